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

"""The taught object's pixels, correlated with the image around the finder's candidates.

Teach keeps the square of (2 ``RADIUS_PX`` + 1)^2 pixels centred on the object's location, large
enough to hold a whole object of the training scale (22-30 px). Its foreground is the pixels whose
colour lies farther than ``FOREGROUND_DISTANCE`` from the median colour of the square's border,
the surface the object lies on (:func:`foreground_masks`). Find samples the search image around a
candidate on grids of several steps, one per size ratio the object may have between the two
images (up to ``max_scale`` either way), and correlates each with the taught square over its
foreground only, at every shift of up to ``SHIFT_PX`` grid steps; the answer is the best
correlation. The correlation is zero-normalised per channel under the foreground and summed over
R, G and B, so it ignores brightness and contrast, and whatever surrounds the object, and is 1
for the same pixels. Why: the look-alikes that pass for a taught object are mostly other emojis
of its kind (another person of the same skin tone) whose feature vectors and colours are close;
their pixels often still differ, and often at the object's edge (a frame, a hat), where a square
that is not masked holds as much of the backdrop as of the object (docs/vision.md). The object
must keep its orientation between teach and find: the squares are not turned.

Images are (B, 3, H, W) in [0, 1] and points (x, y) in continuous pixels (pixel (col, row) is
centred on (col + 0.5, row + 0.5)); samples outside an image repeat its border.
"""

import math
from typing import Union

import torch
import torch.nn.functional as F

RADIUS_PX = 14
SHIFT_PX = 4
SCALE_STEPS = 9
BORDER_PX = 2
# RGB distance in [0, 1] units from the border's median colour: above the backdrops' texture
# (up to about 0.12 per channel in the training scenes) and the pixel noise.
FOREGROUND_DISTANCE = 0.25
# A square with fewer foreground pixels than this is correlated whole: the object does not
# stand out from its surface, and its pixels still say something.
MIN_FOREGROUND = 20
# Below this spread (the root of the summed squared deviations, in units of the [0, 1] pixel
# range) a square has no pattern to correlate, and its correlation is 0: one 8-bit step on one
# pixel is 0.004.
_FLAT = 1e-3


def sampled_squares(images: torch.Tensor, centres: torch.Tensor, half: int,
                    step: torch.Tensor) -> torch.Tensor:
    """Return (B, N, 3, S, S), S = 2 half + 1: images sampled bilinearly around centres (B, N, 2).

    ``step`` (N,) is each square's grid step in pixels (1 samples the image at its own scale).
    """
    batch, count = centres.shape[:2]
    height, width = images.shape[-2:]
    side = 2 * half + 1
    offsets = torch.arange(-half, half + 1, dtype=images.dtype, device=images.device)
    offsets = offsets[None, :] * step[:, None].to(images.dtype)  # (N, S)
    xs = (centres[..., 0, None] + offsets) * (2.0 / width) - 1.0  # (B, N, S)
    ys = (centres[..., 1, None] + offsets) * (2.0 / height) - 1.0
    grid = torch.stack([xs[:, :, None, :].expand(-1, -1, side, -1),
                        ys[:, :, :, None].expand(-1, -1, -1, side)], -1)  # (B, N, S, S, 2)
    squares = F.grid_sample(images, grid.view(batch, count * side, side, 2),
                            mode='bilinear', padding_mode='border', align_corners=False)
    return squares.view(batch, 3, count, side, side).transpose(1, 2)


def turned_grid(centres: torch.Tensor, degrees: torch.Tensor, offsets: torch.Tensor,
                scale: Union[float, torch.Tensor] = 1.0) -> torch.Tensor:
    """Return (B, N, S, S, 2): where a grid of ``offsets`` (S,) turned about centres lies.

    Point (row i, column j) of grid n of image b is the image point that an image turned by
    ``degrees[b, n]`` (clockwise on screen) about ``centres[b, n]`` (B, N, 2), and magnified
    ``scale`` times (a number, or (B, N)), shows at centre + (offsets[j], offsets[i]):
    centre + R(-degrees) (offsets[j], offsets[i]) / scale.
    """
    radians = torch.deg2rad(degrees.to(offsets.dtype))[..., None, None]  # (B, N, 1, 1)
    shrink = 1.0 / torch.as_tensor(scale, dtype=offsets.dtype, device=offsets.device
                                   ).expand(degrees.shape)[..., None, None]
    cos, sin = radians.cos() * shrink, radians.sin() * shrink
    dx, dy = offsets[None, None, None, :], offsets[None, None, :, None]
    return torch.stack([centres[..., 0, None, None] + cos * dx + sin * dy,
                        centres[..., 1, None, None] - sin * dx + cos * dy], -1)


