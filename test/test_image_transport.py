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

"""Image transport over rclpy: QoS matched to the publishers, what a missing image tells, and
the ``/compressed`` twins of the overlays and of the camera."""

import subprocess
import sys
import time

import cv2
import numpy as np
import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import CompressedImage, Image

from pointing_teach.nodes.camera_node import CameraNode
from pointing_teach.nodes.image_codec import array_to_image, image_to_array
from pointing_teach.nodes.image_publisher import decode_compressed, to_compressed
from pointing_teach.nodes.latest_image import (LatestImage, matching_reliability, MAX_STILL_FRAMES,
                                               NoImage)
from pointing_teach.nodes.localizer_node import LocalizerNode

RELIABLE, BEST_EFFORT = ReliabilityPolicy.RELIABLE, ReliabilityPolicy.BEST_EFFORT


def _qos(reliability: ReliabilityPolicy) -> QoSProfile:
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=2, reliability=reliability)


@pytest.fixture
def node(ros_context, executor):
    """Return a plain node on the test's executor."""
    node = rclpy.create_node('viewer', context=ros_context)
    executor.add_node(node)
    return node


def test_the_reliability_that_receives_every_publisher():
    assert matching_reliability([RELIABLE, RELIABLE], BEST_EFFORT) == RELIABLE
    assert matching_reliability([RELIABLE, BEST_EFFORT], RELIABLE) == BEST_EFFORT
    assert matching_reliability([], RELIABLE) == RELIABLE


@pytest.mark.parametrize('publisher, expected', [(RELIABLE, RELIABLE),
                                                 (BEST_EFFORT, BEST_EFFORT)])
def test_the_subscription_takes_the_publishers_reliability(node, spin_until, publisher,
                                                           expected):
    latest = LatestImage(node)
    # No subscription at a guessed reliability to replace later: a node whose subscription
    # was replaced while frames arrived blocked in take_message for good (latest_image.py).
    assert latest.subscription is None and latest.reliability is None
    with pytest.raises(NoImage, match='no publisher of it is visible'):
        latest.get(1.0)
    camera = node.create_publisher(Image, 'image_raw', _qos(publisher))
    assert spin_until(lambda: latest.reliability == expected, timeout=10.0)
    first = latest.subscription
    frame = array_to_image(np.zeros((48, 64, 3), np.uint8), 'rgb8')
    for _ in range(50):
        camera.publish(frame)
        if spin_until(lambda: latest.frames_received > 0, timeout=0.2):
            break
    assert latest.frames_received > 0 and latest.subscription is first


def test_a_best_effort_publisher_joining_makes_the_subscription_best_effort(node, spin_until):
    latest = LatestImage(node)
    node.create_publisher(Image, 'image_raw', _qos(RELIABLE))
    assert spin_until(lambda: latest.reliability == RELIABLE, timeout=10.0)
    node.create_publisher(Image, 'image_raw', _qos(BEST_EFFORT))
    assert spin_until(lambda: latest.reliability == BEST_EFFORT, timeout=10.0)


