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

"""The ``cutout`` executable: cut objects out of photos taken against a plain background.

For ``train --objects`` / ``--hands`` and ``evaluate`` (docs/own_data.md). The background
colour is the median of the photo's border band; a pixel is the object's where its colour
lies more than ``--threshold`` from it (CIELAB distance, so a sheet's shading counts less than
a change of colour). The largest connected region is kept, holes in it smaller than
``HOLE_SHARE`` of its area are filled (a label as pale as the sheet), its edge is feathered
over ``--feather`` px, and the RGBA PNG is written cropped to the object, its longer side at
most ``--max-side`` px. No ROS, no model: numpy and OpenCV.
"""

import argparse
import os
import sys
from typing import List, Optional, Tuple

import cv2
import numpy as np

BORDER_SHARE = 0.02  # the band whose colour is the background: 2 % of the shorter side
MIN_BORDER_PX = 2
THRESHOLD = 18.0  # CIELAB units (delta E 1976)
FEATHER_PX = 1.5
MIN_OBJECT_SHARE = 0.002  # a region smaller than this share of the photo is noise, not it
HOLE_SHARE = 0.02  # holes up to this share of the object are filled; larger ones are see-through
MAX_SIDE_PX = 256  # the scenes draw objects at 22-30 px: more only costs resizing time


class CutoutError(ValueError):
    """A photo the cutout cannot use; the message says what to change."""


def lab(image_rgb: np.ndarray) -> np.ndarray:
    """Return (H, W, 3) float32 CIELAB of a uint8 RGB image (L in 0-100)."""
    return cv2.cvtColor(image_rgb.astype(np.float32) / 255.0, cv2.COLOR_RGB2Lab)


def border_band(shape: Tuple[int, int]) -> np.ndarray:
    """Return a (H, W) bool mask of the photo's border band."""
    height, width = shape
    band = max(MIN_BORDER_PX, int(round(BORDER_SHARE * min(height, width))))
    mask = np.ones((height, width), bool)
    mask[band:height - band, band:width - band] = False
    return mask


def background_colour(image_rgb: np.ndarray) -> np.ndarray:
    """Return the (3,) uint8 RGB median of the border band: the sheet's colour."""
    return np.median(image_rgb[border_band(image_rgb.shape[:2])], axis=0).astype(np.uint8)


def fill_small_holes(mask: np.ndarray, largest_hole: int) -> np.ndarray:
    """Return ``mask`` with its holes (background enclosed by it) up to ``largest_hole`` px set."""
    holes = ~mask
    count, labels, stats, _ = cv2.connectedComponentsWithStats(holes.astype(np.uint8), 8)
    filled = mask.copy()
    height, width = mask.shape
    for label in range(1, count):
        x, y, w, h, area = stats[label]
        touches = x == 0 or y == 0 or x + w == width or y + h == height
        if not touches and area <= largest_hole:
            filled[labels == label] = True
    return filled


def object_mask(image_rgb: np.ndarray, threshold: float = THRESHOLD) -> np.ndarray:
    """Return the (H, W) bool mask of the object in a photo against a plain background.

    Raises :class:`CutoutError` when nothing differs from the background colour enough, or
    when the object reaches the photo's border (its edge there is unknown).
    """
    colour = background_colour(image_rgb)
    distance = np.linalg.norm(lab(image_rgb) - lab(colour[None, None]), axis=2)
    differs = (distance > threshold).astype(np.uint8)
    differs = cv2.morphologyEx(differs, cv2.MORPH_OPEN, np.ones((3, 3), np.uint8))
    count, labels, stats, _ = cv2.connectedComponentsWithStats(differs, 8)
    areas = stats[1:, cv2.CC_STAT_AREA]
    height, width = differs.shape
    if count < 2 or areas.max() < MIN_OBJECT_SHARE * height * width:
        raise CutoutError('no object found: nothing differs from the background colour RGB %s '
                          'by more than %g; photograph the object on a plain sheet of a '
                          'contrasting colour, or lower --threshold'
                          % (tuple(int(c) for c in colour), threshold))
    largest = 1 + int(np.argmax(areas))
    x, y, w, h = (int(v) for v in stats[largest, :4])
    sides = [name for name, touches in (('left', x == 0), ('top', y == 0),
                                        ('right', x + w == width), ('bottom', y + h == height))
             if touches]
    if sides:
        raise CutoutError("the object touches the photo's %s border: photograph it with "
                          'background all round' % ' and '.join(sides))
    mask = labels == largest
    return fill_small_holes(mask, int(HOLE_SHARE * mask.sum()))