def turned_squares(images: torch.Tensor, centres: torch.Tensor, degrees: torch.Tensor,
                   side: int, scale: Union[float, torch.Tensor] = 1.0) -> torch.Tensor:
    """Return (B, N, 3, S, S), S = ``side``: images seen turned by ``degrees`` about centres.

    Square n of image b shows image b turned by ``degrees[b, n]`` (clockwise on screen) about
    ``centres[b, n]`` (B, N, 2), which lies at the square's centre, and magnified ``scale``
    times (a number, or (B, N)); sampled bilinearly.
    """
    batch, count = centres.shape[:2]
    height, width = images.shape[-2:]
    offsets = torch.arange(side, dtype=images.dtype, device=images.device) + 0.5 - side / 2.0
    points = turned_grid(centres, degrees, offsets, scale)
    grid = points * images.new_tensor([2.0 / width, 2.0 / height]) - 1.0
    squares = F.grid_sample(images, grid.view(batch, count * side, side, 2), mode='bilinear',
                            padding_mode='border', align_corners=False)
    return squares.view(batch, 3, count, side, side).transpose(1, 2)


def object_patches(images: torch.Tensor, points: torch.Tensor,
                   radius_px: int = RADIUS_PX) -> torch.Tensor:
    """Return (B, 3, S, S), S = 2 radius_px + 1: the pixels of images around points (B, 2)."""
    return sampled_squares(images, points[:, None], radius_px, images.new_ones(1))[:, 0]


def size_ratios(max_scale: float, steps: int = SCALE_STEPS) -> torch.Tensor:
    """Return the ``steps`` ratios spaced evenly in log from 1 / max_scale to max_scale.

    A ``max_scale`` of 1 (objects keep their size) gives the single ratio 1.
    """
    if not 1.0 <= max_scale < float('inf'):
        raise ValueError('max_scale must be a finite number >= 1, not %r' % max_scale)
    if max_scale == 1.0:
        return torch.ones(1)
    return torch.linspace(-math.log(max_scale), math.log(max_scale), steps).exp()


def foreground_masks(patches: torch.Tensor, distance: float = FOREGROUND_DISTANCE
                     ) -> torch.Tensor:
    """Return (B, S, S) masks of patches (B, 3, S, S): 1 on the object, 0 on its surface.

    The surface's colour is the median of the outer ``BORDER_PX`` pixels of each square; a
    square with fewer than ``MIN_FOREGROUND`` pixels farther than ``distance`` from it is all
    foreground.
    """
    side = patches.shape[-1]
    inner = torch.zeros(side, side, dtype=torch.bool, device=patches.device)
    inner[BORDER_PX:side - BORDER_PX, BORDER_PX:side - BORDER_PX] = True
    surface = patches.flatten(2)[:, :, ~inner.flatten()].median(2).values  # (B, 3)
    # The squared distance: a norm over the channel axis took a fifth of find's pixel test.
    squared = (patches - surface[:, :, None, None]).square().sum(1)
    masks = (squared > distance * distance).to(patches.dtype)
    whole = masks.flatten(1).sum(1) < MIN_FOREGROUND
    return torch.where(whole[:, None, None], torch.ones_like(masks), masks)


def patch_correlation(images: torch.Tensor, points: torch.Tensor, patches: torch.Tensor,
                      max_scale: float = 1.0, shift_px: int = SHIFT_PX) -> torch.Tensor:
    """Return (B, K): the best correlation of patches (B, 3, S, S) around points (B, K, 2).

    Over each patch's foreground (:func:`foreground_masks`), the best over the size ratios of
    :func:`size_ratios` and the shifts of up to ``shift_px`` grid steps (module docstring);
    in [-1, 1].
    """
    batch, count = points.shape[:2]
    side = patches.shape[-1]
    ratios = size_ratios(max_scale).to(images.device)
    regions = sampled_squares(images, points.repeat_interleave(len(ratios), 1),
                              (side - 1) // 2 + shift_px, ratios.repeat(count))
    regions = regions.reshape(-1, 3, *regions.shape[-2:])  # (B * K * Z, 3, L, L)
    per_region = len(regions) // batch
    masks = foreground_masks(patches)[:, None]  # (B, 1, S, S)
    weight = masks.flatten(1).sum(1)  # (B,)
    mean = (patches * masks).flatten(2).sum(2) / weight[:, None]
    template = (patches - mean[:, :, None, None]) * masks
    # Grouped convolutions, one group per region and channel: the cross terms with the
    # template, then each window's masked sums of the pixels per channel and of their
    # squares over the channels (a plain avg_pool2d over the windows took six times as long
    # on these CPUs).
    cross = F.conv2d(regions.reshape(1, -1, *regions.shape[-2:]),
                     template.repeat_interleave(per_region, 0).reshape(-1, 1, side, side),
                     groups=3 * len(regions)).view(len(regions), 3, -1).sum(1)
    both = torch.cat([regions, regions.square().sum(1, keepdim=True)], 1)
    sums = F.conv2d(both.reshape(1, -1, *both.shape[-2:]),
                    masks.repeat_interleave(4 * per_region, 0), groups=4 * len(regions)
                    ).view(len(regions), 4, -1)
    counts = weight.repeat_interleave(per_region)[:, None]
    spread = (sums[:, 3] - sums[:, :3].square().sum(1) / counts).clamp(min=0).sqrt()
    norm = template.flatten(1).norm(dim=1).repeat_interleave(per_region)[:, None]
    correlation = torch.where((spread > _FLAT) & (norm > _FLAT),
                              cross / (spread * norm).clamp(min=_FLAT * _FLAT),
                              torch.zeros_like(cross))
    return correlation.max(1).values.view(batch, count, -1).max(2).values
