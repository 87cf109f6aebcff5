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

"""The robustness conditions: each transform, the scenes they change, ``evaluate --robustness``."""

import inspect
import json

import cv2
import numpy as np
import pytest
import torch

from pointing_teach.sim.world import Realism, SimWorld
from pointing_teach.vision import evaluate
from pointing_teach.vision.conditions import (blurred, CameraChanges, conditions, contrasted,
                                              everything_at_once, jpeg_compressed, noisy, relit,
                                              rescaled, scene_change, TrainingChanges, turned)
from pointing_teach.vision.data import CHECK_SEED, font_generator, TEST_SEED
from pointing_teach.vision.model import build_model, ModelConfig
from pointing_teach.vision.scenes import SceneChange, SceneConfig
from pointing_teach.vision.weights_io import save_weights
from test_vision_scenes import arrow_hand, synthetic_generator


def bar_sprite() -> np.ndarray:
    """Return an opaque 10 x 24 px bar with a red right end, on a transparent canvas."""
    rgba = np.zeros((10, 24, 4), np.uint8)
    rgba[:, :] = (40, 160, 220, 255)
    rgba[:, 20:] = (255, 0, 0, 255)
    return rgba


def area(rgba: np.ndarray) -> float:
    """Return the sprite's alpha area in pixels."""
    return float(rgba[:, :, 3].sum()) / 255.0


@pytest.mark.parametrize('degrees', [90.0, 45.0, 180.0])
def test_a_turn_keeps_the_alpha_area(degrees: float) -> None:
    sprite = bar_sprite()
    assert area(turned(sprite, degrees)) == pytest.approx(area(sprite), rel=0.01)


def test_a_quarter_turn_is_clockwise_on_screen_and_keeps_the_colours() -> None:
    sprite = turned(bar_sprite(), 90.0)
    assert sprite.shape[:2] == (24, 10)  # cropped to the turned bar, the canvas gone
    red = np.nonzero(sprite[:, :, 0] > 200)[0]
    assert red.min() >= 18  # the right end now points down
    # Premultiplied resampling: the inside keeps its colour, no dark fringe from the canvas.
    assert tuple(sprite[5, 5, :3]) == (40, 160, 220)
    assert np.array_equal(turned(bar_sprite(), 360.0), bar_sprite())


def test_a_rescale_scales_the_longer_side_and_the_area() -> None:
    sprite = bar_sprite()
    assert max(rescaled(sprite, 0.5).shape[:2]) == 12
    assert area(rescaled(sprite, 1.6)) == pytest.approx(area(sprite) * 1.6 ** 2, rel=0.05)


def test_light_changes_touch_the_colours_only() -> None:
    sprite = bar_sprite()
    darker = relit(sprite, (0.6, 0.6, 0.6))
    assert tuple(darker[0, 0]) == (24, 96, 132, 255)
    assert tuple(relit(sprite, (1.15, 1.0, 0.85))[0, 0]) == (46, 160, 187, 255)
    flatter = contrasted(sprite, 0.6)
    assert np.ptp(flatter[:, :, 0]) == pytest.approx(0.6 * np.ptp(sprite[:, :, 0]), abs=1)
    assert np.array_equal(flatter[:, :, 3], sprite[:, :, 3])


