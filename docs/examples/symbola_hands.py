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

"""Render the pointing hands of Debian's fonts-symbola for docs/own_data.md's example.

Writes OUT/train, OUT/val and OUT/test: each glyph filled in three skin tones, turned to
point right (``--hand-direction 0``), as RGBA PNGs that ``train --hands`` and ``evaluate
--hands`` take. The 22 glyphs form 11 pairs of mirrored or turned drawings, and a pair stays
in one split, so no held-out hand is the mirror image of a trained one.

    apt install fonts-symbola
    .venv/bin/python docs/examples/symbola_hands.py symbola

Needs Pillow (matplotlib, of the ``train`` extra, brings it) for the font's outlines.
"""

import os
import sys
import unicodedata
from typing import Dict, List, Optional, Tuple

import cv2
import numpy as np
from PIL import Image, ImageDraw, ImageFont

FONT_PATH = '/usr/share/fonts/truetype/ancient-scripts/Symbola_hint.ttf'
# The split of docs/own_data.md's figures, pair by pair.
SPLITS: Dict[str, Tuple[Tuple[int, int], ...]] = {
    'train': ((0x261A, 0x261B), (0x1F446, 0x1F447), (0x1F448, 0x1F449), (0x1F59A, 0x1F59B),
              (0x1F59C, 0x1F59D), (0x1F5A2, 0x1F5A3)),
    'val': ((0x261D, 0x261F), (0x1F598, 0x1F599)),
    'test': ((0x261C, 0x261E), (0x1F59E, 0x1F59F), (0x1F5A0, 0x1F5A1)),
}
TONES = {'light': (246, 212, 180), 'medium': (205, 150, 105), 'dark': (125, 82, 52)}
# Where the fingertip points, from the word the glyph's Unicode name uses (image y down).
DIRECTIONS_DEG = {'RIGHT': 0.0, 'DOWN': 90.0, 'LEFT': 180.0, 'UP': 270.0}
GLYPH_PX = 200
CANVAS_PX = 320
# The outline glyphs are open at the cuff: the smallest closing that encloses at least
# ENCLOSED_INK times the ink closes them; a glyph whose ink already covers SOLID_INK of its
# widest closing is solid.
CLOSINGS_PX = (15, 25, 35, 45, 61)
ENCLOSED_INK = 2.0
SOLID_INK = 0.7
RIM_PX = 5  # the kernel of the erosion that leaves a solid glyph its 2 px outline
INK_SHADE = 0.35  # the outline's colour, as a share of the skin tone


def direction_deg(code: int) -> float:
    """Return where glyph ``code``'s fingertip points, in degrees clockwise from right."""
    name = unicodedata.name(chr(code)).split()
    return next(deg for word, deg in DIRECTIONS_DEG.items() if word in name)


def glyph_ink(font: ImageFont.FreeTypeFont, code: int) -> np.ndarray:
    """Return the (CANVAS_PX, CANVAS_PX) bool mask of glyph ``code`` drawn at the centre."""
    canvas = Image.new('L', (CANVAS_PX, CANVAS_PX), 0)
    ImageDraw.Draw(canvas).text((CANVAS_PX // 2, CANVAS_PX // 2), chr(code), fill=255,
                                font=font, anchor='mm')
    return np.array(canvas) > 127


def enclosed(ink: np.ndarray, closing_px: int) -> np.ndarray:
    """Return the ink and all it encloses once gaps narrower than ``closing_px`` are closed."""
    closed = cv2.morphologyEx(ink.astype(np.uint8), cv2.MORPH_CLOSE,
                              np.ones((closing_px, closing_px), np.uint8))
    outside = closed.copy()
    cv2.floodFill(outside, np.zeros((CANVAS_PX + 2, CANVAS_PX + 2), np.uint8), (0, 0), 2)
    return (outside != 2) | ink


def hand_mask(ink: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
    """Return (the hand's area, its outline) of one glyph's ink."""
    solid = ink.sum() > SOLID_INK * enclosed(ink, CLOSINGS_PX[-1]).sum()
    for closing_px in CLOSINGS_PX:
        hand = enclosed(ink, closing_px)
        if solid or hand.sum() > ENCLOSED_INK * ink.sum():
            break
    if not solid:
        return hand, ink
    inner = cv2.erode(hand.astype(np.uint8), np.ones((RIM_PX, RIM_PX), np.uint8)).astype(bool)
    return hand, hand & ~inner


def hand_image(hand: np.ndarray, outline: np.ndarray, tone: Tuple[int, int, int],
               direction: float) -> np.ndarray:
    """Return the RGBA hand in ``tone``, turned to point right and cropped to its pixels."""
    rgba = np.zeros((CANVAS_PX, CANVAS_PX, 4), np.uint8)
    rgba[hand] = (*tone, 255)
    rgba[outline, :3] = (np.array(tone) * INK_SHADE).astype(np.uint8)
    turn = cv2.getRotationMatrix2D((CANVAS_PX // 2, CANVAS_PX // 2), direction, 1.0)
    turned = cv2.warpAffine(rgba, turn, (CANVAS_PX, CANVAS_PX), flags=cv2.INTER_LINEAR)
    ys, xs = np.nonzero(turned[:, :, 3])
    return turned[ys.min():ys.max() + 1, xs.min():xs.max() + 1]


def main(argv: Optional[List[str]] = None) -> int:
    """Write the three folders under the one folder named on the command line."""
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 1:
        sys.stderr.write('usage: symbola_hands.py OUT\n')
        return 2
    if not os.path.isfile(FONT_PATH):
        sys.stderr.write('symbola_hands: %s not found: apt install fonts-symbola\n' % FONT_PATH)
        return 1
    font = ImageFont.truetype(FONT_PATH, GLYPH_PX)
    for split, pairs in SPLITS.items():
        folder = os.path.join(args[0], split)
        os.makedirs(folder, exist_ok=True)
        for code in (code for pair in pairs for code in pair):
            hand, outline = hand_mask(glyph_ink(font, code))
            for tone_name, tone in TONES.items():
                image = hand_image(hand, outline, tone, direction_deg(code))
                Image.fromarray(image, 'RGBA').save(
                    os.path.join(folder, 'U+%X_%s.png' % (code, tone_name)))
        print('%s: %d images in %s' % (split, 3 * 2 * len(pairs), folder))
    return 0


if __name__ == '__main__':
    sys.exit(main())
