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


"""Hands-free teaching: notice a pointing hand that holds still over the same object.

The localizer runs the model on the latest frame a few times a second and feeds each answer
(where the attention peaks, how sure it is) to :class:`HoldStill`. Once the peak has stayed
within ``radius_px`` of where it settled, with enough confidence, for ``hold_s`` seconds, it
says "teach now" once; it says so again only after the hand has left (a confident peak
elsewhere, or no confident peak at all) and settled anew.
"""

import math
from typing import Optional, Tuple

Pixel = Tuple[float, float]


class HoldStill:
    """Decide when a steady pointing gesture should teach, once per gesture."""

    def __init__(self, hold_s: float, radius_px: float, min_confidence: float) -> None:
        if hold_s <= 0 or radius_px <= 0:
            raise ValueError('hold_s and radius_px must be positive, got %r and %r'
                             % (hold_s, radius_px))
        self.hold_s, self.radius_px, self.min_confidence = hold_s, radius_px, min_confidence
        self._anchor: Optional[Pixel] = None
        self._since = 0.0
        self._taught = False

    def update(self, pixel: Pixel, confidence: float, now_s: float) -> bool:
        """Feed one localization at time ``now_s``; return True when it is time to teach."""
        if confidence < self.min_confidence:
            self.reset()
            return False
        if self._anchor is None or math.dist(pixel, self._anchor) > self.radius_px:
            self._anchor, self._since, self._taught = pixel, now_s, False
            return False
        if self._taught or now_s - self._since < self.hold_s:
            return False
        self._taught = True
        return True

    def reset(self) -> None:
        """Forget the gesture (the hand left, or hands-free teaching was switched off)."""
        self._anchor, self._taught = None, False