def test_a_blur_softens_the_edge_and_spreads_it_into_the_surface() -> None:
    sprite = bar_sprite()
    soft = blurred(sprite, 1.5)
    assert soft.shape[0] > sprite.shape[0] and soft.shape[1] > sprite.shape[1]
    assert area(soft) == pytest.approx(area(sprite), rel=0.02)
    assert 0 < soft[soft.shape[0] // 2, 0, 3] < 128


def test_camera_changes_of_the_whole_image() -> None:
    image = cv2.resize(np.random.default_rng(0).integers(0, 256, (8, 8, 3), np.uint8), (64, 64),
                       interpolation=cv2.INTER_CUBIC)
    compressed = jpeg_compressed(image, 30)
    assert compressed.shape == image.shape and compressed.dtype == np.uint8
    assert 0 < np.abs(compressed.astype(int) - image).mean() < 20
    changed = noisy(image, np.random.default_rng(1), 6.0).astype(int) - image
    assert changed.std() == pytest.approx(6.0, rel=0.1)


def test_random_changes_are_seeded() -> None:
    first = everything_at_once(bar_sprite(), np.random.default_rng(3))
    again = everything_at_once(bar_sprite(), np.random.default_rng(3))
    assert np.array_equal(first, again)
    assert not np.array_equal(first, everything_at_once(bar_sprite(), np.random.default_rng(4)))


def test_a_scene_change_alters_the_search_target_only_and_reproducibly() -> None:
    generator = synthetic_generator()
    plain = generator.pair(5, 2)
    change = SceneChange(search_target=lambda rgba, rng: turned(rgba, 30.0))
    first, again = generator.pair(5, 2, change=change), generator.pair(5, 2, change=change)
    assert np.array_equal(first.search, again.search)
    assert np.array_equal(first.exemplar, plain.exemplar)
    width = plain.search_box[2] - plain.search_box[0]
    assert first.search_box[2] - first.search_box[0] > width  # a turned square is wider
    exemplar = generator.pair(5, 2, change=SceneChange(
        exemplar_target=lambda rgba, rng: rescaled(rgba, 0.5)))
    assert exemplar.target_box[2] - exemplar.target_box[0] == pytest.approx(
        (plain.target_box[2] - plain.target_box[0]) / 2, abs=1)
    absent = generator.pair(5, 2, present=False, change=SceneChange(
        search_target=lambda rgba, rng: relit(rgba, (0.0, 0.0, 0.0))))
    unchanged = generator.pair(5, 2, present=False)
    assert (unchanged.search.max(axis=2) == 0).sum() == 0
    dark = (absent.search.max(axis=2) == 0).sum()
    assert dark >= len(absent.search_names) * 22 * 22  # each object of the scene is changed


def test_training_changes_leave_their_share_of_objects_as_drawn() -> None:
    sprite, rng = bar_sprite(), np.random.default_rng(8)
    changes = TrainingChanges(share=0.5, each=1.0)
    kept = [np.array_equal(changes.search_object(sprite, rng), sprite) for _ in range(400)]
    assert 0.42 < np.mean(kept) < 0.58
    assert np.array_equal(TrainingChanges(share=0.0).search_object(sprite, rng), sprite)
    with pytest.raises(ValueError, match='share must be in'):
        TrainingChanges(share=1.5)


def test_training_changes_turn_rescale_relight_and_blur_the_search_objects() -> None:
    generator = synthetic_generator()
    plain = generator.pair(5, 2)
    everything = TrainingChanges(share=1.0, each=1.0, exemplar_turned=0.0).scene_change()
    first, again = (generator.pair(5, 2, change=everything) for _ in range(2))
    assert np.array_equal(first.search, again.search)  # seeded by the pair
    assert np.array_equal(first.exemplar, plain.exemplar)
    assert not np.array_equal(first.search, plain.search)
    size = first.search_box[2] - first.search_box[0], first.search_box[3] - first.search_box[1]
    assert size != (plain.search_box[2] - plain.search_box[0],
                    plain.search_box[3] - plain.search_box[1])
    # A square turned, rescaled and blurred no longer has one flat colour inside its box.
    x0, y0, x1, y1 = (int(v) for v in first.search_box)
    assert len(np.unique(first.search[y0:y1, x0:x1].reshape(-1, 3), axis=0)) > 20
    unchanged = TrainingChanges(share=0.0, exemplar_turned=0.0).scene_change()
    same = generator.pair(5, 2, change=unchanged)
    assert np.array_equal(same.search, plain.search) and same.search_box == plain.search_box
    turned_exemplar = TrainingChanges(share=0.0, exemplar_turned=1.0).scene_change()
    assert generator.pair(5, 2, change=turned_exemplar).target_box != plain.target_box


def test_a_camera_changes_the_light_and_adds_noise_within_its_bounds() -> None:
    grey, rng = np.full((60, 80, 3), 100, np.uint8), np.random.default_rng(2)
    camera = CameraChanges(share=1.0, vignetting=0.0, shot_noise=0.0)
    seen = [camera.image(grey, rng).astype(np.float64) for _ in range(50)]
    means = np.array([image.mean(axis=(0, 1)) for image in seen])  # (50, 3) channel levels
    assert means.min() >= 100 * 0.7 * 0.9 - 1 and means.max() <= 100 * 1.3 * 1.1 + 1
    assert means.std(axis=0).min() > 5  # the light changes from image to image
    assert np.mean([image.std(axis=(0, 1)).mean() for image in seen]) == pytest.approx(
        2.0, abs=0.2)  # the read noise
    dark_corner = CameraChanges(share=1.0, exposure_drift=0.0, white_balance_drift=0.0,
                                vignetting=0.35, noise_sigma=0.0, shot_noise=0.0)
    levels = [dark_corner.image(grey, rng).min() for _ in range(50)]
    assert 65 <= min(levels) < 100 and max(levels) <= 100
    assert CameraChanges(share=0.0).image(grey, rng) is grey
    with pytest.raises(ValueError, match='share must be in'):
        CameraChanges(share=1.5)


def test_a_trained_camera_draws_the_realistic_worlds_light_and_sensor() -> None:
    # Written out, as the vision package does not import the simulator: kept equal here.
    camera, world = CameraChanges(), Realism()
    assert (camera.exposure_drift, camera.white_balance_drift, camera.vignetting,
            camera.shot_noise) == (world.exposure_drift, world.white_balance_drift,
                                   world.vignetting, world.shot_noise)
    noise = inspect.signature(SimWorld).parameters['noise_sigma'].default
    assert camera.noise_sigma == noise


def test_camera_changes_see_both_images_of_a_pair_and_keep_its_labels() -> None:
    generator = synthetic_generator()
    plain = generator.pair(5, 2)
    change = scene_change(TrainingChanges(share=0.0, exemplar_turned=0.0),
                          CameraChanges(share=1.0))
    first, again = (generator.pair(5, 2, change=change) for _ in range(2))
    assert np.array_equal(first.exemplar, again.exemplar)  # seeded by the pair
    assert not np.array_equal(first.exemplar, plain.exemplar)
    assert not np.array_equal(first.search, plain.search)
    assert (first.target_box, first.search_box, first.fingertip_xy) == (
        plain.target_box, plain.search_box, plain.fingertip_xy)
    assert np.abs(first.exemplar.astype(int) - plain.exemplar).mean() < 40
    assert scene_change(None, None) == SceneChange()


def test_the_conditions_cover_the_issue_and_the_hand_extremes() -> None:
    rows = {c.name: c for c in conditions()}
    for name in ('unchanged', 'turned_15', 'turned_30', 'turned_45', 'turned_90', 'turned_135',
                 'turned_180', 'scaled_0.6', 'scaled_0.8', 'scaled_1.25', 'scaled_1.6',
                 'brightness_0.6', 'brightness_1.4', 'contrast_0.6', 'white_balance',
                 'blur_1.5', 'jpeg_30', 'noise_6', 'everything', 'exemplar_turned',
                 'hand_nearest_turned', 'hand_farthest_turned'):
        assert name in rows
    assert {n for n, c in rows.items() if c.absent} == {
        'unchanged', 'brightness_0.6', 'brightness_1.4', 'contrast_0.6', 'white_balance',
        'blur_1.5', 'jpeg_30', 'noise_6', 'everything'}
    generator = synthetic_generator(SceneConfig(hand_distance_px=(24.0, 64.0)))
    far = rows['hand_farthest_turned'].generator(generator)
    assert far.config.hand_distance_px == (64.0, 64.0) and far.objects == generator.objects
    pair = far.pair(0, 0)
    tip = np.array(pair.fingertip_xy)
    assert np.linalg.norm(tip - np.array(pair.target_xy)) == pytest.approx(64.0, abs=1.0)
    assert arrow_hand().direction_deg == 0.0


def test_evaluate_robustness_writes_every_condition(tmp_path, capsys) -> None:
    objects, hands = tmp_path / 'objects', tmp_path / 'hands'
    objects.mkdir()
    hands.mkdir()
    for index, colour in enumerate([(255, 0, 0), (0, 200, 0), (0, 0, 255)]):
        sprite = np.zeros((24, 20, 4), np.uint8)
        sprite[2:22, 3:17] = colour + (255,)
        cv2.imwrite(str(objects / ('o%d.png' % index)), sprite[:, :, [2, 1, 0, 3]])
    cv2.imwrite(str(hands / 'hand.png'), arrow_hand().rgba[:, :, [2, 1, 0, 3]])
    weights = str(tmp_path / 'tiny.pt')
    torch.manual_seed(0)
    save_weights(weights, build_model(ModelConfig(width=0.0625, min_channels=4)).eval(),
                 SceneConfig(), 0.5, {}, views=2)
    out = tmp_path / 'robust.json'
    assert evaluate.main(['--weights', weights, '--robustness', '--samples', '4', '--objects',
                          str(objects), '--hands', str(hands), '--hand-direction', '0',
                          '--json', str(out), '--figure', str(tmp_path / 'robust.png')]) == 0
    figure = cv2.imread(str(tmp_path / 'robust.png'))
    assert figure.shape[0] > 3 * 158  # a header and one row for each of the three conditions
    results = json.loads(out.read_text())
    assert results['samples'] == 4
    rows = results['robustness']
    assert list(rows) == [c.name for c in conditions()]
    for name, row in rows.items():
        assert {'located', 'found', 'localized'} <= set(row)
        assert 0.0 <= row['found'] <= row['located'] <= 100.0
        assert ('absent_rejected' in row) == (name in ('unchanged', 'brightness_0.6',
                                                       'brightness_1.4', 'contrast_0.6',
                                                       'white_balance', 'blur_1.5', 'jpeg_30',
                                                       'noise_6', 'everything'))
    printed = capsys.readouterr().out
    assert 'turned 90 deg' in printed and '4 pairs per condition' in printed


def test_evaluate_refuses_no_samples_in_one_line(capsys):
    assert evaluate.main(['--samples', '0']) == 2
    assert capsys.readouterr().err == 'evaluate: error: --samples must be at least 1, not 0\n'


def test_evaluate_measures_chosen_conditions_on_training_pairs(tmp_path, capsys) -> None:
    weights = str(tmp_path / 'tiny.pt')
    torch.manual_seed(0)
    save_weights(weights, build_model(ModelConfig(width=0.0625, min_channels=4)).eval(),
                 SceneConfig(), 0.5, {}, views=1)
    out = tmp_path / 'train.json'
    assert evaluate.main(['--weights', weights, '--robustness', '--split', 'train',
                          '--conditions', 'turned_90', 'unchanged', '--samples', '2',
                          '--json', str(out)]) == 0
    results = json.loads(out.read_text())
    assert list(results['robustness']) == ['unchanged', 'turned_90']  # the table's order
    assert (results['split'], results['seed']) == ('train', CHECK_SEED)
    assert results['test_set'] == 'training-split objects and hands, seed %d' % CHECK_SEED
    printed = capsys.readouterr().out
    assert 'changed, training-split objects and hands, seed %d' % CHECK_SEED in printed
    assert 'turned 90 deg' in printed and 'turned 45 deg' not in printed
    train = font_generator('train', SceneConfig()).pair(CHECK_SEED, 0)
    test = font_generator('test', SceneConfig()).pair(TEST_SEED, 0)
    assert not np.array_equal(train.exemplar, test.exemplar)


@pytest.mark.parametrize('flags, said', [
    (['--conditions', 'unchanged'], '--conditions picks rows of the robustness table; add '
                                    '--robustness'),
    (['--robustness', '--conditions', 'turned_91'], 'no robustness condition turned_91; the '
                                                    'conditions are unchanged, turned_15,')])
def test_evaluate_refuses_conditions_it_cannot_measure_in_one_line(flags, said, capsys):
    assert evaluate.main(flags + ['--samples', '1']) in (1, 2)
    error = capsys.readouterr().err
    assert error.startswith('evaluate: error: ' + said) and error.count('\n') == 1
