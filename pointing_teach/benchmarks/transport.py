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

"""``benchmark transport``: frames delivered / published on ``image_raw`` on one machine.

For each publisher reliability a camera stand-in runs as a process of its own (as the camera
does) with the camera node's QoS (keep last 2), waits until the subscriber has matched it, and
publishes ``--seconds`` of frames at ``--fps``. The subscriber is the nodes' own
:class:`LatestImage` in this process, on a multithreaded executor as in the nodes; it counts
what arrives. ``--subscription best_effort`` measures the fixed sensor-data subscription the
nodes used before they matched their publishers.
"""

import argparse
import os
import subprocess
import sys
import time
from typing import List, Optional

RELIABILITIES = ('reliable', 'best_effort')
SETTLE_S = 3.0  # longer than LatestImage's MATCH_PERIOD_S plus discovery
WAIT_FOR_SUBSCRIBER_S = 30.0
DRAIN_S = 2.0

DESCRIPTION = ('frames delivered / published on image_raw, reliable and best-effort '
               'publishers (target: >= 99.5 % at 640x480, 30 fps, 60 s)')


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the options of the transport benchmark."""
    parser.add_argument('--seconds', type=float, default=60.0, help='publishing time per run (s)')
    parser.add_argument('--fps', type=float, default=30.0, help='frame rate (Hz)')
    parser.add_argument('--width', type=int, default=640, help='frame width (px)')
    parser.add_argument('--height', type=int, default=480, help='frame height (px)')
    parser.add_argument('--publisher', choices=RELIABILITIES, nargs='+',
                        default=list(RELIABILITIES), help='publisher reliabilities to run')
    parser.add_argument('--subscription', choices=('matched',) + RELIABILITIES,
                        default='matched',
                        help="the subscriber's reliability: matched to the publisher (the "
                             "nodes' behaviour, default) or fixed")


def _qos(reliability: str):
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=2,
                      reliability=ReliabilityPolicy.RELIABLE if reliability == 'reliable'
                      else ReliabilityPolicy.BEST_EFFORT)


def publish_frames(topic: str, reliability: str, width: int, height: int, fps: float,
                   seconds: float) -> int:
    """Be the camera: publish ``seconds * fps`` bgr8 frames once subscribed; print the count."""
    import numpy as np
    import rclpy
    from sensor_msgs.msg import Image

    from pointing_teach.nodes.image_codec import array_to_image
    from pointing_teach.nodes.runtime import configure_middleware

    configure_middleware()
    rclpy.init()
    node = rclpy.create_node('benchmark_transport_camera')
    try:
        publisher = node.create_publisher(Image, topic, _qos(reliability))
        deadline = time.monotonic() + WAIT_FOR_SUBSCRIBER_S
        while publisher.get_subscription_count() == 0:
            if time.monotonic() > deadline:
                print('error: no subscriber matched in %.0f s' % WAIT_FOR_SUBSCRIBER_S)
                return 1
            rclpy.spin_once(node, timeout_sec=0.1)
        time.sleep(SETTLE_S)
        frame = np.random.default_rng(0).integers(0, 256, (height, width, 3), dtype=np.uint8)
        msg = array_to_image(frame, 'bgr8')
        msg.header.frame_id = 'camera_optical'
        total = int(round(seconds * fps))
        start = time.monotonic()
        for index in range(total):
            # Paced against the start, as a camera's clock would: no drift from slow publishes.
            time.sleep(max(0.0, start + index / fps - time.monotonic()))
            msg.header.stamp = node.get_clock().now().to_msg()
            publisher.publish(msg)
        time.sleep(DRAIN_S)  # a reliable writer may still be repairing the last frames
        print('published %d' % total, flush=True)
        return 0
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


def _run_once(args: argparse.Namespace, reliability: str) -> str:
    import rclpy
    from rclpy.executors import MultiThreadedExecutor
    from rclpy.qos import ReliabilityPolicy

    from pointing_teach.nodes.latest_image import LatestImage

    fixed = {'matched': None, 'reliable': ReliabilityPolicy.RELIABLE,
             'best_effort': ReliabilityPolicy.BEST_EFFORT}[args.subscription]
    # A topic of its own: no other publisher on this ROS_DOMAIN_ID can add frames to the count.
    topic = 'benchmark_transport_%d/image_raw' % os.getpid()
    camera = subprocess.Popen(
        [sys.executable, '-m', 'pointing_teach.benchmarks.transport', topic, reliability,
         str(args.width), str(args.height), repr(args.fps), repr(args.seconds)],
        stdout=subprocess.PIPE, text=True)
    node = rclpy.create_node('benchmark_transport')
    executor = MultiThreadedExecutor()
    executor.add_node(node)
    try:
        latest = LatestImage(node, topic, reliability=fixed)
        while camera.poll() is None:
            executor.spin_once(timeout_sec=0.1)
        deadline = time.monotonic() + 0.5  # frames received but not yet taken count too
        while time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.1)
        # Its last line; Fast DDS may have printed warnings before it.
        output = (camera.stdout.read().strip().splitlines() or [''])[-1]
    finally:
        executor.shutdown()
        node.destroy_node()
        if camera.poll() is None:
            camera.kill()
        camera.wait()
    if not output.startswith('published '):
        raise RuntimeError('the camera stand-in failed: %s' % (output or camera.returncode))
    published = int(output.split()[1])
    return '%-11s %-12s %9d %9d %9.2f' % (
        reliability.replace('_', ' '), {ReliabilityPolicy.RELIABLE: 'reliable'}.get(
            latest.reliability, 'best effort'), published, latest.frames_received,
        100.0 * latest.frames_received / max(1, published))


def run(args: argparse.Namespace) -> int:
    """Run one publisher per reliability; print delivered / published for each."""
    import rclpy

    from pointing_teach.nodes.runtime import configure_middleware, use_own_domain

    if not (args.seconds > 0 and args.fps > 0 and args.width > 0 and args.height > 0):
        print('error: --seconds, --fps, --width and --height must be positive', file=sys.stderr)
        return 2
    configure_middleware()
    use_own_domain()
    rclpy.init()
    try:
        rows = [_run_once(args, reliability) for reliability in args.publisher]
    except RuntimeError as error:
        print('benchmark transport: error: %s' % error, file=sys.stderr)
        return 1
    finally:
        rclpy.try_shutdown()
    print('image_raw %dx%d bgr8 at %g fps for %g s, publisher in its own process, subscriber '
          'LatestImage (%s)' % (args.width, args.height, args.fps, args.seconds,
                                args.subscription))
    print('%-11s %-12s %9s %9s %9s' % (
        'publisher', 'subscription', 'published', 'delivered', '%'))
    print('\n'.join(rows))
    return 0


def _camera_main(argv: Optional[List[str]] = None) -> int:
    topic, reliability, width, height, fps, seconds = (sys.argv[1:] if argv is None else argv)
    return publish_frames(topic, reliability, int(width), int(height), float(fps),
                          float(seconds))


if __name__ == '__main__':
    sys.exit(_camera_main())
