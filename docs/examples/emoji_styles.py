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

"""Object folders of the font's frozen split drawn in another emoji art style.

docs/results/vision.md's "Objects in other art styles": the identities of one split of
pointing_teach/vision/assets/objects.tsv, each drawn by another emoji set, as the RGBA PNG
folder that ``evaluate --objects`` takes. An image set is a folder of files named by their
code points in hex joined by '-' (``1f436.png``, ``1F44D-1F3FB.svg``), as emoji-datasource's
``img/<set>/64`` and OpenMoji's ``color/svg`` are; U+FE0F is ignored on both sides. Each file
is named as the font's sprite is (``U+1F436 dog face.png``), so the skin-tone variants of an
identity group as they do in the font's split. SVG files are rasterised by librsvg's
``rsvg-convert`` (Debian's librsvg2-bin).

``--split novel`` writes instead the set's drawings that share no code point with an object of
either split or a hand, and that the font's rules would take as objects (OpenMoji 17 gives 435:
its own extras, logos, animals and symbols outside Unicode, and the newest emoji, which the
font does not draw): objects the network never trained on and the test split does not hold,
to check a network on new objects without the test split (docs/vision.md, "Training for
robustness", after the fourth run).

    npm pack emoji-datasource-twitter@16.0.0 && tar xzf emoji-datasource-twitter-16.0.0.tgz
    .venv/bin/python docs/examples/emoji_styles.py package/img/twitter/64 twemoji_test
    .venv/bin/evaluate --objects twemoji_test --precision float32
"""

import argparse
import os
import shutil
import subprocess
import sys
from typing import Dict, Iterator, List, Set, Tuple

from pointing_teach.vision.assets import (codepoints_text, HANDS_FILE, OBJECTS_FILE,
                                          parse_codepoints, read_list)
from pointing_teach.vision.freeze_assets import describe, IGNORED, is_object, TONES

VARIATION_SELECTOR = 0xFE0F
SUFFIXES = ('.png', '.svg')
SVG_PX = 72


def sequence_key(codes: Tuple[int, ...]) -> Tuple[int, ...]:
    """Return the code points without U+FE0F, which image sets write or leave out at will."""
    return tuple(code for code in codes if code != VARIATION_SELECTOR)


def split_rows(split: str, rows_path: str = OBJECTS_FILE
               ) -> Iterator[Tuple[Tuple[int, ...], str, str]]:
    """Yield (code points, code point text, name) of the objects of ``split``."""
    for row_split, text, name in read_list(rows_path):
        if row_split == split:
            yield parse_codepoints(text), text, name


def image_set(folder: str) -> Dict[Tuple[int, ...], str]:
    """Return the files of an image set by their code points (without U+FE0F)."""
    files = {}
    for entry in sorted(os.listdir(folder)):
        stem, suffix = os.path.splitext(entry)
        if suffix.lower() not in SUFFIXES:
            continue
        try:
            codes = tuple(int(part, 16) for part in stem.split('-'))
        except ValueError:
            continue  # not named by code points (a sheet, a README)
        files[sequence_key(codes)] = os.path.join(folder, entry)
    return files


def write_png(source: str, target: str) -> None:
    """Copy a PNG, or rasterise an SVG to SVG_PX x SVG_PX, to ``target``."""
    if source.lower().endswith('.png'):
        shutil.copyfile(source, target)
        return
    subprocess.run(['rsvg-convert', '-w', str(SVG_PX), '-h', str(SVG_PX), '-o', target, source],
                   check=True, timeout=60)


def build(images: str, out: str, split: str = 'test', rows_path: str = OBJECTS_FILE) -> List[str]:
    """Write the split's objects that ``images`` draws to ``out``; return the names written."""
    files = image_set(images)
    os.makedirs(out, exist_ok=True)
    written = []
    for codes, text, name in split_rows(split, rows_path):
        source = files.get(sequence_key(codes))
        if source is None:
            continue
        target = '%s %s.png' % (text, name.replace(os.sep, ' '))
        write_png(source, os.path.join(out, target))
        written.append(target)
    return written


def listed_code_points(rows_path: str = OBJECTS_FILE, hands_path: str = HANDS_FILE
                       ) -> Set[int]:
    """Return the code points of every object, in either split, and of every hand.

    Joiners, skin tones and U+FE0F aside: they belong to no identity alone.
    """
    return {code for path in (rows_path, hands_path) for row in read_list(path)
            for code in parse_codepoints(row[1])} - set(TONES) - IGNORED


def build_novel(images: str, out: str, rows_path: str = OBJECTS_FILE,
                hands_path: str = HANDS_FILE) -> List[str]:
    """Write the objects ``images`` draws that share no code point with the lists' ones.

    A newer sequence built of listed code points (a runner facing right, a family in skin
    tones) is a variant of a listed identity, maybe of the test split's, so it is left out.
    Return the names written.
    """
    listed = listed_code_points(rows_path, hands_path)
    os.makedirs(out, exist_ok=True)
    written = []
    for codes, source in sorted(image_set(images).items()):
        if listed & set(codes):
            continue
        target = '%s %s.png' % (codepoints_text(codes), describe(codes).replace(os.sep, ' '))
        path = os.path.join(out, target)
        write_png(source, path)
        with open(path, 'rb') as stream:
            usable = is_object(codes, stream.read())
        if usable:
            written.append(target)
        else:
            os.remove(path)  # a flag, a finger, a letter or a drawing too small to point at
    return written


def main() -> int:
    """Build one folder; say how many of the split's objects the image set draws."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('images', help='folder of PNG or SVG files named by code points')
    parser.add_argument('out', help='the object folder to write')
    parser.add_argument('--split', choices=('train', 'test', 'novel'), default='test',
                        help="the font's split whose identities to draw, or 'novel': objects "
                             "made of code points the font's lists do not have (default "
                             '%(default)s)')
    args = parser.parse_args()
    if not os.path.isdir(args.images):
        sys.stderr.write('emoji_styles: error: %s is not a folder\n' % args.images)
        return 1
    if shutil.which('rsvg-convert') is None and any(
            path.endswith('.svg') for path in image_set(args.images).values()):
        sys.stderr.write('emoji_styles: error: the set is SVG; install librsvg2-bin for '
                         'rsvg-convert\n')
        return 1
    if args.split == 'novel':
        written = build_novel(args.images, args.out)
        print("%s: %d objects made of code points the font's lists do not have"
              % (args.out, len(written)))
        return 0 if written else 1
    total = sum(1 for _ in split_rows(args.split))
    written = build(args.images, args.out, args.split)
    print('%s: %d of the %d %s objects' % (args.out, len(written), total, args.split))
    return 0 if written else 1


if __name__ == '__main__':
    sys.exit(main())
