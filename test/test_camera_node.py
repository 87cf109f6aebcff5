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

"""The camera node over rclpy: what it publishes is what the source holds."""

import dataclasses
import threading
import time

import cv2
import numpy as np
import pytest
from rclpy.executors import MultiThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import CameraInfo, Image

from pointing_teach import camera_info
from pointing_teach.camera_info import CameraCalibration
from pointing_teach.capture import FrameSource
from pointing_teach.nodes import camera_node
from pointing_teach.nodes.camera_node import CameraNode
from pointing_teach.nodes.image_codec import image_to_array
from pointing_teach.nodes.runtime import StartupError


def _frames(count: int):
    rng = np.random.default_rng(11)
    return [rng.integers(0, 256, (24, 32, 3), dtype=np.uint8) for _ in range(count)]


def _camera(ros_context, executor, **parameters) -> CameraNode:
    overrides = [Parameter(name, value=value) for name, value in parameters.items()]
    node = CameraNode(context=ros_context, parameter_overrides=overrides)
    executor.add_node(node)
    return node


def _receiver(ros_context, executor):
    import rclpy

    node = rclpy.create_node('receiver', context=ros_context)
    received = []
    node.create_subscription(Image, 'image_raw', received.append, qos_profile_sensor_data)
    executor.add_node(node)
    return received


def test_video_file_frames_arrive_pixel_exact(tmp_path, ros_context, executor, spin_until):
    path = str(tmp_path / 'clip.avi')
    frames = _frames(3)
    writer = cv2.VideoWriter(path, cv2.VideoWriter_fourcc(*'FFV1'), 10, (32, 24))
    for frame in frames:
        writer.write(frame)
    writer.release()
    received = _receiver(ros_context, executor)
    _camera(ros_context, executor, source=path, fps=50.0)
    assert spin_until(lambda: len(received) >= 6, timeout=15.0)
    indices = []
    for msg in received:
        image = image_to_array(msg)
        matches = [i for i, frame in enumerate(frames) if np.array_equal(image, frame)]
        assert len(matches) == 1, 'a published frame is not one of the video frames'
        indices.append(matches[0])
        assert msg.header.frame_id == 'camera_optical' and msg.encoding == 'bgr8'
    assert set(indices) == {0, 1, 2}
    steps = {(b - a) % 3 for a, b in zip(indices, indices[1:])}
    assert 0 not in steps, 'the video was not read frame after frame'
    stamps = [m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for m in received]
    assert stamps == sorted(stamps) and stamps[0] > 0


def test_folder_in_rgb8_with_resize(tmp_path, ros_context, executor, spin_until):
    frames = _frames(2)
    for index, frame in enumerate(frames):
        cv2.imwrite(str(tmp_path / ('%d.png' % index)), frame)
    received = _receiver(ros_context, executor)
    _camera(ros_context, executor, source=str(tmp_path), fps=50.0, encoding='rgb8',
            width=16, height=12, frame_id='top_camera')
    assert spin_until(lambda: len(received) >= 2, timeout=15.0)
    msg = received[0]
    assert (msg.width, msg.height, msg.encoding, msg.header.frame_id) == (
        16, 12, 'rgb8', 'top_camera')
    expected = cv2.cvtColor(cv2.resize(frames[0], (16, 12), interpolation=cv2.INTER_AREA),
                            cv2.COLOR_BGR2RGB)
    np.testing.assert_array_equal(image_to_array(msg), expected)


@pytest.mark.parametrize('shutdown_at_end', [False, True])
def test_without_loop_the_node_stops_at_the_end(tmp_path, ros_context, executor, spin_until,
                                                shutdown_at_end):
    cv2.imwrite(str(tmp_path / 'only.png'), _frames(1)[0])
    received = _receiver(ros_context, executor)
    overrides = [Parameter('source', value=str(tmp_path)), Parameter('fps', value=50.0),
                 Parameter('loop', value=False)]
    camera = CameraNode(shutdown_at_end=shutdown_at_end, context=ros_context,
                        parameter_overrides=overrides)
    executor.add_node(camera)
    assert spin_until(lambda: camera.finished, timeout=15.0)
    assert camera.frames_published == 1
    # Alone, the executable ends; in the cell, the other nodes go on.
    assert ros_context.ok() is not shutdown_at_end
    assert len(received) <= 1


class FlakyDevice(FrameSource):
    """A device that delivers one frame, then none until it has been reopened twice."""

    description = 'device 9'
    live = True

    def __init__(self, frame):
        self.frame, self.reads, self.reopens = frame, 0, 0

    def read(self):
        self.reads += 1
        return self.frame if self.reads == 1 or self.reopens >= 2 else None

    def reopen(self):
        self.reopens += 1
        return self.reopens >= 2


def test_a_device_that_stops_is_reopened_and_publishing_resumes(
        monkeypatch, ros_context, executor, spin_until):
    device = FlakyDevice(_frames(1)[0])
    monkeypatch.setattr(camera_node, 'open_source', lambda *args, **kwargs: device)
    received = _receiver(ros_context, executor)
    camera = _camera(ros_context, executor, source='9', fps=50.0, loop=False)
    assert spin_until(lambda: len(received) >= 3, timeout=15.0)
    assert device.reopens == 2
    assert not camera.finished and ros_context.ok()


@pytest.mark.parametrize('parameters,message', [
    ({'source': '/no/such/video.mp4'}, 'does not exist'),
    ({'encoding': 'yuv422'}, 'encoding must be one of'),
    ({'reliability': 'sometimes'}, 'reliability must be'),
    ({'fps': 0.0}, 'fps must be positive'),
])
def test_bad_parameters_stop_the_node_with_a_reason(ros_context, parameters, message):
    overrides = [Parameter(name, value=value) for name, value in parameters.items()]
    with pytest.raises(StartupError, match=message):
        CameraNode(context=ros_context, parameter_overrides=overrides)


