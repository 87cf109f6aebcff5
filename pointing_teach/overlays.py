# Copyright 2026 The pointing_teach authors
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""Pictures of what the model attended to, drawn on the camera image (ROS-free).

The maps of the model are at feature-map resolution: cell (row i, column j) is centred on image
pixel (``CELL_OFFSET + STRIDE * j``, ``CELL_OFFSET + STRIDE * i``). They are drawn in place on an
RGB copy of the image, so an overlay has the size of the image it explains.
"""

import math
from typing import Sequence, Tuple, TYPE_CHECKING

import cv2
import numpy as np

from pointing_teach.vision.model import CELL_OFFSET, STRIDE

if TYPE_CHECKING:  # only for the hints: the nodes that draw have torch loaded already
    from pointing_teach.vision.inference import FindResult, TeachResult

GREEN = (40, 220, 60)
RED = (230, 40, 40)
YELLOW = (255, 210, 0)


def map_to_image(values: np.ndarray, image_shape: Tuple[int, ...]) -> np.ndarray:
    """Spread a (h, w) feature-map array over an (H, W) float32 image; outside cells get 0.

    Each cell covers the STRIDE x STRIDE square around its centre pixel.
    """
    height, width = image_shape[:2]
    rows, cols = values.shape
    scaled = cv2.resize(values.astype(np.float32), (cols * STRIDE, rows * STRIDE),
                        interpolation=cv2.INTER_LINEAR)
    canvas = np.zeros((height, width), np.float32)
    top = left = int(round(CELL_OFFSET - STRIDE / 2))
    bottom, right = min(height, top + scaled.shape[0]), min(width, left + scaled.shape[1])
    canvas[top:bottom, left:right] = scaled[:bottom - top, :right - left]
    return canvas


def _heat(image: np.ndarray, weights: np.ndarray, strength: float = 0.65) -> np.ndarray:
    """Blend a colour map of ``weights`` (scaled to its own range) over ``image``."""
    low, high = float(weights.min()), float(weights.max())
    level = (weights - low) / (high - low) if high > low else np.zeros_like(weights)
    colours = cv2.applyColorMap((level * 255).astype(np.uint8), cv2.COLORMAP_JET)[..., ::-1]
    alpha = (strength * level)[..., None]
    return (image * (1 - alpha) + colours * alpha).astype(np.uint8)


def _cross(image: np.ndarray, pixel, colour, size: int = 12) -> None:
    x, y = int(round(pixel[0])), int(round(pixel[1]))
    cv2.drawMarker(image, (x, y), colour, cv2.MARKER_CROSS, size * 2, 2)
    cv2.rectangle(image, (x - size, y - size), (x + size, y + size), colour, 1)


def _caption(image: np.ndarray, text: str, colour) -> None:
    cv2.rectangle(image, (0, 0), (image.shape[1], 18), (0, 0, 0), -1)
    cv2.putText(image, text, (4, 13), cv2.FONT_HERSHEY_SIMPLEX, 0.45, colour, 1, cv2.LINE_AA)


def draw_teach_overlay(rgb: np.ndarray, result: 'TeachResult') -> np.ndarray:
    """Draw a teach result on the exemplar: the beam, x_o*, the hand estimate, the object.

    Outside the selected beam (x_m below half its range) the image is darkened.
    """
    image = rgb.copy()
    low, high = float(result.modulation.min()), float(result.modulation.max())
    if high > low:
        outside = map_to_image((result.modulation < (low + high) / 2).astype(np.float32),
                               image.shape) > 0.5
        image[outside] = (image[outside] * 0.45).astype(np.uint8)
    image = _heat(image, map_to_image(result.attention, image.shape))
    hx, hy = result.hand_pixel
    angle = math.radians(result.hand_angle_deg)
    tip = (int(round(hx + 40 * math.cos(angle))), int(round(hy + 40 * math.sin(angle))))
    cv2.circle(image, (int(round(hx)), int(round(hy))), 6, YELLOW, 2)
    cv2.arrowedLine(image, (int(round(hx)), int(round(hy))), tip, YELLOW, 2, tipLength=0.3)
    _cross(image, result.pixel, GREEN)
    _caption(image, 'taught (%.0f, %.0f)  confidence %.2f' % (
        result.pixel[0], result.pixel[1], result.confidence), GREEN)
    return image


def draw_find_overlay(rgb: np.ndarray, result: 'FindResult', found: bool) -> np.ndarray:
    """Draw a find result on the search image: the response and the location found."""
    response = result.response - result.response.min()
    image = _heat(rgb, map_to_image(response, rgb.shape))
    colour = GREEN if found else RED
    _cross(image, result.pixel, colour)
    _caption(image, '%s (%.0f, %.0f)  confidence %.2f' % (
        'found' if found else 'not found', result.pixel[0], result.pixel[1],
        result.confidence), colour)
    return image


def crop_around(rgb: np.ndarray, pixel: Sequence[float], side: int) -> np.ndarray:
    """Return the ``side`` x ``side`` crop centred on ``pixel``, clipped to the image."""
    height, width = rgb.shape[:2]
    half = side // 2
    x, y = int(round(pixel[0])), int(round(pixel[1]))
    left, top = max(0, x - half), max(0, y - half)
    return rgb[top:min(height, y + half), left:min(width, x + half)].copy()
