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

"""Show find a frame in the light its object was taught in (ROS-free).

A webcam's automatic exposure and white balance change between the scene an object is taught
in and the scene it is looked for in, by tens of percent (a cloud, a person's arm in view), and
the finder's presence score falls with the change. The table fills most of a frame and stays
the same between the two scenes, so the ratio of the frames' per-channel medians measures the
change: teach records its frame's medians (:func:`frame_light`, stored with the object), and
find scales each channel of its frame by the taught medians over its own (:func:`relit`). On
400 new realistic simulated tables (training split, ``benchmark tables``) the finder then found
96.8 % of the correctly taught objects instead of 93.0 % (docs/vision.md).

A change beyond ``MAX_GAIN`` either way, or a channel too dark to measure, is left as it is:
that is a new scene, not a drift of the light.
"""

import math
from typing import Optional, Tuple

import cv2
import numpy as np

from pointing_teach.table_view import Region, View

Light = Tuple[float, float, float]
# Every SAMPLE_STEP-th pixel of every SAMPLE_STEP-th row: a 640x480 frame in about 0.3 ms.
SAMPLE_STEP = 4
MAX_GAIN = 2.0
# Below this median grey level (of 255) a channel's ratio is mostly sensor noise.
MIN_LEVEL = 8.0


def frame_light(rgb: np.ndarray) -> Light:
    """Return the median of each colour channel of an (H, W, 3) uint8 frame, in grey levels.

    As ``np.median`` gives it (the mean of the two middle values of an even count; NaN for a
    frame without pixels), from the channels' histograms: in under half its time.
    """
    sample = np.ascontiguousarray(rgb[::SAMPLE_STEP, ::SAMPLE_STEP]).reshape(-1, 3)
    count = len(sample)
    if count == 0:
        return (math.nan,) * 3
    levels = []
    for channel in range(3):
        below = np.cumsum(np.bincount(sample[:, channel], minlength=256))
        lower, upper = np.searchsorted(below, [(count - 1) // 2 + 1, count // 2 + 1])
        levels.append((float(lower) + float(upper)) / 2.0)
    return tuple(levels)


def light_gains(taught: Light, light: Light) -> Optional[np.ndarray]:
    """Return the (3,) per-channel factors from ``light`` to ``taught``, or None to leave it."""
    taught_levels, levels = np.asarray(taught, np.float64), np.asarray(light, np.float64)
    if taught_levels.shape != (3,) or levels.shape != (3,):
        raise ValueError('a light is three channel levels, not %r and %r' % (taught, light))
    # not (level >= MIN_LEVEL): NaN, the light of a frame without pixels, is left alone too.
    if not (np.all(levels >= MIN_LEVEL) and np.all(taught_levels >= MIN_LEVEL)):
        return None
    gains = taught_levels / levels
    if np.any(gains > MAX_GAIN) or np.any(gains < 1.0 / MAX_GAIN):
        return None
    return gains


def relit(rgb: np.ndarray, taught: Optional[Light],
          light: Optional[Light] = None) -> np.ndarray:
    """Return an (H, W, 3) uint8 image in the ``taught`` light (the image itself if None).

    ``light`` is the image's own (:func:`frame_light`) unless given: a window cut or warped
    from a frame is relit by the whole frame's light, which costs the lookup of its pixels
    only. An image without pixels (the nodes refuse it by size later) is returned as it is.
    """
    if taught is None or rgb.size == 0:
        return rgb
    gains = light_gains(taught, frame_light(rgb) if light is None else light)
    if gains is None:
        return rgb
    levels = np.arange(256, dtype=np.float64)[:, None] * gains[None, :]
    table = np.clip(levels + 0.5, 0, 255).astype(np.uint8)[:, None, :]  # (256, 1, 3)
    return cv2.LUT(np.ascontiguousarray(rgb), table)


def relit_view(view: View, frame: np.ndarray, taught: Optional[Light],
               region: Optional[Region] = None, light: Optional[Light] = None) -> np.ndarray:
    """Return what find sees of ``frame``: ``view``'s warp of it (or of its ``region``), relit.

    Relit (:func:`relit`) to the ``taught`` light from the whole frame's, ``light`` where given
    (else measured), so that only the warped pixels are looked up; with ``taught`` None the warp
    is returned as it is.
    """
    seen = view.warp(frame, region)
    if taught is None:
        return seen
    return relit(seen, taught, frame_light(frame) if light is None else light)
