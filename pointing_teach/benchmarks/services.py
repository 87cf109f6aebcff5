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

"""``benchmark services``: teach and find over ROS against the bare model, on the same frames.

The ``localizer`` and ``finder`` nodes run as processes of their own (as the launch file starts
them), with the same weights and precision, a temporary library and ``label`` / ``object``
fixed so that the library holds one record. This process plays the camera (``image_raw`` at
``--fps``, the frame under test) and the client timing each ``teach_object`` / ``find_object``
round trip, alternating with a call of the bare model in this process on the same frame (on a
worker thread, as the nodes run it), so that load from elsewhere on the machine slows both
alike. The overhead is the difference of
the medians: what ROS, the node and the library add to the model.
"""

import argparse
from concurrent.futures import ThreadPoolExecutor
import os
import subprocess
import sys
import tempfile
import threading
import time
from typing import Dict, List, Tuple

import numpy as np

from pointing_teach import executables
from pointing_teach.benchmarks.model import CAMERA_SIZE, timings
from pointing_teach.benchmarks.timing import cpu_model
from pointing_teach.vision.assets import AssetError
from pointing_teach.vision.model import PRECISIONS
from pointing_teach.vision.weights_io import WeightsError

DESCRIPTION = ('teach and find round trips over ROS against the bare model, median and p95 '
               '(ms), and the overhead (target: <= 10 ms median)')
