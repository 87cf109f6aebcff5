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

"""Teach and find see the mean of a still scene's frames; what moved is not blurred."""

import numpy as np
import pytest

from pointing_teach.still_frames import AGREEMENT_LEVELS, MAX_CHANGED_SHARE, still_mean

SCENE = np.random.default_rng(0).integers(20, 236, (60, 80, 3)).astype(np.float32)


def frames(count: int, sigma: float = 5.0, seed: int = 1) -> list:
    """``count`` frames of SCENE, each with new Gaussian noise of ``sigma`` grey levels."""
    rng = np.random.default_rng(seed)
    return [np.clip(SCENE + rng.normal(0, sigma, SCENE.shape) + 0.5, 0, 255).astype(np.uint8)
            for _ in range(count)]


def noise(image: np.ndarray, rows: slice = slice(None)) -> float:
    return float(np.std(image[rows].astype(np.float32) - SCENE[rows]))


def test_the_mean_of_a_still_scene_keeps_one_over_the_root_of_the_frames_noise():
    still = frames(4)
    assert noise(still_mean(still)) == pytest.approx(noise(still[-1]) / 2, rel=0.1)


def test_one_frame_comes_back_as_it_is():
    (only,) = frames(1)
    assert still_mean([only]) is only


def test_what_moved_keeps_the_newest_frame_s_pixels():
    older, newest = frames(2)
    newest[10:30, 20:40] = 255  # a hand arrived
    mean = still_mean([older, newest])
    assert np.array_equal(mean[10:30, 20:40], newest[10:30, 20:40])
    assert noise(mean, slice(40, None)) < 0.8 * noise(newest, slice(40, None))


def test_a_frame_that_changed_in_over_a_quarter_of_its_pixels_is_left_out():
    _, newest = frames(2, sigma=0.0)
    changed = np.where(newest < 128, newest + 2 * AGREEMENT_LEVELS, newest - 2 * AGREEMENT_LEVELS)
    agreeing = int(len(newest) * (1 - MAX_CHANGED_SHARE)) - 1  # rows, just too few
    changed[:agreeing] = np.clip(newest[:agreeing].astype(np.int16) + 4, 0, 255)
    assert np.array_equal(still_mean([changed, newest]), newest)
    changed[agreeing:agreeing + 2] = newest[agreeing:agreeing + 2]  # now just enough
    assert not np.array_equal(still_mean([changed, newest]), newest)


def test_a_frame_that_agrees_in_most_pixels_is_averaged_where_it_agrees():
    older, newest = frames(2, sigma=0.0)
    older[:10] = 0
    older[10:] = newest[10:] + (newest[10:] < 128) * 4  # agrees within the levels
    mean = still_mean([older, newest])
    assert np.array_equal(mean[:10], newest[:10])
    assert np.array_equal(mean[10:], newest[10:] + (newest[10:] < 128) * 2)


def test_frames_of_two_sizes_are_refused():
    with pytest.raises(ValueError, match='cannot be averaged'):
        still_mean([np.zeros((4, 4, 3), np.uint8), np.zeros((4, 5, 3), np.uint8)])
