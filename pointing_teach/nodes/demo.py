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

"""The ``demo`` executable: the simulated cell, scripted through the README flow, verified.

It starts the cell in this process, calibrates once on the simulated chessboard, then runs rounds
of: a hand points at an object, ``teach_object`` (refused, the hand points again, up to
``--repoint`` times), the table is shuffled, ``find_object``, ``pick``; and checks in the simulated
world that the object on the cup is the one taught. Every call goes over ROS services exactly as a
user's would. It prints a row per round and a summary, saves the teach/find overlays of every round
as PNGs, and exits non-zero when fewer rounds than ``--min-success`` (a share, 90 % by default)
picked the taught object. The world is the realistic one unless ``--world ideal`` is given.
"""

import argparse
import collections
import dataclasses
import math
import os
import sys
import threading
import time
from typing import Callable, Deque, Dict, List, Optional, Sequence, Tuple

import cv2
from geometry_msgs.msg import PointStamped
import numpy as np
import rclpy
from rclpy.exceptions import ParameterException
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from rclpy.time import Time
from sensor_msgs.msg import CameraInfo, Image
from std_srvs.srv import Trigger
import yaml

from pointing_teach import executables, json_report
from pointing_teach.nodes.cell import (build_cell, DEFAULT_WORLD, parameter_arguments,
                                       SIM_NODES, sim_state_overrides, world_parameters, WORLDS)
from pointing_teach.nodes.finder_node import USAGE as FINDER_USAGE
from pointing_teach.nodes.image_codec import image_to_array
from pointing_teach.nodes.runtime import (configure_middleware, InlineMultiThreadedExecutor,
                                          interrupt_nodes, short_gil_switch_interval,
                                          shutdown_executor, spin_until_shutdown, StallWatchdog,
                                          StartupError, use_own_domain)
from pointing_teach.nodes.trigger_client import (call_trigger, READY_TIMEOUT_S, ShutDown,
                                                 shutdown_raises_shut_down)
from pointing_teach.process_group import describe_status, GroupError, ProcessGroup
from pointing_teach.still_frames import DEFAULT_STILL_FRAMES

SERVICE_TIMEOUT_S = 120.0
# What a node started in a process of its own must offer before the demo goes on.
SERVICES_APART = {'finder': 'find_object'}
# The demo's cell: the simulated one, without the console.
CELL_NODES = tuple(name for name in SIM_NODES if name != 'console')


@dataclasses.dataclass
class Round:
    """What one round measured; errors against the simulated world's ground truth."""

    index: int
    target: str
    taught: bool = False
    found: bool = False
    picked_right: bool = False
    teach_pixel_error: float = math.nan
    find_pixel_error: float = math.nan
    position_error_mm: float = math.nan
    picked: Optional[str] = None
    teach_s: float = math.nan
    find_s: float = math.nan
    pick_s: float = math.nan
    yaw_change_deg: float = math.nan
    light: Optional[Dict[str, object]] = None
    track_hz: float = math.nan
    camera_hz: float = math.nan  # frames sim_cell published a second during the tracked pick
    pointings: int = 1  # the hand pointed this often: again after each refused teach
    note: str = ''


class Latest:
    """The newest message of a topic, with a way to wait for the next one."""

    def __init__(self, node, kind, topic: str):
        self._condition = threading.Condition()
        self.msg = None
        self.count = 0
        node.create_subscription(kind, topic, self._store, 10)

    def _store(self, msg) -> None:
        with self._condition:
            self.msg, self.count = msg, self.count + 1
            self._condition.notify_all()

    def after(self, count: int, timeout: float) -> Optional[object]:
        """Return the first message after the ``count``-th one, or None after ``timeout`` s."""
        with self._condition:
            self._condition.wait_for(lambda: self.count > count, timeout)
            return self.msg if self.count > count else None


