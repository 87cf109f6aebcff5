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

"""The user's images: ``--objects``, ``--hands``, ``--backdrops`` and their mix with the font's."""

import dataclasses
import pathlib

import cv2
import numpy as np
import pytest
import torch
from test_vision_training import easy_generator, TINY

from pointing_teach.vision import evaluate, train as train_cli
from pointing_teach.vision.assets import AssetError, load_backdrop_folder
from pointing_teach.vision.data import MixedGenerator, own_generator, OwnImages, VALIDATION_SEED
from pointing_teach.vision.inference import PointingModel
from pointing_teach.vision.model import build_model
from pointing_teach.vision.scenes import photo_backdrop, Recolouring, SceneConfig
from pointing_teach.vision.train import train, TrainConfig
from pointing_teach.vision.weights_io import save_weights

TABLE = (1, 254, 3)  # a colour no synthetic backdrop or sprite would show in bulk


def write_rgb(path: pathlib.Path, image: np.ndarray) -> None:
    cv2.imwrite(str(path), cv2.cvtColor(image, cv2.COLOR_RGB2BGR))


def write_rgba(path: pathlib.Path, rgba: np.ndarray) -> None:
    cv2.imwrite(str(path), cv2.cvtColor(rgba, cv2.COLOR_RGBA2BGRA))


def own_folders(root: pathlib.Path) -> OwnImages:
    """Write two disc objects, a bar hand and a flat green table photo; return the folders."""
    for name in ('objects', 'hands', 'backdrops'):
        (root / name).mkdir()
    generator = easy_generator()
    for sprite in generator.objects[:2]:
        write_rgba(root / 'objects' / (sprite.name.replace(' ', '_') + '.png'), sprite.rgba)
    write_rgba(root / 'hands' / 'bar.png', generator.hands[0].rgba)
    write_rgb(root / 'backdrops' / 'table.jpg', np.full((60, 90, 3), TABLE, np.uint8))
    return OwnImages(str(root / 'objects'), str(root / 'hands'), 0.0, str(root / 'backdrops'))


def test_a_photo_backdrop_is_cropped_tiled_and_resized_from_the_photo() -> None:
    rng = np.random.default_rng(3)
    photo = rng.integers(0, 256, (7, 10, 3), dtype=np.uint8)  # far smaller than the scene
    backdrops = [photo_backdrop(np.random.default_rng(index), [photo], (40, 30))
                 for index in range(5)]
    assert all(b.shape == (30, 40, 3) and b.dtype == np.uint8 for b in backdrops)
    assert np.array_equal(backdrops[0], photo_backdrop(np.random.default_rng(0), [photo],
                                                       (40, 30)))
    assert not np.array_equal(backdrops[0], backdrops[1])
    flat = photo_backdrop(rng, [np.full((500, 800, 3), TABLE, np.uint8)], (40, 30))
    assert (flat == TABLE).all()


def test_scenes_lie_on_the_user_s_table(tmp_path) -> None:
    own = own_folders(tmp_path)
    generator = own_generator(own, 'train', easy_generator().config)
    pair = generator.pair(5, 0)
    for image in (pair.exemplar, pair.search):
        assert (image == TABLE).all(2).mean() > 0.5
    plain = easy_generator().pair(5, 0)
    assert (plain.exemplar == TABLE).all(2).mean() == 0


def test_a_folder_alone_keeps_the_font_for_the_rest(tmp_path, monkeypatch) -> None:
    own = own_folders(tmp_path)
    font = easy_generator()
    # the font's split stands in for what is not given (no font needed in this test)
    monkeypatch.setattr('pointing_teach.vision.data.load_object_sprites',
                        lambda split: font.objects)
    monkeypatch.setattr('pointing_teach.vision.data.load_hand_sprites', lambda split: font.hands)
    only_table = own_generator(OwnImages(backdrops=own.backdrops), 'train', font.config)
    assert only_table.objects == font.objects and only_table.hands == font.hands
    assert len(only_table.backdrops) == 1
    only_objects = own_generator(OwnImages(objects=own.objects), 'train', font.config)
    assert [s.name for s in only_objects.objects] == ['disc_0.png', 'disc_1.png']
    assert not only_objects.backdrops


def test_unusable_folders_are_refused_in_one_line(tmp_path) -> None:
    own = own_folders(tmp_path)
    scene = easy_generator().config
    with pytest.raises(AssetError, match='--hands needs --hand-direction'):
        own_generator(OwnImages(objects=own.objects, hands=own.hands), 'train', scene)
    (tmp_path / 'objects' / 'disc_1.png').unlink()
    with pytest.raises(AssetError, match='holds 1 object image: a scene needs two'):
        own_generator(OwnImages(objects=own.objects), 'train', scene)
    (tmp_path / 'empty').mkdir()
    with pytest.raises(AssetError, match='holds no .png/.jpg/.jpeg images'):
        load_backdrop_folder(str(tmp_path / 'empty'))
    (tmp_path / 'empty' / 'broken.jpg').write_bytes(b'not a jpeg')
    with pytest.raises(AssetError, match='broken.jpg is not a readable PNG or JPEG'):
        load_backdrop_folder(str(tmp_path / 'empty'))


