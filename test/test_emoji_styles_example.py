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

"""docs/examples/emoji_styles.py: the font's split, drawn by another image set."""

import importlib.util
import pathlib

import cv2
import numpy as np

from pointing_teach.vision.assets import identity_key, load_object_folder

PATH = pathlib.Path(__file__).resolve().parents[1] / 'docs' / 'examples' / 'emoji_styles.py'
SPEC = importlib.util.spec_from_file_location('emoji_styles', PATH)
emoji_styles = importlib.util.module_from_spec(SPEC)
SPEC.loader.exec_module(emoji_styles)
ROWS = ('# split\tcode points\tname\n'
        'test\tU+002A U+20E3\tasterisk combining enclosing keycap\n'
        'test\tU+1F44D U+1F3FB\tthumbs up sign tone1\n'
        'test\tU+1F44D U+1F3FF\tthumbs up sign tone5\n'
        'train\tU+1F436\tdog face\n')


def write_sprite(path: pathlib.Path) -> None:
    rgba = np.zeros((64, 64, 4), np.uint8)
    cv2.circle(rgba, (32, 32), 20, (40, 120, 200, 255), -1)
    assert cv2.imwrite(str(path), rgba)


def test_the_split_s_objects_are_named_as_the_font_s_and_group_by_identity(tmp_path) -> None:
    rows = tmp_path / 'objects.tsv'
    rows.write_text(ROWS, encoding='utf-8')
    images = tmp_path / 'set'
    images.mkdir()
    # The set writes U+FE0F where the font's list does not, and draws a training object.
    for stem in ('002a-fe0f-20e3', '1f44d-1f3fb', '1F44D-1F3FF', '1f436'):
        write_sprite(images / (stem + '.png'))
    (images / 'sheet_64.png').write_bytes(b'not named by code points')
    out = tmp_path / 'out'
    written = emoji_styles.build(str(images), str(out), 'test', str(rows))
    assert written == ['U+002A U+20E3 asterisk combining enclosing keycap.png',
                       'U+1F44D U+1F3FB thumbs up sign tone1.png',
                       'U+1F44D U+1F3FF thumbs up sign tone5.png']
    sprites = load_object_folder(str(out))
    assert len(sprites) == 3 and all(sprite.rgba.shape == (41, 41, 4) for sprite in sprites)
    assert {identity_key(sprite.name) for sprite in sprites} == {'U+002A U+20E3', 'U+1F44D'}


def test_the_shipped_list_is_the_one_read_by_default() -> None:
    rows = list(emoji_styles.split_rows('test'))
    assert len(rows) == 879
    assert all(split_codes and name for split_codes, _, name in rows)


def test_novel_objects_share_no_code_point_with_the_lists_and_are_objects(tmp_path) -> None:
    rows = tmp_path / 'objects.tsv'
    rows.write_text(ROWS, encoding='utf-8')
    hands = tmp_path / 'hands.tsv'
    hands.write_text('# split\tcode points\tdirection_deg\tname\n'
                     'train\tU+1F449\t0.0\twhite right pointing backhand index\n',
                     encoding='utf-8')
    images = tmp_path / 'set'
    images.mkdir()
    # Listed: a training object, a skin tone of a test one, a hand; a sequence built of a
    # listed code point (a newer variant) and a keycap of the listed one's U+20E3. Refused by
    # the font's rules: a flag, and a drawing too small to point at. New: two outside Unicode.
    for stem in ('1f436', '1f44d-1f3fc', '1f449', '1f436-200d-e003', '0023-fe0f-20e3',
                 '1f1e9-1f1ea', 'e000', 'E001'):
        write_sprite(images / (stem + '.png'))
    tiny = np.zeros((64, 64, 4), np.uint8)
    tiny[30:34, 30:34] = 255
    assert cv2.imwrite(str(images / 'e002.png'), tiny)
    out = tmp_path / 'out'
    written = emoji_styles.build_novel(str(images), str(out), str(rows), str(hands))
    assert emoji_styles.listed_code_points(str(rows), str(hands)) == {
        0x2A, 0x20E3, 0x1F44D, 0x1F436, 0x1F449}
    assert written == ['U+E000 u+e000.png', 'U+E001 u+e001.png']
    assert sorted(path.name for path in out.iterdir()) == written
    assert len(load_object_folder(str(out))) == 2
