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

"""The network of the paper's section III and its baselines, for any input size >= 42 px.

Backbone (Fig. 2), all 3x3 convolutions "valid" (no padding), ELU after each:
16-32-64, maxpool 2, 64-128, maxpool 2, 256-512-1024 channels, each multiplied by
``ModelConfig.width`` (never below ``min_channels``). A 158x158 image gives a 30x30 map. The
standard receptive-field count for this stack is 42 px (the paper states 34); the output stride
is 4 px and cell (row i, col j) is centred on pixel (4 j + 21, 4 i + 21) (continuous coordinates
of :mod:`pointing_teach.vision.scenes`).

Shapes: images (B, 3, H, W) float in [0, 1]; x_f (B, C, h, w); x_o, x_hp (B, h, w);
x_ho (B, K, h, w), K orientations (made from a direction per cell, see ``orientation_head``);
p_h = softmax(x_hp) over cells, p_o(k | c) = softmax(x_ho) over orientations at each cell, and
the hand's orientation p_o (B, K) = sum_c p_h(c) p_o(. | c).
"""

import math
import os
from dataclasses import asdict, dataclass
from typing import Dict, Optional, Tuple

import torch
from torch import nn
import torch.nn.functional as F

from pointing_teach.vision.beams import kernel_spectrum, soft_modulation

BASE_CHANNELS = (16, 32, 64, 64, 128, 256, 512, 1024)
POOL_AFTER = (2, 4)  # max-pool after the 3rd and the 5th convolution
STRIDE = 4
CELL_OFFSET = 21.0
RECEPTIVE_FIELD = 42
HEADS = ('pointing', 'fc', 'conv')
ORIENTATION_HEADS = ('vector', 'free')
# The location is the soft-argmax of the cells within PEAK_RADIUS of the attention peak,
# weighted by the attention ** PEAK_POWER. Flattened so, the weights follow the object's whole
# response rather than its strongest cell, which sits up to half a cell off the centre. 4 cells
# and 0.5 placed best on training-split pairs (docs/vision.md).
PEAK_RADIUS = 4
PEAK_POWER = 0.5
# Images in [0, 1] are centred and scaled to about unit spread before the first convolution.
INPUT_MEAN = 0.5
INPUT_SCALE = 4.0
# The backbone's arithmetic at inference: 'auto' is bfloat16 where the CPU computes it natively
# (AMX or AVX512-BF16), else float32. Training always computes in float32.
PRECISIONS = ('auto', 'float32', 'bfloat16')


@dataclass(frozen=True)
class ModelConfig:
    """Architecture hyper-parameters; stored with the weights and checked when loading.

    ``head`` is 'pointing' (the paper's model; ``modulation=False`` gives the Siamese baseline
    without attention modulation), 'fc' or 'conv' (the Table I baselines, which need
    ``input_size`` x ``input_size`` images).
    """

    width: float = 1.0
    min_channels: int = 8
    orientations: int = 24
    beam_width_deg: float = 30.0
    beam_inside: float = 0.0
    beam_outside: float = -2.0
    modulation: bool = True
    head: str = 'pointing'
    input_size: int = 158
    # Fixed factor on the 1x1 bottleneck logits and the finder response: the same function
    # class as the paper, but the spatial softmaxes sharpen ``logit_gain`` times faster.
    logit_gain: float = 1.0
    # x_ho: 'vector' reads a direction (a, b) per cell and makes the K orientation logits
    # a cos(theta_k) + b sin(theta_k), so learning one direction teaches its neighbours;
    # 'free' is a free 1x1 convolution to K logits.
    orientation_head: str = 'vector'

    def channels(self) -> Tuple[int, ...]:
        """Return the backbone's channel counts after the width multiplier."""
        return tuple(max(self.min_channels, int(round(c * self.width))) for c in BASE_CHANNELS)

    def to_dict(self) -> Dict[str, object]:
        """Return the config as plain JSON-able values."""
        return asdict(self)


