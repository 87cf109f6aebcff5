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

"""Beam geometry, soft selection, soft-argmax, shapes and weights files of the vision model."""

import dataclasses

import numpy as np
import pytest
import torch
import torch.nn.functional as F

from pointing_teach.vision.beams import beam_bank, beam_kernels, soft_modulation
from pointing_teach.vision.model import (build_model, feature_size, INPUT_MEAN, INPUT_SCALE,
                                         ModelConfig, native_bfloat16, peak_soft_argmax,
                                         soft_argmax, spatial_softmax)
from pointing_teach.vision.scenes import SceneConfig
from pointing_teach.vision.views import FinderRule
from pointing_teach.vision.weights_io import (calibrated_turns, finder_rule, FORMAT,
                                              load_weights, rule_record, save_weights,
                                              WeightsError)

TINY = ModelConfig(width=0.0625, min_channels=4)


def kernel_value(kernels: torch.Tensor, k: int, dx: int, dy: int, h: int, w: int) -> float:
    """Return the mask of orientation ``k`` at offset (dx, dy)."""
    return float(kernels[k, dy + h - 1, dx + w - 1])


def test_beam_geometry_known_cells() -> None:
    h, w = 9, 11
    kernels = beam_kernels(h, w, 24, 30.0)
    # Orientation 0 points along +x: 11.3 deg off the axis is inside, 21.8 deg is not.
    assert kernel_value(kernels, 0, 5, 0, h, w) == 1
    assert kernel_value(kernels, 0, 5, 1, h, w) == 1
    assert kernel_value(kernels, 0, 5, 2, h, w) == 0
    assert kernel_value(kernels, 0, -5, 0, h, w) == 0
    # Orientation 6 is 90 deg: +y, down in the image; orientation 18 is up.
    assert kernel_value(kernels, 6, 0, 4, h, w) == 1
    assert kernel_value(kernels, 6, 0, -4, h, w) == 0
    assert kernel_value(kernels, 18, 0, -4, h, w) == 1
    # Orientation 3 is 45 deg: the diagonal down-right.
    assert kernel_value(kernels, 3, 3, 3, h, w) == 1
    assert kernel_value(kernels, 3, 3, -3, h, w) == 0
    # The hand's own cell is outside every beam: the hand is not the object.
    assert kernels[:, h - 1, w - 1].eq(0).all()


def test_bank_maps_hold_inside_and_outside_values() -> None:
    bank = beam_bank(5, 6, inside=0.0, outside=-2.0)
    assert bank.shape == (24, 30, 5, 6)
    assert set(torch.unique(bank).tolist()) == {0.0, -2.0}
    # Hand at row 2, col 0 pointing right: the cells to its right on the same row are inside.
    assert bank[0, 2 * 6 + 0, 2, 1:].eq(0.0).all()
    assert bank[0, 2 * 6 + 0, 2, 0] == -2.0
    assert bank[0, 2 * 6 + 0, 0, 3] == -2.0


@pytest.mark.parametrize('h,w,row,col,k', [(5, 7, 2, 3, 6), (6, 4, 0, 3, 13), (3, 3, 1, 1, 0)])
def test_one_hot_soft_selection_equals_the_hand_picked_map(h, w, row, col, k) -> None:
    position = torch.zeros(1, h, w)
    position[0, row, col] = 1
    orientation = torch.zeros(1, 24, h, w)
    orientation[0, k] = 1  # every cell would point along k; only the hand's cell counts
    selected = soft_modulation(position, orientation, 30.0, 0.0, -2.0)
    assert torch.allclose(selected[0], beam_bank(h, w)[k, row * w + col], atol=1e-5)


def test_soft_selection_is_the_expectation_over_the_bank() -> None:
    generator = torch.Generator().manual_seed(0)
    position = spatial_softmax(torch.randn(2, 4, 5, generator=generator))
    orientation = torch.softmax(torch.randn(2, 24, 4, 5, generator=generator), 1)
    expected = torch.einsum('bkc,bc,kcyx->byx', orientation.flatten(2), position.flatten(1),
                            beam_bank(4, 5, outside=-3.0))
    assert torch.allclose(soft_modulation(position, orientation, outside=-3.0), expected,
                          atol=1e-5)


