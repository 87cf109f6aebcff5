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

"""Colour histograms around image points and their intersection."""

import pytest
import torch

from pointing_teach.vision.colours import colour_histograms, histogram_intersection


def uniform(rgb: tuple, height: int = 20, width: int = 30) -> torch.Tensor:
    return torch.tensor(rgb, dtype=torch.float32)[None, :, None, None].expand(
        1, 3, height, width).clone()


def at(image: torch.Tensor, *points: tuple) -> torch.Tensor:
    return colour_histograms(image, torch.tensor([points], dtype=torch.float32))[0]


def test_a_colour_at_bin_centres_fills_one_bin_and_midway_shares_two() -> None:
    # With 4 bins, bin centres lie at 1/8, 3/8, 5/8, 7/8.
    histogram = at(uniform((0.125, 0.625, 0.875)), (15.0, 10.0))[0]
    assert histogram.sum() == pytest.approx(1.0)
    assert histogram[0 * 16 + 2 * 4 + 3] == pytest.approx(1.0)
    histogram = at(uniform((0.25, 0.625, 0.875)), (15.0, 10.0))[0]  # red midway between 0 and 1
    assert histogram[0 * 16 + 2 * 4 + 3] == pytest.approx(0.5, abs=1e-5)
    assert histogram[1 * 16 + 2 * 4 + 3] == pytest.approx(0.5, abs=1e-5)
    assert at(uniform((0.0, 1.0, 0.5)), (15.0, 10.0))[0].max() < 1.0  # 0.5 lies on an edge


def test_only_the_pixels_within_the_radius_count() -> None:
    image = uniform((0.1, 0.1, 0.9), 40, 80)
    rows, cols = torch.meshgrid(torch.arange(40) + 0.5, torch.arange(80) + 0.5, indexing='ij')
    red = torch.hypot(cols - 20.0, rows - 20.0) <= 7.0
    image[0, 0][red], image[0, 2][red] = 0.9, 0.1
    near, far, edge, off = at(image, (20.0, 20.0), (60.0, 20.0), (27.0, 20.0), (-20.0, 20.0))
    red_only, blue_only = at(uniform((0.9, 0.1, 0.1)), (5.0, 5.0))[0], at(uniform(
        (0.1, 0.1, 0.9)), (5.0, 5.0))[0]
    assert torch.allclose(near, red_only) and torch.allclose(far, blue_only)
    assert 0.3 < float(histogram_intersection(edge, red_only)) < 0.7
    assert float(off.sum()) == 0.0  # a point off the image sees nothing


def test_intersection_is_one_for_alike_and_zero_for_disjoint_histograms() -> None:
    first, second = at(uniform((0.9, 0.1, 0.1)), (5.0, 5.0), (25.0, 15.0))
    other = at(uniform((0.1, 0.9, 0.1)), (5.0, 5.0))[0]
    assert float(histogram_intersection(first, second)) == pytest.approx(1.0)
    assert float(histogram_intersection(first, other)) == 0.0


def test_fewer_than_two_bins_are_refused() -> None:
    with pytest.raises(ValueError, match='at least 2 bins'):
        colour_histograms(uniform((0.5, 0.5, 0.5)), torch.zeros(1, 1, 2), bins=1)
