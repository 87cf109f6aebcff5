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

"""The localizer's tests of a teach on another object, carried by the weights file."""

import pytest

from pointing_teach.nodes.localizer_node import LocalizerNode
from pointing_teach.vision import pointing_tests
from pointing_teach.vision.inference import PointingModel
from pointing_teach.vision.model import build_model, ModelConfig
from pointing_teach.vision.scenes import SceneConfig
from pointing_teach.vision.weights_io import file_sha256, load_weights, save_weights


def tiny_weights(tmp_path) -> str:
    path = str(tmp_path / 'tiny.pt')
    save_weights(path, build_model(ModelConfig(width=0.125, min_channels=4)), SceneConfig(),
                 0.5, {}, views=2)
    return path


def test_a_file_without_them_has_both_tests_off(tmp_path):
    model = PointingModel.load(tiny_weights(tmp_path))
    assert model.max_attention_elsewhere == pointing_tests.NO_SPLIT_TEST == 1.0
    assert model.hand_reach_px == pointing_tests.NO_REACH_TEST == (0.0, 0.0)


def test_written_limits_reach_the_model_and_the_localizers_defaults(
        tmp_path, ros_context, capsys):
    path = tiny_weights(tmp_path)
    before = file_sha256(path)
    assert pointing_tests.main(['--weights', path, '--max-attention-elsewhere', '0.4',
                                '--hand-reach', '25', '90', '--chosen-on', 'a test',
                                '--write']) == 0
    assert 'max_attention_elsewhere 0.4, hand_reach_px 25-90' in capsys.readouterr().out
    assert file_sha256(path) != before
    _, info = load_weights(path)
    assert info['metrics']['pointing_tests']['chosen_on'] == 'a test'
    model = PointingModel.load(path)
    assert (model.max_attention_elsewhere, model.hand_reach_px) == (0.4, (25.0, 90.0))
    node = LocalizerNode(model=model, context=ros_context, parameter_overrides=[])
    try:
        assert node.get_parameter('max_attention_elsewhere').value == 0.4
        assert list(node.get_parameter('hand_reach_px').value) == [25.0, 90.0]
    finally:
        node.destroy_node()


@pytest.mark.parametrize('most, reach, wrong', [
    (1.5, [30.0, 100.0], 'a share of the attention, from 0 to 1, not 1.5'),
    (0.45, [30.0], 'two distances, near and far'),
    (0.45, [-1.0, 100.0], 'two distances, near and far, of 0 px or more'),
])
def test_limits_out_of_range_are_refused_and_nothing_written(tmp_path, most, reach, wrong):
    path = tiny_weights(tmp_path)
    before = file_sha256(path)
    with pytest.raises(ValueError, match=wrong):
        pointing_tests.write(path, most, reach, '')
    assert file_sha256(path) == before


def test_the_shipped_weights_carry_the_limits_chosen_on_the_training_split():
    model = PointingModel.load(precision='float32')
    assert (model.max_attention_elsewhere, model.hand_reach_px) == (0.4, (30.0, 100.0))
    _, info = load_weights()
    assert 'choose-pointing-tests, train split' in info['metrics']['pointing_tests']['chosen_on']


def test_the_limits_are_chosen_from_the_quantiles_of_teaches_on_the_target_rounded_out():
    elsewhere = [index / 1000 for index in range(400)]  # 0 to 0.399: 1 % above 0.395
    distances = [30.0 + index / 10 for index in range(400)] + [3.0, 140.0]
    most, reach = pointing_tests.choose(elsewhere + [0.0, 0.0], distances)
    assert most == 0.4
    assert reach == (30.0, 70.0)  # quantiles 30.04 and 69.8: outwards to 10 px
    # A refused share of nothing keeps every teach inside, the far outliers too.
    assert pointing_tests.choose(elsewhere + [0.0, 0.0], distances, 0.0) == (0.4, (0.0, 140.0))
    assert pointing_tests.choose([0.97], [50.0])[0] == 1.0  # never above no test


def test_choosing_without_teaches_on_the_target_is_refused():
    with pytest.raises(ValueError, match='got 0 attention shares and 0 hand distances'):
        pointing_tests.choose([], [])


def test_writing_into_a_file_that_is_not_weights_is_refused_and_leaves_it(tmp_path, capsys):
    other = tmp_path / 'notes.txt'
    other.write_text('not a weights file\n')
    assert pointing_tests.main(['--weights', str(other), '--write',
                                '--max-attention-elsewhere', '0.5']) == 1
    assert 'notes.txt is not a weights file of this package' in capsys.readouterr().err
    assert other.read_text() == 'not a weights file\n'
