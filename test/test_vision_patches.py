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

"""The taught object's pixels and their correlation around the finder's candidates."""

import math

import pytest
import torch

from pointing_teach.vision.patches import (object_patches, patch_correlation, RADIUS_PX,
                                           size_ratios)


def pattern(centre: tuple, scale: float = 1.0, height: int = 80, width: int = 90) -> torch.Tensor:
    """A smooth coloured pattern (1, 3, H, W) around ``centre``, ``scale`` times its own size."""
    ys, xs = torch.meshgrid(torch.arange(height) + 0.5, torch.arange(width) + 0.5, indexing='ij')
    u, v = (xs - centre[0]) / scale, (ys - centre[1]) / scale
    blob = torch.exp(-(u * u + (v - 2) ** 2) / 30.0)
    return torch.stack([0.5 + 0.4 * blob * torch.cos(u / 3.0),
                        0.3 + 0.5 * blob * torch.sin(v / 2.5),
                        0.2 + 0.3 * torch.exp(-((u + 4) ** 2 + v * v) / 12.0)])[None]


def correlation(image: torch.Tensor, patch: torch.Tensor, point: tuple,
                max_scale: float = 1.0) -> float:
    return float(patch_correlation(image, torch.tensor([[point]]), patch, max_scale)[0, 0])


def test_a_patch_holds_the_pixels_around_a_pixel_centre() -> None:
    image = torch.rand(1, 3, 30, 40)
    patch = object_patches(image, torch.tensor([[20.5, 12.5]]))
    side = 2 * RADIUS_PX + 1
    assert patch.shape == (1, 3, side, side)
    assert torch.allclose(patch[0], image[0, :, 4:21, 12:29], atol=1e-5)


def test_the_taught_pixels_correlate_fully_where_they_moved_within_the_shifts() -> None:
    taught = pattern((40.0, 40.0))
    patch = object_patches(taught, torch.tensor([[40.0, 40.0]]))
    moved = pattern((47.0, 38.0))
    # The candidate lies 3 px right and 2 px up of the pattern's centre: within 4 px.
    assert correlation(moved, patch, (44.0, 40.0)) == pytest.approx(1.0, abs=1e-4)
    assert correlation(moved, patch, (37.0, 38.0)) < 0.9  # 10 px off


def test_brightness_and_contrast_do_not_change_the_correlation() -> None:
    taught = pattern((40.0, 40.0))
    patch = object_patches(taught, torch.tensor([[40.0, 40.0]]))
    assert correlation(0.5 * taught + 0.2, patch, (40.0, 40.0)) == pytest.approx(1.0, abs=1e-4)
    assert correlation(1.0 - taught, patch, (40.0, 40.0)) < 0.5  # a negative is no match


def test_a_larger_object_is_matched_within_the_size_ratios() -> None:
    patch = object_patches(pattern((40.0, 40.0)), torch.tensor([[40.0, 40.0]]))
    larger = pattern((45.0, 40.0), scale=1.3)
    at_one_size = correlation(larger, patch, (45.0, 40.0))
    over_sizes = correlation(larger, patch, (45.0, 40.0), max_scale=1.36)
    assert over_sizes > 0.99 and at_one_size < over_sizes - 0.02


def test_flat_pixels_correlate_zero_and_points_off_the_image_are_finite() -> None:
    flat = torch.full((1, 3, 40, 40), 0.3)
    patch = object_patches(flat, torch.tensor([[20.0, 20.0]]))
    assert correlation(pattern((20.0, 20.0), height=40, width=40), patch, (20.0, 20.0)) == 0.0
    edge = object_patches(pattern((20.0, 20.0), height=40, width=40), torch.tensor([[20.0, 20.0]]))
    assert math.isfinite(correlation(flat, edge, (-30.0, 55.0)))


def test_size_ratios_are_spaced_in_log_either_way() -> None:
    assert size_ratios(1.0).tolist() == [1.0]
    ratios = size_ratios(1.36, steps=9)
    assert len(ratios) == 9 and float(ratios[4]) == pytest.approx(1.0)
    assert float(ratios[0] * ratios[-1]) == pytest.approx(1.0)
    assert float(ratios[-1]) == pytest.approx(1.36)
    with pytest.raises(ValueError, match='max_scale must be a finite number >= 1'):
        size_ratios(0.8)
