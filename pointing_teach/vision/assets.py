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

"""Emoji sprites from the Noto Color Emoji font, frozen train/test splits, and user image folders.

The font is read with fontTools, without any text layout: the ``cmap`` maps single code points to
glyphs, GSUB ligature lookups (type 4, possibly wrapped in extension lookups) build the
multi-code-point sequences, and the ``CBDT`` strike holds one RGBA PNG per glyph.

Which emoji are objects and which are hands, and on which side of the split each one lies, is
frozen in ``assets/objects.tsv`` and ``assets/hands.tsv`` (written by
:mod:`pointing_teach.vision.freeze_assets`); loading intersects those lists with what the installed
font holds, so the splits never move between machines or font versions.

Every sprite is cropped to the bounding box of its alpha channel, so a sprite pasted at a size
covers exactly its label box.
"""

import os
from dataclasses import dataclass
from typing import Dict, List, Sequence, Tuple

import cv2
import numpy as np

FONT_PATH = '/usr/share/fonts/truetype/noto/NotoColorEmoji.ttf'
ASSET_DIR = os.path.join(os.path.dirname(__file__), 'assets')
OBJECTS_FILE = os.path.join(ASSET_DIR, 'objects.tsv')
HANDS_FILE = os.path.join(ASSET_DIR, 'hands.tsv')
SPLITS = ('train', 'test')
IMAGE_SUFFIXES = ('.png',)
PHOTO_SUFFIXES = ('.png', '.jpg', '.jpeg')


class AssetError(RuntimeError):
    """A font, list or image folder that cannot be used; the message says what to do."""


@dataclass(frozen=True)
class Sprite:
    """An object image: ``rgba`` is (H, W, 4) uint8, cropped to its alpha bounding box."""

    name: str
    rgba: np.ndarray


@dataclass(frozen=True)
class HandSprite(Sprite):
    """A pointing hand; ``direction_deg`` is the fingertip direction in the unrotated image.

    Angles follow :mod:`pointing_teach.vision.scenes`: 0 is image +x (right), 90 is +y (down).
    """

    direction_deg: float = 0.0


def codepoints_text(sequence: Sequence[int]) -> str:
    """Return the sequence as ``'U+1F34E'`` or ``'U+1F44D U+1F3FB'``."""
    return ' '.join('U+%04X' % cp for cp in sequence)


def parse_codepoints(text: str) -> Tuple[int, ...]:
    """Invert :func:`codepoints_text`."""
    return tuple(int(part[2:], 16) for part in text.split())


def read_font_pngs(font_path: str = FONT_PATH) -> Dict[Tuple[int, ...], bytes]:
    """Return {code-point sequence: PNG bytes} for every colour bitmap in the font.

    Raises :class:`AssetError` naming the Debian package when the font is missing.
    """
    if not os.path.isfile(font_path):
        raise AssetError('emoji font %s not found: install it with '
                         '"sudo apt-get install -y fonts-noto-color-emoji" '
                         '(package fonts-noto-color-emoji)' % font_path)
    from fontTools.ttLib import TTFont

    font = TTFont(font_path, lazy=True)
    sequences = {glyph: (cp,) for cp, glyph in font.getBestCmap().items()}
    ligature_tables = [subtable.ExtSubTable if lookup.LookupType == 7 else subtable
                       for lookup in font['GSUB'].table.LookupList.Lookup
                       for subtable in lookup.SubTable]
    ligature_tables = [t for t in ligature_tables if hasattr(t, 'ligatures')]
    # Ligatures build on each other (a tone ligature feeds a ZWJ one): repeat until stable.
    changed = True
    while changed:
        changed = False
        for table in ligature_tables:
            for first, ligatures in table.ligatures.items():
                for ligature in ligatures:
                    parts = [first] + list(ligature.Component)
                    if ligature.LigGlyph not in sequences and all(p in sequences for p in parts):
                        sequences[ligature.LigGlyph] = sum((sequences[p] for p in parts), ())
                        changed = True
    strike = font['CBDT'].strikeData[0]
    pngs = {}
    for glyph, bitmap in strike.items():
        if glyph in sequences:
            bitmap.decompile()
            pngs.setdefault(sequences[glyph], bytes(bitmap.imageData))
    return pngs


def decode_rgba(data: bytes, label: str) -> np.ndarray:
    """Decode PNG bytes to (H, W, 4) uint8 RGBA cropped to the alpha bounding box."""
    image = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_UNCHANGED)
    if image is None or image.ndim != 3 or image.shape[2] != 4:
        raise AssetError('%s is not an RGBA image (it needs a transparent background)' % label)
    return crop_to_alpha(cv2.cvtColor(image, cv2.COLOR_BGRA2RGBA), label)


