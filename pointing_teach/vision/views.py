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

"""Teach and find at inference on mirrored views of each image, their answers combined.

Nothing in training makes the network mirror-symmetric, so a mirrored image is a second,
partly independent look at the same scene (a test-time ensemble that needs no extra
weights). ``views`` mirrored copies run as one batch: view 0 is the image itself, view 1 its
180 degree turn, views 2 and 3 its left-right and up-down mirrors.

- teach: the views' log-attentions (log softmax of x_o + x_m) are summed, so the location is
  where all views agree; each view keeps its own feature, and the object's feature is their
  concatenation (views * D values), view 0 first.
- find: each view's feature is matched to the search features of the same view by cosine
  similarity (f applied as a 1x1 filter to the unit-length features), and the similarity
  maps are averaged. The cosine also serves the presence score; on the held-out test pairs it
  locates better than the raw dot product the finder is trained with (docs/vision.md).
- appearance: teach also returns the colour histogram (:mod:`.colours`) and the pixels
  (:mod:`.patches`) of the image around the object's location. A :class:`FinderRule` with
  weights w_c, w_p makes find score its ``CANDIDATES`` best local maxima of the similarity s by
  (s + w_c i + w_p c) / (1 + w_c + w_p), with i the intersection of their colour histogram with
  the taught one and c the best correlation of the taught pixels around them (s, i and c are
  all 1 for a perfect match), and answer with the best: its location, and its score for the
  presence. With both weights 0 the answer is the highest similarity.

Images are cropped to a height and width of 2 mod 4 first: the two max-pools then drop no
pixel, so a mirrored feature map lines up with the original cell for cell; the map size and
the cell centres are those of the uncropped image.
"""

import math
from dataclasses import dataclass
from typing import Dict, Mapping, Tuple

import torch
import torch.nn.functional as F

from pointing_teach.vision.colours import colour_histograms, histogram_intersection
from pointing_teach.vision.model import peak_soft_argmax, soft_argmax, spatial_softmax
from pointing_teach.vision.patches import object_patches, patch_correlation

MIRRORS: Tuple[Tuple[int, ...], ...] = ((), (-2, -1), (-1,), (-2,))
# Sharpness of the softmax over the averaged cosine similarity: it only shapes the
# sub-cell location around the peak (where the square root of the softmax weighs the cells,
# as softmax(10 * similarity) would) and the global soft-argmax reported beside it. Placed
# on training-split pairs (docs/vision.md).
SIMILARITY_SHARPNESS = 20.0
# The finder's candidates: the best local maxima of the similarity, each the highest cell of
# the (2 CANDIDATE_SEPARATION + 1)^2 cells around it (7 x 7 cells, 28 px: about an object).
CANDIDATES = 3
CANDIDATE_SEPARATION = 3


@dataclass(frozen=True)
class FinderRule:
    """How find scores its candidates (module docstring); a weights file's threshold holds for one.

    ``colour_weight`` and ``patch_weight`` weigh the taught colours and pixels in (0: not at
    all); ``max_scale`` is the largest size ratio, either way, that the pixels are compared at.
    """

    colour_weight: float = 0.0
    patch_weight: float = 0.0
    max_scale: float = 1.0

    def __post_init__(self) -> None:
        for name in ('colour_weight', 'patch_weight'):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise ValueError('%s must be a finite number >= 0, not %r' % (name, value))
        if not (isinstance(self.max_scale, (int, float)) and 1 <= self.max_scale < math.inf):
            raise ValueError('max_scale must be a finite number >= 1, not %r' % self.max_scale)

    @property
    def weighs_appearance(self) -> bool:
        """Whether find chooses among candidates by more than the similarity."""
        return bool(self.colour_weight or self.patch_weight)


def candidate_peaks(similarity: torch.Tensor, count: int = CANDIDATES,
                    separation: int = CANDIDATE_SEPARATION
                    ) -> Tuple[torch.Tensor, torch.Tensor]:
    """Return the ``count`` best local maxima of (B, h, w): values and flat cell indices (B, K).

    Best first; the first is the map's highest cell. Where a map has fewer local maxima the
    missing ones have the value -inf.
    """
    size = 2 * separation + 1
    highest = F.max_pool2d(similarity[:, None], size, 1, separation)[:, 0]
    local = torch.where(similarity == highest, similarity, torch.tensor(float('-inf')))
    return local.flatten(1).topk(min(count, local[0].numel()), 1)


def check_views(views: int) -> int:
    """Return ``views`` if it is 1 to 4, else raise ValueError saying so."""
    if not isinstance(views, int) or not 1 <= views <= len(MIRRORS):
        raise ValueError('views must be an integer from 1 to %d, not %r' % (len(MIRRORS), views))
    return views


def symmetric_crop(images: torch.Tensor) -> torch.Tensor:
    """Return (B, C, H', W') with H', W' the largest sizes <= H, W that are 2 mod 4."""
    height, width = images.shape[-2:]
    return images[..., :height - (height - 2) % 4, :width - (width - 2) % 4]


