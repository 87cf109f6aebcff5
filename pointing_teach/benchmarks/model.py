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

"""``benchmark model``: time teach and find per frame at the native size and at 640x480."""

import argparse
import sys
import time
from typing import Callable, List

import numpy as np
import torch

from pointing_teach.benchmarks.timing import cpu_model
from pointing_teach.vision.assets import AssetError
from pointing_teach.vision.data import font_generator
from pointing_teach.vision.devices import DEFAULT_DEVICE, describe, DEVICE_CHOICES
from pointing_teach.vision.inference import PointingModel
from pointing_teach.vision.model import PRECISIONS
from pointing_teach.vision.scenes import SceneConfig
from pointing_teach.vision.weights_io import WeightsError

DESCRIPTION = 'time the vision model: teach and find per frame, median and p95 (ms)'
CAMERA_SIZE = (640, 480)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the options of the model benchmark."""
    parser.add_argument('--weights', help='weights file (default: the shipped weights)')
    parser.add_argument('--runs', type=int, default=100, help='timed calls per row')
    parser.add_argument('--warmup', type=int, default=5, help='untimed calls first')
    parser.add_argument('--views', type=int, default=None,
                        help='mirrored views per call, 1-4 (default: those of the weights)')
    parser.add_argument('--turns', type=int, default=None,
                        help="the weights file's rule for this many turns (default: its first)")
    parser.add_argument('--threads', type=int, default=None,
                        help="torch threads (default: torch's own choice)")
    parser.add_argument('--precision', choices=PRECISIONS, default='auto',
                        help="the backbone's arithmetic (default: %(default)s, bfloat16 where "
                             'the CPU or GPU computes it natively)')
    parser.add_argument('--device', default=DEFAULT_DEVICE,
                        help='where the model runs: %s (default %%(default)s: the first GPU if '
                             'torch sees one)' % DEVICE_CHOICES)


def timings(call: Callable[[], object], runs: int, warmup: int) -> List[float]:
    """Return ``runs`` wall times (ms) of ``call`` after ``warmup`` untimed calls."""
    for _ in range(warmup):
        call()
    times = []
    for _ in range(runs):
        start = time.perf_counter()
        call()
        times.append(1000.0 * (time.perf_counter() - start))
    return times


def run(args: argparse.Namespace) -> int:
    """Print one row per (size, operation): median and p95 ms per frame."""
    if args.runs < 1 or args.warmup < 0:
        sys.stderr.write('benchmark model: error: --runs must be at least 1 and --warmup at '
                         'least 0\n')
        return 2
    if args.threads:
        torch.set_num_threads(args.threads)
    try:
        model = PointingModel.load(args.weights, views=args.views, precision=args.precision,
                                   device=args.device, turns=args.turns)
        native = model.scene.image_size
        rows = []
        for size in (native, CAMERA_SIZE):
            pair = font_generator('test', SceneConfig(image_size=size)).pair(0, 0)
            feature = model.teach(pair.exemplar).feature
            for name, call in (('teach', lambda: model.teach(pair.exemplar)),
                               ('find', lambda: model.find(pair.search, feature))):
                times = timings(call, args.runs, args.warmup)
                rows.append('%-9s %-6s %9.2f %9.2f' % (
                    '%dx%d' % size, name, np.median(times), np.percentile(times, 95)))
    except (AssetError, WeightsError, ValueError) as error:
        sys.stderr.write('benchmark model: error: %s\n' % error)
        return 1
    print('vision model %s (width %g, D=%d, %d views, %s, %s) on %s, %s, %d runs'
          % (model.weights_sha256[:12], model.config.width, model.net.feature_dim,
             model.views, model.rule.describe_bank(), model.precision, describe(model.device),
             cpu_model(), args.runs))
    print('%-9s %-6s %9s %9s' % ('size', 'call', 'median ms', 'p95 ms'))
    print('\n'.join(rows))
    return 0