def test_the_mix_draws_the_stated_share_reproducibly(tmp_path) -> None:
    base = easy_generator()
    own = own_generator(own_folders(tmp_path), 'train', base.config)
    with pytest.raises(ValueError, match='--own-share'):
        MixedGenerator(base, own, 1.5)
    for share, low, high in ((0.0, 0, 0), (0.3, 45, 75), (1.0, 200, 200)):
        mixed = MixedGenerator(base, own, share)
        drawn = sum(mixed.draws_own(9, index) for index in range(200))
        assert low <= drawn <= high, (share, drawn)
    mixed = MixedGenerator(base, own, 0.5)
    for index in range(6):
        source = own if mixed.draws_own(9, index) else base
        assert np.array_equal(mixed.pair(9, index).exemplar, source.pair(9, index).exemplar)
    variant = mixed.variant(dataclasses.replace(base.config, distractors=(0, 0)), None)
    assert variant.share == 0.5 and variant.own.backdrops == own.backdrops
    assert variant.config.distractors == (0, 0)


def test_training_takes_the_mix(tmp_path) -> None:
    base = easy_generator()
    mixed = MixedGenerator(base, own_generator(own_folders(tmp_path), 'train', base.config), 0.5)
    config = TrainConfig(steps=3, batch_size=4, warmup_steps=1, curriculum=((1, (0, 0)),),
                         finder_steps=1, finder_warmup_steps=1, log_every=1, threads=1)
    result = train(TINY, config, mixed)
    assert len(result['history']) == 3 and np.isfinite(result['history'][-1]['loss'])


def test_train_refuses_hands_without_their_direction(tmp_path, capsys) -> None:
    own = own_folders(tmp_path)
    assert train_cli.main(['--hands', own.hands, '--out', str(tmp_path / 'run')]) == 1
    assert capsys.readouterr().err == (
        'train: error: --hands needs --hand-direction: the direction its images point in\n')


def test_evaluate_reports_on_the_user_s_folders(tmp_path, capsys) -> None:
    own = own_folders(tmp_path)
    weights = tmp_path / 'tiny.pt'
    save_weights(str(weights), build_model(TINY), easy_generator().config, 0.5, {})
    assert evaluate.main(['--weights', str(weights), '--objects', own.objects, '--hands',
                          own.hands, '--hand-direction', '0', '--backdrops', own.backdrops,
                          '--samples', '4', '--baselines', str(tmp_path / 'none')]) == 0
    out = capsys.readouterr().out
    assert 'Table II' in out
    assert 'user folders: objects %s, hands %s, backdrops %s' % (
        own.objects, own.hands, own.backdrops) in out


def test_thresholds_are_calibrated_on_the_pairs_named(tmp_path, capsys) -> None:
    own = own_folders(tmp_path)
    source = str(tmp_path / 'source.pt')
    torch.manual_seed(0)
    save_weights(source, build_model(TINY).eval(), SceneConfig(), 0.5, {}, views=1)

    def calibrated(name: str, *flags: str) -> PointingModel:
        out = tmp_path / name
        assert train_cli.main(['--calibrate', source, '--out', str(out), '--views', '1',
                               '--other-turns', '--threads', '1', '--calibration-pairs', '6',
                               *flags]) == 0
        return PointingModel.load(str(out / 'weights.pt'))

    mine = ['--hands', own.hands, '--hand-direction', '0', '--own-share', '1']
    font_alone = calibrated('font_alone')
    on_font = calibrated('on_font', *mine, '--calibrate-on', 'font')
    on_mix = calibrated('on_mix', *mine)
    assert on_font.threshold == font_alone.threshold != on_mix.threshold
    assert on_font.metrics['threshold_calibration'] == 'train split, seed %d, 6 + 6 pairs' % (
        VALIDATION_SEED)
    assert on_mix.metrics['threshold_calibration'].startswith(
        'train split, own images mixed in, seed')
    assert on_mix.metrics['hand_presence']['pairs'] == 6
    said = capsys.readouterr().err.splitlines()
    weights = str(tmp_path / 'on_mix' / 'weights.pt')
    assert said[-4] == ('calibrating the thresholds of 1 rule on 6 + 6 pairs (train split, own '
                        'images mixed in)')
    assert said[-3].startswith('train: wrote %s: presence threshold %.3f (' % (
        weights, on_mix.threshold))
    assert said[-2:] == ['  check it: evaluate --weights %s' % weights,
                         '  it has no pointing tests yet: benchmark tables --weights %s '
                         '--rounds 600 --seed 7 --choose-pointing-tests --write adds them'
                         % weights]


def test_a_learned_score_is_fitted_on_the_mix_too(tmp_path) -> None:
    # The robustness rows at the hand's extremes are variants of the mix (they crashed on it).
    own = own_folders(tmp_path)
    source = str(tmp_path / 'source.pt')
    torch.manual_seed(0)
    save_weights(source, build_model(TINY).eval(), SceneConfig(), 0.5, {}, views=1)
    out = tmp_path / 'scored'
    assert train_cli.main(['--calibrate', source, '--out', str(out), '--views', '1',
                           '--turns', '4', '--other-turns', '--scorer-pairs', '1',
                           '--calibration-pairs', '4', '--threads', '1', '--objects',
                           own.objects, '--own-share', '0.5']) == 0
    scored = PointingModel.load(str(out / 'weights.pt'))
    assert scored.metrics['scorer_fits'][0].startswith('learned score for 4 turns')
    assert scored.metrics['threshold_calibration'].startswith(
        'train split, own images mixed in, seed')


def test_a_mix_of_generators_drawing_other_looks_is_refused(tmp_path) -> None:
    base = easy_generator()
    own = own_generator(own_folders(tmp_path), 'train', base.config)
    with pytest.raises(ValueError, match='same scenes and looks'):
        MixedGenerator(base.variant(base.config, Recolouring()), own, 0.5)
