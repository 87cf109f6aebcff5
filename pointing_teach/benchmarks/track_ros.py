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

"""``benchmark track-ros``: the ``finder`` node tracking, as its own process, over ROS.

``benchmark track`` times the tracker alone; this times what a user of ``ros2 run finder``
gets. The sequence of ``benchmark track`` (one object moving among still ones, seen by the
tilted wide-lens camera) is taught in this process and stored in a temporary library with the
camera's calibration; a ``finder`` process reads both. This process plays the camera: it shows
the first frame until ``find_object`` finds the object, sets ``track`` on (so the track starts
from that answer, as in the README's flow), then publishes the frames at ``--fps`` in real
time, each stamped with its time in the sequence. Printed: the rate of ``object_pixel``
answers over the sequence, the latency from a frame's publication to its answer (median, p95),
and the frames lost: not answered (the finder was busy and took a newer one) is a drop, an
answer farther than ``--max-error-px`` from the truth or a "lost" on the track is a loss.
"""

import argparse
import math
import os
import subprocess
import sys
import tempfile
import threading
import time
from typing import Dict, List, Tuple

import numpy as np

from pointing_teach import executables
from pointing_teach.benchmarks.services import stop_nodes
from pointing_teach.benchmarks.timing import cpu_model
from pointing_teach.benchmarks.track import add_sequence_arguments, CAMERAS, \
    camera_calibration, MovingScene, sequence_problem
from pointing_teach.vision.assets import AssetError
from pointing_teach.vision.model import PRECISIONS
from pointing_teach.vision.weights_io import WeightsError

DESCRIPTION = ('time the finder node tracking a moving object over ROS, as its own process: '
               'answers per second, latency median and p95 (ms), frames lost')
