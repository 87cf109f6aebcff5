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

"""Accuracy as in the paper: IoU >= 0.5 of the true box and a same-size box at the prediction."""

from typing import Sequence

import numpy as np

IOU_THRESHOLD = 0.5


def iou_at(prediction_xy: Sequence[float], box: Sequence[float]) -> float:
    """Return the IoU of ``box`` (x0, y0, x1, y1) and the same-size box at the prediction."""
    w, h = box[2] - box[0], box[3] - box[1]
    dx = abs(prediction_xy[0] - (box[0] + box[2]) / 2)
    dy = abs(prediction_xy[1] - (box[1] + box[3]) / 2)
    overlap = max(0.0, w - dx) * max(0.0, h - dy)
    return overlap / (2 * w * h - overlap)


def hits(predictions_xy: np.ndarray, boxes: np.ndarray) -> np.ndarray:
    """Return (N,) bool: whether each prediction (N, 2) is accurate for its box (N, 4)."""
    return np.array([iou_at(p, b) >= IOU_THRESHOLD for p, b in zip(predictions_xy, boxes)],
                    dtype=bool)
