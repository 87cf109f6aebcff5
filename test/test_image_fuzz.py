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

"""Random sensor_msgs/Image messages into the localizer, finder and calibration over rclpy.

Sizes 0-4096, every encoding of sensor_msgs' image_encodings.hpp (and a few that are none),
random ``step``, byte order and data length. Each message is followed by a teach or a find
call (every fourth also by a calibrate), which must answer within 5 s; no callback may raise
(the executor would re-raise it here). Most buffers are small, so the 2,000 messages take
seconds; a few are full frames.
"""

import time

import numpy as np
import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from sensor_msgs.msg import Image
from std_srvs.srv import Trigger

from pointing_teach.nodes.calibration_node import CalibrationNode
from pointing_teach.nodes.finder_node import FinderNode
from pointing_teach.nodes.image_codec import array_to_image
from pointing_teach.nodes.image_codec import ENCODINGS as CODEC_ENCODINGS
from pointing_teach.nodes.localizer_node import LocalizerNode

# sensor_msgs/image_encodings.hpp (Jazzy).
ENCODINGS = (
    ['rgb8', 'rgba8', 'rgb16', 'rgba16', 'bgr8', 'bgra8', 'bgr16', 'bgra16', 'mono8', 'mono16']
    + ['%d%sC%d' % (bits, kind, channels)
       for bits, kind in ((8, 'U'), (8, 'S'), (16, 'U'), (16, 'S'), (32, 'S'), (32, 'F'),
                          (64, 'F'))
       for channels in (1, 2, 3, 4)]
    + ['bayer_%s%d' % (order, bits) for bits in (8, 16)
       for order in ('rggb', 'bggr', 'gbrg', 'grbg')]
    + ['yuv422', 'yuv422_yuy2', 'UYVY', 'YUYV', 'nv21', 'nv24'])
NOT_ENCODINGS = ['', 'RGB8', 'rgb8 ', 'jpeg', '\u00e9', 'x' * 300]
MESSAGES = 2000
ANSWER_S = 5.0
MAX_SIDE = 4096


def random_image(rng: np.random.Generator) -> Image:
    """Return an Image whose fields are drawn independently: most are inconsistent."""
    if rng.random() < 0.15:
        return consistent_image(rng)
    msg = Image()
    msg.encoding = str(rng.choice(ENCODINGS + NOT_ENCODINGS if rng.random() < 0.1 else ENCODINGS))
    small = rng.random() < 0.8
    msg.width, msg.height = (int(v) for v in rng.integers(0, 65 if small else MAX_SIDE + 1, 2))
    msg.is_bigendian = bool(rng.random() < 0.2)
    row = msg.width * int(rng.choice([1, 2, 3, 4, 6, 8, 12, 16, 24, 32]))
    msg.step = int(row if rng.random() < 0.5 else rng.integers(0, 2 * row + 17))
    exact = msg.step * msg.height
    length = exact if small and rng.random() < 0.5 else int(rng.integers(0, 4097))
    if length > 2 ** 20:  # a full large frame now and then, not every time
        length = exact if rng.random() < 0.01 else int(rng.integers(0, 4097))
    msg.data = rng.integers(0, 256, length, dtype=np.uint8).tobytes()
    return msg


def consistent_image(rng: np.random.Generator) -> Image:
    """Return a well-formed image of a decodable encoding, 0-80 px a side: the model's edge."""
    encoding = str(rng.choice(sorted(CODEC_ENCODINGS)))
    layout = CODEC_ENCODINGS[encoding]
    height, width = (int(v) for v in rng.integers(0, 81, 2))
    pixels = rng.integers(0, 256, (height, width, layout.dtype.itemsize * layout.channels),
                          dtype=np.uint8)
    msg = Image(height=height, width=width, encoding=encoding,
                step=width * pixels.shape[2], is_bigendian=bool(rng.random() < 0.2))
    msg.data = pixels.tobytes()
    return msg


@pytest.fixture
def executor(ros_context):
    """A single-threaded executor, each callback run inside spin_once.

    The shared fixture's MultiThreadedExecutor spends about 100 ms of Python a message on its
    wait set and its futures when spun in short steps (the 2,000 messages took 220-300 s, near
    the suite's 300 s limit, against 6 s here); what the fuzz tests is the nodes' callbacks.
    """
    executor = SingleThreadedExecutor(context=ros_context)
    try:
        yield executor
    finally:
        nodes = list(executor.get_nodes())
        executor.shutdown()
        for node in nodes:
            node.destroy_node()


def test_random_images_never_bring_the_nodes_down(ros_context, executor, tiny_model, tmp_path):
    library = Parameter('library_dir', value=str(tmp_path / 'objects'))
    localizer = LocalizerNode(model=tiny_model, context=ros_context,
                              parameter_overrides=[library])
    finder = FinderNode(model=tiny_model, context=ros_context, parameter_overrides=[
        library, Parameter('confidence_threshold', value=0.0)])
    calibration = CalibrationNode(context=ros_context, parameter_overrides=[
        Parameter('calibration_file', value=str(tmp_path / 'calibration.yaml'))])
    client = rclpy.create_node('fuzzer', context=ros_context)
    listeners = (localizer, finder, calibration)
    for node in listeners + (client,):
        executor.add_node(node)
    camera = client.create_publisher(Image, 'image_raw', 10)
    services = {name: client.create_client(Trigger, name)
                for name in ('teach_object', 'find_object', 'calibrate')}

    def wait(condition, timeout: float) -> bool:
        deadline = time.monotonic() + timeout
        while not condition():
            if time.monotonic() > deadline:
                return False
            executor.spin_once(timeout_sec=0.002)
        return True

    def show(msg: Image) -> None:
        before = [node.latest.received_at for node in listeners]

        def arrived() -> bool:
            return all(node.latest.received_at not in (None, seen)
                       for node, seen in zip(listeners, before))

        for _ in range(20):
            camera.publish(msg)
            if wait(arrived, 0.5):
                return
        raise AssertionError('the nodes never received a %dx%d %r image'
                             % (msg.width, msg.height, msg.encoding))

    def answer(name: str) -> Trigger.Response:
        future = services[name].call_async(Trigger.Request())
        assert wait(future.done, ANSWER_S), '%s gave no answer within %.0f s' % (name, ANSWER_S)
        return future.result()

    assert wait(lambda: all(c.service_is_ready() for c in services.values()), 10.0)

    scene = np.random.default_rng(5).integers(0, 256, (160, 200, 3), dtype=np.uint8)
    show(array_to_image(scene, 'rgb8'))
    assert answer('teach_object').success
    rng = np.random.default_rng(17)
    refused = 0
    start = time.monotonic()
    for index in range(MESSAGES):
        msg = random_image(rng)
        show(msg)
        responses = [answer('teach_object' if index % 2 else 'find_object')]
        if index % 4 == 0:
            responses.append(answer('calibrate'))
        refused += not responses[0].success
        for response in responses:
            # Every refusal is the node's own: none fell through to the guard (nodes/guard.py).
            assert 'failed unexpectedly' not in response.message, response.message
            assert '\n' not in response.message and 'Traceback' not in response.message
    wall_s = time.monotonic() - start
    print('%d random images, %d refused, %.1f s' % (MESSAGES, refused, wall_s))
    assert refused < MESSAGES  # some reached the model
    show(array_to_image(scene, 'rgb8'))
    assert answer('teach_object').success and answer('find_object').success