def cut_out(image_rgb: np.ndarray, threshold: float = THRESHOLD, feather_px: float = FEATHER_PX,
            max_side_px: int = MAX_SIDE_PX) -> np.ndarray:
    """Return the (h, w, 4) uint8 RGBA object of a photo, cropped to its alpha.

    See the module docstring; raises :class:`CutoutError` as :func:`object_mask` does.
    """
    mask = object_mask(image_rgb, threshold).astype(np.float32)
    # The edge ramps over about feather_px, half inside and half outside the mask: a hard
    # edge would alias into the scenes at 22-30 px.
    alpha = cv2.GaussianBlur(mask, (0, 0), feather_px / 2) if feather_px > 0 else mask
    ys, xs = np.nonzero(alpha > 1.0 / 255)
    crop = (slice(ys.min(), ys.max() + 1), slice(xs.min(), xs.max() + 1))
    rgba = np.dstack([image_rgb[crop], np.round(alpha[crop] * 255).astype(np.uint8)])
    longer = max(rgba.shape[:2])
    if longer > max_side_px:
        scale = max_side_px / longer
        size = (max(1, round(rgba.shape[1] * scale)), max(1, round(rgba.shape[0] * scale)))
        rgba = cv2.resize(rgba, size, interpolation=cv2.INTER_AREA)
    return rgba


def read_photo(path: str) -> np.ndarray:
    """Return a photo file as (H, W, 3) uint8 RGB; raise :class:`CutoutError` if unreadable."""
    image = cv2.imread(path, cv2.IMREAD_COLOR)
    if image is None:
        raise CutoutError('cannot read %s as an image (PNG or JPEG)' % path)
    return cv2.cvtColor(image, cv2.COLOR_BGR2RGB)


def write_rgba(path: str, rgba: np.ndarray) -> None:
    """Write (H, W, 4) RGBA as a PNG."""
    if not cv2.imwrite(path, cv2.cvtColor(rgba, cv2.COLOR_RGBA2BGRA)):
        raise OSError('cannot write %s' % path)


def parse_args(argv: Optional[List[str]]) -> argparse.Namespace:
    """Parse the command line."""
    parser = argparse.ArgumentParser(prog='cutout', description=__doc__.splitlines()[0])
    parser.add_argument('photos', nargs='+', metavar='PHOTO',
                        help='photos (PNG or JPEG) of one object each, on a plain background '
                             'that shows all round it')
    parser.add_argument('--out', default='.', metavar='DIR',
                        help='folder for the RGBA PNGs, one <photo name>.png each (default: '
                             'the current folder)')
    parser.add_argument('--threshold', type=float, default=THRESHOLD,
                        help='colour distance (CIELAB) from the background above which a pixel '
                             'is the object (default %(default)s)')
    parser.add_argument('--feather', type=float, default=FEATHER_PX, metavar='PX',
                        help='width of the soft edge in pixels, 0 for a hard one (default '
                             '%(default)s)')
    parser.add_argument('--max-side', type=int, default=MAX_SIDE_PX, metavar='PX',
                        help='longest side of the written image (default %(default)s)')
    return parser.parse_args(argv)


def main(argv: Optional[List[str]] = None) -> int:
    """Cut out every photo; one line per photo, exit status 1 if any failed."""
    args = parse_args(argv)
    if args.threshold <= 0 or args.feather < 0 or args.max_side < 8:
        sys.stderr.write('cutout: error: --threshold must be positive, --feather >= 0 and '
                         '--max-side >= 8\n')
        return 1
    failed = 0
    os.makedirs(args.out, exist_ok=True)
    for photo in args.photos:
        target = os.path.join(args.out, os.path.splitext(os.path.basename(photo))[0] + '.png')
        try:
            if os.path.abspath(target) == os.path.abspath(photo):
                raise CutoutError('writing %s would replace the photo: give another --out'
                                  % target)
            rgba = cut_out(read_photo(photo), args.threshold, args.feather, args.max_side)
            write_rgba(target, rgba)
        except (CutoutError, OSError) as error:
            sys.stderr.write('cutout: %s: %s\n' % (photo, error))
            failed += 1
            continue
        print('%s -> %s (%dx%d px)' % (photo, target, rgba.shape[1], rgba.shape[0]))
    return 1 if failed else 0


if __name__ == '__main__':
    sys.exit(main())
