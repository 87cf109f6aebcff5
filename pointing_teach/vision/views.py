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
  presence. With both weights 0 the answer is the highest similarity. A rule with a
  ``scorer`` (:mod:`.scoring`) scores the same candidates by a learned function of s, i, c and
  three more terms instead, and its presence is that score's sigmoid.

Turns (beyond the paper; ``FinderRule.turns``): nothing in training shows the network an object
turned between exemplar and search. With T > 1 turns, teach also computes the object's feature
on the exemplar turned by each of 360 k / T degrees about the taught point (a crop of
``TURN_CROP_PX`` around it, pooled under the attention turned alike; the turns that the views
already show are theirs), and keeps the T x views table; find matches every row to its one
backbone pass and keeps, at every cell, the turn whose similarity (averaged over the views),
less ``turn_prior`` (1 - cos turn) / 2, is highest: a turned view of the object must beat the
object as taught by that margin, so that more chances for a distractor cost less. The taught
pixels are turned by the winning turn before they are correlated. So teach costs
about T small crops more, and find the same backbone pass.

Sizes (beyond the paper; ``FinderRule.sizes``): with Z > 1 sizes, each turn is also taught at
the size ratios of :meth:`FinderRule.size_ratios` (1, then ratios spaced evenly in log up to
``SIZE_RANGE`` either way): the crop and the attention grid are magnified about the taught
point, so the row shows the object as large as it will lie in the search image. Find keeps the
best of the T x Z rows at every cell, less the turn prior and ``size_prior`` |ln ratio| /
ln ``SIZE_RANGE``, and resamples the taught pixels by the winning row's turn and size.