class Demo:
    """The cell plus a client node driving it."""

    def __init__(self, output: str, seed: int, time_scale: float,
                 weights: Optional[str] = None, world: str = DEFAULT_WORLD, track: bool = False,
                 parameters: Sequence[Tuple[str, Parameter]] = (), repoint: int = 1):
        """``parameters`` are (node name, parameter) pairs set last, over the world's.

        A refused teach has the hand point again, up to ``repoint`` times a round.

        Raises StartupError for a parameter its node does not have.
        """
        self.output = output
        self.track = track
        self.repoint = repoint
        overrides = sim_state_overrides(os.path.join(output, 'state'))
        overrides['sim_cell'] = [
            Parameter('seed', value=seed),
            Parameter('emulator_time_scale', value=time_scale),
            Parameter('emulator_link', value=os.path.join(output, 'state', 'sim_magician'))]
        model = [Parameter('weights', value=weights)] if weights else []
        for name in ('localizer', 'finder'):
            overrides[name] = overrides[name] + model
        for name, node_parameters in world_parameters(world).items():
            overrides[name] = overrides[name] + node_parameters
        for name, parameter in parameters:
            overrides[name] = overrides.get(name, []) + [parameter]
        # While tracking, the finder runs in a process of its own: in this one, beside the other
        # nodes, the Python executor's hold on the GIL keeps the track to 11-22 Hz.
        apart = ('finder',) if track else ()
        unknown = [(name, parameter.name) for name, parameter in parameters
                   if name in apart and parameter.name not in FINDER_USAGE.parameters]
        try:
            self.nodes = [] if unknown else build_cell(overrides=overrides, without=apart)
        except ParameterException as error:
            raise StartupError('--param: %s' % error) from None
        by_name = {node.get_name(): node for node in self.nodes}
        unknown += [(name, parameter.name) for name, parameter in parameters
                    if name in by_name and not by_name[name].has_parameter(parameter.name)]
        if unknown:
            for node in reversed(self.nodes):
                node.destroy_node()
            raise StartupError('--param: %s has no parameter %r (%s --help lists them)'
                               % (unknown[0][0], unknown[0][1], unknown[0][0]))
        self.sim = self.nodes[0]
        # The nodes in this process that work on "the latest image".
        self.viewers = [by_name[name] for name in ('localizer', 'finder', 'calibration')
                        if name in by_name]
        self._frames_apart = max([_still_frames(overrides[name]) for name in apart], default=0)
        self.client = rclpy.create_node('demo')
        self.executor = InlineMultiThreadedExecutor(num_threads=8)
        for node in self.nodes + [self.client]:
            self.executor.add_node(node)
        self.topics = {topic: Latest(self.client, kind, topic) for topic, kind in (
            ('taught_object', PointStamped), ('object_pixel', PointStamped),
            ('object_position', PointStamped), ('localizer/attention', Image),
            ('finder/attention', Image))}
        # sim_cell sends each frame's camera_info, with its stamp, to the processes apart too.
        self._frame_stamps: Deque[Time] = collections.deque(maxlen=10)
        self._frames = 0
        self.client.create_subscription(CameraInfo, 'camera_info', self._count_frame, 10)
        self._finder_parameters = AsyncParameterClient(self.client, 'finder')
        self._spinner = threading.Thread(target=spin_until_shutdown, args=(self.executor,),
                                         daemon=True)
        self._spinner.start()
        self.apart = ProcessGroup(report=lambda line: print('demo: ' + line, flush=True))
        try:
            for name in apart:
                self._start_apart(name, overrides[name])
        except (GroupError, ShutDown):
            self.close()
            raise

    def _count_frame(self, msg: CameraInfo) -> None:
        self._frame_stamps.append(Time.from_msg(msg.header.stamp))
        self._frames += 1

    def _start_apart(self, name: str, parameters: List[Parameter]) -> None:
        """Start node ``name`` as a process of its own; return once its services answer."""
        self.apart.start(name, executables.command(name) + ['--ros-args']
                         + parameter_arguments({name: parameters}))
        client = self.client.create_client(Trigger, SERVICES_APART[name])
        try:
            self.apart.wait_for(lambda: client.service_is_ready() or not rclpy.ok(),
                                SERVICE_TIMEOUT_S, 'the %s process to offer %s'
                                % (name, SERVICES_APART[name]))
        finally:
            self.client.destroy_client(client)
        if not rclpy.ok():
            raise ShutDown('starting the %s process' % name)

    def close(self) -> None:
        """Stop spinning and destroy every node (the emulator goes with sim_cell)."""
        interrupt_nodes(self.nodes)
        shutdown_executor(self.executor, self._spinner)
        for node in [self.client] + list(reversed(self.nodes)):
            node.destroy_node()
        self.apart.stop()

    def call(self, name: str, data: Optional[bool] = None) -> Tuple[object, float]:
        """Call a Trigger (or, with ``data``, SetBool) service; return (response, seconds).

        Raises RuntimeError, naming it, when a node's own process has ended.
        """
        ended = self.apart.ended()
        if ended is not None:
            raise RuntimeError('the %s process ended (%s); its output is above' % (
                ended.name, describe_status(ended.process.returncode)))
        return call_trigger(self.client, name, data, SERVICE_TIMEOUT_S)

    def fresh_frame(self) -> None:
        """Wait until every node that uses the latest image holds frames rendered after now.

        As many as it looks at (``still_frames``): the person holds still that long. sim_cell
        stamps a frame when it reads the world, so a later stamp shows every change made before
        this call. A node in a process of its own is sent each frame as this one is: by the
        (N + 1)-th frame here it holds the N-th.
        """
        since = self.sim.get_clock().now()
        deadline = time.monotonic() + 10.0
        while time.monotonic() < deadline:
            if all(node.latest.frames_since(since) >= getattr(node, 'still_frames', 1)
                   for node in self.viewers) and (not self.apart.children or sum(
                        stamp >= since for stamp in list(self._frame_stamps))
                        > self._frames_apart):
                return
            if not self.client.context.ok():
                raise ShutDown('waiting for a new frame')
            time.sleep(0.01)
        raise RuntimeError('the simulated camera stopped publishing')

    def save_overlay(self, topic: str, count: int, name: str) -> None:
        """Write the first overlay published on ``topic`` after ``count`` as a PNG."""
        msg = self.topics[topic].after(count, 5.0)
        if msg is not None:
            cv2.imwrite(os.path.join(self.output, name),
                        cv2.cvtColor(image_to_array(msg), cv2.COLOR_RGB2BGR))

    def set_tracking(self, on: bool) -> None:
        """Set the finder's ``track`` parameter over ROS, as a user's ``ros2 param set``."""
        if not self._finder_parameters.wait_for_services(READY_TIMEOUT_S):
            raise RuntimeError('the finder offers no parameter services')
        done = threading.Event()
        future = self._finder_parameters.set_parameters([Parameter('track', value=on)])
        future.add_done_callback(lambda _: done.set())
        if not done.wait(SERVICE_TIMEOUT_S) or not future.result().results[0].successful:
            raise RuntimeError('could not set finder.track to %s' % on)

    def calibrate(self) -> str:
        """Lay the board down, calibrate, take it away; return the calibration message."""
        self.call('sim/show_board', True)
        self.fresh_frame()
        response, _ = self.call('calibrate')
        self.call('sim/show_board', False)
        if not response.success:
            raise RuntimeError(response.message)
        return response.message

    def run_round(self, index: int) -> Round:
        """Point, teach, shuffle, find, pick, verify."""
        world = self.sim.world
        if index > 1:
            self.call('sim/shuffle')  # the person puts the last object back among new ones
        response, _ = self.call('sim/point_at')
        if not response.success:
            return Round(index, '?', note=response.message)
        result = Round(index, world.target)
        taught_yaw = _yaw_deg(world, result.target)
        while True:
            self.fresh_frame()
            counts = {topic: latest.count for topic, latest in self.topics.items()}
            response, result.teach_s = self.call('teach_object')
            if not response.success:  # what the localizer saw when it refused
                self.save_overlay('localizer/attention', counts['localizer/attention'],
                                  'round%02d_teach_refused%d.png' % (index, result.pointings))
            if response.success or result.pointings > self.repoint:
                break
            # The person does what the refusal asks: points at the same object again.
            again, _ = self.call('sim/point_again')
            if not again.success:
                response.message += '; the hand cannot point again: ' + again.message
                break
            result.pointings += 1
            result.note = 'pointed again after: ' + response.message
        result.taught = response.success
        taught = self.topics['taught_object'].after(counts['taught_object'], 5.0)
        if not result.taught or taught is None:
            result.note = response.message
            return result
        result.teach_pixel_error = _distance((taught.point.x, taught.point.y),
                                             world.true_pixel(result.target))
        self.save_overlay('localizer/attention', counts['localizer/attention'],
                          'round%02d_teach.png' % index)

        self.call('sim/shuffle')
        # The turn and the light the finder faces, against the teach scene's.
        result.yaw_change_deg = _turn_deg(_yaw_deg(world, result.target) - taught_yaw)
        result.light = world.truth()['light']
        self.fresh_frame()
        counts = {topic: latest.count for topic, latest in self.topics.items()}
        response, result.find_s = self.call('find_object')
        self.save_overlay('finder/attention', counts['finder/attention'],
                          'round%02d_find.png' % index)
        found = self.topics['object_pixel'].after(counts['object_pixel'], 5.0)
        result.found = response.success and found is not None
        if not result.found:
            result.note = response.message
            return result
        result.find_pixel_error = _distance((found.point.x, found.point.y),
                                            world.true_pixel(result.target))
        if self.topics['object_position'].after(counts['object_position'], 5.0) is None:
            result.note = 'no object_position: is the cell calibrated?'
            return result

        truth_xy = world.position_mm(result.target)
        if self.track:
            # The finder follows the object while the arm goes for it, once per frame.
            self.set_tracking(True)
            tracked, frames = self.topics['object_pixel'].count, self._frames
        before = world.last_grasp
        response, result.pick_s = self.call('pick')
        if self.track:
            result.track_hz = (self.topics['object_pixel'].count - tracked) / result.pick_s
            # The finder answers at most the camera's rate, which this process's load can lower.
            result.camera_hz = (self._frames - frames) / result.pick_s
            self.set_tracking(False)
        # A pick the arm refused leaves the last round's grasp: it is not this round's.
        grasp = world.last_grasp
        if grasp is not None and grasp is not before:
            result.picked = grasp.attached
            result.position_error_mm = _distance(grasp.tool_pose[:2], truth_xy)
        result.picked_right = response.success and result.picked == result.target
        if not result.picked_right:
            result.note = response.message if not response.success else (
                'picked %s instead' % short_name(result.picked or 'nothing'))
        return result


