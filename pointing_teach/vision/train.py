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

"""The ``train`` executable: train the localizer and the Siamese finder jointly.

One step draws ``batch_size`` fresh scene pairs (sample index = step * batch_size + i, so a
resumed run sees exactly the data an uninterrupted one would), and minimises

    MSE(p, target) + MSE(p_hat, target_hat) [present pairs] + w * BCE(presence, present)
        + direction + hand        (pointing_losses)

with coordinates in units of the image side. Only target locations supervise: no hand labels.
Every sprite of a training pair is recoloured (``TrainConfig.recolouring``); the scenes that
calibrate the presence threshold keep the sprites' own colours.
The curriculum starts with exemplars holding the target alone (and the hand), where the
saliency-weighted direction loss teaches the hand maps; distractors follow. The last
``finder_steps`` steps (the finder phase) restart the learning rate and add
``finder_weight * finder_cell_loss``, a cross-entropy on the cosine similarity map that the
nodes match with, and ``finder_negative_weight * batch_negative_loss``, the same for each
exemplar against the batch's other search scenes, where its object is absent.
Every ``checkpoint_every`` steps ``checkpoint.pt`` is rewritten (``--resume`` continues from it);
TensorBoard event files in ``--out`` follow the run live, and a tqdm bar (plain lines on a pipe)
shows its progress (:mod:`.monitor`, the ``train`` extra). The end writes ``weights.pt``,
``metrics.json`` and ``curves.png`` into ``--out``, and with ``--ship`` the package's shipped
weights. ``--baselines`` trains the paper's baselines instead.
``--calibrate WEIGHTS`` trains nothing: it takes that file's network and metrics, calibrates the
thresholds for the finder rule the flags name and writes the same files (no curves).
``--init [WEIGHTS]`` fine-tunes that file's network (the shipped one without a file) instead of
training from scratch, on a short schedule of its own (``FINE_TUNE_*``: every step with the
finder phase's losses, on the curriculum's final scenes, at a lower learning rate); the
presence and hand thresholds are calibrated anew on training pairs, as after any run. The
network written is ``--blend`` of the fine-tuned one and the rest the start's, weight by weight
(:func:`blend_networks`); ``checkpoint.pt`` keeps the fine-tuned one.
``--changed-share S`` draws the search objects of that share of the training pairs turned,
rescaled, relit and blurred (:class:`~.conditions.TrainingChanges`); ``--camera-share S``
shows that share of the exemplars and search images through a webcam's light and sensor
(:class:`~.conditions.CameraChanges`).
``--objects``, ``--hands`` and ``--backdrops`` draw ``--own-share`` of the pairs from the user's
images (:class:`~.data.MixedGenerator`); the thresholds are then calibrated on that mix, or with
``--calibrate-on font`` on the font's pairs alone; ``--calibration-pairs`` sets how many.
``--device`` picks the device (:mod:`.devices`). Under ``torchrun --nproc-per-node N`` the run
is data-parallel (:mod:`.distributed`): ``--batch-size`` is the global batch, each rank trains
on its shard, rank 0 alone writes. The batch negatives of the finder phase are then those of
the rank's own shard.
"""

import argparse
import dataclasses
import json
import math
import os
import sys
import time
from dataclasses import dataclass
from typing import Any, Callable, Dict, List, Optional, Sequence, TextIO, Tuple, Union

import numpy as np
import torch
import torch.nn.functional as F
from torch.nn.parallel import DistributedDataParallel

from pointing_teach.vision.assets import AssetError
from pointing_teach.vision.conditions import (CameraChanges, conditions, scene_change,
                                              TrainingChanges)
from pointing_teach.vision.data import (add_own_image_arguments, Batch, collate, font_generator,
                                        is_present, MixedGenerator, own_generator, own_images,
                                        OwnImages, pair_batches, SCORER_SEED, VALIDATION_SEED)
from pointing_teach.vision.devices import DEFAULT_DEVICE, describe, DEVICE_CHOICES, model_device
from pointing_teach.vision.distributed import backend, mean_over_ranks, Ranks
from pointing_teach.vision.distributed import start as start_ranks, stop as stop_ranks
from pointing_teach.vision.figures import sample_figure
from pointing_teach.vision.hand import calibrate as calibrate_hand, CALIBRATION_PAIRS
from pointing_teach.vision.metrics import hits
from pointing_teach.vision.model import (build_model, CELL_OFFSET, cell_centres, ModelConfig,
                                         STRIDE)
from pointing_teach.vision.monitor import (missing_train_tools, plot_curves, Progress,
                                           TensorBoardLog, TRAIN_TOOLS)
from pointing_teach.vision.scenes import (Recolouring, SceneChange, SceneConfig,
                                          SceneGenerator)
from pointing_teach.vision.scoring import fit_scorer, score_candidates
from pointing_teach.vision.views import (candidates, check_views, FinderRule, search_views,
                                         SIZE_RANGE, teach_then_find, teach_views)
from pointing_teach.vision.weights_io import (load_weights, rule_record, save_weights,
                                              scene_from_dict, set_fields, SHIPPED, WeightsError)

# Shipped recipe (docs/vision.md explains each choice).
SHIPPED_MODEL = ModelConfig(width=0.125, min_channels=8, beam_outside=-4.0, logit_gain=4.0)
SHIPPED_VIEWS = 2  # mirrored views at inference (views.py); the threshold is calibrated for them
# How much the finder weighs the taught colours and pixels into its choice among candidates
# (views.py); placed on training-split pairs (docs/vision.md). The threshold is calibrated for
# them too.
SHIPPED_COLOUR_WEIGHT = 0.6
SHIPPED_PATCH_WEIGHT = 1.0
SAMPLE_PAIRS = 4  # pairs in each TensorBoard image of sample predictions
# Half the pairs from the user's images: enough to learn their look, and the font's half keeps
# what the network knew (docs/own_data.md).
OWN_SHARE = 0.5
SHIPPED_TURNS = 1  # turns the object is taught at (views.py; docs/vision.md)
SHIPPED_TURN_PRIOR = 0.0  # what a half turn costs against the object as taught
# The file's other rule: objects taught at 12 turns, for cells where they lie any way round
# (the realistic world); its prior was placed on training-split pairs (docs/vision.md).
SHIPPED_OTHER_TURNS = (12,)
BANK_TURN_PRIOR = 0.08
# With --sizes: what a size ratio of views.SIZE_RANGE costs, placed on training-split pairs
# (docs/vision.md, "Tried on training pairs").
BANK_SIZE_PRIOR = 0.08
# ``train --init``: a fine-tune of a trained network, all of it with the finder phase's losses
# and on the curriculum's final scenes (the network learned the earlier ones), at a lower
# learning rate than either phase from scratch (docs/vision.md, "Fine-tuning").
FINE_TUNE_STEPS = 1200
FINE_TUNE_LR = 2e-4
FINE_TUNE_WARMUP_STEPS = 50
# The fine-tuned network's share in the one ``--init`` writes. Chosen on validation hands of a
# new style: it kept the font's figures, which the fine-tune alone lost, and learned the new
# hands as well; on the held-out test hands it learned them 2 points less (docs/own_data.md,
# "Blending").
FINE_TUNE_BLEND = 0.5
# With --scorer-pairs N, the banked rules' learned score is fitted on N pairs of every
# robustness condition and this many times N pairs drawn with TrainingChanges, present and
# absent (docs/vision.md, "A learned score of the candidates").
CHANGED_SCORER_PAIRS = 10
# The localizer's tests of a teach on another object: --calibrate keeps a file's, since the
# network they were chosen for is the same.
POINTING_TEST_FIELDS = ('max_attention_elsewhere', 'hand_reach_px')
# Where the thresholds are calibrated: the run's own training pairs, or the font's alone.
CALIBRATION_SOURCES = ('training', 'font')
FINAL_PHASE = ((0, (0, 0)), (0, (1, 1)))  # both early phases end before step 0
BASELINES = {
    'fc': dataclasses.replace(SHIPPED_MODEL, head='fc'),
    'conv': dataclasses.replace(SHIPPED_MODEL, head='conv'),
    'siamese_without_modulation': dataclasses.replace(SHIPPED_MODEL, modulation=False),
}