Images are cropped to a height and width of 2 mod 4 first: the two max-pools then drop no
pixel, so a mirrored feature map lines up with the original cell for cell; the map size and
the cell centres are those of the uncropped image.
"""

import math
from dataclasses import dataclass, field
from typing import Dict, Mapping, Optional, Tuple

import torch
import torch.nn.functional as F

from pointing_teach.vision.colours import colour_histograms, histogram_intersection
from pointing_teach.vision.model import (CELL_OFFSET, peak_soft_argmax, soft_argmax,
                                         spatial_softmax, STRIDE)
from pointing_teach.vision.patches import (object_patches, patch_correlation, RADIUS_PX,
                                           turned_grid, turned_squares)
from pointing_teach.vision.scoring import score_candidates, scorer_size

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
# The crop a turned exemplar is seen through: 7 x 7 cells, the centre one on the taught point,
# whose 42 px receptive fields hold all of a 30 px object.
TURN_CROP_PX = 66
# The largest size ratio between teach and find that a bank of sizes spans, either way: the
# robustness table's 0.6-1.6.
SIZE_RANGE = 1.6
# Taught pixels that are turned at find are kept over a larger square, so that the turned
# square of RADIUS_PX still has pixels in its corners (14 sqrt(2) < 20).
TURNED_PATCH_RADIUS_PX = 20


@dataclass(frozen=True)
class FinderRule:
    """How find scores its candidates (module docstring); a weights file's threshold holds for one.

    ``colour_weight`` and ``patch_weight`` weigh the taught colours and pixels in (0: not at
    all); ``max_scale`` is the largest size ratio, either way, that the pixels are compared at;
    ``turns`` is the number of turns the object is taught at (1: as shown only) and
    ``turn_prior`` what a half turn costs against the turn as taught; ``sizes`` the number of
    sizes each turn is taught at (odd: 1 is one of them) and ``size_prior`` what a size ratio
    of ``SIZE_RANGE`` costs (module docstring). ``scorer``, where not empty, holds the
    parameters of a learned score of the candidates (:mod:`.scoring`) that replaces the
    weighted sum and the network's presence scale.
    """

    colour_weight: float = 0.0
    patch_weight: float = 0.0
    max_scale: float = 1.0
    turns: int = 1
    turn_prior: float = 0.0
    sizes: int = 1
    size_prior: float = 0.0
    scorer: Tuple[float, ...] = field(default=(), repr=False)

    def __post_init__(self) -> None:
        # A weights file gives the scorer back as a list; the rule stays hashable as a tuple.
        try:
            object.__setattr__(self, 'scorer', tuple(float(v) for v in self.scorer))
        except (TypeError, ValueError):
            raise ValueError('scorer must be a sequence of numbers, not %r'
                             % (self.scorer,)) from None
        if self.scorer and (len(self.scorer) != scorer_size() or
                            not all(math.isfinite(v) for v in self.scorer)):
            raise ValueError('scorer must hold %d finite numbers (scoring.scorer_size()), not %d'
                             % (scorer_size(), len(self.scorer)))
        for name in ('colour_weight', 'patch_weight', 'turn_prior', 'size_prior'):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise ValueError('%s must be a finite number >= 0, not %r' % (name, value))
        if not (isinstance(self.max_scale, (int, float)) and 1 <= self.max_scale < math.inf):
            raise ValueError('max_scale must be a finite number >= 1, not %r' % self.max_scale)
        if not (isinstance(self.turns, int) and self.turns >= 1):
            raise ValueError('turns must be an integer >= 1, not %r' % (self.turns,))
        if not (isinstance(self.sizes, int) and self.sizes >= 1 and self.sizes % 2):
            raise ValueError('sizes must be an odd integer >= 1 (1 is one of the sizes), not %r'
                             % (self.sizes,))

    @property
    def banked(self) -> bool:
        """Whether teach keeps more than the object as shown: several turns or sizes."""
        return self.turns > 1 or self.sizes > 1

    @property
    def bank_rows(self) -> int:
        """The rows of the taught table per view: turns x sizes."""
        return self.turns * self.sizes

    def describe_bank(self) -> str:
        """Return what teach keeps, in words: '1 turn', '12 turns', '12 turns x 3 sizes'."""
        turns = '%d turn%s' % (self.turns, '' if self.turns == 1 else 's')
        return turns if self.sizes == 1 else '%s x %d sizes' % (turns, self.sizes)

    @property
    def patch_radius_px(self) -> int:
        """The radius of the taught pixels' square: larger where find turns or resizes it."""
        return TURNED_PATCH_RADIUS_PX if self.banked else RADIUS_PX

    def turn_degrees(self, device: Optional[torch.device] = None) -> torch.Tensor:
        """Return the (turns,) angles the object is taught at, 0 first, on ``device``."""
        return torch.arange(self.turns, dtype=torch.float32, device=device) * (
            360.0 / self.turns)

    def size_ratios(self, device: Optional[torch.device] = None) -> torch.Tensor:
        """Return the (sizes,) size ratios the object is taught at, 1 first, then ascending."""
        spaced = torch.linspace(-math.log(SIZE_RANGE), math.log(SIZE_RANGE), self.sizes,
                                device=device).exp() if self.sizes > 1 else \
            torch.ones(1, device=device)
        middle = self.sizes // 2
        return torch.cat([spaced[middle:middle + 1], spaced[:middle], spaced[middle + 1:]])

    def bank(self, device: Optional[torch.device] = None) -> Tuple[torch.Tensor, torch.Tensor]:
        """Return the angles and size ratios (turns * sizes,) of the table's rows, size-major."""
        degrees, ratios = self.turn_degrees(device), self.size_ratios(device)
        return degrees.repeat(self.sizes), ratios.repeat_interleave(self.turns)

    def bank_prior(self, device: Optional[torch.device] = None) -> torch.Tensor:
        """Return (turns * sizes,): what each row costs in similarity against the object shown."""
        degrees, ratios = self.bank(device)
        return self.turn_prior * (1.0 - torch.cos(torch.deg2rad(degrees))) / 2.0 + \
            self.size_prior * ratios.log().abs() / math.log(SIZE_RANGE)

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
    local = torch.where(similarity == highest, similarity, similarity.new_tensor(-math.inf))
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


