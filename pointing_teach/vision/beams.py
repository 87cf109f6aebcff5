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

"""Beam-shaped attention modulation maps (Fig. 3 of the paper) and their differentiable selection.

For a feature map of h x w cells, the paper's bank holds one map per (orientation k, hand cell c):
value ``inside`` at the cells q within a beam of ``beam_width_deg`` leaving c along orientation
k, ``outside`` elsewhere (the hand's own cell included: the hand is not the object). Orientation
k points along ``k * 360 / orientations`` degrees (0 = +x right, 90 = +y down, as in
:mod:`pointing_teach.vision.scenes`).

The selection is the expectation of the bank under the hand's position p_h(c) and, at each cell,
its orientation p_o(k | c):

    x_m(q) = sum_c sum_k p_h(c) p_o(k | c) bank[k, c, q].

Whether q is inside depends only on the offset q - c, so the bank is a translated kernel and the
sum is K convolutions of p_h p_o(k | .) with kernel_k, computed with FFTs: a 640x480 frame (a
150 x 110 map, whose explicit bank would need 6.5 G values) costs milliseconds.
:func:`beam_bank` builds the explicit bank for small maps and tests.
"""

import math
from typing import Optional

import numpy as np
import torch

NEGLIGIBLE = 1e-30  # hand weights below this are dropped from the modulation (denormals)


def beam_kernels(h: int, w: int, orientations: int, beam_width_deg: float) -> torch.Tensor:
    """Return (orientations, 2h-1, 2w-1) float 0/1 masks; index [k, dy+h-1, dx+w-1] is offset.

    1 means the offset (dx, dy) is not 0 and lies within half the beam width of orientation k.
    """
    dy = torch.arange(-(h - 1), h, dtype=torch.float64)[:, None].expand(2 * h - 1, 2 * w - 1)
    dx = torch.arange(-(w - 1), w, dtype=torch.float64)[None, :].expand(2 * h - 1, 2 * w - 1)
    direction = torch.atan2(dy, dx)
    centres = torch.arange(orientations, dtype=torch.float64) * (2 * math.pi / orientations)
    # Wrap the angular difference into (-pi, pi] before comparing with half the beam width.
    difference = torch.remainder(direction[None] - centres[:, None, None] + math.pi,
                                 2 * math.pi) - math.pi
    inside = difference.abs() <= math.radians(beam_width_deg) / 2 + 1e-9
    inside &= (dx != 0) | (dy != 0)
    return inside.float()


def beam_bank(h: int, w: int, orientations: int = 24, beam_width_deg: float = 30.0,
              inside: float = 0.0, outside: float = -2.0) -> torch.Tensor:
    """Return the explicit bank (orientations, h*w, h, w); hand cell c is row * w + col."""
    kernels = beam_kernels(h, w, orientations, beam_width_deg)
    maps = torch.empty(orientations, h * w, h, w)
    for row in range(h):
        for col in range(w):
            # The map of hand cell (row, col) is the kernel window whose offset 0 lands there.
            window = kernels[:, h - 1 - row:2 * h - 1 - row, w - 1 - col:2 * w - 1 - col]
            maps[:, row * w + col] = outside + (inside - outside) * window
    return maps


def kernel_spectrum(h: int, w: int, orientations: int, beam_width_deg: float) -> torch.Tensor:
    """Return the rfft2 (K, 3h-2, 3w-2 -> half spectrum) of the beam kernels of an h x w map.

    It depends only on the map size and the beam geometry, so callers may keep it.
    """
    size = (3 * h - 2, 3 * w - 2)  # full linear convolution, no circular wrap
    return torch.fft.rfft2(beam_kernels(h, w, orientations, beam_width_deg), s=size)


def soft_modulation(hand_position: torch.Tensor, orientation: torch.Tensor,
                    beam_width_deg: float = 30.0, inside: float = 0.0, outside: float = -2.0,
                    spectrum: Optional[torch.Tensor] = None) -> torch.Tensor:
    """Return x_m (B, h, w): the bank's expectation under the hand distributions.

    ``hand_position`` is p_h (B, h, w), summing to 1 over the cells; ``orientation`` is
    p_o(k | c) (B, K, h, w), summing to 1 over the K orientations at each cell. Differentiable
    in both. ``spectrum`` is :func:`kernel_spectrum` for this size, computed here if None.
    """
    b, h, w = hand_position.shape
    if spectrum is None:
        spectrum = kernel_spectrum(h, w, orientation.shape[1], beam_width_deg)
    size = (3 * h - 2, 3 * w - 2)
    weights = hand_position[:, None] * orientation
    # The cells the hand is surely not at hold denormal floats, which made this FFT 10x slower
    # on x86 (300 ms for a 640x480 frame); their share of x_m is below float precision.
    weights = torch.where(weights > NEGLIGIBLE, weights, torch.zeros((), dtype=weights.dtype))
    product = torch.fft.rfft2(weights, s=size) * spectrum.to(hand_position.device)
    full = torch.fft.irfft2(product.sum(1), s=size)
    inside_probability = full[:, h - 1:2 * h - 1, w - 1:2 * w - 1]
    return outside + (inside - outside) * inside_probability


def circular_mean_deg(weights: np.ndarray) -> np.ndarray:
    """Return the mean angles (degrees) of distributions (..., K) over the K beam orientations.

    A single distribution (K,) gives a 0-d array, usable as a float.
    """
    count = weights.shape[-1]
    angles = np.arange(count) * (2 * np.pi / count)
    return np.degrees(np.arctan2((weights * np.sin(angles)).sum(-1),
                                 (weights * np.cos(angles)).sum(-1)))
