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

"""Batches of scene pairs as tensors, the fixed held-out test sets, and the user's images."""

import argparse
import dataclasses
from dataclasses import dataclass
from typing import Iterator, List, Optional, Sequence, Union

import numpy as np
import torch

from pointing_teach.vision.assets import (AssetError, identity_key, load_backdrop_folder,
                                          load_hand_folder, load_hand_sprites,
                                          load_object_folder, load_object_sprites)
from pointing_teach.vision.scenes import (Recolouring, SceneChange, SceneConfig, SceneGenerator,
                                          ScenePair)

TEST_SEED = 903
TEST_SAMPLES = 1000
VALIDATION_SEED = 77
# Training-split pairs that neither training (its seed, 1 unless --seed says) nor the threshold
# calibration (VALIDATION_SEED) draws: rules are chosen on them, so the test set stays unseen.
CHECK_SEED = 8100
# Training-split pairs the finder's learned score is fitted on and its threshold placed on
# (``train --scorer-pairs``), apart from the calibration's and the check's.
SCORER_SEED = 78
# Which generator of a MixedGenerator draws a pair comes from stream [seed, index, MIX_STREAM],
# apart from the pair's own streams (scenes.CHANGE_STREAM is 1).
MIX_STREAM = 2


def to_tensor(images: Sequence[np.ndarray]) -> torch.Tensor:
    """Stack (H, W, 3) uint8 RGB images into (B, 3, H, W) float32 in [0, 1]."""
    return torch.from_numpy(np.stack(images)).permute(0, 3, 1, 2).float().div_(255.0)


@dataclass
class Batch:
    """Tensors of a list of :class:`ScenePair`: images (B, 3, H, W), points (B, 2), boxes (B, 4).

    ``search_xy``/``search_box`` hold zeros where the target is absent (``present`` False).
    ``shows_target`` (B, B) bool: whether search image j shows an object of exemplar i's target
    identity (the diagonal is ``present``).
    """

    exemplar: torch.Tensor
    search: torch.Tensor
    target_xy: torch.Tensor
    target_box: np.ndarray
    search_xy: torch.Tensor
    search_box: np.ndarray
    present: torch.Tensor
    shows_target: torch.Tensor

    def to(self, device: torch.device) -> 'Batch':
        """Return the batch with its tensors on ``device`` (the boxes stay numpy arrays)."""
        return dataclasses.replace(self, **{
            field.name: getattr(self, field.name).to(device)
            for field in dataclasses.fields(self)
            if isinstance(getattr(self, field.name), torch.Tensor)})


def collate(pairs: Sequence[ScenePair]) -> Batch:
    """Return the :class:`Batch` of ``pairs``."""
    zero = (0.0, 0.0, 0.0, 0.0)
    shown = [{identity_key(name) for name in p.search_names} for p in pairs]
    return Batch(
        exemplar=to_tensor([p.exemplar for p in pairs]),
        search=to_tensor([p.search for p in pairs]),
        target_xy=torch.tensor([p.target_xy for p in pairs], dtype=torch.float32),
        target_box=np.array([p.target_box for p in pairs]),
        search_xy=torch.tensor([p.search_xy or zero[:2] for p in pairs], dtype=torch.float32),
        search_box=np.array([p.search_box or zero for p in pairs]),
        present=torch.tensor([p.present for p in pairs]),
        shows_target=torch.tensor([[identity_key(p.target_name) in names for names in shown]
                                   for p in pairs]))


def pair_batches(generator: Union[SceneGenerator, 'MixedGenerator'], seed: int, count: int,
                 present: bool, device: torch.device, change: SceneChange = SceneChange(),
                 batch_size: int = 50) -> Iterator[Batch]:
    """Yield pairs 0..count-1 of stream ``seed`` as Batches of ``batch_size``, on ``device``."""
    for first in range(0, count, batch_size):
        yield collate([generator.pair(seed, index, present, change)
                       for index in range(first, min(first + batch_size, count))]).to(device)


def is_present(index: int, absent_every: int) -> bool:
    """Whether sample ``index`` keeps its target in the search (1 in ``absent_every`` does not)."""
    return absent_every <= 0 or index % absent_every != absent_every - 1


def font_generator(split: str, scene: SceneConfig) -> SceneGenerator:
    """Return a generator over the frozen ``split`` of the font's objects and hands."""
    return SceneGenerator(load_object_sprites(split), load_hand_sprites(split), scene)