def _still_frames(parameters: List[Parameter]) -> int:
    """Return the ``still_frames`` a node started with ``parameters`` looks at."""
    return next((int(parameter.value) for parameter in parameters
                 if parameter.name == 'still_frames'), DEFAULT_STILL_FRAMES)


def short_name(name: str) -> str:
    """Return an emoji's name without its code points ('U+1F34E red apple' -> 'red apple')."""
    return ' '.join(word for word in name.split() if not word.startswith('U+')) or name


def _yaw_deg(world, name: str) -> float:
    return next(o.yaw_deg for o in world.objects() if o.name == name)


def _turn_deg(degrees: float) -> float:
    """Return a turn in (-180, 180] degrees."""
    return 180.0 - (180.0 - degrees) % 360.0


def _distance(a, b) -> float:
    return float(math.hypot(a[0] - b[0], a[1] - b[1]))


def _stats(values: List[float]) -> Dict[str, float]:
    finite = [v for v in values if not math.isnan(v)]
    if not finite:
        return {'median': math.nan, 'p95': math.nan, 'max': math.nan}
    return {'median': float(np.median(finite)), 'p95': float(np.percentile(finite, 95)),
            'max': float(np.max(finite))}


ROW = '%5s  %-34s  %6s %6s %6s  %8s %8s %8s  %7s %7s %7s  %5s %5s %5s %6s'