@pytest.mark.parametrize('reliability, width, height, fps, frames, needed', [
    ('best_effort', 640, 480, 30, 60, 57),  # 95 %: benchmark transport measures the rate
    ('reliable', 5000, 5000, 1, 1, 1),
])
def test_frames_of_a_camera_in_another_process_arrive(ros_context, reliability, width, height,
                                                      fps, frames, needed):
    """Frames from a publisher in its own process (benchmark transport's camera stand-in).

    Before the subscription matched the publishers and the shared-memory segment was
    enlarged, about a quarter of the 640x480 frames arrived and a 5000x5000 one never did.
    The node spins on a single-threaded executor: spin_once of Jazzy's multithreaded one
    stalled for up to 0.6 s at a time here, longer than the subscription's queue holds.
    """
    node = rclpy.create_node('viewer', context=ros_context)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(node)
    latest = LatestImage(node, 'other_process/image_raw')
    camera = subprocess.Popen([sys.executable, '-m', 'pointing_teach.benchmarks.transport',
                               'other_process/image_raw', reliability, str(width), str(height),
                               str(fps), str(frames / fps)], stdout=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 90.0
        while camera.poll() is None and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        assert camera.wait(timeout=10) == 0
        assert camera.stdout.read().strip().splitlines()[-1] == 'published %d' % frames
        assert latest.frames_received >= needed
        assert latest.get(60.0).rgb.shape == (height, width, 3)
    finally:
        if camera.poll() is None:
            camera.kill()
            camera.wait()
        executor.shutdown()
        node.destroy_node()


def test_no_image_names_the_domain_and_what_to_check(node):
    with pytest.raises(NoImage) as refused:
        LatestImage(node).get(1.0)
    message = str(refused.value)
    assert 'no image received on /image_raw yet' in message
    assert 'no publisher' in message and 'ROS_DOMAIN_ID %d' % node.context.get_domain_id() \
        in message


def test_a_stale_image_says_what_arrived_when_and_from_whom(node, spin_until):
    latest = LatestImage(node)
    camera = node.create_publisher(Image, 'image_raw', _qos(BEST_EFFORT))
    frame = array_to_image(np.zeros((30, 40), np.uint8), 'mono8')
    for _ in range(50):
        camera.publish(frame)
        if spin_until(lambda: latest.frames_received > 0, timeout=0.2):
            break
    with pytest.raises(NoImage) as refused:
        latest.get(0.0)
    message = str(refused.value)
    assert 'the latest image on /image_raw arrived' in message and '40x30 mono8' in message
    assert '1 publisher(s) (best effort)' in message
    assert 'best-effort publisher loses a whole frame' in message


def test_the_newest_frames_are_averaged_where_they_agree_and_frames_since_counted(
        node, spin_until):
    latest = LatestImage(node)
    camera = node.create_publisher(Image, 'image_raw', _qos(RELIABLE))
    assert spin_until(lambda: latest.reliability == RELIABLE, timeout=10.0)
    since = node.get_clock().now()
    levels = [200, 10, 12, 14, 18]  # a 40x30 frame first, then 40x20 ones
    for index, level in enumerate(levels):
        frame = array_to_image(np.full((30 if index == 0 else 20, 40, 3), level, np.uint8),
                               'rgb8')
        frame.header.stamp = node.get_clock().now().to_msg()
        camera.publish(frame)
        assert spin_until(lambda: latest.frames_received == index + 1, timeout=10.0)
    assert latest.frames_since(since) == len(levels)
    assert latest.get(60.0).rgb[0, 0, 0] == 18
    assert latest.get(60.0, frames=3).rgb[0, 0, 0] == 15  # (12 + 14 + 18) / 3, rounded
    # The 40x30 frame is left out, not averaged into a 40x20 one.
    assert latest.get(60.0, frames=8).rgb[0, 0, 0] == 14  # (10 + 12 + 14 + 18) / 4, rounded
    assert latest.get(60.0, frames=8).rgb.shape == (20, 40, 3)


def test_teach_sees_the_mean_of_still_frames_newest_frame(
        ros_context, executor, spin_until, tiny_model, tmp_path, node):
    localizer = LocalizerNode(model=tiny_model, context=ros_context, parameter_overrides=[
        Parameter('library_dir', value=str(tmp_path / 'objects'))])
    executor.add_node(localizer)
    camera = node.create_publisher(Image, 'image_raw', _qos(RELIABLE))
    assert spin_until(lambda: localizer.latest.reliability == RELIABLE, timeout=10.0)
    for index, level in enumerate([100, 110, 120, 130]):
        camera.publish(array_to_image(np.full((160, 200, 3), level, np.uint8), 'rgb8'))
        assert spin_until(lambda: localizer.latest.frames_received == index + 1, timeout=10.0)
    assert localizer.latest_image().rgb[0, 0, 0] == 120  # still_frames 3: 110, 120, 130
    localizer.set_parameters([Parameter('still_frames', value=1)])
    assert localizer.latest_image().rgb[0, 0, 0] == 130
    assert localizer.latest_image(frames=4).rgb[0, 0, 0] == 115
    for outside in (0, MAX_STILL_FRAMES + 1):
        assert not localizer.set_parameters(
            [Parameter('still_frames', value=outside)])[0].successful
    assert localizer.still_frames == 1


def test_jpeg_round_trip_and_format_string():
    rgb = np.zeros((20, 30, 3), np.uint8)
    rgb[..., 0] = 200  # red
    msg = to_compressed(rgb, 'rgb8')
    assert msg.format == 'rgb8; jpeg compressed bgr8'
    decoded = decode_compressed(msg)
    assert decoded.shape == rgb.shape and abs(int(decoded[10, 15, 2]) - 200) < 8
    assert to_compressed(rgb[..., 0].copy(), 'mono8').format == 'mono8; jpeg compressed mono8'
    with pytest.raises(ValueError, match='cannot JPEG-compress 16UC1'):
        to_compressed(np.zeros((2, 2), np.uint16), '16UC1')


def test_teach_overlay_also_on_compressed_and_drawn_only_when_watched(
        ros_context, executor, spin_until, call, tiny_model, tmp_path, node):
    localizer = LocalizerNode(model=tiny_model, context=ros_context, parameter_overrides=[
        Parameter('library_dir', value=str(tmp_path / 'objects'))])
    executor.add_node(localizer)
    drawn = []
    localizer.publish_overlay(localizer._overlay, lambda: drawn.append(1), None)
    assert drawn == []  # nobody watches: not drawn at all
    scene = np.random.default_rng(5).integers(0, 256, (160, 200, 3), dtype=np.uint8)
    overlays = []
    node.create_subscription(CompressedImage, 'localizer/attention/compressed',
                             overlays.append, 1)
    camera = node.create_publisher(Image, 'image_raw', _qos(RELIABLE))
    msg = array_to_image(scene, 'rgb8')
    for _ in range(50):
        camera.publish(msg)
        if spin_until(lambda: localizer.latest.frames_received > 0, timeout=0.2):
            break
    assert spin_until(lambda: localizer._overlay.subscribed(), timeout=10.0)
    assert call(node, 'teach_object').success
    assert spin_until(lambda: overlays, timeout=10.0)
    assert overlays[0].format == 'rgb8; jpeg compressed bgr8'
    assert decode_compressed(overlays[0]).shape == scene.shape


def test_camera_publishes_image_raw_compressed(ros_context, executor, spin_until, node):
    camera = CameraNode(context=ros_context, parameter_overrides=[
        Parameter('publish_compressed', value=True), Parameter('width', value=64),
        Parameter('height', value=48), Parameter('fps', value=20.0)])
    executor.add_node(camera)
    raw, compressed = [], []
    node.create_subscription(Image, 'image_raw', raw.append, _qos(RELIABLE))
    node.create_subscription(CompressedImage, 'image_raw/compressed', compressed.append,
                             _qos(RELIABLE))

    def same_frame():  # the synthetic pattern moves: compare a frame with its own JPEG
        stamps = {(m.header.stamp.sec, m.header.stamp.nanosec): m for m in raw}
        for msg in compressed:
            if (msg.header.stamp.sec, msg.header.stamp.nanosec) in stamps:
                return msg, stamps[msg.header.stamp.sec, msg.header.stamp.nanosec]
        return None

    assert spin_until(same_frame, timeout=15.0)
    jpeg_msg, raw_msg = same_frame()
    assert jpeg_msg.format == 'bgr8; jpeg compressed bgr8'
    assert jpeg_msg.header.frame_id == 'camera_optical'
    jpeg = decode_compressed(jpeg_msg)
    assert jpeg.shape == image_to_array(raw_msg).shape == (48, 64, 3)
    assert cv2.PSNR(jpeg, np.ascontiguousarray(image_to_array(raw_msg))) > 20