def turned_features(net: torch.nn.Module, images: torch.Tensor, points: torch.Tensor,
                    attention: torch.Tensor, degrees: torch.Tensor, scale: float = 1.0
                    ) -> torch.Tensor:
    """Return (B, N, D): the object's feature with images (B, 3, H, W) turned by ``degrees``.

    Each turn (N,) about the taught points (B, 2) is seen through a ``TURN_CROP_PX`` crop
    centred on the point, magnified ``scale`` times, and its x_f is pooled under the attention
    (B, h, w) turned and magnified alike.
    """
    batch, count = points.shape[0], degrees.shape[0]
    centres = points[:, None].expand(-1, count, -1)
    angles = degrees[None].expand(batch, -1)
    crops = turned_squares(images, centres, angles, TURN_CROP_PX, scale)
    x_f = net.backbone(crops.flatten(0, 1))  # (B * N, D, c, c)
    cells = x_f.shape[-1]
    # Where each crop cell's centre lies in the image, then in the attention's cell grid.
    offsets = torch.arange(cells, dtype=images.dtype, device=images.device) * STRIDE + \
        CELL_OFFSET - TURN_CROP_PX / 2
    cell_points = turned_grid(centres, angles, offsets, scale)
    height, width = attention.shape[-2:]
    to_unit = images.new_tensor([2.0 / max(width - 1, 1), 2.0 / max(height - 1, 1)])
    grid = (cell_points - CELL_OFFSET) / STRIDE * to_unit - 1.0
    weights = F.grid_sample(attention[:, None], grid.view(batch, count * cells, cells, 2),
                            mode='bilinear', padding_mode='zeros', align_corners=True)
    weights = weights.view(batch * count, cells, cells)
    weights = weights / weights.flatten(1).sum(1).clamp(min=1e-12)[:, None, None]
    return torch.einsum('ncyx,nyx->nc', x_f, weights).view(batch, count, -1)


def teach_views(net: torch.nn.Module, images: torch.Tensor, views: int,
                rule: FinderRule = FinderRule()) -> Dict[str, torch.Tensor]:
    """Return :meth:`PointingNet.teach` combined over ``views`` mirrors of images (B, 3, H, W).

    ``attention``, ``target_xy`` and ``peak_xy`` are those of the combined attention,
    ``feature`` is (B, views * R * D): view by view, the object's feature at each of the R
    rows of :meth:`FinderRule.bank` (its turns and sizes; module docstring), ``colour`` (B, M)
    the colour histogram and ``patch`` (B, 3, S, S) the pixels at ``peak_xy`` (over the larger
    square of :attr:`FinderRule.patch_radius_px` where the rule banks), ``hand_peak`` (B,) the
    views' mean; the other maps are those of view 0.
    """
    batch = images.shape[0]
    out = net.teach(mirrored(symmetric_crop(images), check_views(views)))
    logits = out['x_o'] + out['x_m']
    log_attention = F.log_softmax(logits.flatten(1), 1).view_as(logits)
    attention = spatial_softmax(unmirrored(log_attention, views).sum(0))
    combined = {key: value[:batch] for key, value in out.items()}
    peak_xy = peak_soft_argmax(attention)
    per_view = out['feature'].view(views, batch, -1).transpose(0, 1)  # (B, views, D)
    if rule.banked:
        per_view = bank_table(net, images, peak_xy, attention, per_view, rule)
    combined.update(attention=attention, target_xy=soft_argmax(attention), peak_xy=peak_xy,
                    feature=per_view.reshape(batch, -1),
                    hand_peak=out['hand_peak'].view(views, batch).mean(0),
                    colour=colour_histograms(images, peak_xy[:, None])[:, 0],
                    patch=object_patches(images, peak_xy, rule.patch_radius_px))
    return combined


def view_turns(degrees: torch.Tensor, views: int) -> torch.Tensor:
    """Return (views, T): the turns of the image that view v shows at ``degrees`` (T,)."""
    return (degrees[None, :] + 180.0 * torch.arange(views, device=degrees.device)[:, None]
            ) % 360.0


def turn_table(net: torch.nn.Module, images: torch.Tensor, points: torch.Tensor,
               attention: torch.Tensor, per_view: torch.Tensor, degrees: torch.Tensor
               ) -> torch.Tensor:
    """Return (B, views, T, D): view v's feature of the object turned by ``degrees`` (T,).

    View v shows the image turned by 180 v degrees, so its row k is the feature at
    degrees[k] + 180 v; the turns the views show (0, and 180 with two views) keep the views'
    own features (B, views, D), the others come from :func:`turned_features`.
    """
    views = per_view.shape[1]
    if views > 2:
        raise ValueError('turns need views that are turns themselves: 1 or 2 views, not %d'
                         % views)
    wanted = view_turns(degrees, views)
    shown = 180.0 * torch.arange(views, dtype=degrees.dtype, device=degrees.device)
    distinct = torch.unique(wanted)
    missing = distinct[~torch.isin(distinct, shown)]
    features = per_view if not len(missing) else torch.cat(
        [per_view, turned_features(net, images, points, attention, missing)],
        1)  # (B, views + M, D): the views' turns first
    angles = torch.cat([shown, missing])
    index = (wanted[..., None] == angles).float().argmax(-1)  # (views, T) into angles
    return features[:, index]