def _print_row(r: Round) -> None:
    def fmt(value: float, digits: int = 1) -> str:
        return '-' if math.isnan(value) else '%.*f' % (digits, value)

    print(ROW % (r.index, short_name(r.target)[:34], 'yes' if r.taught else 'no',
                 'yes' if r.found else 'no', 'yes' if r.picked_right else 'NO',
                 fmt(r.teach_pixel_error), fmt(r.find_pixel_error), fmt(r.position_error_mm),
                 fmt(r.teach_s, 2), fmt(r.find_s, 2), fmt(r.pick_s, 1),
                 fmt(r.yaw_change_deg, 0), fmt(r.light['exposure'] if r.light else math.nan, 2),
                 fmt(r.track_hz, 0), fmt(r.camera_hz, 0))
          + ('  ' + r.note if r.note else ''), flush=True)


def summarize(rounds: List[Round], calibration: str) -> Dict[str, object]:
    """Return the demo's summary figures."""
    def column(name: str) -> List[float]:
        return [getattr(r, name) for r in rounds]

    return {
        'rounds': len(rounds),
        'picked_right': sum(r.picked_right for r in rounds),
        'picked_right_first_pointing': sum(r.picked_right and r.pointings == 1 for r in rounds),
        'pointed_again': sum(r.pointings > 1 for r in rounds),
        # A round the finder answers "not here" ends before the pick, so nothing is picked.
        'not_found': sum(r.taught and not r.found for r in rounds),
        'picked_wrong': sum(r.picked is not None and not r.picked_right for r in rounds),
        'success_rate': sum(r.picked_right for r in rounds) / max(1, len(rounds)),
        'calibration': calibration,
        'teach_pixel_error': _stats(column('teach_pixel_error')),
        'find_pixel_error': _stats(column('find_pixel_error')),
        # How well the arm picks what it was sent for; a wrong pick counts in picked_wrong.
        'position_error_mm': _stats([r.position_error_mm for r in rounds if r.picked_right]),
        'latency_s': {name: _stats(column(name + '_s')) for name in ('teach', 'find', 'pick')},
        'track_hz': _stats(column('track_hz')),
        'camera_hz': _stats(column('camera_hz')),
    }