def feature_size(size: int) -> int:
    """Return the feature-map length for an input length (valid convs, two 2x2 pools)."""
    return ((size - 6) // 2 - 4) // 2 - 6


class Backbone(nn.Module):
    """The "Conv" block of Fig. 2: (B, 3, H, W) -> x_f (B, C, h, w)."""

    def __init__(self, channels: Tuple[int, ...]) -> None:
        """Build the valid 3x3 convolutions with ELU and the two max-pools."""
        super().__init__()
        layers, previous = [], 3
        for index, count in enumerate(channels):
            layers.append(nn.Conv2d(previous, count, 3))
            # ELU is increasing, so it commutes with a max-pool: pooling first gives the same
            # numbers for a quarter of the ELUs on the largest maps (find 3 % faster).
            if index in POOL_AFTER:
                layers.append(nn.MaxPool2d(2))
            layers.append(nn.ELU())
            previous = count
        self.layers = nn.Sequential(*layers)
        self.inference_dtype = torch.float32  # see use_precision
        # He initialisation keeps the spatial contrast of the image through the eight layers;
        # with PyTorch's default the per-cell differences of x_f start 50x smaller than its
        # mean and the hand (a few cells of the map) took thousands of steps to surface.
        for layer in self.layers:
            if isinstance(layer, nn.Conv2d):
                nn.init.kaiming_normal_(layer.weight, nonlinearity='relu')
                nn.init.zeros_(layer.bias)

    def forward(self, images: torch.Tensor) -> torch.Tensor:
        """Return x_f (float32); inputs smaller than the receptive field are refused.

        Without autograd (inference) the convolutions compute in ``inference_dtype``.
        """
        if min(images.shape[-2:]) < RECEPTIVE_FIELD:
            raise ValueError('input %s is smaller than the %d px receptive field'
                             % (tuple(images.shape[-2:]), RECEPTIVE_FIELD))
        normalised = (images - INPUT_MEAN) * INPUT_SCALE
        if self.inference_dtype == torch.float32 or torch.is_grad_enabled():
            return self.layers(normalised)
        with torch.autocast(images.device.type, dtype=self.inference_dtype):
            return self.layers(normalised).float()


# oneDNN's instruction sets (its dnnl_cpu_isa_t) that hold no bfloat16 arithmetic: capped to
# one of them by ONEDNN_MAX_CPU_ISA, its convolutions emulate bfloat16, slower than float32.
ISAS_WITHOUT_BFLOAT16 = frozenset(
    ('SSE41', 'AVX', 'AVX2', 'AVX2_VNNI', 'AVX512_CORE', 'AVX512_CORE_VNNI'))


def native_bfloat16() -> bool:
    """Whether this CPU computes bfloat16 natively (AMX or AVX512-BF16) for torch's convolutions.

    torch has no public test of it; its private probes are used where they exist. A CPU that
    has it but whose oneDNN is capped below it (``ONEDNN_MAX_CPU_ISA=AVX2``, as the README's
    speed figures for AVX2-only CPUs are taken) does not.
    """
    capped = (os.environ.get('ONEDNN_MAX_CPU_ISA') or os.environ.get('DNNL_MAX_CPU_ISA') or '')
    if capped.strip().upper() in ISAS_WITHOUT_BFLOAT16:
        return False
    probes = ('_is_amx_tile_supported', '_is_avx512_bf16_supported')
    return any(getattr(torch.cpu, name, lambda: False)() for name in probes)


def use_precision(model: nn.Module, precision: str = 'auto') -> str:
    """Set the inference arithmetic of ``model``'s backbone; return 'float32' or 'bfloat16'.

    ``precision`` is one of :data:`PRECISIONS`. Only the convolutions run in bfloat16, under
    autocast, and x_f comes back in float32: the softmaxes, the beam FFTs and the cosine
    similarities stay float32. On the held-out test pairs the shipped weights score the same
    in both but for one absent scene in 1,000 (docs/vision.md), and the backbone is about 1.4
    times faster where the CPU computes bfloat16 natively (an emulated one is slower, so 'auto'
    picks float32 there). On a GPU 'auto' picks bfloat16 where the GPU supports it; the model
    must be on its device first.
    """
    if precision not in PRECISIONS:
        raise ValueError('precision must be one of %s, not %r'
                         % (', '.join(PRECISIONS), precision))
    if precision == 'auto':
        on_gpu = next(model.parameters()).device.type == 'cuda'
        native = torch.cuda.is_bf16_supported() if on_gpu else native_bfloat16()
        precision = 'bfloat16' if native else 'float32'
    for module in model.modules():
        if isinstance(module, Backbone):
            module.inference_dtype = getattr(torch, precision)
    return precision


def cell_centres(h: int, w: int, dtype: torch.dtype = torch.float32,
                 device: Optional[torch.device] = None) -> Tuple[torch.Tensor, torch.Tensor]:
    """Return (xs (w,), ys (h,)): the pixel centres of an h x w feature map's columns and rows."""
    def centres(count: int) -> torch.Tensor:
        return torch.arange(count, dtype=dtype, device=device) * STRIDE + CELL_OFFSET
    return centres(w), centres(h)


def soft_argmax(weights: torch.Tensor) -> torch.Tensor:
    """Return (B, 2) expected (x, y) in pixels of a (B, h, w) distribution over cells."""
    cols, rows = cell_centres(*weights.shape[-2:], weights.dtype, weights.device)
    return torch.stack([(weights.sum(1) * cols).sum(-1), (weights.sum(2) * rows).sum(-1)], -1)


def peak_soft_argmax(weights: torch.Tensor, radius: int = PEAK_RADIUS,
                     power: float = PEAK_POWER, peak: Optional[torch.Tensor] = None
                     ) -> torch.Tensor:
    """Return (B, 2) soft-argmax (pixels) of ``weights ** power`` near the peak of (B, h, w).

    Only the cells within ``radius`` cells of the peak count. Where the attention is split
    between two objects the global soft-argmax lands between them, on neither; around the
    peak it lands on the stronger one, with sub-cell precision. Training keeps the global
    soft-argmax (differentiable everywhere, as the paper has it). ``peak`` (B,) names the
    peak cells by their flat index; the default is each map's highest cell.
    """
    h, w = weights.shape[-2:]
    if peak is None:
        peak = weights.flatten(1).argmax(1)
    rows = torch.arange(h, device=weights.device)[None, :, None]
    cols = torch.arange(w, device=weights.device)[None, None, :]
    near = ((rows - (peak // w)[:, None, None]).abs() <= radius) & (
        (cols - (peak % w)[:, None, None]).abs() <= radius)
    local = weights.pow(power) * near
    return soft_argmax(local / local.sum((1, 2), keepdim=True))


def spatial_softmax(logits: torch.Tensor) -> torch.Tensor:
    """Softmax of (B, h, w) over all cells."""
    return F.softmax(logits.flatten(1), dim=1).view_as(logits)


class PointingNet(nn.Module):
    """The attention-modulated localizer and Siamese finder of the paper (``head='pointing'``)."""

    def __init__(self, config: ModelConfig) -> None:
        """Build the backbone, the three 1x1 bottlenecks and the presence calibration."""
        super().__init__()
        self.config = config
        channels = config.channels()
        self.backbone = Backbone(channels)
        self.objectness = nn.Conv2d(channels[-1], 1, 1)
        self.hand_position = nn.Conv2d(channels[-1], 1, 1)
        if config.orientation_head not in ORIENTATION_HEADS:
            raise ValueError('orientation_head must be one of %s, not %r'
                             % (ORIENTATION_HEADS, config.orientation_head))
        vector = config.orientation_head == 'vector'
        self.hand_orientation = nn.Conv2d(channels[-1], 2 if vector else config.orientations, 1)
        angles = torch.arange(config.orientations) * (2 * math.pi / config.orientations)
        # (K, 2) maps a direction (a, b) to the K logits; None for the free head.
        self.register_buffer('orientation_basis', torch.stack([angles.cos(), angles.sin()], 1)
                             if vector else None, persistent=False)
        for head in (self.objectness, self.hand_position, self.hand_orientation):
            nn.init.normal_(head.weight, std=0.01)
            nn.init.zeros_(head.bias)
        # Beyond the paper: "is the object here" = sigmoid(scale * (max cosine - bias)).
        self.presence = nn.Parameter(torch.tensor([10.0, 0.5]))
        # Beam-kernel spectra by map size and device: pure functions of the size, computed
        # once each (a dict write of a finished tensor is atomic, so concurrent callers stay safe).
        self.spectra: Dict[Tuple[int, int, torch.device], torch.Tensor] = {}

    def beam_spectrum(self, h: int, w: int, device: torch.device) -> torch.Tensor:
        """Return the cached :func:`kernel_spectrum` of an h x w map, on ``device``.

        Cached per device: a 640x480 frame's spectrum is 14 MB, too much to copy to a GPU
        on every call.
        """
        spectrum = self.spectra.get((h, w, device))
        if spectrum is None:
            # A normal tensor even when first asked for under inference_mode: training may
            # reuse it, and autograd cannot save inference tensors.
            with torch.inference_mode(False):
                spectrum = kernel_spectrum(h, w, self.config.orientations,
                                           self.config.beam_width_deg).to(device)
            self.spectra[(h, w, device)] = spectrum
        return spectrum

    @property
    def feature_dim(self) -> int:
        """Length of the object feature f."""
        return self.config.channels()[-1]

    def teach(self, images: torch.Tensor) -> Dict[str, torch.Tensor]:
        """Localize the pointed-at object in exemplars (B, 3, H, W).

        Returns x_f, x_o, x_m, x_o* (attention), p_h, p_o (B, K), p_o_cells (B, K, h, w),
        hand_xy (B, 2), target_xy (B, 2; global soft-argmax, for training), peak_xy (B, 2;
        around the peak, for use) in pixels, the feature f (B, C) and ``hand_peak`` (B,), the
        highest hand-position logit: how strongly the likeliest hand cell looks like a hand
        (p_h is a softmax, so it names a cell even where there is no hand).
        """
        x_f = self.backbone(images)
        gain = self.config.logit_gain
        x_o = gain * self.objectness(x_f)[:, 0]
        x_hp = gain * self.hand_position(x_f)[:, 0]
        p_h = spatial_softmax(x_hp)
        # An orientation distribution at every cell; the hand's is its p_h-weighted mean.
        x_ho = self.hand_orientation(x_f)
        if self.orientation_basis is not None:
            x_ho = torch.einsum('kc,bcyx->bkyx', self.orientation_basis, x_ho)
        p_o_cells = F.softmax(gain * x_ho, dim=1)
        p_o = torch.einsum('bkyx,byx->bk', p_o_cells, p_h)
        if self.config.modulation:
            x_m = soft_modulation(p_h, p_o_cells, self.config.beam_width_deg,
                                  self.config.beam_inside, self.config.beam_outside,
                                  self.beam_spectrum(*p_h.shape[-2:], p_h.device))
        else:
            x_m = torch.zeros_like(x_o)
        attention = spatial_softmax(x_o + x_m)
        feature = torch.einsum('bcyx,byx->bc', x_f, attention)
        return {'x_f': x_f, 'x_o': x_o, 'x_m': x_m, 'attention': attention, 'p_h': p_h,
                'p_o': p_o, 'p_o_cells': p_o_cells, 'hand_xy': soft_argmax(p_h),
                'target_xy': soft_argmax(attention), 'peak_xy': peak_soft_argmax(attention),
                'feature': feature, 'hand_peak': x_hp.flatten(1).max(1).values}

    def presence_of(self, best_cosine: torch.Tensor) -> torch.Tensor:
        """Return "the object is here" in [0, 1] from the best cosine similarity (B,)."""
        return torch.sigmoid(self.presence[0] * (best_cosine - self.presence[1]))

    def find(self, images: torch.Tensor, feature: torch.Tensor) -> Dict[str, torch.Tensor]:
        """Localize the object of ``feature`` (B, C) in search images (B, 3, H, W).

        Returns the search features x_f, the response (B, h, w) (f as a 1x1 filter, times
        logit_gain / sqrt(C)), its softmax ``attention``, ``target_xy`` and ``peak_xy`` (B, 2)
        as in :meth:`teach`, the cosine similarity of f and each cell's x_f ``cosine``
        (B, h, w), and ``presence`` (B,) in [0, 1] from the best cosine.
        """
        x_f = self.backbone(images)
        response = torch.einsum('bcyx,bc->byx', x_f, feature) * (
            self.config.logit_gain / math.sqrt(x_f.shape[1]))
        attention = spatial_softmax(response)
        cosine = torch.einsum('bcyx,bc->byx', F.normalize(x_f, dim=1),
                              F.normalize(feature, dim=1))
        return {'x_f': x_f, 'response': response, 'attention': attention, 'cosine': cosine,
                'target_xy': soft_argmax(attention), 'peak_xy': peak_soft_argmax(attention),
                'presence': self.presence_of(cosine.flatten(1).max(1).values)}


class RegressionNet(nn.Module):
    """The Table I baselines: an FC or a Conv head regressing (x, y) from x_f (fixed size)."""

    def __init__(self, config: ModelConfig) -> None:
        """Build the backbone and the head named by ``config.head`` (scaled by the width)."""
        super().__init__()
        self.config = config
        channels = config.channels()
        self.backbone = Backbone(channels)
        side = feature_size(config.input_size)

        def scaled(count: int) -> int:
            return max(config.min_channels, int(round(count * config.width)))
        if config.head == 'fc':
            self.head = nn.Sequential(
                nn.Flatten(), nn.Linear(channels[-1] * side * side, scaled(1024)), nn.ELU(),
                nn.Linear(scaled(1024), scaled(256)), nn.ELU(), nn.Linear(scaled(256), 2))
        else:
            wide = scaled(2048)
            convs, previous = [], channels[-1]
            for index in range(5):
                convs += [nn.Conv2d(previous, wide, 3), nn.ELU()]
                if index in (0, 2):
                    convs.append(nn.MaxPool2d(2))
                previous = wide
            self.head = nn.Sequential(*convs, nn.AdaptiveAvgPool2d(1), nn.Flatten(),
                                      nn.Linear(wide, 2))

    def teach(self, images: torch.Tensor) -> Dict[str, torch.Tensor]:
        """Return ``target_xy`` = ``peak_xy`` (B, 2) in pixels (the head regresses it)."""
        xy = self.head(self.backbone(images)) * self.config.input_size
        return {'target_xy': xy, 'peak_xy': xy}


def build_model(config: ModelConfig) -> nn.Module:
    """Return the network for ``config`` (randomly initialised)."""
    if config.head not in HEADS:
        raise ValueError('head must be one of %s, not %r' % (HEADS, config.head))
    return PointingNet(config) if config.head == 'pointing' else RegressionNet(config)