def test_soft_argmax_of_known_maps() -> None:
    weights = torch.zeros(2, 30, 30)
    weights[0, 4, 7] = 1.0  # row 4, col 7
    weights[1, 0, 0] = weights[1, 2, 2] = 0.5
    xy = soft_argmax(weights)
    assert xy[0].tolist() == [4 * 7 + 21.0, 4 * 4 + 21.0]
    assert xy[1].tolist() == [25.0, 25.0]


def test_peak_soft_argmax_lands_on_the_stronger_of_two_objects() -> None:
    weights = torch.zeros(1, 30, 30)
    weights[0, 5, 5] = 0.3  # a weaker object
    weights[0, 20, 20], weights[0, 20, 21] = 0.5, 0.2  # the stronger one, spread over 2 cells
    # The global soft-argmax lands between the two, on neither.
    assert soft_argmax(weights)[0].tolist() == pytest.approx([83.8, 83.0], abs=1e-4)
    # Around the peak only, the other object ignored: (20, 20) and (20, 21) weighted by the
    # square roots of 0.5 and 0.2 (PEAK_POWER), or 5:2 at power 1.
    share = 0.2 ** 0.5 / (0.5 ** 0.5 + 0.2 ** 0.5)
    assert peak_soft_argmax(weights)[0].tolist() == pytest.approx(
        [4 * (20 + share) + 21.0, 4 * 20 + 21.0], abs=1e-4)
    assert peak_soft_argmax(weights, power=1.0)[0].tolist() == pytest.approx(
        [4 * (20 + 2 / 7) + 21.0, 4 * 20 + 21.0], abs=1e-4)


def test_peak_soft_argmax_counts_only_cells_within_the_radius() -> None:
    weights = torch.zeros(1, 30, 30)
    weights[0, 10, 10], weights[0, 10, 13] = 0.6, 0.4
    # 3 cells off the peak: inside a radius of 3, outside a radius of 2.
    assert peak_soft_argmax(weights, radius=2)[0].tolist() == pytest.approx(
        [4 * 10 + 21.0, 4 * 10 + 21.0], abs=1e-4)
    share = 0.4 ** 0.5 / (0.6 ** 0.5 + 0.4 ** 0.5)
    assert peak_soft_argmax(weights, radius=3)[0].tolist() == pytest.approx(
        [4 * (10 + 3 * share) + 21.0, 4 * 10 + 21.0], abs=1e-4)


def test_native_size_gives_the_papers_30_by_30_map() -> None:
    assert feature_size(158) == 30
    assert feature_size(42) == 1


@pytest.mark.parametrize('height,width', [(42, 42), (63, 97), (101, 58)])
def test_odd_input_shapes(height, width) -> None:
    net = build_model(TINY).eval()
    with torch.inference_mode():
        taught = net.teach(torch.rand(2, 3, height, width))
        found = net.find(torch.rand(1, 3, width, height), taught['feature'][:1])
    assert taught['attention'].shape == (2, feature_size(height), feature_size(width))
    assert taught['x_m'].shape == taught['x_o'].shape == taught['attention'].shape
    assert taught['feature'].shape == (2, net.feature_dim)
    assert found['response'].shape == (1, feature_size(width), feature_size(height))
    assert torch.allclose(taught['attention'].sum((1, 2)), torch.ones(2))


def test_the_backbone_is_the_papers_order_of_elu_then_max_pool() -> None:
    # The backbone pools before its ELU (the same numbers, fewer ELUs): check against the
    # paper's order, convolution, ELU, pool, run by hand with the same layers.
    backbone = build_model(TINY).backbone.eval()
    images = torch.rand(2, 3, 63, 70)
    x = (images - INPUT_MEAN) * INPUT_SCALE
    for layer in backbone.layers:
        if isinstance(layer, torch.nn.Conv2d):
            x = F.elu(layer(x))
        elif isinstance(layer, torch.nn.MaxPool2d):
            x = layer(x)
    with torch.inference_mode():
        assert torch.equal(backbone(images), x.detach())


