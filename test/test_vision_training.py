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

"""A short training run on an easy configuration, the inference API and the command lines."""

import json
import math
import os
import threading

import numpy as np
import pytest
import torch
import torch.nn.functional as F

from pointing_teach.vision import evaluate, train as train_cli
from pointing_teach.vision.assets import FONT_PATH, HandSprite, Sprite
from pointing_teach.vision.colours import colour_histograms
from pointing_teach.vision.data import collate, font_generator, to_tensor
from pointing_teach.vision.inference import PointingModel
from pointing_teach.vision.metrics import hits, iou_at
from pointing_teach.vision.model import build_model, feature_size, ModelConfig
from pointing_teach.vision.patches import object_patches
from pointing_teach.vision.scenes import Recolouring, SceneConfig, SceneGenerator
from pointing_teach.vision.train import (absent_cell_loss, batch_negative_loss, beam_hits,
                                         blend_networks, box_blur, calibrate_threshold,
                                         FINAL_PHASE, FINE_TUNE_BLEND, FINE_TUNE_LR,
                                         FINE_TUNE_STEPS, finder_cell_loss, image_saliency,
                                         learning_rate, phase_generators,
                                         pointing_losses, step_batch, step_losses, train,
                                         train_config_from_args, TrainConfig)
from pointing_teach.vision.weights_io import (calibrated_turns, file_sha256, load_weights,
                                              save_weights)

EASY_SCENE = SceneConfig(image_size=(94, 94), object_size_px=(16, 18), hand_size_px=(18, 20),
                         hand_distance_px=(16, 30), distractors=(0, 0),
                         search_distractors=(0, 0))
TINY = ModelConfig(width=0.0625, min_channels=4, logit_gain=4.0)


def easy_generator() -> SceneGenerator:
    """Return a generator of bright discs among no distractors, with a dark bar-shaped hand."""
    rng = np.random.default_rng(1)
    objects = []
    for index in range(6):
        rgba = np.zeros((24, 24, 4), np.uint8)
        yy, xx = np.mgrid[0:24, 0:24]
        disc = (yy - 11.5) ** 2 + (xx - 11.5) ** 2 < 144
        rgba[disc] = tuple(rng.integers(150, 256, 3)) + (255,)
        objects.append(Sprite('disc %d' % index, rgba))
    hand = np.zeros((10, 30, 4), np.uint8)
    hand[:, :, 3] = 255
    return SceneGenerator(objects, [HandSprite('bar', hand, 0.0)], EASY_SCENE)


def test_iou_of_same_size_boxes() -> None:
    box = (10.0, 10.0, 40.0, 40.0)
    assert iou_at((25.0, 25.0), box) == pytest.approx(1.0)
    assert iou_at((35.0, 25.0), box) == pytest.approx(20 / 40)  # shifted by a third: 0.5
    assert iou_at((90.0, 25.0), box) == 0.0
    assert hits(np.array([[25.0, 25.0], [36.0, 25.0]]), np.array([box, box])).tolist() == [
        True, False]


def test_short_training_beats_chance_by_a_wide_margin() -> None:
    generator = easy_generator()
    config = TrainConfig(steps=100, batch_size=12, lr=3e-3, warmup_steps=10, absent_every=0,
                         log_every=20, curriculum=(), finder_steps=20, finder_warmup_steps=5,
                         finder_negative_weight=0.5)
    result = train(TINY, config, generator)
    model, history = result['model'], result['history']
    assert ['finder_ce' in record for record in history] == [False] * 4 + [True]
    assert ['negative_ce' in record for record in history] == [False] * 4 + [True]
    batch = collate([generator.pair(12345, i) for i in range(200)])
    with torch.inference_mode():
        predicted = model.teach(batch.exemplar)['target_xy'].numpy()
    accuracy = hits(predicted, batch.target_box).mean()
    centre = np.tile([[47.0, 47.0]], (200, 1))  # the best constant guess
    chance = hits(centre, batch.target_box).mean()
    assert accuracy > chance + 0.4, (accuracy, chance)


