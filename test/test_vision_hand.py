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

"""The hand-presence test: its score, its calibration rule, and the shipped threshold."""

import numpy as np
import pytest
import torch

from pointing_teach.vision.data import font_generator, VALIDATION_SEED
from pointing_teach.vision.hand import (ACCEPT_TARGET, main, REFUSE_TARGET,
                                        separating_threshold, write_threshold)
from pointing_teach.vision.inference import PointingModel
from pointing_teach.vision.model import build_model, ModelConfig
from pointing_teach.vision.scenes import SceneConfig
from pointing_teach.vision.weights_io import save_weights


def test_the_threshold_beats_both_targets_by_the_widest_margin() -> None:
    accepted = np.arange(100.0)  # 0..99
    refused = np.arange(100.0) - 95.0  # -95..4: 1 splits them at 99 % and 96 %
    threshold = separating_threshold(accepted, refused)
    assert 0.0 < threshold <= 1.0
    assert np.mean(accepted >= threshold) - ACCEPT_TARGET == pytest.approx(0.01)
    assert np.mean(refused < threshold) - REFUSE_TARGET == pytest.approx(0.01)


@pytest.fixture(scope='module')
def shipped() -> PointingModel:
    torch.set_num_threads(min(2, torch.get_num_threads()))
    return PointingModel.load(precision='float32')


def test_the_shipped_weights_refuse_a_noise_frame_and_accept_a_pointing_hand(shipped) -> None:
    assert shipped.hand_threshold is not None
    noise = np.random.default_rng(0).integers(0, 256, (240, 320, 3), dtype=np.uint8)
    taught = shipped.teach(noise)
    assert not taught.hand_seen and taught.hand_score < shipped.hand_threshold
    pair = font_generator('train', shipped.scene).pair(VALIDATION_SEED, 0, True)
    assert shipped.teach(pair.exemplar).hand_seen
    assert not shipped.teach(pair.search).hand_seen


def test_weights_without_a_hand_threshold_teach_from_any_image(tmp_path) -> None:
    path = str(tmp_path / 'older.pt')
    save_weights(path, build_model(ModelConfig(width=0.125, min_channels=4)), SceneConfig(),
                 0.5, {})
    older = PointingModel.load(path)
    assert older.hand_threshold is None
    assert older.teach(np.zeros((60, 60, 3), np.uint8)).hand_seen
    write_threshold(path, 1e9, {'calibration': 'a test'})
    assert PointingModel.load(path).hand_threshold == 1e9
    assert not PointingModel.load(path).teach(np.zeros((60, 60, 3), np.uint8)).hand_seen


def test_the_command_stores_a_threshold_and_reports_one_line_errors(tmp_path, capsys) -> None:
    path = str(tmp_path / 'tiny.pt')
    save_weights(path, build_model(ModelConfig(width=0.125, min_channels=4)), SceneConfig(),
                 0.5, {'kept': 1}, views=2)
    assert main(['--weights', path, '--samples', '6', '--write']) == 0
    printed = capsys.readouterr().out
    assert 'training pairs (calibration): 6 scenes with a hand' in printed
    stored = torch.load(path, weights_only=True)
    assert 'hand_threshold %.3f' % stored['hand_threshold'] in printed
    assert stored['metrics']['kept'] == 1 and stored['metrics']['hand_presence']['pairs'] == 6
    assert main(['--weights', str(tmp_path / 'missing.pt')]) == 1
    assert capsys.readouterr().err.startswith('hand: error: weights file ')