OBJECT_ID = 'tracked'
READY_TIMEOUT_S = 120.0
SETTLE_S = 1.0
START_S = 1000.0  # the sequence's first stamp
OBJECT_SIZE_MM = 16.25  # the objects' size and the finder's object_size_mm, as benchmark track


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the options of the ROS tracking benchmark."""
    parser.add_argument('--weights', help='weights file (default: the shipped weights)')
    parser.add_argument('--precision', choices=PRECISIONS, default='auto',
                        help="the finder's precision parameter (default: %(default)s)")
    parser.add_argument('--threads', type=int, default=0,
                        help="the finder's threads parameter: torch threads, 0 for torch's "
                             'choice (default: %(default)s)')
    add_sequence_arguments(parser, frames=300)


def _start_finder(args: argparse.Namespace, scratch: str,
                  object_size_mm: float) -> subprocess.Popen:
    parameters = ['-p', 'library_dir:=' + os.path.join(scratch, 'objects'),
                  '-p', 'calibration_file:=' + os.path.join(scratch, 'calibration.yaml'),
                  '-p', 'object:=' + OBJECT_ID, '-p', 'object_size_mm:=%g' % object_size_mm,
                  '-p', 'precision:=' + args.precision, '-p', 'threads:=%d' % args.threads,
                  '-p', 'turns:=%d' % args.turns]
    if args.weights:
        parameters += ['-p', 'weights:=' + os.path.abspath(args.weights)]
    log = open(os.path.join(scratch, 'finder.log'), 'wb')
    return subprocess.Popen(executables.command('finder') + ['--ros-args'] + parameters,
                            stdout=log, stderr=subprocess.STDOUT)


class _Camera:
    """The camera stand-in and the finder's client, spun on a thread of its own."""

    def __init__(self) -> None:
        import rclpy
        from geometry_msgs.msg import PointStamped
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.parameter_client import AsyncParameterClient
        from rclpy.qos import DurabilityPolicy, QoSProfile
        from sensor_msgs.msg import Image
        from std_msgs.msg import String
        from std_srvs.srv import Trigger

        from pointing_teach.nodes.runtime import spin_until_shutdown

        self.node = rclpy.create_node('benchmark_track_ros')
        self._camera = self.node.create_publisher(Image, 'image_raw', 1)
        self.answers: Dict[Tuple[int, int], Tuple[float, float, float]] = {}
        self.states: List[str] = []
        self.node.create_subscription(PointStamped, 'object_pixel', self._on_pixel, 100)
        self.node.create_subscription(String, 'finder/track_state',
                                      lambda msg: self.states.append(msg.data),
                                      QoSProfile(depth=10,
                                                 durability=DurabilityPolicy.TRANSIENT_LOCAL))
        self.find = self.node.create_client(Trigger, 'find_object')
        self.parameters = AsyncParameterClient(self.node, 'finder')
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)
        self._spinner = threading.Thread(target=spin_until_shutdown, args=(self.executor,),
                                         daemon=True)
        self._spinner.start()

    def _on_pixel(self, msg) -> None:
        stamp = (msg.header.stamp.sec, msg.header.stamp.nanosec)
        self.answers[stamp] = (time.perf_counter(), msg.point.x, msg.point.y)

    def publish(self, rgb: np.ndarray, stamp_s: float) -> Tuple[int, int]:
        """Publish ``rgb`` stamped ``stamp_s``; return the stamp as (sec, nanosec)."""
        from rclpy.time import Time

        from pointing_teach.nodes.image_codec import array_to_image

        msg = array_to_image(rgb, 'rgb8')
        msg.header.frame_id = 'camera_optical'
        msg.header.stamp = Time(seconds=stamp_s).to_msg()
        self._camera.publish(msg)
        return msg.header.stamp.sec, msg.header.stamp.nanosec

    def find_object(self, rgb: np.ndarray, finder: subprocess.Popen, period_s: float) -> str:
        """Show ``rgb`` until find_object answers; return its message (RuntimeError if not)."""
        from std_srvs.srv import Trigger

        deadline = time.monotonic() + READY_TIMEOUT_S
        while time.monotonic() < deadline:
            if finder.poll() is not None:
                raise RuntimeError('the finder exited (%d) before it answered' % finder.poll())
            self.publish(rgb, START_S)
            if self.find.service_is_ready():
                future = self.find.call_async(Trigger.Request())
                while not future.done() and time.monotonic() < deadline:
                    self.publish(rgb, START_S)
                    time.sleep(period_s)
                response = future.result()
                if response is not None and response.success:
                    return response.message
                if response is not None and 'no image received' not in response.message:
                    raise RuntimeError('find_object failed: ' + response.message)
            time.sleep(period_s)
        raise RuntimeError('find_object did not answer in %.0f s' % READY_TIMEOUT_S)

    def set_track(self, on: bool) -> None:
        """Set the finder's ``track``; RuntimeError if it is refused or not set in time."""
        from rclpy.parameter import Parameter

        future = self.parameters.set_parameters([Parameter('track', value=on)])
        deadline = time.monotonic() + 10.0
        while not future.done() and time.monotonic() < deadline:
            time.sleep(0.01)
        if not future.done() or not future.result().results[0].successful:
            raise RuntimeError('could not set finder.track to %s' % on)

    def close(self) -> None:
        """Stop the executor and destroy the node."""
        from pointing_teach.nodes.runtime import shutdown_executor

        shutdown_executor(self.executor, self._spinner)
        self.node.destroy_node()


def _sequence(args: argparse.Namespace, scene: MovingScene, frames: List[np.ndarray],
              scratch: str) -> Tuple[Dict, List[Tuple[int, int]], List[float], List[str], str]:
    """Run the finder on the sequence; return answers, stamps, publish times, states, find."""
    import rclpy

    from pointing_teach.nodes.runtime import configure_middleware, use_own_domain

    configure_middleware()
    use_own_domain()
    finder = _start_finder(args, scratch, OBJECT_SIZE_MM)
    rclpy.init()
    camera = None
    try:
        camera = _Camera()
        period = 1.0 / args.fps
        found = camera.find_object(frames[0], finder, period)
        camera.set_track(True)
        stamps, published = [], []
        start = time.perf_counter()
        for index, frame in enumerate(frames):
            arrival = start + index * period
            now = time.perf_counter()
            if now < arrival:
                time.sleep(arrival - now)
            published.append(time.perf_counter())
            stamps.append(camera.publish(frame, START_S + index * period))
        time.sleep(SETTLE_S)
        camera.set_track(False)
        return dict(camera.answers), stamps, published, list(camera.states), found
    finally:
        if camera is not None:
            camera.close()
        rclpy.try_shutdown()
        stop_nodes([finder])


