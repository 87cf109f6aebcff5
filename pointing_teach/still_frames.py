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

"""A still scene from the last few camera frames: their mean, pixel by pixel where they agree.

A webcam's sensor noise is new in every frame, and the mean of N frames of a still scene keeps
one over the square root of N of it. Teach and find look at still scenes: a person holds the
pointing hand still for a moment, and objects lie still. Under the realistic world's camera
the noise is what most limits teach's hand test (docs/vision.md, "Averaging still frames").

Nothing that moved is blurred: where a pixel of an older frame differs from the newest frame's
by more than ``AGREEMENT_LEVELS`` in any channel (the hand arriving, the arm passing), the
newest frame's value is kept. An older frame that differs so in more than
``MAX_CHANGED_SHARE`` of its pixels (the light changed, the camera was moved) is left out.
"""

from typing import Sequence

import cv2
import numpy as np

# Two frames' noise differs by sqrt(2) times a frame's: 2-7 grey levels under the realistic
# world's camera (2 levels plus 0.3 sqrt(level)), so a still pixel rarely differs by this.
AGREEMENT_LEVELS = 30
MAX_CHANGED_SHARE = 0.25
# What the localizer and the finder average by default: a tenth of a second at 30 fps.
DEFAULT_STILL_FRAMES = 3


def still_mean(frames: Sequence[np.ndarray]) -> np.ndarray:
    """Return the newest of ``frames`` (the last) averaged with the older ones where they agree.

    All (H, W, 3) uint8 and of one shape; one frame, or frames without pixels, come back as
    the newest is.
    """
    newest = frames[-1]
    if len(frames) == 1 or newest.size == 0:
        return newest
    total = newest.astype(np.float32)
    count = np.ones(newest.shape[:2], np.float32)
    least_agreeing = (1.0 - MAX_CHANGED_SHARE) * count.size
    for frame in frames[:-1]:
        if frame.shape != newest.shape:
            raise ValueError('frames of %s and %s cannot be averaged'
                             % (frame.shape, newest.shape))
        red, green, blue = cv2.split(cv2.absdiff(frame, newest))
        agrees = (cv2.max(cv2.max(red, green), blue) <= AGREEMENT_LEVELS).view(np.uint8)
        if cv2.countNonZero(agrees) < least_agreeing:
            continue
        cv2.accumulate(frame, total, agrees)
        cv2.accumulate(agrees, count)
    return cv2.convertScaleAbs(total / count[:, :, None])
