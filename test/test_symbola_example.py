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

"""docs/examples/symbola_hands.py, the hands of docs/own_data.md's example, without the font."""

import importlib.util
import pathlib

import cv2
import numpy as np

PATH = pathlib.Path(__file__).resolve().parents[1] / 'docs' / 'examples' / 'symbola_hands.py'
SPEC = importlib.util.spec_from_file_location('symbola_hands', PATH)
symbola = importlib.util.module_from_spec(SPEC)
SPEC.loader.exec_module(symbola)
SIZE = symbola.CANVAS_PX
CENTRE = (SIZE // 2, SIZE // 2)


def test_a_mirrored_pair_never_straddles_two_splits() -> None:
    codes = [code for pairs in symbola.SPLITS.values() for pair in pairs for code in pair]
    assert len(codes) == len(set(codes)) == 22
    assert [len(pairs) for pairs in symbola.SPLITS.values()] == [6, 2, 3]


def test_the_direction_comes_from_the_glyph_s_name() -> None:
    assert symbola.direction_deg(0x261B) == 0.0  # BLACK RIGHT POINTING INDEX
    assert symbola.direction_deg(0x1F447) == 90.0  # WHITE DOWN POINTING BACKHAND INDEX
    assert symbola.direction_deg(0x261C) == 180.0
    assert symbola.direction_deg(0x261D) == 270.0


def test_an_outline_open_at_the_cuff_is_filled_and_keeps_its_ink() -> None:
    ink = np.zeros((SIZE, SIZE), np.uint8)
    cv2.circle(ink, CENTRE, 60, 1, 3)
    ink[CENTRE[1] + 50:, CENTRE[0] - 6:CENTRE[0] + 6] = 0  # the open cuff
    ink = ink.astype(bool)
    hand, outline = symbola.hand_mask(ink)
    assert np.array_equal(outline, ink)
    assert hand[CENTRE[1], CENTRE[0]] and not hand[5, 5]
    assert hand.sum() > 0.95 * np.pi * 60 ** 2


def test_a_solid_glyph_gets_a_rim_for_its_outline() -> None:
    ink = np.zeros((SIZE, SIZE), np.uint8)
    cv2.circle(ink, CENTRE, 60, 1, -1)
    ink = ink.astype(bool)
    hand, outline = symbola.hand_mask(ink)
    assert np.array_equal(hand, ink)
    assert outline[CENTRE[1], CENTRE[0] + 59] and not outline[CENTRE[1], CENTRE[0]]
    assert outline.sum() < 0.1 * hand.sum()


def test_a_hand_pointing_down_is_turned_to_point_right() -> None:
    hand = np.zeros((SIZE, SIZE), bool)
    hand[100:160, 130:190] = True  # the palm, above
    hand[160:240, 155:165] = True  # the finger, pointing down
    image = symbola.hand_image(hand, np.zeros_like(hand), (200, 150, 100), 90.0)
    alpha = image[:, :, 3] > 0
    assert image.shape[1] > image.shape[0]  # lying, no longer standing
    columns = alpha.sum(axis=0)
    assert columns[-10:].max() < 15 < columns[:10].min()  # the finger right, the palm left
    assert tuple(image[alpha][0, :3]) == (200, 150, 100)
