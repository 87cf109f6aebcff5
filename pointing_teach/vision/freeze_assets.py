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

"""Write the frozen object and hand lists (``assets/*.tsv``) from the installed emoji font.

Run once by a maintainer (``python -m pointing_teach.vision.freeze_assets``); the committed lists
then fix the splits for every machine. Splits are by identity with a fixed seed: objects about
75/25 with all skin-tone variants of one emoji on the same side, hands 25/5 by (base, tone).
"""

import sys
import unicodedata
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np

from pointing_teach.vision.assets import (codepoints_text, decode_rgba, FONT_PATH, HANDS_FILE,
                                          OBJECTS_FILE, read_font_pngs)

SEED = 20260
TONES = (0x1F3FB, 0x1F3FC, 0x1F3FD, 0x1F3FE, 0x1F3FF)
# Fingertip direction of each usable pointing base in the unrotated image (0 right, 90 down).
HAND_BASES = {0x1F446: -90.0, 0x1F447: 90.0, 0x1F448: 180.0, 0x1F449: 0.0, 0x261D: -90.0}
# Single fingers never serve as objects: they would look like the pointing cue itself.
FINGERS = set(HAND_BASES) | {0x1FAF5, 0x1F595}
IGNORED = {0xFE0F, 0x200D}
OBJECT_TEST_FRACTION = 0.25
HAND_TEST_COUNT = 5
MIN_ALPHA_PIXELS = 400
HEADER_OBJECTS = '# split\tcode points\tname (frozen by pointing_teach.vision.freeze_assets)\n'
HEADER_HANDS = '# split\tcode points\tdirection_deg\tname (0 = +x right, 90 = +y down)\n'


def describe(sequence: Sequence[int]) -> str:
    """Return a short lower-case name: Unicode names joined, tones shortened."""
    words = []
    for cp in sequence:
        if cp in TONES:
            words.append('tone%d' % (TONES.index(cp) + 1))
        elif cp not in IGNORED:
            words.append(unicodedata.name(chr(cp), 'U+%04X' % cp).lower())
    return ' '.join(words)


def is_object(sequence: Tuple[int, ...], png: bytes) -> bool:
    """Whether an emoji may serve as an object: no finger, flag, tone swatch, ASCII or blank."""
    if FINGERS & set(sequence) or set(sequence) <= set(TONES) | IGNORED:
        return False
    if any(0x1F1E6 <= cp <= 0x1F1FF or 0xE0020 <= cp <= 0xE007F for cp in sequence):
        return False  # flags: near-identical rectangles, not objects one points at
    if len(sequence) == 1 and sequence[0] < 0x80:
        return False
    return int((decode_rgba(png, describe(sequence))[:, :, 3] > 0).sum()) >= MIN_ALPHA_PIXELS


def identity(sequence: Tuple[int, ...]) -> Tuple[int, ...]:
    """Return the sequence without tones and variation selectors: variants share an identity."""
    return tuple(cp for cp in sequence if cp not in TONES and cp != 0xFE0F)


def object_rows(pngs: Dict[Tuple[int, ...], bytes], rng: np.random.Generator) -> List[str]:
    """Return the object list lines, split about 75/25 by identity."""
    groups: Dict[Tuple[int, ...], List[Tuple[int, ...]]] = {}
    for sequence in sorted(pngs):
        if is_object(sequence, pngs[sequence]):
            groups.setdefault(identity(sequence), []).append(sequence)
    keys = sorted(groups)
    order = rng.permutation(len(keys))
    total = sum(len(v) for v in groups.values())
    test, count = set(), 0
    for index in order:
        if count >= OBJECT_TEST_FRACTION * total:
            break
        test.add(keys[index])
        count += len(groups[keys[index]])
    return ['%s\t%s\t%s\n' % ('test' if key in test else 'train', codepoints_text(seq),
                              describe(seq))
            for key in keys for seq in groups[key]]


def hand_rows(pngs: Dict[Tuple[int, ...], bytes], rng: np.random.Generator) -> List[str]:
    """Return the hand list lines: 5 bases x 6 tones, 5 identities held out."""
    hands = []
    for base, direction in sorted(HAND_BASES.items()):
        for tone in (None,) + TONES:
            sequence = (base,) if tone is None else (base, tone)
            if sequence not in pngs and (base, 0xFE0F) in pngs and tone is None:
                sequence = (base, 0xFE0F)
            if sequence in pngs:
                hands.append((sequence, direction))
    test = set(rng.choice(len(hands), size=HAND_TEST_COUNT, replace=False).tolist())
    return ['%s\t%s\t%.1f\t%s\n' % ('test' if i in test else 'train', codepoints_text(seq),
                                    direction, describe(seq))
            for i, (seq, direction) in enumerate(hands)]


def build_lists(font_path: str = FONT_PATH) -> Tuple[List[str], List[str]]:
    """Return (object lines, hand lines) with their headers, as the frozen files hold them."""
    pngs = read_font_pngs(font_path)
    rng = np.random.default_rng(SEED)
    objects = object_rows(pngs, rng)
    return [HEADER_OBJECTS] + objects, [HEADER_HANDS] + hand_rows(pngs, rng)


def main(argv: Optional[List[str]] = None) -> int:
    """Write the frozen lists next to the package's assets."""
    del argv
    objects, hands = build_lists()
    for path, lines in ((OBJECTS_FILE, objects), (HANDS_FILE, hands)):
        with open(path, 'w', encoding='utf-8') as stream:
            stream.writelines(lines)
        print('%s: %d entries' % (path, len(lines) - 1))
    return 0


if __name__ == '__main__':
    sys.exit(main())