class SlowDevice(FrameSource):
    """A device whose reads take 0.3 s and which records a close that lands inside a read."""

    description = 'device 8'
    live = True

    def __init__(self, frame):
        self.frame, self.reading, self.closed_during_read = frame, threading.Event(), False

    def read(self):
        self.reading.set()
        time.sleep(0.3)
        self.reading.clear()
        return self.frame

    def close(self):
        self.closed_during_read = self.reading.is_set()


def test_the_source_is_never_released_under_a_read(monkeypatch, ros_context):
    device = SlowDevice(_frames(1)[0])
    monkeypatch.setattr(camera_node, 'open_source', lambda *args, **kwargs: device)
    camera = CameraNode(context=ros_context, parameter_overrides=[
        Parameter('source', value='8'), Parameter('fps', value=50.0)])
    spinner = MultiThreadedExecutor(num_threads=2, context=ros_context)
    spinner.add_node(camera)
    thread = threading.Thread(target=spinner.spin, daemon=True)
    thread.start()
    assert device.reading.wait(5.0)
    camera.destroy_node()  # with a read in flight, as a node torn down from another thread
    spinner.shutdown()
    thread.join(5.0)
    assert not device.closed_during_read


# A webcam's calibration at the synthetic pattern's size, with distortion and a rectified P.
WEBCAM = CameraCalibration(
    width=64, height=48, camera_name='webcam', k=(61.25, 0, 32.125, 0, 61.5, 23.75, 0, 0, 1),
    distortion_model='plumb_bob', d=(-0.31, 0.095, 0.0012, -0.0008, 0.0),
    r=(1, 0, 0, 0, 1, 0, 0, 0, 1), p=(54.0, 0, 32.25, 0, 0, 57.5, 23.5, 0, 0, 0, 1, 0))


def _info_receiver(ros_context, executor):
    """Return the (image, camera_info) lists a subscriber node fills."""
    import rclpy

    node = rclpy.create_node('info_receiver', context=ros_context)
    images, infos = [], []
    node.create_subscription(Image, 'image_raw', images.append, 10)
    node.create_subscription(CameraInfo, 'camera_info', infos.append, 10)
    executor.add_node(node)
    return images, infos


def _stamp(msg) -> int:
    return msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec


def test_a_calibration_file_is_published_with_each_frame(tmp_path, monkeypatch, ros_context,
                                                         executor, spin_until):
    monkeypatch.setenv('ROS_HOME', str(tmp_path))
    camera_info.save(WEBCAM, tmp_path / 'camera_info' / 'webcam.yaml')
    images, infos = _info_receiver(ros_context, executor)
    _camera(ros_context, executor, source='synthetic', width=64, height=48, fps=50.0,
            camera_name='webcam', frame_id='top_camera',
            camera_info_url='file://${ROS_HOME}/camera_info/${NAME}.yaml')
    assert spin_until(lambda: len(infos) >= 3 and len(images) >= 3, timeout=15.0)
    image_stamps = {_stamp(msg) for msg in images}
    for info in infos:
        assert _stamp(info) in image_stamps, 'a camera_info whose stamp no frame has'
        assert info.header.frame_id == 'top_camera'
        assert (info.width, info.height, info.distortion_model) == (64, 48, 'plumb_bob')
        assert tuple(info.k) == WEBCAM.k and tuple(info.d) == WEBCAM.d
        assert tuple(info.r) == WEBCAM.r and tuple(info.p) == WEBCAM.p


def test_without_a_calibration_no_camera_info_is_published(ros_context, executor, spin_until):
    images, infos = _info_receiver(ros_context, executor)
    camera = _camera(ros_context, executor, source='synthetic', width=64, height=48, fps=50.0)
    assert spin_until(lambda: len(images) >= 3, timeout=15.0)
    assert infos == []
    assert camera.get_publishers_info_by_topic('camera_info') == []


def test_a_calibration_of_another_size_is_refused_once(tmp_path, ros_context, executor,
                                                       spin_until):
    path = tmp_path / 'webcam.yaml'
    camera_info.save(dataclasses.replace(WEBCAM, width=640, height=480), path)
    images, infos = _info_receiver(ros_context, executor)
    camera = _camera(ros_context, executor, source='synthetic', width=64, height=48, fps=50.0,
                     camera_info_url=str(path))
    assert spin_until(lambda: len(images) >= 3, timeout=15.0)
    assert infos == [] and camera.frames_published >= 3


@pytest.mark.parametrize('text,message', [
    ('image_width: [640\n', 'webcam.yaml: not valid YAML at line 2'),
    (camera_info.dump(WEBCAM).replace('plumb_bob', 'fisheye'),
     "distortion_model 'fisheye' is not one of"),
    (None, 'cannot read .*webcam.yaml: No such file'),
])
def test_a_bad_calibration_file_stops_the_node_with_one_line(tmp_path, ros_context, text,
                                                             message):
    path = tmp_path / 'webcam.yaml'
    if text is not None:
        path.write_text(text)
    with pytest.raises(StartupError, match=message) as raised:
        CameraNode(context=ros_context, parameter_overrides=[
            Parameter('source', value='synthetic'),
            Parameter('camera_info_url', value='file://' + str(path))])
    assert str(raised.value).startswith('camera_info_url: ') and '\n' not in str(raised.value)