@dataclass(frozen=True)
class OwnImages:
    """The user's folders (``--objects``, ``--hands``, ``--backdrops``); None where not given.

    ``hand_direction_deg`` is the fingertip direction of the unrotated hand images.
    """

    objects: Optional[str] = None
    hands: Optional[str] = None
    hand_direction_deg: Optional[float] = None
    backdrops: Optional[str] = None

    @property
    def given(self) -> bool:
        """Whether any folder is given."""
        return any(folder is not None for folder in (self.objects, self.hands, self.backdrops))

    def describe(self) -> str:
        """Return the folders for a log line or a results file."""
        return ', '.join('%s %s' % (name, folder) for name, folder in (
            ('objects', self.objects), ('hands', self.hands), ('backdrops', self.backdrops))
            if folder is not None)


def add_own_image_arguments(parser: argparse.ArgumentParser, use: str, split: str) -> None:
    """Add ``--objects``, ``--hands``, ``--hand-direction`` and ``--backdrops`` (train too).

    ``use`` says what the tool does with them, ``split`` which font split stands in for a
    folder not given.
    """
    parser.add_argument('--objects', metavar='DIR',
                        help='folder of RGBA PNG objects (transparent background) to %s '
                             "instead of the font's %s objects" % (use, split))
    parser.add_argument('--hands', metavar='DIR',
                        help='folder of RGBA PNG pointing hands to %s instead of the '
                             "font's %s hands (with --hand-direction)" % (use, split))
    parser.add_argument('--hand-direction', type=float, metavar='DEG',
                        help='fingertip direction of the unrotated --hands images, degrees '
                             '(0 = right, 90 = down)')
    parser.add_argument('--backdrops', metavar='DIR',
                        help='folder of photos of your table (PNG or JPEG, any size, cropped '
                             'and tiled at random) to lay the scenes on instead of the '
                             'synthetic backdrops')


def own_images(args: argparse.Namespace) -> OwnImages:
    """Return the folders the command line names."""
    return OwnImages(args.objects, args.hands, args.hand_direction, args.backdrops)


def own_generator(own: OwnImages, split: str, scene: SceneConfig) -> SceneGenerator:
    """Return a generator over the user's folders, the font's ``split`` where one is missing.

    Raises :class:`AssetError` for hands without their direction, or an unusable folder.
    """
    if own.hands is not None and own.hand_direction_deg is None:
        raise AssetError('--hands needs --hand-direction: the direction its images point in')
    objects = (load_object_folder(own.objects) if own.objects is not None
               else load_object_sprites(split))
    hands = (load_hand_folder(own.hands, own.hand_direction_deg) if own.hands is not None
             else load_hand_sprites(split))
    if len(objects) < 2:
        raise AssetError('%s holds %d object image: a scene needs two at least (a target and a '
                         'distractor)' % (own.objects, len(objects)))
    backdrops = load_backdrop_folder(own.backdrops) if own.backdrops is not None else ()
    return SceneGenerator(objects, hands, scene, backdrops=backdrops)


class MixedGenerator:
    """Pairs from two generators: ``own`` for a ``share`` of the indices, ``base`` for the rest.

    Which one draws pair (seed, index) is itself drawn from its own stream, so every pair is
    as reproducible as a single generator's. Offers what training asks of a generator:
    ``config``, ``recolouring``, ``pair`` and ``variant``.
    """

    def __init__(self, base: SceneGenerator, own: SceneGenerator, share: float) -> None:
        """Mix ``own`` into ``base`` at ``share`` (0 to 1)."""
        if not 0.0 <= share <= 1.0:
            raise ValueError('the share of own images (--own-share) must lie in [0, 1], not %r'
                             % share)
        if own.config != base.config or own.recolouring != base.recolouring:
            raise ValueError('the generators of a mix must draw the same scenes and looks')
        self.base, self.own, self.share = base, own, share
        self.config, self.recolouring = base.config, base.recolouring

    def pair(self, seed: int, index: int, present: bool = True,
             change: SceneChange = SceneChange()) -> ScenePair:
        """Return pair ``index`` of stream ``seed``, from ``own`` or ``base`` (see the class)."""
        source = self.own if self.draws_own(seed, index) else self.base
        return source.pair(seed, index, present, change)

    def draws_own(self, seed: int, index: int) -> bool:
        """Whether pair (seed, index) comes from the user's images."""
        return bool(np.random.default_rng([seed, index, MIX_STREAM]).random() < self.share)

    def variant(self, config: SceneConfig, recolouring: Optional[Recolouring]
                ) -> 'MixedGenerator':
        """Return the mix of both generators' variants."""
        return MixedGenerator(self.base.variant(config, recolouring),
                              self.own.variant(config, recolouring), self.share)


def test_pairs(generator: SceneGenerator, present: bool, samples: int = TEST_SAMPLES,
               seed: int = TEST_SEED) -> List[ScenePair]:
    """Return the fixed test set: pairs 0..samples-1 of ``seed``, target present or absent.

    Sample ``index`` of the absent set usually shows the same exemplar as in the present set:
    both draw it first from the same stream.
    """
    return [generator.pair(seed, index, present) for index in range(samples)]
