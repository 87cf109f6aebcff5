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

"""Emoji assets, their frozen splits, user folders and the deterministic scene generator."""

import math
from typing import Optional

import cv2
import numpy as np
import pytest

from pointing_teach.vision import assets
from pointing_teach.vision.assets import (AssetError, HandSprite, identity_key, load_hand_folder,
                                          load_hand_sprites, load_object_folder,
                                          load_object_sprites, read_font_pngs, Sprite)
from pointing_teach.vision.data import collate
from pointing_teach.vision.freeze_assets import build_lists
from pointing_teach.vision.scenes import (box_centre, paste_sprite, Recolouring, recolour,
                                          rotated_hand, rotated_hand_with_tip, SceneConfig,
                                          SceneGenerator, unit)

needs_font = pytest.mark.skipif(not __import__('os').path.isfile(assets.FONT_PATH),
                                reason='fonts-noto-color-emoji is not installed')


def square(colour, size: int = 40) -> np.ndarray:
    """Return an opaque RGBA square of ``colour``."""
    rgba = np.zeros((size, size, 4), np.uint8)
    rgba[:, :] = tuple(colour) + (255,)
    return rgba


def arrow_hand(name: str = 'arrow') -> HandSprite:
    """Return a synthetic hand: a bar with a one-pixel finger pointing right (0 degrees)."""
    rgba = np.zeros((20, 40, 4), np.uint8)
    rgba[6:14, 0:30] = (200, 150, 120, 255)
    rgba[9:11, 30:40] = (200, 150, 120, 255)
    return HandSprite(name, rgba, 0.0)


SQUARE_COLOURS = [(255, 0, 0), (0, 255, 0), (0, 0, 255), (255, 255, 0), (0, 255, 255)]


def synthetic_generator(config: SceneConfig = SceneConfig(),
                        recolouring: Optional[Recolouring] = None) -> SceneGenerator:
    """Return a generator over coloured squares and the arrow hand (no font needed)."""
    objects = [Sprite('square %d' % i, square(c)) for i, c in enumerate(SQUARE_COLOURS)]
    return SceneGenerator(objects, [arrow_hand()], config, recolouring)


def test_missing_font_names_the_package() -> None:
    with pytest.raises(AssetError, match='fonts-noto-color-emoji') as error:
        read_font_pngs('/nonexistent/NotoColorEmoji.ttf')
    assert 'apt-get install' in str(error.value)


@needs_font
def test_splits_are_disjoint_by_identity() -> None:
    train, test = load_object_sprites('train'), load_object_sprites('test')
    train_ids = {identity_key(s.name) for s in train}
    assert train_ids.isdisjoint(identity_key(s.name) for s in test)
    assert 0.22 < len(test) / (len(train) + len(test)) < 0.28
    hands_train, hands_test = load_hand_sprites('train'), load_hand_sprites('test')
    assert (len(hands_train), len(hands_test)) == (25, 5)
    assert {h.name for h in hands_train}.isdisjoint(h.name for h in hands_test)
    every = train + test + hands_train + hands_test
    assert not any('U+1FAF5' in s.name for s in every)
    assert all(s.rgba.dtype == np.uint8 and s.rgba.shape[2] == 4 for s in every)


def test_skin_tone_variants_share_an_identity() -> None:
    assert identity_key('U+1F44D U+1F3FB thumbs up sign tone1') == 'U+1F44D'
    assert identity_key('U+1F44D thumbs up sign') == 'U+1F44D'
    assert identity_key('my_mug.png') == 'my_mug.png'


@needs_font
def test_frozen_lists_are_what_the_installed_font_gives() -> None:
    objects, hands = build_lists()
    with open(assets.OBJECTS_FILE, encoding='utf-8') as stream:
        assert stream.readlines() == objects
    with open(assets.HANDS_FILE, encoding='utf-8') as stream:
        assert stream.readlines() == hands


def test_unknown_split_is_refused() -> None:
    with pytest.raises(AssetError, match='split'):
        load_object_sprites('validation')