def succeeded(summary: Dict[str, object], min_success: float) -> bool:
    """Whether at least ``min_success`` (a share of the rounds) picked the taught object."""
    return summary['picked_right'] >= math.ceil(min_success * summary['rounds'] - 1e-9)


def parse_parameter(text: str) -> Tuple[str, Parameter]:
    """Return (node, parameter) of ``NODE:NAME:=VALUE``, the value read as YAML, as ros2 -p does.

    Raises argparse.ArgumentTypeError naming what is wrong.
    """
    node, _, rest = text.partition(':')
    name, assign, value = rest.partition(':=')
    if not (node and name and assign):
        raise argparse.ArgumentTypeError('%r is not NODE:NAME:=VALUE (for example '
                                         'localizer:max_attention_elsewhere:=0.45)' % text)
    if node not in CELL_NODES:
        raise argparse.ArgumentTypeError('%r: the cell has no node %r (it has %s)'
                                         % (text, node, ', '.join(CELL_NODES)))
    try:
        return node, Parameter(name, value=yaml.safe_load(value))
    except (yaml.YAMLError, TypeError) as error:
        raise argparse.ArgumentTypeError('%r: the value is not a parameter value (%s)'
                                         % (text, str(error).splitlines()[0]))


def run(args: argparse.Namespace, progress: Callable[[str], None] = print) -> Dict[str, object]:
    """Run the demo; return the report (the rounds and the summary)."""
    os.makedirs(args.output, exist_ok=True)
    rclpy.init(args=[])
    demo = None
    try:
        # Beyond the service calls, a round reads topics and sets parameters over rcl too.
        with shutdown_raises_shut_down(rclpy.get_default_context(), 'running the demo'):
            demo = Demo(args.output, args.seed, args.time_scale, args.weights, args.world,
                        args.track, args.param, args.repoint)
            calibration = demo.calibrate()
            progress(calibration)
            print(ROW % ('round', 'object', 'taught', 'found', 'picked', 'teach px', 'find px',
                         'pick mm', 'teach s', 'find s', 'pick s', 'turn', 'light', 'track',
                         'camera'))
            rounds = []
            for index in range(1, args.rounds + 1):
                rounds.append(demo.run_round(index))
                _print_row(rounds[-1])
    finally:
        if demo is not None:
            demo.close()
        rclpy.try_shutdown()
    return {'summary': dict(summarize(rounds, calibration), world=args.world),
            'rounds': [dataclasses.asdict(r) for r in rounds]}