def test_smaller_than_the_receptive_field_is_refused() -> None:
    with pytest.raises(ValueError, match='receptive field'):
        build_model(TINY).teach(torch.rand(1, 3, 41, 80))


def test_width_multiplier_and_minimum_channels() -> None:
    assert ModelConfig().channels() == (16, 32, 64, 64, 128, 256, 512, 1024)
    assert ModelConfig(width=0.125, min_channels=8).channels() == (8, 8, 8, 8, 16, 32, 64, 128)


@pytest.mark.parametrize('head', ['fc', 'conv'])
def test_baseline_heads_regress_a_point(head) -> None:
    net = build_model(dataclasses.replace(TINY, head=head)).eval()
    assert net.teach(torch.rand(3, 3, 158, 158))['target_xy'].shape == (3, 2)


def test_weights_round_trip(tmp_path) -> None:
    net = build_model(TINY).eval()
    path = str(tmp_path / 'w.pt')
    save_weights(path, net, SceneConfig(), 0.42, {'note': 'test'})
    loaded, info = load_weights(path, expected=TINY, precision='float32')
    images = torch.rand(1, 3, 60, 70)
    with torch.inference_mode():
        assert torch.equal(net.teach(images)['feature'], loaded.teach(images)['feature'])
    assert info['threshold'] == 0.42 and info['metrics'] == {'note': 'test'}
    assert len(info['sha256']) == 64 and info['precision'] == 'float32'


def test_a_file_with_rules_for_several_turns_loads_the_one_asked_for(tmp_path) -> None:
    path = str(tmp_path / 'w.pt')
    bank = FinderRule(colour_weight=0.6, turns=12, turn_prior=0.08)
    save_weights(path, build_model(TINY), SceneConfig(), 0.42, {}, views=2,
                 rule=FinderRule(colour_weight=0.6),
                 other_rules=[rule_record(1, bank, 0.37)])
    _, first = load_weights(path, precision='float32')
    assert (first['turns'], first['threshold'], first['views']) == (1, 0.42, 2)
    _, chosen = load_weights(path, precision='float32', turns=12)
    assert finder_rule(chosen) == bank and (chosen['threshold'], chosen['views']) == (0.37, 1)
    assert calibrated_turns(chosen) == calibrated_turns(first) == [1, 12]
    assert load_weights(path, precision='float32', turns=1)[1]['threshold'] == 0.42
    with pytest.raises(WeightsError, match=r'no finder rule for 5 turns \(it has 1, 12\): '
                                           r'calibrate one with train --calibrate'):
        load_weights(path, turns=5)
    with pytest.raises(WeightsError, match=r'turns must be at least 1 \(1: the object as taught '
                                           r'only\), not 0'):
        load_weights(path, turns=0)
    with pytest.raises(ValueError, match='one rule per number of turns'):
        save_weights(path, build_model(TINY), SceneConfig(), 0.42, {},
                     other_rules=[rule_record(1, FinderRule(), 0.3)])


def test_bfloat16_inference_stays_close_and_training_stays_float32(tmp_path) -> None:
    path = str(tmp_path / 'w.pt')
    save_weights(path, build_model(TINY), SceneConfig(), 0.5, {})
    plain, _ = load_weights(path, precision='float32')
    fast, info = load_weights(path, precision='bfloat16')
    assert info['precision'] == 'bfloat16'
    images = torch.rand(2, 3, 60, 70)
    with torch.inference_mode():
        exact, rounded = plain.backbone(images), fast.backbone(images)
    assert rounded.dtype == torch.float32 and not torch.equal(exact, rounded)
    assert torch.nn.functional.cosine_similarity(exact, rounded, dim=1).min() > 0.999
    # With autograd on (training) the convolutions compute in float32 whatever was chosen.
    assert torch.equal(fast.backbone(images).detach(), exact)


def test_precision_auto_follows_the_cpu_and_unknown_ones_are_refused(tmp_path) -> None:
    path = str(tmp_path / 'w.pt')
    save_weights(path, build_model(TINY), SceneConfig(), 0.5, {})
    _, info = load_weights(path)
    assert info['precision'] == ('bfloat16' if native_bfloat16() else 'float32')
    refusal = "precision must be one of auto, float32, bfloat16, not 'half'"
    with pytest.raises(ValueError, match=refusal):
        load_weights(path, precision='half')


