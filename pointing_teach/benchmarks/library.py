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

"""``benchmark library``: what the object library costs a find, at a library of many objects."""

import argparse
import tempfile

import numpy as np

from pointing_teach.benchmarks.timing import print_table, time_runs
from pointing_teach.library import ObjectLibrary, weights_fingerprint

DESCRIPTION = 'the library part of a find: the most recent object or a named one, N objects'
# A shipped feature: two views of 512 network values, 64 colour bins, 3 x 21 x 21 pixels.
FEATURE_DIM = 2 * 512 + 64 + 3 * 21 * 21


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the library benchmark's options."""
    parser.add_argument('--objects', type=int, default=341, help='records in the library')
    parser.add_argument('--runs', type=int, default=50)


def fill(directory: str, objects: int) -> str:
    """Save ``objects`` records of the shipped feature length; return their weights' digest."""
    rng = np.random.default_rng(0)
    weights = weights_fingerprint(b'benchmark')
    library = ObjectLibrary(directory)
    for _ in range(objects):
        library.save(rng.normal(size=FEATURE_DIM).astype(np.float32), weights,
                     rng.integers(0, 256, (48, 48, 3), dtype=np.uint8), (24.0, 24.0))
    return weights


def run(args: argparse.Namespace) -> int:
    """Time the three ways a finder reads its target, print the table."""
    with tempfile.TemporaryDirectory() as directory:
        weights = fill(directory, args.objects)
        reader = ObjectLibrary(directory)
        timings = [
            # A finder's first find (or a new process): every record is read once.
            time_runs('most recent, fresh reader',
                      lambda: ObjectLibrary(directory).load_most_recent(weights, FEATURE_DIM),
                      args.runs),
            time_runs('most recent, the same reader',
                      lambda: reader.load_most_recent(weights, FEATURE_DIM), args.runs),
            time_runs('named object', lambda: reader.load('object-1', weights, FEATURE_DIM),
                      args.runs),
        ]
    print_table('object library, %d objects' % args.objects, timings)
    return 0