def main(argv: Optional[List[str]] = None) -> int:
    """Parse the options, run the demo, print the summary; 0 if enough rounds succeeded."""
    parser = argparse.ArgumentParser(prog='demo', description=__doc__.splitlines()[0])
    parser.add_argument('--rounds', type=int, default=10, help='rounds to run (default 10)')
    parser.add_argument('--json', help='write the rounds and the summary to this file')
    parser.add_argument('--output', default='demo_output',
                        help='folder for the overlays and the cell state (default demo_output)')
    parser.add_argument('--weights', help='model weights file (default: the shipped weights)')
    parser.add_argument('--seed', type=int, default=0, help='seed of the simulated world')
    parser.add_argument('--world', choices=sorted(WORLDS), default=DEFAULT_WORLD,
                        help="the simulated world (sim_cell's world parameter, default %s)"
                             % DEFAULT_WORLD)
    parser.add_argument('--track', action='store_true',
                        help='turn finder.track on while the arm picks; report its rate and '
                             "the camera's in Hz")
    parser.add_argument('--param', type=parse_parameter, action='append', default=[],
                        metavar='NODE:NAME:=VALUE',
                        help="set a node's parameter, over the world's (repeatable), as ros2 "
                             "run's -p: e.g. localizer:max_attention_elsewhere:=0.45")
    parser.add_argument('--repoint', type=int, default=1,
                        help='when a teach is refused, have the hand point again (at the same '
                             'object, placed anew) up to this often a round, as a person told '
                             'to would (default 1; 0: never)')
    parser.add_argument('--min-success', type=float, default=0.9,
                        help='exit non-zero when fewer than this share of the rounds picked '
                             'the taught object (default 0.9; 1: every round must)')
    parser.add_argument('--time-scale', type=float, default=1.0,
                        help='emulated arm motion time factor (1.0 real time, 0.1 faster)')
    args = parser.parse_args(argv)
    if args.rounds < 1 or args.time_scale <= 0 or args.repoint < 0:
        parser.error('--rounds must be >= 1, --time-scale > 0 and --repoint >= 0')
    if not 0.0 <= args.min_success <= 1.0:
        parser.error('--min-success is a share of the rounds, 0-1, not %g' % args.min_success)
    if args.json:
        try:
            json_report.prepare(args.json)
        except json_report.ReportPathError as error:
            parser.error(str(error))
    configure_middleware()
    use_own_domain()
    print('demo on ROS_DOMAIN_ID=%s, discovery %s; overlays in %s/' % (
        os.environ['ROS_DOMAIN_ID'], os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'], args.output))
    try:
        # Its nodes spin in this process, as run_nodes' do.
        with StallWatchdog(), short_gil_switch_interval():
            report = run(args)
    except ShutDown as error:
        print('demo: %s' % error, file=sys.stderr)
        return 130
    except (StartupError, RuntimeError) as error:
        print('error: %s' % error, file=sys.stderr)
        return 1
    summary = report['summary']
    print('picked the taught object in %d of %d rounds (%.0f%%; %d on the first pointing, the '
          'hand pointed again in %d), a wrong one in %d, "not here" in %d; position error of '
          'those picks median %.1f mm, max %.1f mm; teach %.2f s, find %.2f s median over ROS' % (
              summary['picked_right'], summary['rounds'], 100 * summary['success_rate'],
              summary['picked_right_first_pointing'], summary['pointed_again'],
              summary['picked_wrong'], summary['not_found'],
              summary['position_error_mm']['median'], summary['position_error_mm']['max'],
              summary['latency_s']['teach']['median'], summary['latency_s']['find']['median']))
    if args.json and not json_report.save(args.json, report, 'demo'):
        return 1
    if succeeded(summary, args.min_success):
        return 0
    print('demo: fewer than %.0f%% of the rounds picked the taught object (--min-success); '
          "each round's overlays are in %s/" % (100 * args.min_success, args.output),
          file=sys.stderr)
    return 1
