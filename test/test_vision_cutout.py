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

"""The ``cutout`` helper on synthetic photos: a shaded, noisy sheet with an object on it."""

from typing import Tuple

import cv2
import numpy as np
import pytest

from pointing_teach.vision.assets import load_object_folder
from pointing_teach.vision.cutout import cut_out, CutoutError, main

SHEET = (236, 232, 224)
RED = (190, 40, 35)


def photo(centre: Tuple[int, int] = (160, 120), axes: Tuple[int, int] = (60, 40),
          size: Tuple[int, int] = (320, 240), seed: int = 0) -> Tuple[np.ndarray, np.ndarray]:
    """Return (photo RGB, object mask): a red ellipse on a sheet lit unevenly, with noise."""
    width, height = size
    rng = np.random.default_rng(seed)
    shading = np.linspace(-10, 6, width)[None, :, None]  # the lamp is on the right
    image = np.array(SHEET, np.float32) + shading + rng.normal(0, 2.5, (height, width, 3))
    mask = np.zeros((height, width), np.uint8)
    cv2.ellipse(mask, centre, axes, 0, 0, 360, 1, -1)
    image[mask > 0] = np.array(RED) + rng.normal(0, 4, (int(mask.sum()), 3))
    return np.clip(image, 0, 255).astype(np.uint8), mask > 0


def iou(first: np.ndarray, second: np.ndarray) -> float:
    return float((first & second).sum() / (first | second).sum())


def test_the_object_is_cut_out_cropped_to_it() -> None:
    image, mask = photo()
    rgba = cut_out(image)
    ys, xs = np.nonzero(mask)
    truth = mask[ys.min():ys.max() + 1, xs.min():xs.max() + 1]
    # the crop holds the feathered rim too: up to 2 px beyond the object on each side
    assert 0 <= rgba.shape[0] - truth.shape[0] <= 4 and 0 <= rgba.shape[1] - truth.shape[1] <= 4
    opaque = rgba[:, :, 3] > 127
    top, left = (rgba.shape[0] - truth.shape[0]) // 2, (rgba.shape[1] - truth.shape[1]) // 2
    placed = np.zeros_like(opaque)
    placed[top:top + truth.shape[0], left:left + truth.shape[1]] = truth
    assert iou(opaque, placed) > 0.97
    assert np.abs(rgba[opaque][:, :3].mean(0) - RED).max() < 10
    # the feather: a soft rim, the inside opaque
    assert ((rgba[:, :, 3] > 0) & (rgba[:, :, 3] < 255)).any()
    assert (rgba[truth.shape[0] // 2, :, 3] == 255).sum() > truth.shape[1] * 0.9


def test_a_small_pale_label_is_filled_and_a_large_hole_stays_open() -> None:
    image, _ = photo(axes=(80, 60))
    cv2.rectangle(image, (155, 115), (165, 125), SHEET, -1)  # a label as pale as the sheet
    labelled = cut_out(image, feather_px=0)
    assert (labelled[:, :, 3] == 255).sum() > 0.99 * np.pi * 80 * 60
    cv2.ellipse(image, (160, 120), (50, 35), 0, 0, 360, SHEET, -1)  # a ring now
    ring = cut_out(image, feather_px=0)
    centre = ring[ring.shape[0] // 2, ring.shape[1] // 2]
    assert centre[3] == 0


def test_a_blank_sheet_is_refused_saying_what_to_do() -> None:
    image, _ = photo(axes=(0, 0))
    with pytest.raises(CutoutError, match='no object found: .* contrasting colour'):
        cut_out(image)


@pytest.mark.parametrize('centre, side', [((30, 120), 'left'), ((160, 225), 'bottom')])
def test_an_object_at_the_border_is_refused_naming_the_side(centre, side) -> None:
    image, _ = photo(centre=centre)
    with pytest.raises(CutoutError, match="touches the photo's %s border" % side):
        cut_out(image)


def test_a_large_photo_gives_an_image_of_at_most_max_side() -> None:
    image, _ = photo(centre=(800, 600), axes=(300, 200), size=(1600, 1200))
    rgba = cut_out(image, max_side_px=128)
    assert max(rgba.shape[:2]) == 128 and rgba.shape[2] == 4


def test_main_writes_pngs_that_train_reads_and_names_each_failure(tmp_path, capsys) -> None:
    good, _ = photo()
    blank, _ = photo(axes=(0, 0))
    for name, image in (('cup.jpg', good), ('empty.png', blank)):
        cv2.imwrite(str(tmp_path / name), cv2.cvtColor(image, cv2.COLOR_RGB2BGR))
    out = tmp_path / 'objects'
    assert main([str(tmp_path / 'cup.jpg'), str(tmp_path / 'empty.png'),
                 str(tmp_path / 'missing.png'), '--out', str(out)]) == 1
    captured = capsys.readouterr()
    assert 'cup.png' in captured.out
    lines = captured.err.splitlines()
    assert len(lines) == 2 and 'empty.png: no object found' in lines[0]
    assert 'missing.png: cannot read' in lines[1]
    (sprite,) = load_object_folder(str(out))
    assert sprite.name == 'cup.png' and sprite.rgba.shape[2] == 4


def test_main_refuses_to_overwrite_the_photo(tmp_path, capsys) -> None:
    image, _ = photo()
    cv2.imwrite(str(tmp_path / 'cup.png'), cv2.cvtColor(image, cv2.COLOR_RGB2BGR))
    assert main([str(tmp_path / 'cup.png'), '--out', str(tmp_path)]) == 1
    assert 'would replace the photo' in capsys.readouterr().err