def run(args: argparse.Namespace) -> int:
    """Print the finder node's answer rate, latency and losses over a 30 fps sequence."""
    from pointing_teach.library import ObjectLibrary
    from pointing_teach.overlays import crop_around
    from pointing_teach.relight import frame_light
    from pointing_teach.vision.inference import PointingModel

    problem = sequence_problem(args) or ('--threads must be at least 0'
                                         if args.threads < 0 else '')
    if problem:
        sys.stderr.write('benchmark track-ros: error: %s\n' % problem)
        return 2
    try:
        model = PointingModel.load(args.weights, precision=args.precision,
                                   turns=args.turns or None)
        camera, lens = CAMERAS['tilted']
        scene = MovingScene(camera_calibration(camera, lens), OBJECT_SIZE_MM, seed=args.seed,
                            fps=args.fps, speed_mm_s=args.speed_mm_s, scene=model.scene)
        teach_frame = scene.frame(0, hand=True)
        seen = scene.view.warp(teach_frame)
        taught = model.teach(seen)
        frames = [scene.frame(index) for index in range(args.frames)]
    except (AssetError, WeightsError, ValueError) as error:
        sys.stderr.write('benchmark track-ros: error: %s\n' % error)
        return 1
    with tempfile.TemporaryDirectory(prefix='benchmark-track-ros-') as scratch:
        scene.calibration.save(os.path.join(scratch, 'calibration.yaml'))
        pixel = scene.view.view_to_image([taught.pixel])[0]
        ObjectLibrary(os.path.join(scratch, 'objects')).save(
            taught.feature, model.weights_sha256, crop_around(seen, taught.pixel, 64),
            (float(pixel[0]), float(pixel[1])), object_id=OBJECT_ID,
            confidence=taught.confidence, light=frame_light(teach_frame))
        try:
            answers, stamps, published, states, found = _sequence(args, scene, frames, scratch)
        except RuntimeError as error:
            with open(os.path.join(scratch, 'finder.log'), errors='replace') as stream:
                log = stream.read()[-2000:]
            sys.stderr.write('benchmark track-ros: error: %s\nthe finder said:\n%s\n'
                             % (error, log))
            return 1
    latency, errors = [], []
    for index, (stamp, sent) in enumerate(zip(stamps, published)):
        if stamp in answers:
            received, x, y = answers[stamp]
            latency.append(1000.0 * (received - sent))
            errors.append(float(np.hypot(x - scene.truth(index)[0], y - scene.truth(index)[1])))
    duration = args.frames / args.fps
    lost = sum(error > args.max_error_px for error in errors)
    print('track-ros benchmark: the finder node as its own process, tilted camera 640x480 at '
          '%g fps, object at %g mm/s, %d frames; before the sequence: %s'
          % (args.fps, args.speed_mm_s, args.frames, found))
    print("cpu %s, model %s, %s, precision %s, threads %s (the finder's log names what it "
          'runs)' % (cpu_model(), model.weights_sha256[:12], model.rule.describe_bank(),
                     args.precision, args.threads or "torch's choice"))
    print('answered %.1f per second (%d of %d frames; %d taken over by a newer frame)'
          % (len(errors) / duration, len(errors), args.frames, args.frames - len(errors)))
    print('latency from publication to answer ms: median %.1f, p95 %.1f'
          % (np.median(latency) if latency else math.nan,
             np.percentile(latency, 95) if latency else math.nan))
    print('lost %d of %d answers (%.1f %%, > %g px off); error px median %.2f, max %.2f; '
          'track states: %s' % (
              lost, len(errors), 100.0 * lost / len(errors) if errors else math.nan,
              args.max_error_px, np.median(errors) if errors else math.nan,
              max(errors) if errors else math.nan,
              ', '.join(state.split(' ')[0] for state in states)))
    return 0