@dataclass(frozen=True)
class TrainConfig:
    """Optimisation settings (Adam as in the paper; lr and its schedule are our choice)."""

    steps: int = 9600  # all of them, the finder phase included
    batch_size: int = 16
    lr: float = 1e-3
    final_lr_fraction: float = 0.05  # cosine decay to this fraction of lr
    warmup_steps: int = 200
    weight_decay: float = 1e-8
    clip_grad_norm: float = 1.0  # guards Adam's moments against rare spikes
    absent_every: int = 4  # every 4th search scene lacks the target (presence training)
    presence_weight: float = 0.05
    pointing_weight: float = 1.0  # direction + hand losses (see pointing_losses)
    near_target_px: float = 32.0  # cells this close see the target itself (pointing_losses)
    # The direction loss is weighted by image_saliency ** saliency_power: the backdrop cells,
    # which cannot know where the target is, otherwise drown the few cells of the hand.
    saliency_power: float = 4.0
    seed: int = 1
    checkpoint_every: int = 250
    log_every: int = 50  # steps per history record, TensorBoard scalar and line on a pipe
    sample_every: int = 400  # steps per TensorBoard image of sample predictions
    threads: int = 2
    # Processes drawing the batches ahead of the steps (0: the training process itself). On a
    # GPU the scenes are what takes the time: 16 pairs take about 0.1 s of one CPU core.
    workers: int = 0
    # Curriculum: (before step, exemplar distractors (min, max)) phases, then the scene's own
    # range. Alone with the hand, the target teaches x_o objectness in a few hundred steps,
    # and the only other thing the saliency weights show is the hand, whose direction the
    # direction loss then learns; distractors come once the hand maps can suppress them.
    curriculum: Tuple[Tuple[int, Tuple[int, int]], ...] = ((2500, (0, 0)), (4000, (1, 1)))
    # Finder phase (beyond the paper): the MSE of the finder's soft-argmax barely tells the
    # target's cells from a look-alike's once the mean lands near the target; a cross-entropy
    # on the cosine map (finder_cell_loss) does, on the similarity the nodes match with, and
    # its "absent" class trains the not-here decision too.
    finder_steps: int = 1600
    finder_lr: float = 3e-4
    finder_warmup_steps: int = 50
    finder_weight: float = 0.5
    finder_temperature: float = 16.0
    finder_radius_px: float = 6.0
    finder_absent_cosine: float = 0.6
    # Every other search scene of the batch lacks this exemplar's target: B - 1 free absent
    # scenes per exemplar for the not-here decision (finder_cell_loss on each, this weight).
    finder_negative_weight: float = 0.5
    # New colours for every sprite of a training pair (scenes.Recolouring): 1,184 object
    # identities and 25 hands are few looks to learn objectness and hands from; the
    # validation and calibration scenes keep the sprites' own colours, as the test sets do.
    recolouring: Optional[Recolouring] = Recolouring()
    # The search objects turned, rescaled, relit and blurred in a share of the training pairs
    # (conditions.TrainingChanges, docs/vision.md "Training for robustness"); None: as drawn.
    changes: Optional[TrainingChanges] = None
    # A webcam's light drift, vignetting and noise on a share of the training images
    # (conditions.CameraChanges, docs/vision.md "The camera in training"); None: as drawn.
    camera: Optional[CameraChanges] = None

    def __post_init__(self) -> None:
        """Refuse a finder phase longer than the run (a fine-tune may be all finder phase)."""
        if not 0 <= self.finder_steps <= self.steps:
            raise ValueError('the finder phase (%d steps) cannot be longer than the %d steps '
                             'of the whole run' % (self.finder_steps, self.steps))

    @property
    def main_steps(self) -> int:
        """Steps before the finder phase."""
        return self.steps - self.finder_steps


def phase_generators(generator: SceneGenerator,
                     config: TrainConfig) -> List[Tuple[int, SceneGenerator]]:
    """Return [(before step, generator)]: the curriculum's, then ``generator``'s own scenes.

    All of them recolour their sprites with ``config.recolouring``.
    """
    scenes = [dataclasses.replace(generator.config, distractors=distractors)
              for _, distractors in config.curriculum] + [generator.config]
    ends = [end for end, _ in config.curriculum] + [config.steps + 1]
    return [(end, generator.variant(scene, config.recolouring))
            for end, scene in zip(ends, scenes)]


def phase_boundaries(config: TrainConfig, scene: SceneConfig) -> List[Tuple[int, str]]:
    """Return [(step, name)] of the phases that start after step 0: curriculum, finder phase."""
    def distractors(low_high: Tuple[int, int]) -> str:
        low, high = low_high
        count = str(low) if low == high else '%d-%d' % (low, high)
        return 'exemplars: %s distractor%s' % (count, '' if high == 1 else 's')
    ranges = [distractors for _, distractors in config.curriculum] + [scene.distractors]
    starts = [0] + [end for end, _ in config.curriculum]
    boundaries = [(start, distractors(low_high)) for start, low_high in zip(starts, ranges)
                  if 0 < start < config.steps]
    if config.finder_steps and config.main_steps:
        boundaries.append((config.main_steps, 'finder phase'))
    return sorted(boundaries)


def step_batch(phases: List[Tuple[int, SceneGenerator]], config: TrainConfig,
               step: int, ranks: Ranks = Ranks()) -> Batch:
    """Return this rank's shard of the batch of ``step``, from its phase's scenes.

    The global batch is pairs step * batch_size onwards; rank r of W takes the r-th of W
    equal shards, so the ranks together draw what one process would. ``config.changes`` and
    ``config.camera`` alter them (:class:`~.conditions.TrainingChanges`, ``CameraChanges``).
    """
    offset, size = ranks.shard(config.batch_size)
    first = step * config.batch_size + offset
    source = next(g for end, g in phases if step < end)
    change = scene_change(config.changes, config.camera)
    return collate([source.pair(config.seed, i, is_present(i, config.absent_every), change)
                    for i in range(first, first + size)])


def learning_rate(config: TrainConfig, step: int) -> float:
    """Return the lr of ``step``: linear warm-up, then cosine decay, once per phase."""
    if step < config.main_steps:
        top, warmup, start, length = config.lr, config.warmup_steps, 0, config.main_steps
    else:
        top, warmup = config.finder_lr, config.finder_warmup_steps
        start, length = config.main_steps, config.finder_steps
    step -= start
    if step < warmup:
        return top * (step + 1) / warmup
    progress = (step - warmup) / max(1, length - warmup)
    low = config.final_lr_fraction
    return top * (low + (1 - low) * 0.5 * (1 + math.cos(math.pi * min(progress, 1.0))))


def beam_hits(target_xy: torch.Tensor, shape: Tuple[int, int], orientations: int,
              beam_width_deg: float, near_px: float) -> Tuple[torch.Tensor, torch.Tensor]:
    """Return (hits (B, K, h, w), valid (B, h, w)): is the target inside each cell's beam k.

    ``valid`` drops the cells within ``near_px`` of the target: their receptive field holds part
    of the target, so they can tell its direction from what they see of it, and they would
    teach p_h that the hand sits next to the object.
    """
    h, w = shape
    xs, ys = cell_centres(h, w, device=target_xy.device)
    dx = target_xy[:, 0, None, None] - xs[None, None, :]
    dy = target_xy[:, 1, None, None] - ys[None, :, None]
    direction = torch.atan2(dy, dx)
    centres = torch.arange(orientations, dtype=torch.float32, device=target_xy.device) * (
        2 * math.pi / orientations)
    difference = torch.remainder(direction[:, None] - centres[None, :, None, None] + math.pi,
                                 2 * math.pi) - math.pi
    hits = (difference.abs() <= math.radians(beam_width_deg) / 2).float()
    return hits, torch.hypot(dx, dy) > near_px


