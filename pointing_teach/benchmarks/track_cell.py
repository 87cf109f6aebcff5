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

"""``benchmark track-cell``: the whole simulated cell tracking, as ``cell`` runs it.

It starts ``cell --no-console --world realistic`` (with ``--processes`` unless
``--one-process``), goes through the README flow over ROS (calibrate on the board, point,
teach, shuffle, find), turns ``finder.track`` on, and counts the ``object_pixel`` messages
while the object lies still for ``--seconds`` and while the arm picks it. Unlike ``track`` and
``track-ros``, the simulated camera renders its 30 fps on the same cores, and every node of
the cell runs beside the finder; the share of a core each process used while the object lay
still is printed too.
"""

import argparse
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
from typing import Callable, Dict, List, NamedTuple, Tuple

from pointing_teach import executables
from pointing_teach.benchmarks.timing import cpu_model, cpu_seconds
from pointing_teach.vision.model import PRECISIONS

DESCRIPTION = ("the simulated cell tracking at the camera's rate: object_pixel messages a "
               'second while the object lies still and while the arm picks it, and the CPU of '
               "each of the cell's processes (target: >= 30 Hz)")
READY_TIMEOUT_S = 180.0
CALL_TIMEOUT_S = 120.0
STOP_TIMEOUT_S = 60.0
POINTINGS = 3


class Figures(NamedTuple):
    """What the benchmark measured: rates in messages a second.

    ``*_hz`` count object_pixel, ``*_camera_hz`` the frames sim_cell rendered meanwhile: the
    finder cannot answer more often than frames come.
    """

    still_hz: float
    still_camera_hz: float
    picking_hz: float
    picking_camera_hz: float
    pick_s: float
    shares: Dict[str, float]  # process name: share of a core while the object lay still


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the options of the cell tracking benchmark."""
    parser.add_argument('--seconds', type=float, default=20.0,
                        help='how long to count while the object lies still (default 20)')
    parser.add_argument('--one-process', action='store_true',
                        help='run the cell in one process (cell without --processes)')
    parser.add_argument('--threads', type=int, default=0,
                        help="the finder's torch threads (its threads parameter; 0: torch's "
                             'choice)')
    parser.add_argument('--precision', choices=PRECISIONS, default='auto',
                        help="the finder's precision parameter (default: %(default)s)")


def _children(log_path: str, cell_pid: int) -> Dict[str, int]:
    """Return the cell's processes, {name: pid}, from the lines ``cell --processes`` prints."""
    with open(log_path) as log:
        started = {line.split()[2]: int(line.split('(pid ')[1].split(')')[0])
                   for line in log if line.startswith('cell: started ')}
    return started or {'cell': cell_pid}


def _shares(pids: Dict[str, int], seconds: float) -> Dict[str, float]:
    """Wait ``seconds``; return the share of a core each process used meanwhile."""
    before = {name: cpu_seconds(pid) for name, pid in pids.items()}
    started = time.monotonic()
    time.sleep(seconds)
    elapsed = time.monotonic() - started
    return {name: (cpu_seconds(pid) - before[name]) / elapsed for name, pid in pids.items()}


def _rate(answers_hz: float, frames_hz: float) -> str:
    """Return the tracking rate beside the camera's, and the share of frames answered."""
    return '%.1f object_pixel a second, of %.1f frames a second (%.1f %% answered)' % (
        answers_hz, frames_hz, 100.0 * answers_hz / frames_hz if frames_hz else 0.0)


