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

"""Colour histograms of the pixels around image points, compared by their intersection.

The network is trained to tolerate colour changes (every training sprite is recoloured, see
docs/vision.md), so that what it learns of shapes carries over to new objects; the colours that
tell a look-alike of another identity from the taught object are then best compared directly.
The finder weighs this comparison into the choice among its best candidates (:mod:`.views`).

A histogram has ``bins ** 3`` bins over RGB. Each pixel's weight is shared trilinearly among
the 8 nearest bin centres, so a colour near a bin edge, or a small change of lighting, moves
weight gradually instead of jumping a bin. Only the pixels whose centres lie within
``radius_px`` of the point count (inside an object of the training scale, 22-30 px), and the
histogram sums to 1 (all zeros for a point off the image).
"""

import itertools
import math

import torch

BINS = 4
RADIUS_PX = 6.0


def colour_histograms(images: torch.Tensor, points: torch.Tensor, bins: int = BINS,
                      radius_px: float = RADIUS_PX) -> torch.Tensor:
    """Return (B, N, bins ** 3) histograms of images (B, 3, H, W) in [0, 1] at points (B, N, 2).

    Points are (x, y) in continuous pixels: pixel (col, row) is centred on (col + 0.5, row + 0.5).
    """
    if bins < 2:
        raise ValueError('a colour histogram needs at least 2 bins per channel, not %r' % bins)
    batch, _, height, width = images.shape
    reach = int(math.ceil(radius_px))
    offsets = torch.arange(-reach, reach + 1, device=images.device)
    cols = points[..., 0].floor().long()[..., None, None] + offsets[None, :]  # (B, N, 1, S)
    rows = points[..., 1].floor().long()[..., None, None] + offsets[:, None]  # (B, N, S, 1)
    inside = (torch.hypot(cols + 0.5 - points[..., 0, None, None],
                          rows + 0.5 - points[..., 1, None, None]) <= radius_px) & \
        (cols >= 0) & (cols < width) & (rows >= 0) & (rows < height)
    flat = (rows.clamp(0, height - 1) * width + cols.clamp(0, width - 1)).flatten(1)
    pixels = torch.gather(images.flatten(2), 2, flat[:, None].expand(-1, 3, -1))  # (B, 3, P)
    position = (pixels * bins - 0.5).clamp(0, bins - 1)
    low = position.floor().clamp(max=bins - 2)
    share = position - low  # (B, 3, P): the weight of the upper bin, per channel
    up = torch.tensor(list(itertools.product((0, 1), repeat=3)), device=images.device)  # (8, 3)
    weight = torch.where(up[None, :, :, None].bool(), share[:, None], 1 - share[:, None]).prod(2)
    weight = weight * inside.flatten(1)[:, None].to(images.dtype)  # (B, 8, P)
    strides = torch.tensor([bins * bins, bins, 1], device=images.device)
    index = ((low.long()[:, None] + up[None, :, :, None]) * strides[:, None]).sum(2)
    block = torch.arange(points.shape[1], device=images.device).repeat_interleave(
        offsets.numel() ** 2) * bins ** 3  # each point's own bins
    histograms = images.new_zeros(batch, points.shape[1] * bins ** 3).scatter_add_(
        1, (index + block).flatten(1), weight.flatten(1))
    histograms = histograms.view(batch, points.shape[1], bins ** 3)
    return histograms / histograms.sum(-1, keepdim=True).clamp(min=1e-12)


def histogram_intersection(first: torch.Tensor, second: torch.Tensor) -> torch.Tensor:
    """Return the shared weight of two (broadcastable) histograms (..., M): 1 alike, 0 disjoint."""
    return torch.minimum(first, second).sum(-1)