def test_paste_sprite_composites_alpha_and_clips() -> None:
    canvas = np.zeros((50, 50, 3), np.uint8)
    sprite = square((200, 100, 50), 10)
    sprite[:, :5, 3] = 0  # left half transparent
    box = paste_sprite(canvas, sprite, (3.0, 25.0))
    assert box == (-2.0, 20.0, 8.0, 30.0)
    assert tuple(canvas[25, 5]) == (200, 100, 50)
    assert tuple(canvas[25, 1]) == (0, 0, 0)
    paste_sprite(canvas, square((10, 20, 30), 40), (25.0, 25.0), size_px=4)
    assert tuple(canvas[25, 25]) == (10, 20, 30) and tuple(canvas[25, 20]) == (0, 0, 0)


@pytest.mark.parametrize('angle', [0.0, 90.0, 180.0, -90.0, 33.0, 200.0])
def test_rotated_hand_points_its_finger_along_the_angle(angle) -> None:
    rgba, tip = rotated_hand_with_tip(arrow_hand(), angle, 40)
    assert rotated_hand(arrow_hand(), angle, 40).shape == rgba.shape
    ys, xs = np.nonzero(rgba[:, :, 3] > 127)
    points = np.stack([xs + 0.5, ys + 0.5], 1)
    reach = points @ unit(angle)
    # The fingertip is the opaque point furthest along the pointing direction.
    assert reach.max() - tip @ unit(angle) < 1.5
    centre = np.array(rgba.shape[1::-1]) / 2
    assert (tip - centre) @ unit(angle) > 15


def test_generator_is_deterministic_and_labels_the_target() -> None:
    generator = synthetic_generator()
    first, again = generator.pair(5, 17), generator.pair(5, 17)
    other = generator.pair(5, 18)
    assert np.array_equal(first.exemplar, again.exemplar)
    assert np.array_equal(first.search, again.search)
    assert first.target_box == again.target_box
    assert not np.array_equal(first.exemplar, other.exemplar)
    assert first.target_xy == box_centre(first.target_box)
    assert first.search_xy == box_centre(first.search_box)
    assert first.exemplar.shape == first.search.shape == (158, 158, 3)


def test_exemplar_geometry_follows_the_paper() -> None:
    config = SceneConfig()
    generator = synthetic_generator(config)
    for index in range(30):
        pair = generator.pair(2, index)
        tip, target = np.array(pair.fingertip_xy), np.array(pair.target_xy)
        distance = np.linalg.norm(target - tip)
        assert config.hand_distance_px[0] - 1 <= distance <= config.hand_distance_px[1] + 1
        # The hand points at the target (within rounding of the pasted sprite).
        ray, offset = unit(pair.pointing_deg), target - tip
        off_ray = abs(ray[0] * offset[1] - ray[1] * offset[0])
        assert off_ray < 1.5
        for key in ('target_box', 'search_box', 'hand_box'):
            x0, y0, x1, y1 = getattr(pair, key)
            assert 0 <= x0 < x1 <= 158 and 0 <= y0 < y1 <= 158
        x0, y0, x1, y1 = pair.hand_box
        # The fingertip is the hand's extreme opaque pixel: on its box, within rounding.
        assert x0 - 1 <= tip[0] <= x1 + 1 and y0 - 1 <= tip[1] <= y1 + 1, 'tip off the hand'


def test_absent_search_scenes_lack_the_target() -> None:
    generator = synthetic_generator()
    pair = generator.pair(3, 4, present=False)
    assert not pair.present and pair.search_xy is None and pair.search_box is None


def test_search_scenes_name_the_objects_they_show() -> None:
    generator = synthetic_generator()
    colours = {sprite.name: tuple(sprite.rgba[0, 0, :3]) for sprite in generator.objects}
    for present in (True, False):
        for index in range(10):
            pair = generator.pair(4, index, present)
            pixels = pair.search.reshape(-1, 3)
            shown = {name for name, colour in colours.items()
                     if np.all(pixels == colour, axis=1).sum() > 100}
            assert shown == set(pair.search_names)
            assert (pair.target_name in pair.search_names) == present
            assert pair.target_name not in pair.search_names[1:]


def test_recolour_turns_the_hue_and_scales_saturation_and_value_keeping_alpha() -> None:
    red = square((255, 0, 0), 4)
    red[0, 0, 3] = 7
    assert recolour(red, None) is red
    for look, colour in [((120.0, 1.0, 1.0), (0, 255, 0)), ((-120.0, 1.0, 1.0), (0, 0, 255)),
                         ((0.0, 1.0, 0.5), (128, 0, 0)), ((0.0, 0.0, 1.0), (255, 255, 255)),
                         ((0.0, 2.0, 1.5), (255, 0, 0))]:
        out = recolour(red, look)
        assert np.abs(out[:, :, :3].astype(int) - colour).max() <= 1, look
        assert np.array_equal(out[:, :, 3], red[:, :, 3])