def bank_table(net: torch.nn.Module, images: torch.Tensor, points: torch.Tensor,
               attention: torch.Tensor, per_view: torch.Tensor, rule: FinderRule
               ) -> torch.Tensor:
    """Return (B, views, R, D): view v's feature at each row of :meth:`FinderRule.bank`.

    The rows at size 1 are :func:`turn_table`'s; at another size each distinct turn the views
    ask for (a view's rows are the turns 180 v degrees on) is seen once, through a magnified
    crop.
    """
    degrees = rule.turn_degrees(images.device)
    rows = [turn_table(net, images, points, attention, per_view, degrees)]
    wanted = view_turns(degrees, per_view.shape[1])
    distinct = torch.unique(wanted)
    index = (wanted[..., None] == distinct).float().argmax(-1)  # (views, T) into distinct
    for ratio in rule.size_ratios(images.device)[1:].tolist():
        rows.append(turned_features(net, images, points, attention, distinct, ratio)[:, index])
    return torch.cat(rows, 2)


def find_views(net: torch.nn.Module, images: torch.Tensor, taught: Mapping[str, torch.Tensor],
               views: int, rule: FinderRule = FinderRule()) -> Dict[str, torch.Tensor]:
    """Locate the objects taught by :func:`teach_views` in images (B, 3, H, W).

    ``taught`` holds their ``feature`` (B, views * D) and, where ``rule`` weighs them in, their
    ``colour`` (B, M) and ``patch`` (B, 3, S, S). Returns ``response`` (B, h, w), the cosine
    similarity averaged over the views, its softmax ``attention``, ``target_xy`` (its global
    soft-argmax) and ``peak_xy`` (B, 2), the answer's location, and ``presence`` (B,) in
    [0, 1] from the answer's score.
    """
    search = search_views(net, images, taught, views, rule)
    similarity, attention = search['similarity'], search['attention']
    if not (rule.weighs_appearance or rule.scorer):
        peak_xy = peak_soft_argmax(attention)
        presence = net.presence_of(similarity.flatten(1).max(1).values)
    else:
        points, evidence = candidates(images, taught, rule, search)
        if rule.scorer:
            best, chosen = score_candidates(evidence, rule.scorer).max(1)
            presence = torch.sigmoid(best)
        else:
            similar, colour, pixels = evidence[..., 0], evidence[..., 1], evidence[..., 2]
            best, chosen = ((similar + rule.colour_weight * colour + rule.patch_weight * pixels)
                            / (1.0 + rule.colour_weight + rule.patch_weight)).max(1)
            presence = net.presence_of(best)
        peak_xy = points[torch.arange(images.shape[0], device=images.device), chosen]
    return {'response': similarity, 'attention': attention,
            'target_xy': soft_argmax(attention), 'peak_xy': peak_xy, 'presence': presence}


def search_views(net: torch.nn.Module, images: torch.Tensor, taught: Mapping[str, torch.Tensor],
                 views: int, rule: FinderRule) -> Dict[str, torch.Tensor]:
    """Match the taught objects to images (B, 3, H, W) in one backbone pass over the views.

    Returns ``averaged`` (B, rows, h, w), every bank row's cosine averaged over the views;
    ``similarity`` (B, h, w), the best row's less its prior, and ``row``, which row that is;
    and ``attention``, the softmax of the similarity.
    """
    batch = images.shape[0]
    rows = rule.bank_rows
    x_f = net.backbone(mirrored(symmetric_crop(images), check_views(views)))
    per_view = taught['feature'].view(batch, views, rows, -1).transpose(0, 1).reshape(
        views * batch, rows, -1)
    cosine = torch.einsum('bcyx,btc->btyx', F.normalize(x_f, dim=1),
                          F.normalize(per_view, dim=2))
    averaged = unmirrored(cosine, views).mean(0)
    similarity, row = (averaged - rule.bank_prior(images.device)[:, None, None]).max(1)
    return {'averaged': averaged, 'similarity': similarity, 'row': row,
            'attention': spatial_softmax(SIMILARITY_SHARPNESS * similarity)}