def crop_to_alpha(rgba: np.ndarray, label: str) -> np.ndarray:
    """Crop (H, W, 4) RGBA to the bounding box of alpha > 0."""
    ys, xs = np.nonzero(rgba[:, :, 3] > 0)
    if len(xs) == 0:
        raise AssetError('%s is fully transparent' % label)
    return np.ascontiguousarray(rgba[ys.min():ys.max() + 1, xs.min():xs.max() + 1])


def read_list(path: str) -> List[List[str]]:
    """Read a frozen tab-separated list, skipping ``#`` comment lines."""
    with open(path, encoding='utf-8') as stream:
        return [line.rstrip('\n').split('\t') for line in stream
                if line.strip() and not line.startswith('#')]


def check_split(split: str) -> None:
    """Raise :class:`AssetError` unless ``split`` is 'train' or 'test'."""
    if split not in SPLITS:
        raise AssetError('split must be one of %s, not %r' % (SPLITS, split))


def load_object_sprites(split: str, font_path: str = FONT_PATH) -> List[Sprite]:
    """Return the object sprites of the frozen ``split`` ('train'/'test') that the font holds."""
    check_split(split)
    pngs = read_font_pngs(font_path)
    sprites = []
    for row_split, codes, name in read_list(OBJECTS_FILE):
        sequence = parse_codepoints(codes)
        if row_split == split and sequence in pngs:
            label = '%s %s' % (codes, name)
            sprites.append(Sprite(label, decode_rgba(pngs[sequence], label)))
    return sprites


def load_hand_sprites(split: str, font_path: str = FONT_PATH) -> List[HandSprite]:
    """Return the pointing-hand sprites of the frozen ``split`` that the font holds."""
    check_split(split)
    pngs = read_font_pngs(font_path)
    sprites = []
    for row_split, codes, direction, name in read_list(HANDS_FILE):
        sequence = parse_codepoints(codes)
        if row_split == split and sequence in pngs:
            label = '%s %s' % (codes, name)
            sprites.append(HandSprite(label, decode_rgba(pngs[sequence], label),
                                      float(direction)))
    return sprites


def folder_images(folder: str, suffixes: Tuple[str, ...] = IMAGE_SUFFIXES) -> List[str]:
    """Return the sorted image paths in ``folder``; raise :class:`AssetError` if there are none."""
    if not os.path.isdir(folder):
        raise AssetError('image folder %s does not exist' % folder)
    paths = sorted(os.path.join(folder, name) for name in os.listdir(folder)
                   if name.lower().endswith(suffixes))
    if not paths:
        raise AssetError('image folder %s holds no %s images' % (folder, '/'.join(suffixes)))
    return paths


def read_rgba_file(path: str) -> np.ndarray:
    """Read one RGBA PNG file, cropped to its alpha bounding box."""
    with open(path, 'rb') as stream:
        return decode_rgba(stream.read(), path)


def load_object_folder(folder: str) -> List[Sprite]:
    """Return one sprite per RGBA PNG in ``folder`` (transparent background), named by file."""
    return [Sprite(os.path.basename(path), read_rgba_file(path)) for path in folder_images(folder)]


def load_hand_folder(folder: str, direction_deg: float) -> List[HandSprite]:
    """Return the RGBA PNG hands in ``folder``; each points along ``direction_deg`` unrotated."""
    return [HandSprite(os.path.basename(path), read_rgba_file(path), float(direction_deg))
            for path in folder_images(folder)]


def load_backdrop_folder(folder: str) -> List[np.ndarray]:
    """Return the photos (PNG or JPEG, any size) in ``folder`` as (H, W, 3) uint8 RGB."""
    photos = []
    for path in folder_images(folder, PHOTO_SUFFIXES):
        image = cv2.imread(path, cv2.IMREAD_COLOR)
        if image is None:
            raise AssetError('backdrop %s is not a readable PNG or JPEG image' % path)
        photos.append(cv2.cvtColor(image, cv2.COLOR_BGR2RGB))
    return photos


def identity_key(name: str) -> str:
    """Return the identity shared by the skin-tone variants of an emoji sprite name.

    ``'U+1F44D U+1F3FB thumbs up sign tone1'`` gives ``'U+1F44D'``; a name that does not start
    with code points (a user's file) is its own identity.
    """
    codes = []
    for part in name.split():
        if not part.startswith('U+'):
            break
        codes.append(part)
    variants = {'U+FE0F'} | {'U+%04X' % cp for cp in range(0x1F3FB, 0x1F400)}
    return ' '.join(c for c in codes if c not in variants) or name