LABEL = 'benchmark-object'
READY_TIMEOUT_S = 120.0
CALL_TIMEOUT_S = 30.0
SETTLE_S = 0.5
CANDIDATE_PAIRS = 20


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the options of the services benchmark."""
    parser.add_argument('--weights', help='weights file (default: the shipped weights)')
    parser.add_argument('--runs', type=int, default=30, help='timed calls per row')
    parser.add_argument('--warmup', type=int, default=3, help='untimed calls first')
    parser.add_argument('--fps', type=float, default=30.0,
                        help='rate at which the frame under test is published (Hz)')
    parser.add_argument('--precision', choices=PRECISIONS, default='auto',
                        help="the backbone's arithmetic (default: %(default)s)")


def _frames(model) -> List[Tuple[Tuple[int, int], np.ndarray, np.ndarray]]:
    """Return (size, exemplar, search) at the model's native size and at 640x480.

    Each is the first test pair whose hand the model sees: a teach the localizer refuses for
    want of a hand (a few scenes in a hundred) would time a refusal, not a teach.
    """
    from pointing_teach.vision.data import font_generator
    from pointing_teach.vision.scenes import SceneConfig

    frames = []
    for size in (model.scene.image_size, CAMERA_SIZE):
        generator = font_generator('test', SceneConfig(image_size=size))
        for index in range(CANDIDATE_PAIRS):
            pair = generator.pair(0, index)
            if model.teach(pair.exemplar).hand_seen:
                break
        frames.append((size, pair.exemplar, pair.search))
    return frames


def _start_nodes(args: argparse.Namespace, library: str, log_dir: str) -> List[subprocess.Popen]:
    common = ['-p', 'library_dir:=' + library, '-p', 'precision:=' + args.precision]
    if args.weights:
        common += ['-p', 'weights:=' + os.path.abspath(args.weights)]
    commands = {
        'localizer': common + ['-p', 'label:=' + LABEL],
        'finder': common + ['-p', 'object:=' + LABEL, '-p', 'confidence_threshold:=0.0'],
    }
    processes = []
    for name, parameters in commands.items():
        log = open(os.path.join(log_dir, name + '.log'), 'wb')
        processes.append(subprocess.Popen(
            executables.command(name) + ['--ros-args'] + parameters,
            stdout=log, stderr=subprocess.STDOUT))
    return processes


def stop_nodes(processes: List[subprocess.Popen]) -> None:
    """Stop the node processes: SIGTERM, then SIGKILL for one that has not ended in 15 s."""
    for process in processes:
        process.terminate()
    for process in processes:
        try:
            process.wait(timeout=15)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait(timeout=15)


class _Client:
    """The camera stand-in and the service client, in this process.

    Its executor spins on a thread of its own from start to close, so that the camera
    publishes during the bare model's calls too: like a real camera, it loads the machine
    (and the nodes receive its frames) whichever of the two is being timed.
    """

    def __init__(self, fps: float) -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from sensor_msgs.msg import Image
        from std_srvs.srv import Trigger

        from pointing_teach.nodes.runtime import spin_until_shutdown

        self.node = rclpy.create_node('benchmark_services')
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)
        self._camera = self.node.create_publisher(Image, 'image_raw', 1)
        self._frame = None
        self.node.create_timer(1.0 / fps, self._publish)
        self._clients = {name: self.node.create_client(Trigger, name)
                         for name in ('teach_object', 'find_object')}
        self._request = Trigger.Request()
        self._spinner = threading.Thread(target=spin_until_shutdown, args=(self.executor,),
                                         daemon=True)
        self._spinner.start()

    def _publish(self) -> None:
        frame = self._frame
        if frame is not None:
            frame.header.stamp = self.node.get_clock().now().to_msg()
            self._camera.publish(frame)

    def show(self, rgb: np.ndarray) -> None:
        """Publish ``rgb`` from now on, and give the nodes time to receive it."""
        from pointing_teach.nodes.image_codec import array_to_image

        frame = array_to_image(rgb, 'rgb8')
        frame.header.frame_id = 'camera_optical'
        self._frame = frame
        time.sleep(SETTLE_S)

    def wait_ready(self, processes: List[subprocess.Popen]) -> None:
        """Wait until both services are up; raise RuntimeError if a node died or timed out."""
        deadline = time.monotonic() + READY_TIMEOUT_S
        while not all(client.service_is_ready() for client in self._clients.values()):
            if any(process.poll() is not None for process in processes):
                raise RuntimeError('a node exited before its service came up')
            if time.monotonic() > deadline:
                raise RuntimeError('the services did not come up in %.0f s' % READY_TIMEOUT_S)
            time.sleep(0.1)

    def call(self, service: str) -> None:
        """Call ``service`` once; raise RuntimeError if it fails or does not answer in time."""
        answered = threading.Event()
        future = self._clients[service].call_async(self._request)
        future.add_done_callback(lambda _: answered.set())
        if not answered.wait(CALL_TIMEOUT_S):
            raise RuntimeError('%s gave no answer in %.0f s' % (service, CALL_TIMEOUT_S))
        if not future.result().success:
            raise RuntimeError('%s failed: %s' % (service, future.result().message))

    def close(self) -> None:
        """Stop the executor and destroy the client node."""
        from pointing_teach.nodes.runtime import shutdown_executor

        shutdown_executor(self.executor, self._spinner)
        self.node.destroy_node()


def _interleaved(worker: ThreadPoolExecutor, bare, ros, runs: int,
                 warmup: int) -> Tuple[List[float], List[float]]:
    """Time ``bare`` (on ``worker``) and ``ros`` alternately: a busy machine slows both alike.

    The nodes run the model on a thread of their executor's pool, so the bare model runs on
    a worker thread too: on the 2-core development machine, under load, torch ran the same
    teach 15 times slower on the main thread than on a worker thread.
    """
    for _ in range(warmup):
        worker.submit(bare).result()
        ros()
    bare_ms, ros_ms = [], []
    for _ in range(runs):
        bare_ms += worker.submit(timings, bare, 1, 0).result()
        ros_ms += timings(ros, 1, 0)
    return bare_ms, ros_ms


def _measure(args: argparse.Namespace, model) -> Dict[Tuple, Tuple[List[float], List[float]]]:
    import rclpy

    from pointing_teach.nodes.runtime import configure_middleware, use_own_domain

    configure_middleware()
    use_own_domain()
    times = {}
    with tempfile.TemporaryDirectory(prefix='benchmark-services-') as scratch:
        processes = _start_nodes(args, os.path.join(scratch, 'objects'), scratch)
        rclpy.init()
        client = None
        worker = ThreadPoolExecutor(max_workers=1)
        try:
            client = _Client(args.fps)
            client.wait_ready(processes)
            for size, exemplar, search in _frames(model):
                feature = model.teach(exemplar).feature
                client.show(exemplar)
                times[size, 'teach'] = _interleaved(
                    worker, lambda: model.teach(exemplar), lambda: client.call('teach_object'),
                    args.runs, args.warmup)
                client.show(search)
                times[size, 'find'] = _interleaved(
                    worker, lambda: model.find(search, feature),
                    lambda: client.call('find_object'), args.runs, args.warmup)
        finally:
            worker.shutdown()
            if client is not None:
                client.close()
            rclpy.try_shutdown()
            stop_nodes(processes)
    return times


def run(args: argparse.Namespace) -> int:
    """Print one row per (size, call): bare and ROS median and p95, and the overhead."""
    from pointing_teach.vision.inference import PointingModel

    if args.runs < 1 or args.warmup < 0 or not args.fps > 0:
        print('error: --runs must be >= 1, --warmup >= 0 and --fps > 0', file=sys.stderr)
        return 2
    try:
        model = PointingModel.load(args.weights, precision=args.precision)
        times = _measure(args, model)
    except (AssetError, WeightsError, ValueError, RuntimeError) as error:
        print('benchmark services: error: %s' % error, file=sys.stderr)
        return 1
    print('teach_object / find_object round trips vs the bare model %s (%s), %d runs, '
          'image_raw at %g Hz, on %s' % (model.weights_sha256[:12], model.precision,
                                         args.runs, args.fps, cpu_model()))
    print('%-9s %-6s %11s %11s %11s %11s %13s' % (
        'size', 'call', 'bare median', 'bare p95', 'ROS median', 'ROS p95', 'overhead ms'))
    for (size, call), (b, r) in times.items():
        print('%-9s %-6s %11.1f %11.1f %11.1f %11.1f %13.1f' % (
            '%dx%d' % size, call, np.median(b), np.percentile(b, 95), np.median(r),
            np.percentile(r, 95), np.median(r) - np.median(b)))
    return 0