def box_blur(images: torch.Tensor, size: int) -> torch.Tensor:
    """Return the mean over each pixel's ``size`` x ``size`` window, clipped at the borders.

    A row pass then a column pass (count_include_pad=False): the values of one square pooling,
    at a fraction of its cost for these kernel sizes.
    """
    rows = F.avg_pool2d(images, (1, size), 1, (0, size // 2), count_include_pad=False)
    return F.avg_pool2d(rows, (size, 1), 1, (size // 2, 0), count_include_pad=False)


def image_saliency(images: torch.Tensor, shape: Tuple[int, int], power: float) -> torch.Tensor:
    """Return (B, h, w) weights of the feature cells: how much the image shows there.

    The local difference from a 17 px box blur, averaged over 17 px around each cell centre,
    normalised to mean 1 per image, clipped at 5 and raised to ``power``. It is computed from
    the pixels alone (no label): the smooth backdrop scores low, sprite edges high.
    """
    h, w = shape
    blur = images
    for _ in range(2):
        blur = box_blur(blur, 9)
    # Every cell's window lies inside the image (the receptive field is wider), so one
    # strided pooling from the first window's corner averages exactly the cells' windows.
    window = 17
    first = int(CELL_OFFSET) - window // 2
    detail = (images - blur).abs().sum(1, keepdim=True)[:, :, first:, first:]
    cells = F.avg_pool2d(detail, window, STRIDE)[:, 0, :h, :w]
    cells = cells / cells.mean((1, 2), keepdim=True).clamp(min=1e-6)
    return cells.clamp(max=5.0) ** power


def pointing_losses(taught: Dict[str, torch.Tensor], target_xy: torch.Tensor,
                    config: ModelConfig, near_px: float,
                    cell_weights: Optional[torch.Tensor] = None
                    ) -> Tuple[torch.Tensor, torch.Tensor]:
    """Return (direction loss, hand loss), both derived from the target location only.

    Direction: at every cell farther than ``near_px`` from the target, -log P(the target lies
    in the cell's beam) under p_o(k | c), averaged over those cells with ``cell_weights``
    (B, h, w) (uniform if None); only the hand's cells can know where the target is, so only
    they learn a confident answer. Hand: the same per-cell loss (held fixed, the near cells at
    chance) averaged under p_h, so p_h moves to the cells that know the direction - the hand -
    without a hand label.
    """
    p_o_cells = taught['p_o_cells']
    hits, valid = beam_hits(target_xy, p_o_cells.shape[-2:], config.orientations,
                            config.beam_width_deg, near_px)
    per_cell = -torch.log((p_o_cells * hits).sum(1) + 1e-4)
    weights = valid.float() if cell_weights is None else valid * cell_weights
    direction = (per_cell * weights).sum((1, 2)) / weights.sum((1, 2)).clamp(min=1e-6)
    chance = torch.full_like(per_cell, -math.log(config.beam_width_deg / 360.0))
    hand = (taught['p_h'] * torch.where(valid, per_cell.detach(), chance)).sum((1, 2))
    return direction.mean(), hand.mean()


def finder_cell_loss(cosine: torch.Tensor, target_xy: torch.Tensor, present: torch.Tensor,
                     temperature: float, radius_px: float, absent_cosine: float) -> torch.Tensor:
    """Return the cross-entropy of "where is the target, if anywhere" on the cosine map.

    The classes are the cells of ``cosine`` (B, h, w), the finder's similarity map, with
    logits T * cosine, and "absent" with logit T * ``absent_cosine``. Where ``present`` (B,)
    the answer is the cells within ``radius_px`` of ``target_xy`` (B, 2, pixels), so every
    other cell, look-alike distractors included, is a negative and the target must also beat
    ``absent_cosine``; elsewhere the answer is "absent", so no cell may reach it. That is the
    rule the finder decides by: the best cell, if its similarity clears a threshold.
    Returns the (B,) loss of each map.
    """
    xs, ys = cell_centres(*cosine.shape[-2:], cosine.dtype, cosine.device)
    near = torch.hypot(xs[None, None, :] - target_xy[:, 0, None, None],
                       ys[None, :, None] - target_xy[:, 1, None, None]) <= radius_px
    answer = torch.cat([near.flatten(1) & present[:, None], ~present[:, None]], 1)
    logits = temperature * torch.cat(
        [cosine.flatten(1), torch.full_like(cosine[:, 0, :1], absent_cosine)], 1)
    inside = logits.masked_fill(~answer, -math.inf)
    return torch.logsumexp(logits, 1) - torch.logsumexp(inside, 1)


def absent_cell_loss(cosine: torch.Tensor, temperature: float,
                     absent_cosine: float) -> torch.Tensor:
    """Return the (B,) :func:`finder_cell_loss` of maps (B, h, w) that lack the target.

    The same cross-entropy with "absent" as the answer, without the near-target mask that
    only a present target needs (the batch negatives are 15 maps an exemplar).
    """
    absent = temperature * absent_cosine
    logits = torch.cat([temperature * cosine.flatten(1),
                        torch.full_like(cosine[:, 0, :1], absent)], 1)
    return torch.logsumexp(logits, 1) - absent


def batch_negative_loss(search_x_f: torch.Tensor, features: torch.Tensor,
                        shows_target: torch.Tensor, config: TrainConfig) -> torch.Tensor:
    """Return :func:`finder_cell_loss` of every exemplar on the other pairs' search scenes.

    ``search_x_f`` (B, C, h, w) and ``features`` (B, C) come from the same batch: feature i
    matched against search j != i must say "absent", unless ``shows_target`` (B, B) says
    that search j holds an object of exemplar i's identity (a distractor may be one).
    """
    cosine = torch.einsum('jcyx,ic->ijyx', F.normalize(search_x_f, dim=1),
                          F.normalize(features, dim=1))
    negatives = ~shows_target & ~torch.eye(len(features), dtype=torch.bool,
                                           device=features.device)
    if not negatives.any():
        return cosine.new_zeros(())
    return absent_cell_loss(cosine[negatives], config.finder_temperature,
                            config.finder_absent_cosine).mean()


def step_losses(model: torch.nn.Module, batch: Batch, config: TrainConfig,
                focus_on_hand: bool = False, finder_phase: bool = False) -> Dict[str, object]:
    """Return the loss terms and predictions of one batch (any head).

    With ``focus_on_hand`` the direction loss is also weighted by p_h (held fixed): once
    exemplars hold distractors, their cells are salient too, and their confidently wrong
    directions would otherwise unlearn the hand's. ``finder_phase`` adds
    :func:`finder_cell_loss` and :func:`batch_negative_loss`.
    """
    side = float(batch.exemplar.shape[-1])
    taught = model.teach(batch.exemplar)
    out = {'teach_xy': taught['target_xy'],
           'loss': F.mse_loss(taught['target_xy'] / side, batch.target_xy / side)}
    if 'p_o_cells' in taught and config.pointing_weight > 0:
        weights = image_saliency(batch.exemplar, taught['p_o_cells'].shape[-2:],
                                 config.saliency_power)
        if focus_on_hand:
            weights = weights * taught['p_h'].detach()
        direction, hand = pointing_losses(taught, batch.target_xy, model.config,
                                          config.near_target_px, weights)
        out['loss'] = out['loss'] + config.pointing_weight * (direction + hand)
        out['direction'] = direction
    if 'feature' in taught:
        found = model.find(batch.search, taught['feature'])
        present = batch.present
        if present.any():
            out['loss'] = out['loss'] + F.mse_loss(found['target_xy'][present] / side,
                                                   batch.search_xy[present] / side)
        if finder_phase and config.finder_weight > 0:
            out['finder_ce'] = finder_cell_loss(
                found['cosine'], batch.search_xy, present, config.finder_temperature,
                config.finder_radius_px, config.finder_absent_cosine).mean()
            out['loss'] = out['loss'] + config.finder_weight * out['finder_ce']
        if finder_phase and config.finder_negative_weight > 0:
            out['negative_ce'] = batch_negative_loss(found['x_f'], taught['feature'],
                                                     batch.shows_target, config)
            out['loss'] = out['loss'] + config.finder_negative_weight * out['negative_ce']
        out['loss'] = out['loss'] + config.presence_weight * F.binary_cross_entropy(
            found['presence'].clamp(1e-6, 1 - 1e-6), present.float())
        out['find_xy'] = found['target_xy']
        out['presence'] = found['presence']
    return out


class StepBatches(torch.utils.data.Dataset):
    """The batches of a run's steps from ``start`` on, for a DataLoader's worker processes.

    Item i is :func:`step_batch` of step start + i: a pure function of the step, so the
    workers draw exactly what the training process would, in any order.
    """

    def __init__(self, phases: List[Tuple[int, SceneGenerator]], config: TrainConfig,
                 ranks: Ranks, start: int) -> None:
        """Keep what :func:`step_batch` needs."""
        self.phases, self.config, self.ranks, self.start = phases, config, ranks, start

    def __len__(self) -> int:
        """Return the steps left."""
        return self.config.steps - self.start

    def __getitem__(self, index: int) -> Batch:
        """Return the batch of step ``start + index``."""
        return step_batch(self.phases, self.config, self.start + index, self.ranks)


class StepLoss(torch.nn.Module):
    """:func:`step_losses` of a network as a module: what DistributedDataParallel wraps.

    DDP synchronises the gradients of what its module's ``forward`` computed; the network's
    own entry points are ``teach`` and ``find``, so the whole loss is the forward here.
    """

    def __init__(self, net: torch.nn.Module, config: TrainConfig) -> None:
        """Wrap ``net``, trained with ``config``."""
        super().__init__()
        self.net, self.config = net, config

    def forward(self, batch: Batch, focus_on_hand: bool,
                finder_phase: bool) -> Dict[str, object]:
        """Return :func:`step_losses` of the batch."""
        return step_losses(self.net, batch, self.config, focus_on_hand, finder_phase)


def window_means(window: List[Dict[str, float]]) -> Dict[str, float]:
    """Average a list of per-step records key by key."""
    return {k: float(np.mean([r[k] for r in window if k in r])) for k in window[-1]}


def train(model_config: ModelConfig, train_config: TrainConfig, generator: SceneGenerator,
          out_dir: Optional[str] = None, resume: bool = False,
          stream: Optional[TextIO] = None,
          init: Optional[Dict[str, torch.Tensor]] = None,
          device: torch.device = torch.device('cpu'), ranks: Ranks = Ranks(),
          on_step: Optional[Callable[[int, torch.nn.Module], None]] = None
          ) -> Dict[str, object]:
    """Train a model, from scratch or from the state dict ``init``; return its results.

    The results are {'model', 'history', 'wall_s'}; a checkpoint that ``resume`` continues
    from replaces ``init``.

    With ``out_dir``, checkpoints go to ``out_dir/checkpoint.pt`` and TensorBoard event files
    (the history's scalars, sample predictions every ``sample_every`` steps) into ``out_dir``;
    they need the ``train`` extra. ``stream`` gets the progress (:class:`.monitor.Progress`).
    The model trains on ``device``. Among several ``ranks`` (:mod:`.distributed`, the
    process group joined) it trains with DistributedDataParallel on this rank's shard of each
    batch, and only rank 0 writes files and the progress; the history's figures are the ranks'
    means. A checkpoint holds no trace of the ranks: any number of them resumes it.
    ``on_step(step, model)`` is called after each optimiser step (``step`` 1-based).
    """
    torch.set_num_threads(train_config.threads)
    # Peaked softmaxes send denormal floats through the backward pass; on these CPUs they
    # made a step 3x slower after a few hundred steps.
    torch.set_flush_denormal(True)
    torch.manual_seed(train_config.seed)
    ranks.shard(train_config.batch_size)  # refuse a batch that does not split before starting
    model = build_model(model_config)
    if init is not None:
        model.load_state_dict(init)
    model.to(device)
    optimizer = torch.optim.Adam(model.parameters(), lr=train_config.lr,
                                 weight_decay=train_config.weight_decay)
    start, history, wall = 0, [], 0.0
    checkpoint = os.path.join(out_dir, 'checkpoint.pt') if out_dir else None
    if resume and checkpoint and os.path.isfile(checkpoint):
        state = torch.load(checkpoint, map_location='cpu', weights_only=True)
        if state['model_config'] != model_config.to_dict():
            raise ValueError('checkpoint %s was made with another model config' % checkpoint)
        if state.get('batch_size', train_config.batch_size) != train_config.batch_size:
            raise ValueError('checkpoint %s was made with --batch-size %d (the global batch, '
                             'whatever the ranks); resume with it'
                             % (checkpoint, state['batch_size']))
        model.load_state_dict(state['model'])
        optimizer.load_state_dict(state['optimizer'])  # moves the moments to the model's device
        start, history, wall = state['step'], state['history'], state['wall_s']
    loss = StepLoss(model, train_config)
    runner = DistributedDataParallel(loss) if ranks.world_size > 1 else loss
    writes = out_dir is not None and ranks.main
    phases = phase_generators(generator, train_config)
    # The same few pairs (the validation seed's) in every image: the board shows the model
    # change, not the data.
    samples = [generator.pair(VALIDATION_SEED, i) for i in range(SAMPLE_PAIRS)] if writes else []
    window: List[Dict[str, float]] = []
    began = time.monotonic() - wall
    progress = Progress(train_config.steps, stream if ranks.main else None,
                        train_config.log_every, start)
    board = TensorBoardLog(out_dir, start) if writes else None
    model.train()
    try:
        batches = torch.utils.data.DataLoader(
            StepBatches(phases, train_config, ranks, start), batch_size=None,
            num_workers=train_config.workers,
            prefetch_factor=4 if train_config.workers else None)
        for step, batch in zip(range(start, train_config.steps), batches):
            for group in optimizer.param_groups:
                group['lr'] = learning_rate(train_config, step)
            batch = batch.to(device)
            out = runner(batch, focus_on_hand=step >= phases[0][0],
                         finder_phase=step >= train_config.main_steps)
            optimizer.zero_grad(set_to_none=True)
            out['loss'].backward()  # DDP averages the gradients over the ranks here
            torch.nn.utils.clip_grad_norm_(model.parameters(), train_config.clip_grad_norm)
            optimizer.step()
            if on_step is not None:
                on_step(step + 1, model)
            window.append(step_record(out, batch))
            window = window[-train_config.log_every:]
            progress.update(step, window_means(window))
            last = step + 1 == train_config.steps
            if (step + 1) % train_config.log_every == 0 or last:
                history.append(dict(mean_over_ranks(window_means(window), device),
                                    step=step + 1, lr=learning_rate(train_config, step),
                                    wall_s=time.monotonic() - began))
                if board is not None:
                    board.record(history[-1])
            if board is not None and model_config.head == 'pointing' and (
                    (step + 1) % train_config.sample_every == 0 or last):
                model.eval()
                board.image('samples', sample_figure(model, samples), step + 1)
                model.train()
            if writes and ((step + 1) % train_config.checkpoint_every == 0 or last):
                save_checkpoint(checkpoint, {
                    'model_config': model_config.to_dict(), 'model': model.state_dict(),
                    'optimizer': optimizer.state_dict(), 'step': step + 1,
                    'batch_size': train_config.batch_size, 'history': history,
                    'wall_s': time.monotonic() - began})
    finally:
        progress.close()
        if board is not None:
            board.close()
    model.eval()
    return {'model': model, 'history': history, 'wall_s': time.monotonic() - began}


def save_checkpoint(path: str, state: Dict[str, object]) -> None:
    """Write ``state`` to ``path`` through a temporary file, so a kill never leaves half a file.

    Tensors are saved where they are; ``torch.load(map_location='cpu')`` reads them anywhere.
    """
    partial = path + '.partial'
    torch.save(state, partial)
    os.replace(partial, path)


def step_record(out: Dict[str, object], batch: Batch) -> Dict[str, float]:
    """Return the loss and the batch accuracies of one step (in %)."""
    record = {'loss': float(out['loss'].detach()),
              **{key: float(out[key].detach()) for key in ('direction', 'finder_ce',
                                                           'negative_ce')
                 if key in out},
              'teach_acc': 100.0 * hits(out['teach_xy'].detach().cpu().numpy(),
                                        batch.target_box).mean()}
    if 'find_xy' in out:
        present = batch.present.cpu().numpy()
        found = hits(out['find_xy'].detach().cpu().numpy()[present], batch.search_box[present])
        record['find_acc'] = 100.0 * found.mean() if len(found) else 0.0
        record['presence_acc'] = 100.0 * float(
            ((out['presence'].detach() >= 0.5) == batch.present).float().mean())
    return record


def presence_scores(model: torch.nn.Module, generator: SceneGenerator, seed: int, samples: int,
                    present: bool, views: int, rule: FinderRule,
                    batch_size: int = 50) -> np.ndarray:
    """Return (samples,) presence confidences of the finder on fresh pairs of ``seed``."""
    scores = []
    with torch.inference_mode():
        for batch in pair_batches(generator, seed, samples, present, model_device(model),
                                  batch_size=batch_size):
            _, found = teach_then_find(model, batch.exemplar, batch.search, views, rule)
            scores.append(found['presence'].cpu().numpy())
    return np.concatenate(scores)


def calibrate_threshold(present: np.ndarray, absent: np.ndarray) -> float:
    """Return the threshold that maximises the worse of present and absent accuracy."""
    candidates = np.unique(np.concatenate([present, absent]))
    best, best_score = 0.5, -1.0
    for low, high in zip(candidates[:-1], candidates[1:]):
        threshold = (low + high) / 2
        score = min((present >= threshold).mean(), (absent < threshold).mean())
        if score > best_score:
            best, best_score = float(threshold), score
    return best


def scorer_rows(generator: Union[SceneGenerator, MixedGenerator], pairs: int
                ) -> List[Tuple[Union[SceneGenerator, MixedGenerator], SceneChange, int, bool]]:
    """Return the rows a learned score is fitted on: (generator, change, pairs, absent too).

    Every robustness condition's row with ``pairs`` pairs, and a row of ``CHANGED_SCORER_PAIRS``
    times as many drawn with :class:`~.conditions.TrainingChanges`.
    """
    rows = [(c.generator(generator), c.change, pairs, c.absent) for c in conditions()]
    return rows + [(generator, TrainingChanges().scene_change(), CHANGED_SCORER_PAIRS * pairs,
                    True)]


def candidate_answers(model: torch.nn.Module, generator: Union[SceneGenerator, MixedGenerator],
                      change: SceneChange, count: int, present: bool, views: int,
                      rule: FinderRule, batch_size: int = 50
                      ) -> Tuple[torch.Tensor, torch.Tensor]:
    """Return the finder's candidates' evidence (N, K, E) on pairs 0..count-1 of SCORER_SEED.

    Also (N,) which candidate is the target (IoU >= 0.5 with its box), K where none is.
    """
    evidence, answers = [], []
    with torch.inference_mode():
        for batch in pair_batches(generator, SCORER_SEED, count, present, model_device(model),
                                  change, batch_size):
            taught = teach_views(model, batch.exemplar, views, rule)
            search = search_views(model, batch.search, taught, views, rule)
            points, found = candidates(batch.search, taught, rule, search)
            points = points.cpu().numpy()
            on_target = np.stack([hits(points[:, k], batch.search_box)
                                  for k in range(points.shape[1])], 1) if present else \
                np.zeros(points.shape[:2], dtype=bool)
            answers.append(torch.from_numpy(np.where(on_target.any(1), on_target.argmax(1),
                                                     points.shape[1])))
            evidence.append(found.float().cpu())
    return torch.cat(evidence), torch.cat(answers)


def place_scored_threshold(best: np.ndarray, located: np.ndarray, rows: np.ndarray,
                           present: np.ndarray) -> Tuple[float, float, float]:
    """Return the logit threshold for "found" and the mean found and least rejected there.

    The threshold maximises the worse of the mean over rows of the present pairs found
    (located and at or above it) and the least share of absent pairs rejected in any row that
    has them. ``best`` (N,) is each pair's best logit, ``located`` whether that candidate is
    the target, ``rows`` (N,) each pair's row and ``present`` whether its target is there.
    """
    finite = np.unique(best[np.isfinite(best)])
    middles = (finite[:-1] + finite[1:]) / 2 if len(finite) > 1 else finite
    thresholds = middles[np.linspace(0, len(middles) - 1, min(len(middles), 2000)).astype(int)]
    above = best[None, :] >= thresholds[:, None]  # (T, N)
    found = [(above[:, mask] & located[mask]).mean(1) for mask in
             (present & (rows == row) for row in np.unique(rows[present]))]
    rejected = [(~above[:, mask]).mean(1) for mask in
                (~present & (rows == row) for row in np.unique(rows[~present]))]
    mean_found, least_rejected = np.mean(found, 0), np.min(rejected, 0)
    best_index = int(np.argmax(np.minimum(mean_found, least_rejected)))
    return (float(thresholds[best_index]), float(mean_found[best_index]),
            float(least_rejected[best_index]))


def fit_rule_scorer(model: torch.nn.Module, generator: Union[SceneGenerator, MixedGenerator],
                    views: int, rule: FinderRule, pairs: int) -> Tuple[FinderRule, float, str]:
    """Return ``rule`` with a learned score of its candidates, its presence threshold, a summary.

    Fitted and placed on training-split pairs of :func:`scorer_rows` (seed ``SCORER_SEED``);
    the threshold is :func:`place_scored_threshold`'s, as a presence (the logit's sigmoid).
    """
    parts = []
    for index, (source, change, count, absent) in enumerate(scorer_rows(generator, pairs)):
        for present in (True, False) if absent else (True,):
            evidence, answers = candidate_answers(model, source, change, count, present, views,
                                                  rule)
            parts.append((evidence, answers, np.full(count, index), np.full(count, present)))
    evidence = torch.cat([part[0] for part in parts])
    answers = torch.cat([part[1] for part in parts])
    rows = np.concatenate([part[2] for part in parts])
    present = np.concatenate([part[3] for part in parts])
    scored = dataclasses.replace(rule, scorer=fit_scorer(evidence, answers))
    best, chosen = score_candidates(evidence, scored.scorer).max(1)
    threshold, found, rejected = place_scored_threshold(
        best.numpy(), (chosen == answers).numpy() & present, rows, present)
    summary = ('learned score for %s on %d pairs (train split, seed %d): %.1f %% found on '
               'average over the rows, %.1f %% of the absent rejected in the worst'
               % (rule.describe_bank(), len(answers), SCORER_SEED, 100 * found, 100 * rejected))
    return scored, 1.0 / (1.0 + math.exp(-threshold)), summary


def parse_args(argv: Optional[List[str]]) -> argparse.Namespace:
    """Parse the command line."""
    parser = argparse.ArgumentParser(prog='train', description=__doc__.splitlines()[0])
    defaults = TrainConfig()
    parser.add_argument('--out', default='runs/train', help='run folder (default %(default)s)')
    parser.add_argument('--init', nargs='?', const='shipped', metavar='WEIGHTS',
                        help='fine-tune the network of this weights file (no file, or '
                             "'shipped': the package's) instead of training from scratch; the "
                             'defaults become the fine-tune schedule (%d steps, all with the '
                             "finder phase's losses, lr %g, exemplars with the scene's own "
                             'distractors from the first step)' % (FINE_TUNE_STEPS, FINE_TUNE_LR))
    parser.add_argument('--blend', type=float,
                        help="with --init: the fine-tuned network's share in the weights "
                             "written, the rest --init's network, weight by weight; 1 writes "
                             'the fine-tuned network as it is (default %g)' % FINE_TUNE_BLEND)
    parser.add_argument('--steps', type=int,
                        help='all steps, the finder phase included (default %d, %d with --init)'
                             % (defaults.steps, FINE_TUNE_STEPS))
    parser.add_argument('--finder-steps', type=int,
                        help='steps of the final finder phase (default %d, all with --init)'
                             % defaults.finder_steps)
    parser.add_argument('--batch-size', type=int, default=defaults.batch_size,
                        help='pairs per step, all ranks together under torchrun (default '
                             '%(default)s)')
    parser.add_argument('--lr', type=float,
                        help='peak learning rate (default %g, then %g in the finder phase; %g '
                             'with --init)' % (defaults.lr, defaults.finder_lr, FINE_TUNE_LR))
    parser.add_argument('--seed', type=int, default=defaults.seed)
    parser.add_argument('--workers', type=int, default=defaults.workers,
                        help='processes drawing the scenes ahead of the steps, per rank; 0 '
                             'draws them in the training process (default %(default)s; on a '
                             'GPU give it a few of the CPU cores)')
    parser.add_argument('--threads', type=int, default=defaults.threads,
                        help='torch CPU threads per process (default %(default)s)')
    parser.add_argument('--width', type=float,
                        help="backbone width (default %g; with --init, the file's)"
                             % SHIPPED_MODEL.width)
    parser.add_argument('--beam-outside', type=float,
                        help="beam logit outside the beam (default %g; with --init, the file's)"
                             % SHIPPED_MODEL.beam_outside)
    parser.add_argument('--changed-share', type=float, default=0.0,
                        help='share of training search objects drawn turned, rescaled, relit '
                             'and blurred against the exemplar, 0 for none (default '
                             '%(default)s; docs/vision.md, "Training for robustness")')
    parser.add_argument('--camera-share', type=float, default=0.0,
                        help="share of training images seen through a webcam's light drift, "
                             'vignetting and sensor noise, 0 for none (default %(default)s; '
                             'docs/vision.md, "The camera in training")')
    parser.add_argument('--views', type=int, default=SHIPPED_VIEWS,
                        help='mirrored views the weights file asks for at inference, 1-4; the '
                             'presence threshold is calibrated for them (default %(default)s)')
    parser.add_argument('--colour-weight', type=float, default=SHIPPED_COLOUR_WEIGHT,
                        help='how much the finder weighs colours in, 0 for not at all; the '
                             'presence threshold is calibrated for it (default %(default)s)')
    parser.add_argument('--patch-weight', type=float, default=SHIPPED_PATCH_WEIGHT,
                        help="how much the finder weighs the taught object's pixels in, 0 for "
                             'not at all; the presence threshold is calibrated for it (default '
                             '%(default)s)')
    parser.add_argument('--turns', type=int, default=SHIPPED_TURNS,
                        help='turns the finder teaches each object at, 1 for as shown only; the '
                             'presence threshold is calibrated for them (default %(default)s)')
    parser.add_argument('--turn-prior', type=float,
                        help="what a half turn costs in the finder's similarity against the "
                             'object as taught (default %g for 1 turn, %g for more)'
                             % (SHIPPED_TURN_PRIOR, BANK_TURN_PRIOR))
    parser.add_argument('--sizes', type=int, default=1,
                        help='sizes the finder teaches each turn at (odd: 1, 3, ...; ratios up '
                             'to %g either way), 1 for as shown only; the presence threshold is '
                             'calibrated for them (default %%(default)s)' % SIZE_RANGE)
    parser.add_argument('--size-prior', type=float, default=BANK_SIZE_PRIOR,
                        help="with --sizes: what a size ratio of %g costs in the finder's "
                             'similarity against the object as taught (default %%(default)s)'
                             % SIZE_RANGE)
    parser.add_argument('--other-turns', type=int, nargs='*', default=list(SHIPPED_OTHER_TURNS),
                        metavar='TURNS',
                        help='also calibrate rules teaching at these numbers of turns (prior %g), '
                             "which the nodes' turns parameter picks (default %s; none: the "
                             'flag alone)' % (BANK_TURN_PRIOR,
                                              ' '.join(map(str, SHIPPED_OTHER_TURNS))))
    parser.add_argument('--calibrate', metavar='WEIGHTS',
                        help="train nothing: calibrate this weights file's network for the "
                             'finder rule the flags name, and write it as a run would')
    parser.add_argument('--calibrate-on', choices=CALIBRATION_SOURCES, default='training',
                        help="pairs the thresholds are calibrated on: 'training', those the "
                             "run trains on (with --own-share's mix), or 'font', the font's "
                             "training split alone, which keeps the font's operating point "
                             'when your own images are mixed in (default %(default)s)')
    parser.add_argument('--calibration-pairs', type=int, default=CALIBRATION_PAIRS,
                        help='present and as many absent training pairs the presence '
                             'threshold of each rule is calibrated on; more cost time and '
                             'place it more surely; the hand threshold is calibrated on as '
                             'many scenes with a hand and without (default %(default)s)')
    parser.add_argument('--scorer-pairs', type=int, default=0, metavar='PAIRS',
                        help='fit a learned score of the candidates for each rule with turns '
                             'or sizes, on PAIRS training pairs of every robustness condition '
                             'and %d times as many randomly changed ones, and place its '
                             'threshold there (about 3 min with 12 turns and 100 on 2 cores; '
                             'default 0: the weighted sum, its threshold calibrated as above)'
                             % CHANGED_SCORER_PAIRS)
    parser.add_argument('--curriculum', type=int, nargs=2, metavar=('NONE_UNTIL', 'ONE_UNTIL'),
                        help='steps with no / one exemplar distractor (default %d %d, 0 0 with '
                             '--init)' % tuple(end for end, _ in defaults.curriculum))
    parser.add_argument('--resume', action='store_true',
                        help='continue from --out/checkpoint.pt (with any number of ranks)')
    parser.add_argument('--device', default=DEFAULT_DEVICE,
                        help='where to train: %s (default %%(default)s: the first GPU if torch '
                             'sees one; under torchrun each rank takes the GPU of its '
                             'LOCAL_RANK)' % DEVICE_CHOICES)
    parser.add_argument('--ship', action='store_true',
                        help='also write the weights to the package (%s)' % SHIPPED)
    add_own_image_arguments(parser, 'train on', 'training')
    parser.add_argument('--own-share', type=float, default=OWN_SHARE,
                        help='share of the training pairs drawn from --objects/--hands/'
                             "--backdrops, the rest from the font's data (default "
                             '%(default)s)')
    parser.add_argument('--baselines', nargs='*', choices=sorted(BASELINES),
                        help='train these baselines (none named: all) into --out/<name>')
    return parser.parse_args(argv)


def finder_rules(args: argparse.Namespace, scene: SceneConfig) -> List[FinderRule]:
    """Return the rules the command line names: ``--turns``/``--sizes``', ``--other-turns``'.

    The first teaches at ``--turns`` and ``--sizes``, each other one at its turns and one size.
    Raises ValueError (naming the field) for a rule that cannot be.
    """
    def prior(turns: int) -> float:
        return SHIPPED_TURN_PRIOR if turns == 1 else BANK_TURN_PRIOR
    first = FinderRule(args.colour_weight, args.patch_weight, scene.object_size_ratio,
                       args.turns, args.turn_prior if args.turn_prior is not None
                       else prior(args.turns), args.sizes,
                       args.size_prior if args.sizes > 1 else 0.0)
    others = [t for t in dict.fromkeys(args.other_turns) if (t, 1) != (first.turns, first.sizes)]
    return [first] + [FinderRule(args.colour_weight, args.patch_weight, scene.object_size_ratio,
                                 t, prior(t)) for t in others]


def finish(result: Dict[str, object], model_config: ModelConfig, train_config: TrainConfig,
           scene: SceneConfig, generator: Union[SceneGenerator, MixedGenerator], out_dir: str,
           ship: bool, views: int, rules: Sequence[FinderRule],
           pairs: int = CALIBRATION_PAIRS, scorer_pairs: int = 0,
           pointing_tests: Optional[Dict[str, Any]] = None) -> None:
    """Calibrate a threshold for each matching rule, then write weights, metrics, curves.

    The thresholds are calibrated on ``pairs`` present and absent pairs of ``generator``. With
    ``scorer_pairs``, each rule that banks (turns or sizes) gets a learned score of its
    candidates instead, and its threshold is placed with it (:func:`fit_rule_scorer`). The
    first rule is the file's own; the others are its ``other_rules``. ``pointing_tests``
    (:data:`POINTING_TEST_FIELDS`) are written as they are given.
    """
    model = result['model']
    threshold, hand_threshold, other_rules = 0.5, None, []
    metrics = dict(result.get('metrics') or {
        'train': dataclasses.asdict(train_config), 'wall_s': result['wall_s'],
        'final': result['history'][-1] if result['history'] else {},
        **({'init': result['init']} if 'init' in result else {})})
    rule = rules[0]
    summary = ''
    if model_config.head == 'pointing':
        source = 'train split, own images mixed in' if isinstance(
            generator, MixedGenerator) else 'train split'
        sys.stderr.write('calibrating the thresholds of %d rule%s on %d + %d pairs (%s)\n'
                         % (len(rules), '' if len(rules) == 1 else 's', pairs, pairs, source))
        thresholds, scored = [], []
        for each in rules:
            if scorer_pairs and each.banked:
                each, value, fitted = fit_rule_scorer(model, generator, views, each,
                                                      scorer_pairs)
                sys.stderr.write('  %s\n' % fitted)
                metrics.setdefault('scorer_fits', []).append(fitted)
            else:
                # Calibrated on training objects and hands: the test split stays unseen.
                present, absent = (
                    presence_scores(model, generator, VALIDATION_SEED, pairs, True, views, each),
                    presence_scores(model, generator, VALIDATION_SEED, pairs, False, views,
                                    each))
                value = calibrate_threshold(present, absent)
                if not scored:
                    summary = (' (%.1f %% of the present and %.1f %% of the absent calibration '
                               'pairs judged right)' % (100.0 * np.mean(present >= value),
                                                        100.0 * np.mean(absent < value)))
            scored.append(each)
            thresholds.append(value)
        rules, rule, threshold = scored, scored[0], thresholds[0]
        other_rules = [rule_record(views, each, value)
                       for each, value in zip(rules[1:], thresholds[1:])]
        metrics['threshold_calibration'] = '%s, seed %d, %d + %d pairs' % (
            source, VALIDATION_SEED, pairs, pairs)
        hand_threshold, metrics['hand_presence'] = calibrate_hand(model, generator, views, pairs)
        summary = (': presence threshold %.3f%s, hand threshold %.3g'
                   % (threshold, summary, hand_threshold))
    else:
        views, rule = 1, FinderRule()  # the regression baselines neither teach nor find
    targets = [os.path.join(out_dir, 'weights.pt')] + ([SHIPPED] if ship else [])
    for path in targets:
        save_weights(path, model, scene, threshold, metrics, views, rule, hand_threshold,
                     other_rules)
        if pointing_tests:
            set_fields(path, pointing_tests, {})
    with open(os.path.join(out_dir, 'metrics.json'), 'w') as stream:
        json.dump(dict(metrics, history=result['history'], threshold=threshold,
                       other_rules=other_rules), stream, indent=1)
    if result['history']:
        plot_curves(result['history'], os.path.join(out_dir, 'curves.png'),
                    phase_boundaries(train_config, scene))
    sys.stderr.write('train: wrote %s%s\n' % (' and '.join(targets), summary))
    if model_config.head == 'pointing':
        sys.stderr.write('  check it: evaluate --weights %s\n' % targets[0])
    if model_config.head == 'pointing' and not pointing_tests:
        # The nodes refuse fewer bad teaches without them (docs/own_data.md, section 4).
        sys.stderr.write('  it has no pointing tests yet: benchmark tables --weights %s '
                         '--rounds 600 --seed 7 --choose-pointing-tests --write adds them\n'
                         % targets[-1])


def calibrate(args: argparse.Namespace, train_config: TrainConfig,
              generator: Union[SceneGenerator, MixedGenerator], views: int,
              rules: Sequence[FinderRule]) -> int:
    """Write ``args.calibrate``'s network, calibrated for ``views`` and ``rules``, as a run would.

    Its metrics (the training run's) and its pointing tests (the network's) are kept; the
    thresholds and their calibration are new.
    """
    model, info = load_weights(args.calibrate, precision='float32')
    if scene_from_dict(info['scene']) != generator.config:
        raise ValueError('%s was trained at another scene scale than train draws' % args.calibrate)
    os.makedirs(args.out, exist_ok=True)
    sys.stderr.write('calibrating %s for %d views and %s into %s\n'
                     % (args.calibrate, views, ', '.join(map(str, rules)), args.out))
    finish({'model': model, 'history': [], 'metrics': info['metrics'],
            'wall_s': info['metrics'].get('wall_s')}, model.config, train_config,
           generator.config, generator, args.out, args.ship, views, rules,
           args.calibration_pairs, args.scorer_pairs,
           {name: info[name] for name in POINTING_TEST_FIELDS if name in info})
    return 0


def train_config_from_args(args: argparse.Namespace) -> TrainConfig:
    """Return the :class:`TrainConfig` the command line names (the fine-tune's with ``--init``).

    Raises ValueError for a finder phase longer than the run.
    """
    defaults = TrainConfig()
    fine_tune = args.init is not None

    def chosen(given: object, scratch: object, fine: object) -> object:
        return given if given is not None else (fine if fine_tune else scratch)
    steps = chosen(args.steps, defaults.steps, FINE_TUNE_STEPS)
    lr = chosen(args.lr, defaults.lr, FINE_TUNE_LR)
    given_curriculum = None if args.curriculum is None else tuple(
        zip(args.curriculum, ((0, 0), (1, 1))))
    schedule = dict(finder_lr=lr, warmup_steps=FINE_TUNE_WARMUP_STEPS,
                    finder_warmup_steps=FINE_TUNE_WARMUP_STEPS) if fine_tune else {}
    changes = TrainingChanges(share=args.changed_share) if args.changed_share > 0 else None
    camera = CameraChanges(share=args.camera_share) if args.camera_share > 0 else None
    return TrainConfig(steps=steps, batch_size=args.batch_size, lr=lr, seed=args.seed,
                       threads=args.threads, workers=args.workers,
                       curriculum=chosen(given_curriculum, defaults.curriculum, FINAL_PHASE),
                       finder_steps=chosen(args.finder_steps, defaults.finder_steps, steps),
                       changes=changes, camera=camera, **schedule)


def blend_networks(start: Dict[str, torch.Tensor], tuned: Dict[str, torch.Tensor],
                   share: float) -> Dict[str, torch.Tensor]:
    """Return ``share`` of ``tuned`` plus ``1 - share`` of ``start``, tensor by tensor.

    Weight-space ensembling of a fine-tune with the network it began from (WiSE-FT, Wortsman
    et al., CVPR 2022): a fine-tune this short stays in the start's basin, so the mean of the
    two is a network too, and it keeps more of what the start knew than the fine-tune does.
    Integer buffers (counts) are ``tuned``'s. Both must be state dicts of one architecture.
    """
    return {name: torch.lerp(start[name].to(value.device), value, share)
            if value.is_floating_point() else value for name, value in tuned.items()}


def initial_network(path: str, scene: SceneConfig) -> Tuple[torch.nn.Module, Dict[str, str]]:
    """Return (network, its record for the metrics) of the weights file ``--init`` names.

    'shipped' names the package's weights. Raises WeightsError or ValueError for a file that
    cannot be read or was trained at another scene scale than ``scene``.
    """
    path = SHIPPED if path == 'shipped' else path
    model, info = load_weights(path, precision='float32')
    if scene_from_dict(info['scene']) != scene:
        raise ValueError('%s was trained at another scene scale than train draws' % path)
    return model, {'path': path, 'sha256': info['sha256']}


def training_generator(own: OwnImages, share: float, scene: SceneConfig
                       ) -> Union[SceneGenerator, MixedGenerator]:
    """Return the font's training split, with the user's images mixed in at ``share``."""
    font = font_generator('train', scene)
    if not own.given:
        return font
    return MixedGenerator(font, own_generator(own, 'train', scene), share)


def main(argv: Optional[List[str]] = None) -> int:
    """Run ``train``; errors are one line on stderr and exit status 1."""
    args = parse_args(argv)
    missing = missing_train_tools()
    if missing:
        sys.stderr.write('train: error: the training tools are not installed (%s): run %s in '
                         'the checkout, or pip install %s\n'
                         % (', '.join(missing), "pip install -e '.[train]'",
                            ' '.join(TRAIN_TOOLS)))
        return 1
    given = [args.steps, args.lr, args.width]
    for flag in ('workers', 'scorer_pairs'):
        if getattr(args, flag) < 0:
            sys.stderr.write('train: error: --%s must be 0 or more, not %d\n'
                             % (flag.replace('_', '-'), getattr(args, flag)))
            return 1
    if (min(args.batch_size, args.threads, args.calibration_pairs) < 1 or
            any(v is not None and v <= 0 for v in given)):
        sys.stderr.write('train: error: --steps, --batch-size, --threads, --calibration-pairs, '
                         '--width and --lr must be positive\n')
        return 1
    if args.init is not None and (args.calibrate or args.baselines is not None or
                                  args.width is not None or args.beam_outside is not None):
        sys.stderr.write('train: error: --init fine-tunes the network of its file as it is: '
                         'no --calibrate, --baselines, --width or --beam-outside with it\n')
        return 1
    if args.blend is not None and args.init is None:
        sys.stderr.write('train: error: --blend mixes a fine-tune with the network it began '
                         'from: give it with --init\n')
        return 1
    if args.blend is not None and not 0.0 < args.blend <= 1.0:
        sys.stderr.write('train: error: --blend must be in (0, 1], not %g\n' % args.blend)
        return 1
    for flag in ('changed_share', 'camera_share'):
        if not 0.0 <= getattr(args, flag) <= 1.0:
            sys.stderr.write('train: error: --%s must be in [0, 1], not %g\n'
                             % (flag.replace('_', '-'), getattr(args, flag)))
            return 1
    try:
        check_views(args.views)
    except ValueError as error:
        sys.stderr.write('train: error: --%s\n' % error)
        return 1
    scene = SceneConfig()
    try:
        rules = finder_rules(args, scene)
    except ValueError as error:
        sys.stderr.write('train: error: --%s\n' % str(error).replace('_', '-', 1))
        return 1
    try:
        train_config = train_config_from_args(args)
    except ValueError as error:
        sys.stderr.write('train: error: --finder-steps: %s\n' % error)
        return 1
    # Before anything computes or logs: --calibrate and the log's device line honour it too.
    torch.set_num_threads(train_config.threads)
    model_config = dataclasses.replace(
        SHIPPED_MODEL, width=SHIPPED_MODEL.width if args.width is None else args.width,
        beam_outside=(SHIPPED_MODEL.beam_outside if args.beam_outside is None
                      else args.beam_outside))
    if args.baselines is None:
        runs = [('', model_config)]
    else:
        runs = [(n, BASELINES[n]) for n in args.baselines or sorted(BASELINES)]
    ranks = Ranks()
    try:
        ranks, device = start_ranks(args.device)
        generator = training_generator(own_images(args), args.own_share, scene)
        calibration = (generator.base if args.calibrate_on == 'font' and
                       isinstance(generator, MixedGenerator) else generator)
        if args.calibrate:
            if ranks.world_size > 1:
                raise ValueError('--calibrate runs in one process, not under torchrun')
            return calibrate(args, train_config, calibration, views=args.views, rules=rules)
        init, init_record = None, None
        if args.init is not None:
            network, init_record = initial_network(args.init, scene)
            runs, init = [('', network.config)], network.state_dict()
        for name, config in runs:
            out_dir = os.path.join(args.out, name)
            verb = 'training' if init is None else 'fine-tuning'
            if ranks.main:
                os.makedirs(out_dir, exist_ok=True)
                sys.stderr.write('%s %s into %s on %s, float32, %s\n' % (
                    verb, name or 'the pointing model', out_dir, describe(device),
                    '1 process' if ranks.world_size == 1 else '%d ranks (%s)' % (
                        ranks.world_size, backend())))
            result = train(config, train_config, generator, out_dir, args.resume, sys.stderr,
                           init, device, ranks)
            if init_record:
                share = FINE_TUNE_BLEND if args.blend is None else args.blend
                result['model'].load_state_dict(
                    blend_networks(init, result['model'].state_dict(), share))
                result['init'] = dict(init_record, blend=share)
            if ranks.main:
                finish(result, config, train_config, scene, calibration, out_dir,
                       args.ship and args.baselines is None, args.views, rules,
                       args.calibration_pairs, args.scorer_pairs)
    except (AssetError, ValueError, OSError, WeightsError) as error:
        sys.stderr.write('train: error%s: %s\n' % (
            ' (rank %d)' % ranks.rank if ranks.world_size > 1 else '', error))
        return 1
    except torch.distributed.DistError as error:  # another rank died or hung past the timeout
        sys.stderr.write('train: error (rank %d): the ranks lost each other (%s); --resume '
                         'continues from the last checkpoint\n'
                         % (ranks.rank, str(error).splitlines()[0]))
        return 1
    except KeyboardInterrupt:
        sys.stderr.write('\ntrain: interrupted; --resume continues from the last checkpoint\n')
        return 130
    finally:
        stop_ranks()
    return 0


if __name__ == '__main__':
    sys.exit(main())
