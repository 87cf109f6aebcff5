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

from pointing_teach.vision.patches import (foreground_masks, object_patches, patch_correlation,
                                           RADIUS_PX, size_ratios)

HEIGHT, WIDTH = 80, 90


def backdrop(rgb: tuple, ramp: float = 0.0) -> torch.Tensor:
    """A (1, 3, H, W) surface of one colour, brightening by ``ramp`` from left to right."""
    xs = torch.linspace(0.0, ramp, WIDTH)[None, None, None, :]
    return (torch.tensor(rgb)[None, :, None, None] + xs).expand(1, 3, HEIGHT, WIDTH).clone()


def with_object(image: torch.Tensor, centre: tuple, scale: float = 1.0,
                stripe: bool = True) -> torch.Tensor:
    """Paint a 22 px disc ``scale`` times its size at ``centre``: a red-green ramp, a blue half
    and (``stripe``) a dark stripe across its top, as an emoji has parts."""
    ys, xs = torch.meshgrid(torch.arange(HEIGHT) + 0.5, torch.arange(WIDTH) + 0.5, indexing='ij')
    u, v = (xs - centre[0]) / scale, (ys - centre[1]) / scale
    inside = u * u + v * v <= 11.0 ** 2
    colour = torch.stack([torch.full_like(u, 0.85), 0.2 + 0.6 * (u + 11) / 22,
                          torch.where(v > 0, 0.8, 0.2)])
    if stripe:
        colour = torch.where(((v > -8) & (v < -5))[None], torch.tensor(0.05), colour)
    out = image.clone()
    out[0] = torch.where(inside[None], colour, image[0])
    return out


def taught_patch(image: torch.Tensor, centre: tuple) -> torch.Tensor:
    return object_patches(image, torch.tensor([centre]))


def correlation(image: torch.Tensor, patch: torch.Tensor, point: tuple,
                max_scale: float = 1.0) -> float:
    return float(patch_correlation(image, torch.tensor([[point]]), patch, max_scale)[0, 0])


GREY = (0.45, 0.45, 0.45)


def test_a_patch_holds_the_pixels_around_a_pixel_centre() -> None:
    image = torch.rand(1, 3, HEIGHT, WIDTH)
    patch = object_patches(image, torch.tensor([[40.5, 30.5]]))
    side = 2 * RADIUS_PX + 1
    assert patch.shape == (1, 3, side, side)
    assert torch.allclose(patch[0], image[0, :, 16:45, 26:55], atol=1e-5)


def test_the_foreground_is_the_object_and_a_flat_square_is_taken_whole() -> None:
    image = with_object(backdrop(GREY), (40.0, 40.0))
    mask = foreground_masks(taught_patch(image, (40.0, 40.0)))[0]
    truth = (with_object(backdrop((0.0, 0.0, 0.0)), (40.0, 40.0), stripe=False)
             != 0).any(1)[0, 26:55, 26:55].float()
    assert float((mask * truth).sum() / torch.maximum(mask, truth).sum()) > 0.9  # IoU
    assert foreground_masks(taught_patch(backdrop(GREY), (40.0, 40.0))).min() == 1.0


def test_the_taught_object_correlates_fully_on_another_surface_and_a_lookalike_does_not() -> None:
    patch = taught_patch(with_object(backdrop(GREY), (40.0, 40.0)), (40.0, 40.0))
    elsewhere = with_object(backdrop((0.1, 0.5, 0.3), ramp=0.3), (45.0, 38.0))
    # Bilinear samples between pixel centres blend the disc's edge with its surface.
    assert correlation(elsewhere, patch, (45.0, 38.0)) == pytest.approx(1.0, abs=0.01)
    assert correlation(elsewhere, patch, (48.0, 41.0)) == pytest.approx(1.0, abs=0.01)  # 3 px
    assert correlation(elsewhere, patch, (55.0, 38.0)) < 0.9  # 10 px off
    plain = with_object(backdrop(GREY), (40.0, 40.0), stripe=False)  # no stripe on top
    assert correlation(plain, patch, (40.0, 40.0)) < 0.9


def test_brightness_and_contrast_do_not_change_the_correlation() -> None:
    taught = with_object(backdrop(GREY), (40.0, 40.0))
    patch = taught_patch(taught, (40.0, 40.0))
    assert correlation(0.5 * taught + 0.2, patch, (40.0, 40.0)) == pytest.approx(1.0, abs=1e-3)
    assert correlation(1.0 - taught, patch, (40.0, 40.0)) < 0.5  # a negative is no match


def test_a_larger_object_is_matched_within_the_size_ratios() -> None:
    patch = taught_patch(with_object(backdrop(GREY), (40.0, 40.0)), (40.0, 40.0))
    larger = with_object(backdrop(GREY), (45.0, 40.0), scale=1.3)
    at_one_size = correlation(larger, patch, (45.0, 40.0))
    over_sizes = correlation(larger, patch, (45.0, 40.0), max_scale=1.36)
    assert over_sizes > 0.95 and at_one_size < over_sizes - 0.03


def test_flat_pixels_correlate_zero_and_points_off_the_image_are_finite() -> None:
    flat = backdrop(GREY)
    patch = taught_patch(flat, (40.0, 40.0))
    assert correlation(with_object(flat, (40.0, 40.0)), patch, (40.0, 40.0)) == 0.0
    edge = taught_patch(with_object(flat, (40.0, 40.0)), (40.0, 40.0))
    assert math.isfinite(correlation(flat, edge, (-30.0, 95.0)))


def test_size_ratios_are_spaced_in_log_either_way() -> None:
    assert size_ratios(1.0).tolist() == [1.0]
    ratios = size_ratios(1.36, steps=9)
    assert len(ratios) == 9 and float(ratios[4]) == pytest.approx(1.0)
    assert float(ratios[0] * ratios[-1]) == pytest.approx(1.0)
    assert float(ratios[-1]) == pytest.approx(1.36)
    with pytest.raises(ValueError, match='max_scale must be a finite number >= 1'):
        size_ratios(0.8)
