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

"""``benchmark codec``: encode + decode of a camera frame through sensor_msgs/Image."""

import argparse

import numpy as np

from pointing_teach.benchmarks.timing import print_table, time_runs
from pointing_teach.nodes.image_codec import array_to_image, image_to_array

DESCRIPTION = 'sensor_msgs/Image encode + decode of a frame (target: < 1 ms for 640x480 bgr8)'


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the codec benchmark's options."""
    parser.add_argument('--width', type=int, default=640)
    parser.add_argument('--height', type=int, default=480)
    parser.add_argument('--encoding', default='bgr8')
    parser.add_argument('--runs', type=int, default=1000)


def run(args: argparse.Namespace) -> int:
    """Time encode, decode and both, print the table."""
    frame = np.random.default_rng(0).integers(
        0, 256, (args.height, args.width, 3), dtype=np.uint8)
    msg = array_to_image(frame, args.encoding)
    timings = [
        time_runs('encode', lambda: array_to_image(frame, args.encoding), args.runs),
        time_runs('decode', lambda: image_to_array(msg), args.runs),
        time_runs('encode + decode',
                  lambda: image_to_array(array_to_image(frame, args.encoding)), args.runs),
    ]
    print_table('image codec, %dx%d %s' % (args.width, args.height, args.encoding), timings)
    return 0
