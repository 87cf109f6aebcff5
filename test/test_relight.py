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

"""Find sees its frame in the light the object was taught in."""

import math
import warnings

import numpy as np
import pytest

from pointing_teach.relight import (frame_light, light_gains, MAX_GAIN, relit, relit_view,
                                    SAMPLE_STEP)
from pointing_teach.sim.optics import gain_map, Light
from pointing_teach.table_view import RawView


def table(seed: int = 0) -> np.ndarray:
    """A textured table with a few bright objects on it, (120, 160, 3) uint8."""
    rng = np.random.default_rng(seed)
    image = np.clip(rng.normal([140, 110, 90], 12, (120, 160, 3)), 0, 255)
    for x, y in rng.integers(10, 100, (4, 2)):
        image[y:y + 12, x:x + 12] = rng.integers(0, 256, 3)
    return image.astype(np.uint8)


def lit(image: np.ndarray, light: Light) -> np.ndarray:
    falloff = np.ones(image.shape[:2] + (1,), np.float32)
    return np.clip(image * gain_map(light, falloff) + 0.5, 0, 255).astype(np.uint8)


def test_a_drift_of_exposure_and_white_balance_is_undone():
    scene = table()
    taught = frame_light(lit(scene, Light(1.2, (0.95, 1.0, 1.08))))
    later = lit(scene, Light(0.75, (1.08, 0.93, 0.96)))
    back = relit(later, taught)
    expected = lit(scene, Light(1.2, (0.95, 1.0, 1.08)))
    # Within the rounding of two 8-bit quantizations, not the 30-40 % the drift moved it.
    assert np.abs(later.astype(int) - expected).mean() > 20
    assert np.abs(back.astype(int) - expected).mean() < 1.5
    assert back.dtype == np.uint8 and back.shape == later.shape


def test_the_same_light_leaves_the_frame_alone():
    scene = table(1)
    assert np.array_equal(relit(scene, frame_light(scene)), scene)
    assert relit(scene, None) is scene


@pytest.mark.parametrize('shape', [(120, 160, 3), (121, 157, 3), (5, 3, 3), (1, 1, 3)])
def test_the_light_is_each_channel_s_median_of_the_sampled_pixels(shape):
    # Odd and even counts of sampled pixels: an even count's median is the two middle ones' mean.
    frame = np.random.default_rng(sum(shape)).integers(0, 256, shape, dtype=np.uint8)
    frame[..., 1] //= 3
    sample = frame[::SAMPLE_STEP, ::SAMPLE_STEP].reshape(-1, 3)
    assert frame_light(frame) == tuple(np.median(sample, axis=0))


def test_a_window_relit_by_its_frame_s_light_is_that_window_of_the_relit_frame():
    scene = lit(table(2), Light(0.8, (1.05, 1.0, 0.9)))
    taught = frame_light(table(2))
    window = scene[30:90, 40:100]
    assert np.array_equal(relit(window, taught, frame_light(scene)),
                          relit(scene, taught)[30:90, 40:100])
    assert not np.array_equal(relit(window, taught), relit(scene, taught)[30:90, 40:100])


def test_a_view_of_a_frame_is_relit_by_the_frame_s_light():
    scene = lit(table(2), Light(0.8, (1.05, 1.0, 0.9)))
    taught, view = frame_light(table(2)), RawView((160, 120))
    assert np.array_equal(relit_view(view, scene, taught, (40, 30, 100, 90)),
                          relit(scene, taught)[30:90, 40:100])
    assert relit_view(view, scene, None, (40, 30, 100, 90)).base is scene  # the warp as it is


@pytest.mark.parametrize('light', [(200.0, 200.0, 200.0), (3.0, 100.0, 100.0)])
def test_beyond_a_drift_the_frame_is_left_as_it_is(light):
    # More than MAX_GAIN darker, or a channel too dark to measure: another scene, not a drift.
    dark = np.full((40, 40, 3), 200.0 / (MAX_GAIN + 0.5), np.float32).astype(np.uint8)
    assert light_gains(light, frame_light(dark)) is None
    assert relit(dark, light) is dark


def test_a_frame_without_pixels_is_left_as_it_is():
    # An empty Image message reaches the finder as an (0, W, 3) frame; it is refused by size
    # after this, and must not make NaN medians (and their warnings) on the way.
    empty = np.zeros((0, 5, 3), np.uint8)
    with warnings.catch_warnings():
        warnings.simplefilter('error')
        assert relit(empty, (100.0, 100.0, 100.0)) is empty


def test_a_window_of_a_frame_without_pixels_is_left_as_it_is():
    # A frame without pixels has no light (NaN): a window relit by it is not made NaN.
    assert all(math.isnan(level) for level in frame_light(np.zeros((0, 5, 3), np.uint8)))
    window = table(3)[:40, :40]
    assert relit(window, (100.0, 100.0, 100.0), (math.nan,) * 3) is window


def test_a_light_is_three_levels():
    with pytest.raises(ValueError, match='three channel levels'):
        light_gains((1.0, 2.0), (1.0, 2.0, 3.0))
