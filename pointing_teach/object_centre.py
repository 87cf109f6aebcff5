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

"""The centre of an object's pixels around where the model found it, for the arm to go to.

The finder's peak lies on the part of the object that matches the taught feature best, which
need not be its middle: for a long or bent object it can be a centimetre off. The arm wants the
middle. Around the peak the table is locally one colour, so the object's pixels are those that
differ from the colour of a rim around them; their centroid is the answer. It is refused, and the
peak kept, where that segmentation does not look like one object: no pixels at the peak, a
region reaching the window's edge (a textured table, a neighbour touching it), or too few
pixels. Pixels use the continuous convention of :mod:`pointing_teach.vision.scenes`.
"""

from typing import Optional, Sequence, Tuple

import cv2
import numpy as np

# A pixel is the object's where its colour lies farther from the table's (RGB distance, grey
# levels) than this, and than NOISE_FACTOR times the rim's own noise (the median distance of the
# window's rim from its median colour). Both chosen on training-split tables (docs/vision.md):
# a larger factor loses an object's pale parts on a grainy table.
MIN_CONTRAST = 18.0
NOISE_FACTOR = 2.5
# Pixels of a gap that still count as one object (emoji have outlines and separate parts).
BRIDGE_PX = 2
# The segmented object must cover at least this share of the largest object's square: less is
# mostly one part of an object in several (a sign's letter without its arrows, of the table's
# colour), whose centroid is farther from the middle than the peak. Chosen on training-split
# tables (docs/vision.md).
MIN_AREA_SHARE = 0.25


def object_centre(rgb: np.ndarray, pixel: Sequence[float],
                  size_px: float) -> Optional[Tuple[float, float]]:
    """Return the centroid (x, y) of the object at ``pixel`` in ``rgb``, or None.

    ``rgb`` is (H, W, 3) uint8; ``size_px`` the largest object's side in its pixels. The
    window searched reaches ``size_px`` from ``pixel`` each way, so an object of that size
    whose peak lies less than half its side from its middle is inside it.
    """
    height, width = rgb.shape[:2]
    half = int(round(size_px))
    col, row = int(np.floor(pixel[0])), int(np.floor(pixel[1]))
    x0, y0 = max(0, col - half), max(0, row - half)
    x1, y1 = min(width, col + half + 1), min(height, row + half + 1)
    if not (x0 <= col < x1 and y0 <= row < y1) or min(x1 - x0, y1 - y0) < 8:
        return None
    window = cv2.GaussianBlur(rgb[y0:y1, x0:x1].astype(np.float32), (0, 0), 0.8)
    rim = np.concatenate([window[:2].reshape(-1, 3), window[-2:].reshape(-1, 3),
                          window[2:-2, :2].reshape(-1, 3), window[2:-2, -2:].reshape(-1, 3)])
    table = np.median(rim, axis=0)
    noise = float(np.median(np.linalg.norm(rim - table, axis=1)))
    mask = (np.linalg.norm(window - table, axis=2)
            > max(MIN_CONTRAST, NOISE_FACTOR * noise)).astype(np.uint8)
    side = 2 * BRIDGE_PX + 1
    mask = cv2.morphologyEx(mask, cv2.MORPH_CLOSE, np.ones((side, side), np.uint8))
    count, labels, stats, centroids = cv2.connectedComponentsWithStats(mask, connectivity=8)
    if count < 2:
        return None
    label = _label_at(labels, col - x0, row - y0, size_px / 4)
    if label is None:
        return None
    left, top, w, h, area = stats[label]
    if left == 0 or top == 0 or left + w >= labels.shape[1] or top + h >= labels.shape[0]:
        return None
    if area < MIN_AREA_SHARE * size_px ** 2:
        return None
    cx, cy = centroids[label]
    return float(cx + x0 + 0.5), float(cy + y0 + 0.5)


def _label_at(labels: np.ndarray, col: int, row: int, reach: float) -> Optional[int]:
    """Return the region at (col, row), else the nearest within ``reach`` pixels, else None."""
    if labels[row, col]:
        return int(labels[row, col])
    rows, cols = np.nonzero(labels)
    distances = np.hypot(cols - col, rows - row)
    nearest = int(np.argmin(distances))
    return int(labels[rows[nearest], cols[nearest]]) if distances[nearest] <= reach else None


def answer_pixel(rgb: np.ndarray, pixel: Sequence[float], size_px: float,
                 centre: bool = True) -> Tuple[float, float]:
    """Return the finder's answer for the model's peak ``pixel`` in ``rgb``.

    With ``centre``, that is :func:`object_centre` where it finds one; else, or where it finds
    none, the peak itself.
    """
    middle = object_centre(rgb, pixel, size_px) if centre else None
    return (float(pixel[0]), float(pixel[1])) if middle is None else middle