def test_only_the_training_phases_recolour_their_sprites() -> None:
    generator = easy_generator()
    config = TrainConfig(curriculum=((10, (0, 0)),), recolouring=Recolouring(scale=0.5))
    phases = phase_generators(generator, config)
    assert [end for end, _ in phases] == [10, config.steps + 1]
    assert all(g.recolouring == config.recolouring for _, g in phases)
    assert phases[-1][1].config == generator.config and generator.recolouring is None
    plain, recoloured = generator.pair(3, 0), phases[-1][1].pair(3, 0)
    assert not np.array_equal(plain.exemplar, recoloured.exemplar)
    unchanged = phase_generators(generator, TrainConfig(recolouring=None))[-1][1].pair(3, 0)
    assert np.array_equal(plain.exemplar, unchanged.exemplar)


def test_the_finder_phase_restarts_the_learning_rate() -> None:
    config = TrainConfig(steps=1000, lr=1e-3, warmup_steps=100, finder_steps=200,
                         finder_lr=3e-4, finder_warmup_steps=20, final_lr_fraction=0.05)
    assert learning_rate(config, 0) == pytest.approx(1e-5)
    assert learning_rate(config, 99) == pytest.approx(1e-3)
    assert learning_rate(config, 799) == pytest.approx(5e-5, rel=1e-3)
    assert learning_rate(config, 800) == pytest.approx(3e-4 / 20)
    assert learning_rate(config, 819) == pytest.approx(3e-4)
    assert learning_rate(config, 999) == pytest.approx(1.5e-5, rel=1e-2)
    assert learning_rate(TrainConfig(steps=100, finder_steps=100, finder_lr=2e-4,
                                     finder_warmup_steps=10), 9) == pytest.approx(2e-4)
    with pytest.raises(ValueError, match='finder phase'):
        TrainConfig(steps=100, finder_steps=101)


def test_finder_cell_loss_rewards_similarity_at_the_target() -> None:
    # Target at pixel (41, 25): nearest to cell (row 1, col 5), centred on (41, 25); within
    # 6 px of it lie the 3 x 3 cells around that cell (the diagonal ones 5.7 px away).
    target, present, absent = torch.tensor([[41.0, 25.0]]), torch.tensor([True]), torch.tensor(
        [False])

    def loss(cosine: torch.Tensor, here: torch.Tensor) -> float:
        return float(finder_cell_loss(cosine, target, here, 16.0, 6.0, 0.5))
    uniform = torch.zeros(1, 4, 8)
    # 32 cells at logit 0 and "absent" at 8.
    assert loss(uniform, present) == pytest.approx(math.log(32 + math.exp(8)) - math.log(9))
    assert loss(uniform, absent) == pytest.approx(math.log(32 + math.exp(8)) - 8, abs=1e-5)
    at_target = uniform.clone()
    at_target[0, 1, 5] = 1.0
    elsewhere = uniform.clone()
    elsewhere[0, 3, 0] = 1.0
    assert loss(at_target, present) < 0.01
    assert loss(at_target, absent) > 7.0  # a cell clears the absent level: wrong for absent
    assert loss(elsewhere, present) == pytest.approx(
        math.log(31 + math.exp(16) + math.exp(8)) - math.log(9))


def test_absent_cell_loss_is_the_finder_cell_loss_of_absent_maps() -> None:
    seeded = torch.Generator().manual_seed(0)
    cosine = torch.rand(5, 4, 8, generator=seeded) * 2 - 1
    anywhere = torch.rand(5, 2, generator=seeded) * 40  # no target: its place must not count
    general = finder_cell_loss(cosine, anywhere, torch.zeros(5, dtype=torch.bool), 16.0, 6.0,
                               0.6)
    assert torch.allclose(absent_cell_loss(cosine, 16.0, 0.6), general, atol=1e-5)
    assert not torch.allclose(absent_cell_loss(cosine, 16.0, 0.3), general, atol=1e-3)


def test_batch_negatives_are_the_other_pairs_search_scenes() -> None:
    # Two pairs, 2-channel features on 1 x 2 maps; both cells of both search images hold
    # exemplar 1's feature.
    features = torch.tensor([[1.0, 0.0], [0.0, 1.0]])
    search_x_f = features[1, None, :, None, None].expand(2, 2, 1, 2)
    config = TrainConfig(finder_temperature=16.0, finder_absent_cosine=0.5)
    # Feature 0 on search 1 is orthogonal: 2 cells at logit 0 and "absent" at 8, a right
    # "absent"; feature 1 on search 0 finds its object: a wrong one. The diagonal never counts.
    right = math.log(2 + math.exp(8)) - 8
    wrong = math.log(2 * math.exp(16) + math.exp(8)) - 8

    def loss(shows_target: torch.Tensor) -> float:
        return float(batch_negative_loss(search_x_f, features, shows_target, config))
    assert loss(torch.eye(2, dtype=torch.bool)) == pytest.approx((right + wrong) / 2, abs=1e-4)
    # Search 0 does show exemplar 1's identity (a distractor): that pair is no negative.
    assert loss(torch.tensor([[True, False], [True, True]])) == pytest.approx(right, abs=1e-5)
    assert loss(torch.tensor([[True, True], [False, True]])) == pytest.approx(wrong, abs=1e-4)
    assert loss(torch.ones(2, 2, dtype=torch.bool)) == 0.0


