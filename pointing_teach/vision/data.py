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

"""Batches of scene pairs as tensors, and the fixed held-out test sets."""

from dataclasses import dataclass
from typing import List, Sequence

import numpy as np
import torch

from pointing_teach.vision.assets import identity_key, load_hand_sprites, load_object_sprites
from pointing_teach.vision.scenes import SceneConfig, SceneGenerator, ScenePair

TEST_SEED = 903
TEST_SAMPLES = 1000
VALIDATION_SEED = 77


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


def is_present(index: int, absent_every: int) -> bool:
    """Whether sample ``index`` keeps its target in the search (1 in ``absent_every`` does not)."""
    return absent_every <= 0 or index % absent_every != absent_every - 1


def font_generator(split: str, scene: SceneConfig) -> SceneGenerator:
    """Return a generator over the frozen ``split`` of the font's objects and hands."""
    return SceneGenerator(load_object_sprites(split), load_hand_sprites(split), scene)


def test_pairs(generator: SceneGenerator, present: bool, samples: int = TEST_SAMPLES,
               seed: int = TEST_SEED) -> List[ScenePair]:
    """Return the fixed test set: pairs 0..samples-1 of ``seed``, target present or absent.

    Sample ``index`` of the absent set usually shows the same exemplar as in the present set:
    both draw it first from the same stream.
    """
    return [generator.pair(seed, index, present) for index in range(samples)]
