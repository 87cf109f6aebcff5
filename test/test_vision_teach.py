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

"""How a teach's attention divides: on the object found and off it (the localizer's split test)."""

import numpy as np
import torch

from pointing_teach.vision.data import font_generator, VALIDATION_SEED
from pointing_teach.vision.inference import PointingModel


def test_the_attention_on_and_off_the_object_are_disjoint_shares():
    torch.set_num_threads(min(2, torch.get_num_threads()))
    shipped = PointingModel.load(precision='float32')
    generator = font_generator('train', shipped.scene)
    elsewhere = []
    for index in range(6):
        taught = shipped.teach(generator.pair(VALIDATION_SEED, index, True).exemplar)
        assert 0.0 <= taught.attention_elsewhere <= 1.0 - taught.confidence + 1e-6
        elsewhere.append(taught.attention_elsewhere)
    # A hand pointing at one object on a training scene: the attention is on it, mostly.
    assert np.median(elsewhere) < 0.1, elsewhere
    noise = np.random.default_rng(0).integers(0, 256, (240, 320, 3), dtype=np.uint8)
    assert shipped.teach(noise).attention_elsewhere > max(elsewhere)