@pytest.mark.parametrize('variable', ['ONEDNN_MAX_CPU_ISA', 'DNNL_MAX_CPU_ISA'])
def test_auto_takes_float32_where_onednn_is_capped_below_bfloat16(
        tmp_path, monkeypatch, variable) -> None:
    path = str(tmp_path / 'w.pt')
    save_weights(path, build_model(TINY), SceneConfig(), 0.5, {})
    monkeypatch.setenv(variable, 'avx2')
    assert not native_bfloat16()
    assert load_weights(path)[1]['precision'] == 'float32'
    # Asked for, bfloat16 is still given: the cap only changes what 'auto' takes.
    assert load_weights(path, precision='bfloat16')[1]['precision'] == 'bfloat16'


def test_mismatched_or_foreign_weights_are_refused(tmp_path) -> None:
    path = str(tmp_path / 'w.pt')
    save_weights(path, build_model(TINY), SceneConfig(), 0.5, {})
    with pytest.raises(WeightsError, match='width=0.0625 \\(expected 0.125\\)'):
        load_weights(path, expected=dataclasses.replace(TINY, width=0.125))
    foreign = tmp_path / 'foreign.pt'
    torch.save({'format': FORMAT, 'model': TINY.to_dict(), 'state_dict': {'x': torch.zeros(1)},
                'scene': {}, 'threshold': 0.5, 'metrics': {}}, str(foreign))
    with pytest.raises(WeightsError, match='does not fit'):
        load_weights(str(foreign))
    older = tmp_path / 'older.pt'
    torch.save({'format': FORMAT - 1, 'model': TINY.to_dict()}, str(older))
    with pytest.raises(WeightsError, match='has format %d.*train it again' % (FORMAT - 1)):
        load_weights(str(older))
    (tmp_path / 'junk.pt').write_bytes(b'not a torch file')
    with pytest.raises(WeightsError, match='not a weights file'):
        load_weights(str(tmp_path / 'junk.pt'))
    with pytest.raises(WeightsError, match='not found'):
        load_weights(str(tmp_path / 'missing.pt'))


def test_modulation_can_be_switched_off() -> None:
    net = build_model(dataclasses.replace(TINY, modulation=False)).eval()
    with torch.inference_mode():
        assert np.all(net.teach(torch.rand(1, 3, 60, 60))['x_m'].numpy() == 0)


def test_beam_spectra_cached_in_inference_mode_still_train() -> None:
    net = build_model(TINY)
    with torch.inference_mode():
        first = net.teach(torch.rand(1, 3, 60, 60))['x_m']
    assert list(net.spectra) == [(feature_size(60), feature_size(60), torch.device('cpu'))]
    out = net.teach(torch.rand(1, 3, 60, 60))
    out['target_xy'].sum().backward()  # would fail on an inference-mode spectrum
    assert first.shape == out['x_m'].shape


def test_vector_orientation_head_turns_a_direction_into_the_beam_logits() -> None:
    net = build_model(dataclasses.replace(TINY, logit_gain=4.0)).eval()
    assert net.hand_orientation.out_channels == 2
    with torch.no_grad():
        net.hand_orientation.weight.zero_()
        net.hand_orientation.bias.copy_(torch.tensor([0.0, 2.0]))  # (cos, sin) of 90 deg
        p_o = net.teach(torch.rand(1, 3, 60, 60))['p_o_cells']
    assert p_o.shape[1] == 24
    assert (p_o[0].argmax(0) == 6).all()  # orientation 6 = 90 degrees, down
    assert torch.allclose(p_o[0, 5], p_o[0, 7])  # symmetric around it
    free = build_model(dataclasses.replace(TINY, orientation_head='free'))
    assert free.hand_orientation.out_channels == 24
    with pytest.raises(ValueError, match='orientation_head must be one of'):
        build_model(dataclasses.replace(TINY, orientation_head='polar'))