def test_threshold_calibration_separates_the_scores() -> None:
    threshold = calibrate_threshold(np.array([0.8, 0.9, 0.7]), np.array([0.1, 0.3, 0.2]))
    assert 0.3 < threshold < 0.7


@pytest.fixture
def tiny_weights(tmp_path) -> str:
    """Write randomly initialised tiny weights (two views) and return their path."""
    path = str(tmp_path / 'tiny.pt')
    torch.manual_seed(0)
    save_weights(path, build_model(TINY).eval(), SceneConfig(), 0.5, {}, views=2)
    return path


@pytest.mark.parametrize('views', [1, 2])
def test_inference_api_on_camera_frames(tiny_weights, views) -> None:
    model = PointingModel.load(tiny_weights, views=views)
    # The network's 64 values per view, the 4 x 4 x 4 bins of the colour histogram, then the
    # 3 x 29 x 29 pixels around the object.
    pixels = 3 * 29 * 29
    size = 64 * views + 64 + pixels
    assert len(model.weights_sha256) == 64 and model.feature_dim == size
    frame = np.random.default_rng(0).integers(0, 256, (480, 640, 3), dtype=np.uint8)
    taught = model.teach(frame)
    assert taught.feature.shape == (size,) and taught.feature.dtype == np.float32
    point = torch.tensor([taught.pixel])
    assert taught.feature[-pixels - 64:-pixels] == pytest.approx(colour_histograms(
        to_tensor([frame]), point[None])[0, 0].numpy(), abs=1e-6)
    assert taught.feature[-pixels:] == pytest.approx(
        object_patches(to_tensor([frame]), point)[0].flatten().numpy(), abs=1e-5)
    assert taught.attention.shape == taught.modulation.shape == taught.objectness.shape == (
        110, 150)
    assert 0.0 <= taught.confidence <= 1.0
    assert 0 <= taught.pixel[0] <= 640 and 0 <= taught.pixel[1] <= 480
    assert -180.0 <= taught.hand_angle_deg <= 180.0
    found = model.find(frame[:301, :203], taught.feature)
    assert found.response.shape == (65, 41)
    assert found.found == (found.confidence >= 0.5)
    with pytest.raises(ValueError, match='feature of shape'):
        model.find(frame, taught.feature[:10])
    with pytest.raises(ValueError, match='uint8'):
        model.teach(frame.astype(np.float32))
    with pytest.raises(ValueError, match='receptive field'):
        model.teach(frame[:30])