def candidates(images: torch.Tensor, taught: Mapping[str, torch.Tensor], rule: FinderRule,
               search: Mapping[str, torch.Tensor]) -> Tuple[torch.Tensor, torch.Tensor]:
    """Return the ``CANDIDATES`` best local maxima of a search: locations (B, K, 2), evidence.

    ``search`` is :func:`search_views`' answer; the evidence (B, K, E) is
    :func:`candidate_evidence`'s.
    """
    similarity = search['similarity']
    values, cells = candidate_peaks(similarity)
    count = cells.shape[1]
    points = peak_soft_argmax(search['attention'].repeat_interleave(count, 0),
                              peak=cells.flatten()).view(similarity.shape[0], count, 2)
    return points, candidate_evidence(images, taught, rule, values, cells, points,
                                      search['averaged'], similarity, search['row'])


def candidate_evidence(images: torch.Tensor, taught: Mapping[str, torch.Tensor],
                       rule: FinderRule, values: torch.Tensor, cells: torch.Tensor,
                       points: torch.Tensor, averaged: torch.Tensor, similarity: torch.Tensor,
                       row: torch.Tensor) -> torch.Tensor:
    """Return (B, K, E): the evidence of :data:`.scoring.CANDIDATE_EVIDENCE` per candidate.

    ``values`` and ``cells`` (B, K) are the candidates' similarities and flat cells,
    ``points`` (B, K, 2) their locations, ``averaged`` (B, rows, h, w) every bank row's cosine
    averaged over the views, ``similarity`` and ``row`` (B, h, w) the best row's, less its
    prior, and which row it is. A term the rule gives no weight (and no scorer) is 0.
    """
    zeros = values.new_zeros(values.shape)
    colour = histogram_intersection(colour_histograms(images, points), taught['colour'][:, None]
                                    ) if rule.colour_weight or rule.scorer else zeros
    rows = row.flatten(1).gather(1, cells)
    pixels = taught_pixels_correlation(images, points, taught['patch'], rows, rule
                                       ) if rule.patch_weight or rule.scorer else zeros
    as_taught = averaged[:, 0].flatten(1).gather(1, cells)
    map_mean = similarity.flatten(1).mean(1, keepdim=True).expand_as(values)
    row_prior = rule.bank_prior(images.device)[rows]
    return torch.stack([values, colour, pixels, as_taught, map_mean, row_prior], -1)


def taught_pixels_correlation(images: torch.Tensor, points: torch.Tensor, patches: torch.Tensor,
                              rows: torch.Tensor, rule: FinderRule) -> torch.Tensor:
    """Return (B, K): the taught pixels (B, 3, S, S) correlated around points (B, K, 2).

    Where the rule banks, each candidate's pixels are first turned and resized as its row
    (B, K) of :meth:`FinderRule.bank` says.
    """
    if not rule.banked:
        return patch_correlation(images, points, patches, rule.max_scale)
    batch, count = points.shape[:2]
    middle = patches.new_full((batch, count, 2), patches.shape[-1] / 2.0)
    degrees, ratios = rule.bank(patches.device)
    turned = turned_squares(patches, middle, degrees[rows], 2 * RADIUS_PX + 1, ratios[rows])
    return patch_correlation(images.repeat_interleave(count, 0), points.view(-1, 1, 2),
                             turned.flatten(0, 1), rule.max_scale).view(batch, count)


def teach_then_find(net: torch.nn.Module, exemplars: torch.Tensor, searches: torch.Tensor,
                    views: int, rule: FinderRule = FinderRule()
                    ) -> Tuple[Dict[str, torch.Tensor], Dict[str, torch.Tensor]]:
    """Teach the objects of exemplars (B, 3, H, W), find them in searches; return both results."""
    taught = teach_views(net, exemplars, views, rule)
    return taught, find_views(net, searches, taught, views, rule)