def test_a_recoloured_target_keeps_its_look_in_both_images() -> None:
    generator = synthetic_generator(recolouring=Recolouring(object_hue_deg=180.0, scale=0.0))
    looks = set()
    for index in range(12):
        pair = generator.pair(7, index)
        inside = [image[int(y), int(x)] for image, (x, y) in
                  ((pair.exemplar, pair.target_xy), (pair.search, pair.search_xy))]
        assert np.abs(inside[0].astype(int) - inside[1]).max() <= 1
        looks.add(tuple(inside[0]))
    assert not looks <= set(SQUARE_COLOURS), 'nothing was recoloured'
    assert len(looks) == 12


def test_a_batch_knows_which_search_shows_which_target() -> None:
    pairs = [synthetic_generator().pair(6, index, index % 2 == 0) for index in range(8)]
    shows = collate(pairs).shows_target
    for i, pair in enumerate(pairs):
        for j, other in enumerate(pairs):
            assert bool(shows[i, j]) == (pair.target_name in other.search_names)
    assert shows.diagonal().tolist() == [pair.present for pair in pairs]
    assert not shows.all() and shows.sum() > shows.diagonal().sum()


def test_distractors_stay_off_the_pointing_cone() -> None:
    config = SceneConfig(distractors=(3, 3))
    generator = synthetic_generator(config)
    cone = math.cos(math.radians(config.cone_half_angle_deg))
    rng = np.random.default_rng(0)
    for _ in range(20):
        drawn = generator.exemplar(rng)
        if drawn is None:
            continue
        image, _, _, target_box, tip, angle, _ = drawn
        allowed = generator.off_cone(tip, angle)
        assert not allowed(box_centre(target_box))
        # Every distractor square (a pure colour) sits outside the cone.
        for colour in ((255, 0, 0), (0, 255, 0), (0, 0, 255), (255, 255, 0), (0, 255, 255)):
            mask = np.all(image == colour, axis=2).astype(np.uint8)
            count, _, stats, centres = cv2.connectedComponentsWithStats(mask)
            for label in range(1, count):
                if stats[label, cv2.CC_STAT_AREA] < 200:
                    continue  # a partly covered blob is not a whole sprite
                offset = centres[label] + 0.5 - tip
                inside = offset @ unit(angle) >= cone * np.linalg.norm(offset)
                near_target = np.linalg.norm(centres[label] + 0.5 - box_centre(target_box)) < 3
                assert near_target or not inside


def test_user_folders_feed_the_generator(tmp_path) -> None:
    objects, hands = tmp_path / 'objects', tmp_path / 'hands'
    objects.mkdir()
    hands.mkdir()
    for index, colour in enumerate([(255, 0, 0), (0, 0, 255), (0, 200, 0)]):
        cv2.imwrite(str(objects / ('thing%d.png' % index)),
                    cv2.cvtColor(square(colour), cv2.COLOR_RGBA2BGRA))
    cv2.imwrite(str(hands / 'hand.png'), cv2.cvtColor(arrow_hand().rgba, cv2.COLOR_RGBA2BGRA))
    sprites = load_object_folder(str(objects))
    hand_sprites = load_hand_folder(str(hands), 0.0)
    assert [s.name for s in sprites] == ['thing0.png', 'thing1.png', 'thing2.png']
    assert hand_sprites[0].direction_deg == 0.0 and hand_sprites[0].rgba.shape == (8, 40, 4)
    pair = SceneGenerator(sprites, hand_sprites).pair(0, 0)
    assert pair.exemplar.shape == (158, 158, 3)
    with pytest.raises(AssetError, match='no .png'):
        load_object_folder(str(tmp_path))
    cv2.imwrite(str(tmp_path / 'rgb.png'), np.zeros((5, 5, 3), np.uint8))
    with pytest.raises(AssetError, match='RGBA'):
        load_object_folder(str(tmp_path))


def test_impossible_scene_config_is_an_error_not_a_hang() -> None:
    generator = synthetic_generator(SceneConfig(image_size=(60, 60), distractors=(3, 3),
                                                attempts=5))
    with pytest.raises(ValueError, match='no room'):
        generator.pair(0, 0)
