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

"""The sample-prediction figure, drawn on the images' own pixels with OpenCV.

It needs no plotting library, so ``evaluate`` runs without the ``train`` extra; the training
curves are drawn with matplotlib (:mod:`.monitor`).
"""

from typing import Sequence, Tuple

import cv2
import numpy as np
import torch

from pointing_teach.vision.beams import circular_mean_deg
from pointing_teach.vision.data import collate
from pointing_teach.vision.devices import model_device
from pointing_teach.vision.scenes import ScenePair
from pointing_teach.vision.views import FinderRule, teach_then_find


def write_png(path: str, image_rgb: np.ndarray) -> None:
    """Write an RGB image as a compressed PNG."""
    if not cv2.imwrite(path, cv2.cvtColor(image_rgb, cv2.COLOR_RGB2BGR),
                       [cv2.IMWRITE_PNG_COMPRESSION, 9]):
        raise OSError('could not write %s' % path)


def heat(values: np.ndarray, shape: Tuple[int, int]) -> np.ndarray:
    """Return a (H, W, 3) RGB colour map of an (h, w) feature map, each cell on its pixels.

    Cell (i, j) covers the 4 x 4 pixels around its centre (4 j + 21, 4 i + 21); the border
    that no cell centre reaches stays black.
    """
    low, high = float(values.min()), float(values.max())
    scaled = ((values - low) / (high - low if high > low else 1.0) * 255).astype(np.uint8)
    coloured = cv2.applyColorMap(cv2.resize(scaled, None, fx=4, fy=4,
                                            interpolation=cv2.INTER_NEAREST), cv2.COLORMAP_VIRIDIS)
    canvas = np.zeros(shape + (3,), np.uint8)
    patch = coloured[:shape[0] - 19, :shape[1] - 19]
    canvas[19:19 + patch.shape[0], 19:19 + patch.shape[1]] = patch
    return cv2.cvtColor(canvas, cv2.COLOR_BGR2RGB)


def mark(image: np.ndarray, xy: Sequence[float], colour: Tuple[int, int, int]) -> None:
    """Draw a cross at ``xy`` (continuous pixel coordinates) in place."""
    centre = (int(xy[0]), int(xy[1]))
    cv2.drawMarker(image, centre, colour, cv2.MARKER_CROSS, 9, 2)


def sample_figure(net: torch.nn.Module, pairs: Sequence[ScenePair], views: int = 1,
                  rule: FinderRule = FinderRule()) -> np.ndarray:
    """Return the paper-style figure: per pair exemplar, x_o, x_m, x_o*, search, response.

    Green boxes are the truth, red crosses the predictions; the yellow cross is the soft hand
    position with its soft orientation. x_o and x_m are those of the image itself, x_o* and
    the response those combined over ``views`` mirrored views; the search's cross is the
    finder's answer, with the taught appearance weighed in by ``rule`` (:mod:`.views`).
    """
    batch = collate(pairs).to(model_device(net))
    with torch.inference_mode():
        taught, found = teach_then_find(net, batch.exemplar, batch.search, views, rule)
    taught, found = ({key: value.cpu() for key, value in out.items()} for out in (taught, found))
    rows = []
    for index, pair in enumerate(pairs):
        shape = pair.exemplar.shape[:2]
        exemplar, search = pair.exemplar.copy(), pair.search.copy()
        for image, box in ((exemplar, pair.target_box), (search, pair.search_box)):
            if box is not None:
                cv2.rectangle(image, (int(box[0]), int(box[1])), (int(box[2]) - 1,
                              int(box[3]) - 1), (0, 200, 0), 1)
        mark(exemplar, taught['peak_xy'][index].numpy(), (230, 0, 0))
        mark(search, found['peak_xy'][index].numpy(), (230, 0, 0))
        hand = taught['hand_xy'][index].numpy()
        angle = float(np.radians(circular_mean_deg(taught['p_o'][index].numpy())))
        mark(exemplar, hand, (255, 220, 0))
        tip = hand + 25 * np.array([np.cos(angle), np.sin(angle)])
        cv2.line(exemplar, (int(hand[0]), int(hand[1])), (int(tip[0]), int(tip[1])),
                 (255, 220, 0), 1)
        maps = [taught['x_o'][index], taught['x_m'][index], taught['attention'][index]]
        panels = [exemplar] + [heat(m.numpy(), shape) for m in maps] + [
            search, heat(found['response'][index].numpy(), shape)]
        rows.append(np.concatenate([np.pad(p, ((2, 2), (2, 2), (0, 0)), constant_values=255)
                                    for p in panels], axis=1))
    header = np.full((18, rows[0].shape[1], 3), 255, np.uint8)
    step = rows[0].shape[1] // 6
    for column, title in enumerate(('exemplar x', 'x_o', 'x_m', 'x_o*', 'search', 'response')):
        cv2.putText(header, title, (column * step + 6, 13), cv2.FONT_HERSHEY_SIMPLEX, 0.42,
                    (0, 0, 0), 1, cv2.LINE_AA)
    return np.concatenate([header] + rows, axis=0)
