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

"""``benchmark dobot``: the Magician driver against the emulator on a pty.

Two figures: the round trip of a GetPose request (median over ``--requests``) through pyserial
and the pty, and the duration of a full pick (JUMP to the target, suction, lift, JUMP to the
drop, release, return) with the emulator at real-time scale and the node's default speeds.
"""

import argparse
import subprocess
import sys
import time
from typing import Tuple

from pointing_teach.benchmarks.timing import print_table, Timing, time_runs
from pointing_teach.robot.emulator import MagicianEmulator
from pointing_teach.robot.magician import DobotError, Magician

DESCRIPTION = 'Dobot driver vs the emulator: GetPose round trip, full pick duration'
READY = (200.0, 0.0, 50.0, 0.0)  # the node's default home pose
TARGET = (240.0, -50.0)
PICK_Z = -40.0
DROP = (150.0, 150.0, -30.0, 0.0)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add this benchmark's options."""
    parser.add_argument('--requests', type=int, default=1000,
                        help='GetPose requests to time (default 1000)')
    parser.add_argument('--time-scale', type=float, default=1.0,
                        help='emulator time scale for the pick (1.0 = real time, the figure)')
    parser.add_argument('--in-process', action='store_true',
                        help='run the emulator as a thread of this process instead of as the '
                             'dobot_emulator executable (shares the GIL with the client)')
    parser.add_argument('--no-pick', action='store_true', help='only time GetPose')


class _Emulator:
    """The emulator as a separate process (like the cell) or a thread of this one."""

    def __init__(self, time_scale: float, in_process: bool) -> None:
        self.time_scale = time_scale
        self.in_process = in_process

    def __enter__(self) -> str:
        if self.in_process:
            self._emulator = MagicianEmulator(time_scale=self.time_scale)
            return self._emulator.start()
        self._process = subprocess.Popen(
            [sys.executable, '-m', 'pointing_teach.robot.emulator',
             '--time-scale', repr(self.time_scale)], stdout=subprocess.PIPE, text=True)
        port = self._process.stdout.readline().strip()
        if not port:
            raise DobotError('dobot_emulator did not print a port')
        return port

    def __exit__(self, *exc_info: object) -> None:
        if self.in_process:
            self._emulator.stop()
            return
        self._process.terminate()
        try:
            self._process.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self._process.kill()
            self._process.wait(timeout=10)


def _measure(args: argparse.Namespace) -> Tuple[Timing, float]:
    with _Emulator(args.time_scale, args.in_process) as port:
        arm = Magician(port, home_pose=READY)
        arm.connect()
        try:
            round_trip = time_runs('GetPose round trip (%d requests)' % args.requests,
                                   lambda: arm.client.request('GetPose'), args.requests,
                                   warmup=20)
            pick = float('nan')
            if not args.no_pick:
                arm.move_to(READY)
                started = time.perf_counter()
                arm.pick_and_place(TARGET, PICK_Z, DROP, ready=READY)
                pick = time.perf_counter() - started
        finally:
            arm.close()
    return round_trip, pick


def run(args: argparse.Namespace) -> int:
    """Run the benchmark and print its table; return the exit status."""
    if args.requests < 1 or args.time_scale <= 0.0:
        print('error: --requests must be >= 1 and --time-scale > 0', file=sys.stderr)
        return 2
    try:
        round_trip, pick = _measure(args)
    except (DobotError, OSError) as error:
        print('error: %s' % error, file=sys.stderr)
        return 1
    where = 'a thread of this process' if args.in_process else 'the dobot_emulator process'
    print_table('Dobot Magician driver, pyserial over a pty to %s' % where, [round_trip])
    if not args.no_pick:
        print('full pick at emulator time scale %g: %.2f s  (target (%.0f, %.0f, %.0f) mm, drop '
              '(%.0f, %.0f, %.0f) mm, return to (%.0f, %.0f, %.0f) mm, default node speeds)'
              % ((args.time_scale, pick) + TARGET + (PICK_Z,) + DROP[:3] + READY[:3]))
    return 0
