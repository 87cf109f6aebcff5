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


"""Hands-free teaching's decision: once per steady gesture, again only after the hand left."""

import pytest

from pointing_teach.hold_still import HoldStill


def feed(hold: HoldStill, samples):
    """Return the times at which ``hold`` said "teach" for (time, pixel, confidence) samples."""
    return [now for now, pixel, confidence in samples if hold.update(pixel, confidence, now)]


def test_a_hand_held_still_teaches_once_after_the_hold_time():
    hold = HoldStill(hold_s=1.0, radius_px=5.0, min_confidence=0.3)
    samples = [(t * 0.25, (100.0 + (t % 2), 50.0), 0.8) for t in range(20)]
    assert feed(hold, samples) == [1.0]


def test_it_teaches_again_only_after_the_hand_left_and_settled_anew():
    hold = HoldStill(hold_s=1.0, radius_px=5.0, min_confidence=0.3)
    still = [(t * 0.5, (100.0, 50.0), 0.8) for t in range(5)]          # taught at 1.0
    away = [(3.0, (100.0, 50.0), 0.1)]                                  # no confident hand
    back = [(3.5 + t * 0.5, (100.0, 50.0), 0.8) for t in range(4)]      # taught at 4.5
    other = [(6.0 + t * 0.5, (200.0, 90.0), 0.8) for t in range(4)]     # taught at 7.0
    assert feed(hold, still + away + back + other) == [1.0, 4.5, 7.0]


def test_a_wandering_or_unsure_hand_never_teaches():
    hold = HoldStill(hold_s=1.0, radius_px=5.0, min_confidence=0.3)
    wandering = [(t * 0.25, (100.0 + 6.0 * t, 50.0), 0.9) for t in range(20)]
    unsure = [(10.0 + t * 0.25, (100.0, 50.0), 0.2) for t in range(20)]
    assert feed(hold, wandering + unsure) == []


def test_reset_forgets_the_gesture():
    hold = HoldStill(hold_s=0.5, radius_px=5.0, min_confidence=0.0)
    assert feed(hold, [(0.0, (1.0, 1.0), 0.5), (0.6, (1.0, 1.0), 0.5)]) == [0.6]
    hold.reset()
    assert feed(hold, [(0.7, (1.0, 1.0), 0.5), (1.3, (1.0, 1.0), 0.5)]) == [1.3]


def test_nonsense_settings_are_refused():
    with pytest.raises(ValueError, match='positive'):
        HoldStill(hold_s=0.0, radius_px=5.0, min_confidence=0.3)
