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

"""The middle of an object's pixels about the finder's peak, without ROS."""

import numpy as np
import pytest

from pointing_teach.object_centre import answer_pixel, object_centre

SIZE_PX = 30


def table(rng: np.random.Generator, shape=(120, 160)) -> np.ndarray:
    """A table: a slow blue-green gradient with sensor noise, as the simulated one."""
    rows, cols = np.mgrid[0:shape[0], 0:shape[1]]
    rgb = np.stack([20 + 0.1 * cols, 60 + 0.2 * rows, 100 + 0.05 * cols], axis=2)
    return np.clip(rgb + rng.normal(0, 4, rgb.shape), 0, 255).astype(np.uint8)


def draw_l(rgb: np.ndarray, left: int, top: int) -> np.ndarray:
    """Draw an orange L of 24 x 24 px (bars 6 px thick); return its pixels' mask."""
    mask = np.zeros(rgb.shape[:2], bool)
    mask[top:top + 24, left:left + 6] = True
    mask[top + 18:top + 24, left:left + 24] = True
    rgb[mask] = (230, 140, 40)
    return mask


def centroid(mask: np.ndarray) -> np.ndarray:
    rows, cols = np.nonzero(mask)
    return np.array([cols.mean() + 0.5, rows.mean() + 0.5])


def test_the_centre_of_a_bent_object_is_its_pixels_centroid_not_the_peak_on_one_arm():
    rng = np.random.default_rng(0)
    rgb = table(rng)
    mask = draw_l(rgb, 60, 40)
    peak = (63.5, 45.5)  # near the top of the upright bar
    centre = object_centre(rgb, peak, SIZE_PX)
    assert centre is not None
    assert np.hypot(*(np.array(centre) - centroid(mask))) < 0.5
    assert np.hypot(*(np.array(peak) - centroid(mask))) > 8
    assert answer_pixel(rgb, peak, SIZE_PX) == centre
    assert answer_pixel(rgb, peak, SIZE_PX, centre=False) == peak  # centre_on_object off


def test_a_pale_part_on_a_grainy_table_counts_as_the_object_s():
    rows, cols = np.mgrid[0:120, 0:160]
    rgb = np.stack([20 + 0.1 * cols, 60 + 0.2 * rows, 100 + 0.05 * cols], axis=2)
    rgb = rgb + np.random.default_rng(2).normal(0, 13, rgb.shape)
    whole = np.zeros(rgb.shape[:2], bool)
    whole[40:64, 60:84] = True
    rgb[40:64, 60:72] += (120, 60, -60)  # the bright half
    rgb[40:64, 72:84] += (14, 13, 10)  # the pale half: about 23 grey levels off the table
    centre = object_centre(np.clip(rgb, 0, 255).astype(np.uint8), (65.5, 50.5), SIZE_PX)
    assert centre is not None
    assert np.hypot(*(np.array(centre) - centroid(whole))) < 2.5  # 5.7 px with the bright half


def test_a_peak_just_beside_the_object_still_gives_its_centre():
    rng = np.random.default_rng(1)
    rgb = table(rng)
    mask = draw_l(rgb, 60, 40)
    centre = object_centre(rgb, (68.5, 50.5), SIZE_PX)  # 3 px right of the upright bar
    assert centre is not None and np.hypot(*(np.array(centre) - centroid(mask))) < 0.5


@pytest.mark.parametrize('case', ['textured table', 'touching neighbour', 'bare table'])
def test_what_does_not_look_like_one_object_keeps_the_peak(case):
    rng = np.random.default_rng(2)
    rgb = table(rng)
    draw_l(rgb, 60, 40)
    peak = (63.5, 45.5)
    if case == 'textured table':
        rgb[:] = rng.integers(0, 256, rgb.shape, dtype=np.uint8)
    elif case == 'touching neighbour':
        rgb[58:64, 84:130] = (200, 40, 160)  # a long object against the L's foot
    else:
        rgb[:] = table(rng)
    assert object_centre(rgb, peak, SIZE_PX) is None
    assert answer_pixel(rgb, peak, SIZE_PX) == peak


def test_one_part_of_an_object_in_several_keeps_the_peak():
    # A sign's letter among arrows of the table's colour: the letter alone stands out, and its
    # centroid would be farther from the object's middle than the peak on it.
    rng = np.random.default_rng(4)
    rgb = table(rng)
    rgb[45:57, 62:74] = (230, 140, 40)  # 144 px: a sixth of the largest object's square
    assert object_centre(rgb, (66.5, 50.5), SIZE_PX) is None
    rgb[57:70, 62:74] = (230, 140, 40)  # the whole object: 300 px
    assert object_centre(rgb, (66.5, 50.5), SIZE_PX) == pytest.approx((68.0, 57.5), abs=0.5)


def test_an_object_at_the_image_border_is_refused_not_misplaced():
    rng = np.random.default_rng(3)
    rgb = table(rng)
    mask = draw_l(rgb, 0, 40)  # cut by the left edge: its middle is unknown
    assert object_centre(rgb, (3.5, 45.5), SIZE_PX) is None
    rgb = table(rng)
    mask = draw_l(rgb, 4, 4)  # inside, near the corner: the window is clipped
    centre = object_centre(rgb, (7.5, 9.5), SIZE_PX)
    assert centre is not None and np.hypot(*(np.array(centre) - centroid(mask))) < 0.5