def test_concurrent_calls_give_the_same_answers(tiny_weights) -> None:
    model = PointingModel.load(tiny_weights)
    frames = [np.random.default_rng(i).integers(0, 256, (120, 160, 3), dtype=np.uint8)
              for i in range(4)]
    expected = [model.teach(f).pixel for f in frames]
    results = {}

    def work(index: int) -> None:
        for _ in range(5):
            results.setdefault(index, set()).add(model.teach(frames[index]).pixel)
    threads = [threading.Thread(target=work, args=(i,)) for i in range(4)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert [results[i] for i in range(4)] == [{p} for p in expected]


def test_command_line_errors_are_one_line(tmp_path, capsys) -> None:
    assert evaluate.main(['--weights', str(tmp_path / 'missing.pt')]) == 1
    error = capsys.readouterr().err
    assert error.startswith('evaluate: error:') and error.count('\n') == 1
    assert evaluate.main(['--weights', str(tmp_path / 'missing.pt'), '--objects', 'x']) == 1
    capsys.readouterr()
    for flag in ('--width', '--calibration-pairs'):
        assert train_cli.main(['--out', str(tmp_path / 'run'), flag, '0']) == 1
        assert capsys.readouterr().err == ('train: error: --steps, --batch-size, --threads, '
                                           '--calibration-pairs, --width and --lr must be '
                                           'positive\n')
    assert train_cli.main(['--out', str(tmp_path / 'run'), '--steps', '100',
                           '--finder-steps', '101']) == 1
    assert capsys.readouterr().err == (
        'train: error: --finder-steps: the finder phase (101 steps) cannot be longer than the '
        '100 steps of the whole run\n')
    assert train_cli.main(['--out', str(tmp_path / 'run'), '--init', '--width', '1']) == 1
    assert capsys.readouterr().err == (
        'train: error: --init fine-tunes the network of its file as it is: no --calibrate, '
        '--baselines, --width or --beam-outside with it\n')
    assert train_cli.main(['--out', str(tmp_path / 'run'), '--blend', '0.5']) == 1
    assert capsys.readouterr().err == (
        'train: error: --blend mixes a fine-tune with the network it began from: give it with '
        '--init\n')
    assert train_cli.main(['--out', str(tmp_path / 'run'), '--init', '--blend', '0']) == 1
    assert capsys.readouterr().err == 'train: error: --blend must be in (0, 1], not 0\n'
    assert train_cli.main(['--out', str(tmp_path / 'run'), '--sizes', '2']) == 1
    assert capsys.readouterr().err == ('train: error: --sizes must be an odd integer >= 1 (1 is '
                                       'one of the sizes), not 2\n')
    assert train_cli.main(['--out', str(tmp_path / 'run'), '--changed-share', '2']) == 1
    assert capsys.readouterr().err == 'train: error: --changed-share must be in [0, 1], not 2\n'
    assert train_cli.main(['--out', str(tmp_path / 'run'), '--camera-share', '-1']) == 1
    assert capsys.readouterr().err == 'train: error: --camera-share must be in [0, 1], not -1\n'
    assert train_cli.main(['--out', str(tmp_path / 'run'), '--init',
                           str(tmp_path / 'missing.pt')]) == 1
    assert capsys.readouterr().err.endswith('not found\n')
    assert train_cli.main(['--out', str(tmp_path / 'run'), '--colour-weight', '-1']) == 1
    assert capsys.readouterr().err == (
        'train: error: --colour-weight must be a finite number >= 0, not -1.0\n')
    assert train_cli.main(['--out', str(tmp_path / 'run'), '--patch-weight', 'inf']) == 1
    assert capsys.readouterr().err == (
        'train: error: --patch-weight must be a finite number >= 0, not inf\n')


def test_beam_hits_and_pointing_losses_follow_the_geometry() -> None:
    # Target at pixel (61, 21): straight right of cell (row 0, col 0) centred on (21, 21).
    hits, valid = beam_hits(torch.tensor([[61.0, 21.0]]), (3, 12), 24, 30.0, 32.0)
    assert hits[0, :, 0, 0].nonzero().flatten().tolist() == [0, 1, 23]
    # Cell (row 2, col 10) is centred on (61, 29): the target is straight up (-90 = 270 deg).
    assert hits[0, 18, 2, 10] == 1 and hits[0, 6, 2, 10] == 0
    # Cells within 32 px of the target (here (29..93, 21)) are left out; (21, 21) is 40 px away.
    assert not valid[0, 0, 10] and not valid[0, 0, 2] and valid[0, 0, 0]
    # A perfect orientation map at every cell gives a near-zero direction loss.
    p_o = hits / hits.sum(1, keepdim=True).clamp(min=1)
    p_h = torch.zeros(1, 3, 12)
    p_h[0, 0, 0] = 1
    direction, hand = pointing_losses({'p_o_cells': p_o, 'p_h': p_h}, torch.tensor(
        [[61.0, 21.0]]), ModelConfig(), 32.0)
    assert direction < 1e-3 and hand < 1e-3
    uniform = torch.full_like(p_o, 1 / 24)
    direction, _ = pointing_losses({'p_o_cells': uniform, 'p_h': p_h}, torch.tensor(
        [[61.0, 21.0]]), ModelConfig(), 32.0)
    assert direction > 2.0
    # p_h on the target itself explains nothing: the hand loss there is chance, not zero.
    on_target = torch.zeros(1, 3, 12)
    on_target[0, 0, 10] = 1
    _, hand = pointing_losses({'p_o_cells': p_o, 'p_h': on_target}, torch.tensor(
        [[61.0, 21.0]]), ModelConfig(), 32.0)
    assert hand == pytest.approx(-math.log(30.0 / 360.0))


@pytest.mark.parametrize('size', [94, 158, 161])
def test_image_saliency_pools_each_cells_window(size: int) -> None:
    # The definition, pixel by pixel: square poolings at full resolution, read at the cells.
    torch.manual_seed(size)
    images = torch.rand(2, 3, size, size)
    blur = F.avg_pool2d(F.avg_pool2d(images, 9, 1, 4, count_include_pad=False), 9, 1, 4,
                        count_include_pad=False)
    detail = F.avg_pool2d((images - blur).abs().sum(1, keepdim=True), 17, 1, 8,
                          count_include_pad=False)[:, 0]
    cells = feature_size(size)
    centres = torch.arange(cells) * 4 + 21
    expected = detail[:, centres][:, :, centres]
    expected = (expected / expected.mean((1, 2), keepdim=True)).clamp(max=5.0) ** 2
    assert torch.allclose(image_saliency(images, (cells, cells), 2.0), expected, rtol=1e-4)
    assert torch.allclose(box_blur(images, 9), F.avg_pool2d(images, 9, 1, 4,
                                                            count_include_pad=False), atol=1e-6)


def test_image_saliency_scores_a_sprite_above_the_backdrop() -> None:
    # A smooth two-colour ramp with one 20 px square on it, centred on cell (row 10, col 20).
    ramp = torch.linspace(0.2, 0.8, 158)
    image = torch.stack([ramp[None, :].expand(158, 158), ramp[:, None].expand(158, 158),
                         torch.full((158, 158), 0.5)])[None].clone()
    image[0, :, 51:71, 91:111] = torch.tensor([0.9, 0.1, 0.1])[:, None, None]
    weights = image_saliency(image, (30, 30), power=1.0)
    assert weights.shape == (1, 30, 30)
    assert weights[0, 25, 5] < 1.0 < weights[0, 10, 20]  # below and above the mean, 1
    assert weights[0, 10, 20] > 4 * weights[0, 25, 5]
    assert image_saliency(image, (30, 30), power=4.0)[0, 10, 20] == pytest.approx(
        float(weights[0, 10, 20]) ** 4, rel=1e-4)


def test_sizes_make_the_first_rule_bank_turns_and_sizes_beside_the_other_turns() -> None:
    args = train_cli.parse_args(['--turns', '12', '--sizes', '3'])
    first, other = train_cli.finder_rules(args, SceneConfig())
    assert (first.turns, first.sizes, first.turn_prior, first.size_prior) == (
        12, 3, train_cli.BANK_TURN_PRIOR, train_cli.BANK_SIZE_PRIOR)
    assert (other.turns, other.sizes, other.size_prior) == (12, 1, 0.0)
    plain = train_cli.finder_rules(train_cli.parse_args(['--size-prior', '0.3']), SceneConfig())
    assert [(r.sizes, r.size_prior) for r in plain] == [(1, 0.0), (1, 0.0)]


@pytest.mark.skipif(not os.path.isfile(FONT_PATH),
                    reason='fonts-noto-color-emoji is not installed')
def test_calibrate_rewrites_a_network_for_another_rule_and_keeps_its_metrics(
        tmp_path, capsys) -> None:
    source = str(tmp_path / 'source.pt')
    torch.manual_seed(0)
    save_weights(source, build_model(TINY).eval(), SceneConfig(), 0.5, {'wall_s': 12.0},
                 views=2)
    out = tmp_path / 'calibrated'
    threads = torch.get_num_threads()
    try:
        assert train_cli.main(['--calibrate', source, '--out', str(out), '--turns', '4',
                               '--other-turns', '1', '4', '--views', '1', '--threads',
                               '1']) == 0
        assert torch.get_num_threads() == 1
    finally:
        torch.set_num_threads(threads)
    model = PointingModel.load(str(out / 'weights.pt'))
    assert model.views == 1 and model.rule.turns == 4 and model.rule.patch_weight == 1.0
    assert model.rule.turn_prior == train_cli.BANK_TURN_PRIOR
    as_shown = PointingModel.load(str(out / 'weights.pt'), turns=1)
    assert as_shown.rule.turn_prior == 0.0 and as_shown.threshold != model.threshold
    assert calibrated_turns(load_weights(str(out / 'weights.pt'))[1]) == [1, 4]
    assert model.metrics['wall_s'] == 12.0 and 'threshold_calibration' in model.metrics
    assert model.threshold != 0.5
    assert train_cli.main(['--calibrate', str(tmp_path / 'missing.pt'), '--out',
                           str(out)]) == 1
    assert capsys.readouterr().err.endswith('not found\n')


def test_init_names_the_fine_tune_schedule() -> None:
    fine = train_config_from_args(train_cli.parse_args(['--init']))
    assert (fine.steps, fine.finder_steps, fine.lr, fine.finder_lr) == (
        FINE_TUNE_STEPS, FINE_TUNE_STEPS, FINE_TUNE_LR, FINE_TUNE_LR)
    assert fine.curriculum == FINAL_PHASE and fine.changes is None
    assert all(step < end for step in (0, fine.steps - 1)
               for end, _ in phase_generators(easy_generator(), fine)[-1:])
    assert [end for end, _ in phase_generators(easy_generator(), fine)[:-1]] == [0, 0]
    scratch = train_config_from_args(train_cli.parse_args(['--changed-share', '0.5']))
    assert (scratch.steps, scratch.finder_steps, scratch.lr) == (9600, 1600, 1e-3)
    assert scratch.changes.share == 0.5 and scratch.camera is None
    camera = train_config_from_args(train_cli.parse_args(['--init', '--camera-share', '0.25']))
    assert camera.camera.share == 0.25 and camera.changes is None
    own = train_config_from_args(train_cli.parse_args(['--init', 'x.pt', '--steps', '30',
                                                       '--finder-steps', '10']))
    assert (own.steps, own.finder_steps) == (30, 10)


@pytest.mark.skipif(not os.path.isfile(FONT_PATH),
                    reason='fonts-noto-color-emoji is not installed')
def test_a_fine_tune_starts_from_its_weights_and_writes_a_loadable_file(tmp_path) -> None:
    source = str(tmp_path / 'source.pt')
    torch.manual_seed(0)
    save_weights(source, build_model(TINY).eval(), SceneConfig(), 0.5, {}, views=2)
    out = tmp_path / 'fine'
    argv = ['--init', source, '--out', str(out), '--steps', '1', '--batch-size', '4',
            '--threads', '1', '--changed-share', '0.5', '--other-turns']
    assert train_cli.main(argv) == 0
    config = train_config_from_args(train_cli.parse_args(argv))
    initial, _ = load_weights(source, precision='float32')
    initial.train()
    torch.manual_seed(config.seed)
    batch = step_batch(phase_generators(font_generator('train', SceneConfig()), config),
                       config, 0)
    with torch.no_grad():
        first = step_losses(initial, batch, config, focus_on_hand=True, finder_phase=True)
    metrics = json.loads((out / 'metrics.json').read_text())
    assert metrics['history'][0]['loss'] == pytest.approx(float(first['loss']), rel=1e-5)
    assert metrics['init']['sha256'] == file_sha256(source)
    model = PointingModel.load(str(out / 'weights.pt'))
    assert model.views == 2 and 'threshold_calibration' in model.metrics
    assert model.metrics['hand_presence']['pairs'] == 400
    assert calibrated_turns(load_weights(str(out / 'weights.pt'))[1]) == [1]
    tuned, _ = load_weights(str(out / 'weights.pt'), precision='float32')
    moved = [not torch.equal(a, b) for a, b in zip(initial.state_dict().values(),
                                                   tuned.state_dict().values())]
    assert any(moved)
    # What is written lies half way between the start and the fine-tune the checkpoint keeps.
    assert metrics['init']['blend'] == FINE_TUNE_BLEND == 0.5
    fine_tuned = torch.load(out / 'checkpoint.pt', weights_only=True)['model']
    for name, value in tuned.state_dict().items():
        expected = (initial.state_dict()[name] + fine_tuned[name]) / 2
        assert torch.allclose(value, expected, atol=1e-7) if value.is_floating_point() else (
            torch.equal(value, fine_tuned[name]))


def test_a_blend_mixes_two_networks_weight_by_weight_and_keeps_the_counts() -> None:
    start = {'weight': torch.zeros(3), 'count': torch.tensor(4)}
    tuned = {'weight': torch.tensor([1.0, 2.0, -4.0]), 'count': torch.tensor(9)}
    blended = blend_networks(start, tuned, 0.25)
    assert torch.equal(blended['weight'], torch.tensor([0.25, 0.5, -1.0]))
    assert torch.equal(blended['count'], torch.tensor(9))
    assert torch.equal(blend_networks(start, tuned, 1.0)['weight'], tuned['weight'])