def _flow(node, cell: subprocess.Popen, count: List[int], stamps: List[int],
          processes: Callable[[], Dict[str, int]], seconds: float) -> Figures:
    """Run the README flow to a find, then track and pick; return the figures.

    ``stamps`` grows with the stamp (ns) of every frame sim_cell renders; ``processes()``
    names the cell's processes once they all run.
    """
    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient

    from pointing_teach.nodes.trigger_client import call_trigger

    def fresh_frames(count: int = 2) -> None:
        """Wait for ``count`` frames rendered after now: by the second the nodes hold the first.

        sim_cell publishes each frame's camera_info (small) with the frame's stamp.
        """
        since = node.get_clock().now().nanoseconds
        deadline = time.monotonic() + READY_TIMEOUT_S
        while sum(stamp > since for stamp in stamps[-10:]) < count:
            if time.monotonic() > deadline:
                raise RuntimeError('sim_cell published no frame for %.0f s' % READY_TIMEOUT_S)
            time.sleep(0.01)

    def call(name: str, data=None) -> float:
        deadline = time.monotonic() + READY_TIMEOUT_S
        while True:  # right after start a node may not hold a frame yet, and says so
            if cell.poll() is not None:
                raise RuntimeError('the cell ended (status %s) before %s'
                                   % (cell.returncode, name))
            try:
                response, seconds_taken = call_trigger(node, name, data, CALL_TIMEOUT_S)
            except RuntimeError:
                if time.monotonic() > deadline:
                    raise
                continue
            if response.success:
                return seconds_taken
            if 'no image' not in response.message or time.monotonic() > deadline:
                raise RuntimeError('%s: %s' % (name, response.message))
            time.sleep(0.5)

    for name, data in (('sim/show_board', True), ('calibrate', None),
                       ('sim/show_board', False), ('sim/point_at', None)):
        call(name, data)
        fresh_frames()
    for pointing in range(POINTINGS):  # as the demo: a refused teach, the hand points again
        try:
            call('teach_object')
            break
        except RuntimeError:
            if pointing == POINTINGS - 1:
                raise
            call('sim/point_again')
            fresh_frames()
    for name in ('sim/shuffle', 'find_object'):
        call(name)
        fresh_frames()
    parameters = AsyncParameterClient(node, 'finder')
    if not parameters.wait_for_services(30.0):
        raise RuntimeError('the finder offers no parameter services')
    future = parameters.set_parameters([Parameter('track', value=True)])
    deadline = time.monotonic() + 30.0
    while not future.done() and time.monotonic() < deadline:
        time.sleep(0.01)
    if not future.done() or not future.result().results[0].successful:
        raise RuntimeError('could not set finder.track')

    def rates(since: Tuple[int, int], seconds: float) -> Tuple[float, float]:
        """Return object_pixel and frames a second over ``seconds`` since the counts given."""
        return (count[0] - since[0]) / seconds, (len(stamps) - since[1]) / seconds

    time.sleep(2.0)  # past the first frames of the track
    since, started = (count[0], len(stamps)), time.monotonic()
    shares = _shares(processes(), seconds)
    still = rates(since, time.monotonic() - started)
    since = (count[0], len(stamps))
    pick_s = call('pick')
    return Figures(*still, *rates(since, pick_s), pick_s, shares)


def run(args: argparse.Namespace) -> int:
    """Run the cell, measure, print the figures; 0 on success."""
    if args.seconds <= 0 or args.threads < 0:
        sys.stderr.write('benchmark track-cell: error: --seconds must be above 0 and --threads '
                         'at least 0\n')
        return 2
    import rclpy
    from geometry_msgs.msg import PointStamped
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.time import Time
    from sensor_msgs.msg import CameraInfo

    from pointing_teach.nodes.runtime import (configure_middleware, shutdown_executor,
                                              use_own_domain)

    configure_middleware()
    use_own_domain()
    command = executables.command('cell') + ['--no-console', '--world', 'realistic'] + (
        [] if args.one_process else ['--processes']) + [
        '--ros-args', '-p', 'finder:threads:=%d' % args.threads,
        '-p', 'finder:precision:=' + args.precision]
    with tempfile.TemporaryDirectory() as home:
        log_path = os.path.join(home, 'cell.log')
        with open(log_path, 'w') as log:
            cell = subprocess.Popen(command, env=dict(os.environ, ROS_HOME=home),
                                    stdout=log, stderr=subprocess.STDOUT)
        context = rclpy.Context()
        rclpy.init(context=context)
        node = rclpy.create_node('benchmark_track_cell', context=context)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        spinner = threading.Thread(target=executor.spin, daemon=True)
        spinner.start()
        count = [0]

        def counted(_: PointStamped) -> None:
            count[0] += 1
        node.create_subscription(PointStamped, 'object_pixel', counted, 50)
        stamps: List[int] = []
        node.create_subscription(CameraInfo, 'camera_info', lambda msg: stamps.append(
            Time.from_msg(msg.header.stamp).nanoseconds), 10)
        try:
            figures = _flow(node, cell, count, stamps, lambda: _children(log_path, cell.pid),
                            args.seconds)
        except RuntimeError as error:
            with open(log_path, errors='replace') as log:
                said = log.read()[-1500:]
            print('benchmark track-cell: %s (the cell said: %s)' % (error, said),
                  file=sys.stderr)
            return 1
        finally:
            shutdown_executor(executor, spinner)
            node.destroy_node()
            context.try_shutdown()
            cell.send_signal(signal.SIGINT)
            try:
                cell.wait(timeout=STOP_TIMEOUT_S)
            except subprocess.TimeoutExpired:
                cell.kill()
                cell.wait()
    print('cell %s, realistic world, finder threads %s, precision %s, %s, %d cores'
          % ('in one process' if args.one_process else 'one process a node',
             args.threads or "torch's choice", args.precision, cpu_model(),
             os.cpu_count() or 0))
    print('object still, %.0f s: %s' % (
        args.seconds, _rate(figures.still_hz, figures.still_camera_hz)))
    print('while the arm picks it, %.1f s: %s' % (figures.pick_s, _rate(
        figures.picking_hz, figures.picking_camera_hz)))
    print('share of a core while still: ' + ', '.join(
        '%s %.0f %%' % (name, 100 * share) for name, share in figures.shares.items()))
    return 0