def mirrored(images: torch.Tensor, views: int) -> torch.Tensor:
    """Return the (views * B, ...) stack of the ``views`` mirrors of (B, ...), view-major."""
    return torch.cat([images.flip(dims) if dims else images for dims in MIRRORS[:views]])


def unmirrored(maps: torch.Tensor, views: int) -> torch.Tensor:
    """Return (views, B, ...) from the (views * B, ...) maps of :func:`mirrored` views."""
    parts = maps.chunk(views)
    return torch.stack([part.flip(dims) if dims else part
                        for part, dims in zip(parts, MIRRORS[:views])])


def teach_views(net: torch.nn.Module, images: torch.Tensor, views: int) -> Dict[str, torch.Tensor]:
    """Return :meth:`PointingNet.teach` combined over ``views`` mirrors of images (B, 3, H, W).

    ``attention``, ``target_xy`` and ``peak_xy`` are those of the combined attention,
    ``feature`` is (B, views * D), ``colour`` (B, M) the colour histogram and ``patch``
    (B, 3, S, S) the pixels at ``peak_xy``, ``hand_peak`` (B,) the views' mean; the other maps
    are those of view 0.
    """
    batch = images.shape[0]
    out = net.teach(mirrored(symmetric_crop(images), check_views(views)))
    logits = out['x_o'] + out['x_m']
    log_attention = F.log_softmax(logits.flatten(1), 1).view_as(logits)
    attention = spatial_softmax(unmirrored(log_attention, views).sum(0))
    combined = {key: value[:batch] for key, value in out.items()}
    peak_xy = peak_soft_argmax(attention)
    combined.update(attention=attention, target_xy=soft_argmax(attention), peak_xy=peak_xy,
                    feature=out['feature'].view(views, batch, -1).transpose(0, 1)
                    .reshape(batch, -1),
                    hand_peak=out['hand_peak'].view(views, batch).mean(0),
                    colour=colour_histograms(images, peak_xy[:, None])[:, 0],
                    patch=object_patches(images, peak_xy))
    return combined


def find_views(net: torch.nn.Module, images: torch.Tensor, taught: Mapping[str, torch.Tensor],
               views: int, rule: FinderRule = FinderRule()) -> Dict[str, torch.Tensor]:
    """Locate the objects taught by :func:`teach_views` in images (B, 3, H, W).

    ``taught`` holds their ``feature`` (B, views * D) and, where ``rule`` weighs them in, their
    ``colour`` (B, M) and ``patch`` (B, 3, S, S). Returns ``response`` (B, h, w), the cosine
    similarity averaged over the views, its softmax ``attention``, ``target_xy`` (its global
    soft-argmax) and ``peak_xy`` (B, 2), the answer's location, and ``presence`` (B,) in
    [0, 1] from the answer's score.
    """
    batch = images.shape[0]
    x_f = net.backbone(mirrored(symmetric_crop(images), check_views(views)))
    per_view = taught['feature'].view(batch, views, -1).transpose(0, 1).reshape(views * batch, -1)
    cosine = torch.einsum('bcyx,bc->byx', F.normalize(x_f, dim=1),
                          F.normalize(per_view, dim=1))
    similarity = unmirrored(cosine, views).mean(0)
    attention = spatial_softmax(SIMILARITY_SHARPNESS * similarity)
    if not rule.weighs_appearance:
        peak_xy = peak_soft_argmax(attention)
        best = similarity.flatten(1).max(1).values
    else:
        values, cells = candidate_peaks(similarity)
        count = cells.shape[1]
        points = peak_soft_argmax(attention.repeat_interleave(count, 0),
                                  peak=cells.flatten()).view(batch, count, 2)
        scores = values
        if rule.colour_weight:
            scores = scores + rule.colour_weight * histogram_intersection(
                colour_histograms(images, points), taught['colour'][:, None])
        if rule.patch_weight:
            scores = scores + rule.patch_weight * patch_correlation(
                images, points, taught['patch'], rule.max_scale)
        best, chosen = (scores / (1.0 + rule.colour_weight + rule.patch_weight)).max(1)
        peak_xy = points[torch.arange(batch), chosen]
    return {'response': similarity, 'attention': attention,
            'target_xy': soft_argmax(attention), 'peak_xy': peak_xy,
            'presence': net.presence_of(best)}


def teach_then_find(net: torch.nn.Module, exemplars: torch.Tensor, searches: torch.Tensor,
                    views: int, rule: FinderRule = FinderRule()
                    ) -> Tuple[Dict[str, torch.Tensor], Dict[str, torch.Tensor]]:
    """Teach the objects of exemplars (B, 3, H, W), find them in searches; return both results."""
    taught = teach_views(net, exemplars, views)
    return taught, find_views(net, searches, taught, views, rule)
