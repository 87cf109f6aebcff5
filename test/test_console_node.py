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


"""The console node over rclpy: its bounded calls, the arm state it reads, hands-free teaching.

The page itself is driven in a real browser in test_console_browser.py; here the node's own
answers are checked without one.
"""

import asyncio
import contextlib
import json
import threading
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped
import numpy as np
import pytest
import rclpy
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.parameter import Parameter
from sensor_msgs.msg import Image
from std_srvs.srv import Trigger

from pointing_teach.library import ObjectLibrary
from pointing_teach.nodes.console_node import ConsoleNode
from pointing_teach.nodes.image_codec import array_to_image
from pointing_teach.nodes.localizer_node import LocalizerNode
from pointing_teach.nodes.runtime import StartupError


@pytest.fixture
def spinning(executor):
    """Spin ``executor`` in a thread (the console's calls block a worker, as the server's do)."""
    thread = threading.Thread(target=executor.spin, daemon=True)
    thread.start()
    yield executor


@contextlib.contextmanager
def page_open(node: ConsoleNode):
    """Keep a page (a WebSocket client) on ``node``'s console; yield the JSON it receives."""
    import aiohttp

    leave, received = threading.Event(), []

    async def visit():
        async with aiohttp.ClientSession() as session:
            async with session.ws_connect('http://127.0.0.1:%d/ws' % node.server.port) as ws:
                while not leave.is_set():
                    try:
                        message = await ws.receive(timeout=0.1)
                    except asyncio.TimeoutError:
                        continue
                    if message.type == aiohttp.WSMsgType.TEXT:
                        received.append(json.loads(message.data))
    visitor = threading.Thread(target=asyncio.run, args=(visit(),))
    visitor.start()
    try:
        yield received
    finally:
        leave.set()
        visitor.join()


def console(context, **parameters) -> ConsoleNode:
    return ConsoleNode(context=context, parameter_overrides=[Parameter('port', value=0)] + [
        Parameter(name, value=value) for name, value in parameters.items()])


def localizer_of(context, library: ObjectLibrary, model, **parameters) -> LocalizerNode:
    return LocalizerNode(model=model, context=context, parameter_overrides=[
        Parameter('library_dir', value=str(library.directory))] + [
        Parameter(name, value=value) for name, value in parameters.items()])


def seed(library: ObjectLibrary, model, object_id: str) -> None:
    """Store an object as the localizer would have (the console test needs no camera)."""
    exemplar = np.zeros((8, 8, 3), np.uint8)
    exemplar[:, :, 0] = 255
    library.save(np.ones(model.feature_dim, np.float32), model.weights_sha256, exemplar,
                 (4.0, 4.0), object_id=object_id)


def received_library(received) -> list:
    states = [message for message in received if message['type'] == 'state']
    return [entry['id'] for entry in states[-1]['library']] if states else []


def test_an_absent_service_is_answered_at_once(ros_context, spinning):
    node = console(ros_context)
    spinning.add_node(node)
    started = time.monotonic()
    answer = node.act('pick', '')
    assert not answer.success
    assert answer.message == '/pick is not available: is the dobot node running?'
    assert time.monotonic() - started < 3.0
    teach = node.act('teach', 'cup')
    assert teach.message == '/localizer/set_parameters is not available: is the localizer node ' \
                            'running?'


def test_a_port_in_use_is_one_line_saying_what_to_do(ros_context):
    first = console(ros_context)
    try:
        with pytest.raises(StartupError, match=r'console: cannot serve on 127.0.0.1:%d: .*'
                           r'choose another with -p console:port:=' % first.server.port):
            console(ros_context, port=first.server.port)
    finally:
        first.destroy_node()


def test_a_service_that_does_not_answer_in_time_is_reported(ros_context, spinning):
    node = console(ros_context, stop_timeout_s=0.3)
    arm = rclpy.create_node('dobot', context=ros_context)

    def slow_stop(request, response):
        time.sleep(1.5)
        response.success, response.message = True, 'stopped late'
        return response
    arm.create_service(Trigger, 'dobot/stop', slow_stop, callback_group=ReentrantCallbackGroup())
    for each in (node, arm):
        spinning.add_node(each)
    started = time.monotonic()
    answer = node.act('stop', '')
    assert not answer.success and answer.message.startswith(
        'no answer from /dobot/stop within 0.3 s')
    assert time.monotonic() - started < 1.4


def test_the_arm_state_comes_from_diagnostics_and_the_pose(ros_context, spinning):
    node = console(ros_context)
    arm = rclpy.create_node('dobot', context=ros_context)
    diagnostics = arm.create_publisher(DiagnosticArray, '/diagnostics', 10)
    pose = arm.create_publisher(PoseStamped, 'dobot/pose', 10)
    for each in (node, arm):
        spinning.add_node(each)
    assert node.state()['arm']['message'].startswith('no /diagnostics from the dobot node')
    status = DiagnosticStatus(name='dobot: Magician', level=DiagnosticStatus.ERROR,
                              message='alarm: 0x11 inverse kinematics: target unreachable')
    status.values = [KeyValue(key='connected', value='True'),
                     KeyValue(key='activity', value='picking'),
                     KeyValue(key='alarms', value='0x11 inverse kinematics: target unreachable')]
    calibration = DiagnosticStatus(name='calibration', level=DiagnosticStatus.OK,
                                   message='calibrated from chessboard: RMS 0.10 mm')

    def arm_state():
        return node.state()['arm']

    deadline = time.monotonic() + 10.0
    x = 0.2
    with page_open(node):  # the pose is followed only while a page is open
        while time.monotonic() < deadline and arm_state()['motion'] != 'moving':
            diagnostics.publish(DiagnosticArray(status=[status, calibration]))
            msg = PoseStamped()
            msg.pose.position.x = x
            pose.publish(msg)
            x += 0.01  # 10 mm a step: the tool moves
            time.sleep(0.05)
        state = node.state()
        assert state['arm']['connected'] and state['arm']['motion'] == 'moving'
        assert state['arm']['alarms'] == '0x11 inverse kinematics: target unreachable'
        assert state['calibration'] == {'calibrated': True,
                                        'message': 'calibrated from chessboard: RMS 0.10 mm'}
        time.sleep(0.8)  # the pose stops changing
        assert node.state()['arm']['motion'] == 'picking'


def test_hands_free_teaching_teaches_once_while_the_hand_holds_still(
        ros_context, spinning, tmp_path, tiny_model):
    library = ObjectLibrary(tmp_path / 'objects')
    page = console(ros_context)
    localizer = localizer_of(ros_context, library, tiny_model, auto_teach=True,
                             auto_teach_hold_s=0.4, auto_teach_period_s=0.05,
                             auto_teach_min_confidence=0.0)
    camera = rclpy.create_node('camera', context=ros_context)
    publisher = camera.create_publisher(Image, 'image_raw', 1)
    for each in (localizer, camera, page):
        spinning.add_node(each)
    frame = np.random.default_rng(3).integers(0, 256, (120, 160, 3), dtype=np.uint8)
    deadline = time.monotonic() + 20.0
    with page_open(page) as received:
        while time.monotonic() < deadline and not library.ids():
            publisher.publish(array_to_image(frame, 'rgb8'))
            time.sleep(0.05)
        assert library.ids() == ['object-1']
        for _ in range(30):  # the same still scene for 1.5 s more: no second teach
            publisher.publish(array_to_image(frame, 'rgb8'))
            time.sleep(0.05)
        assert library.ids() == ['object-1']
    events = [message['text'] for message in received if message['type'] == 'event']
    assert len(events) == 1 and events[0].startswith('object-1 taught, not from this page')


def test_the_camera_and_pose_are_followed_only_while_a_page_is_open(ros_context, spinning):
    node = console(ros_context)
    watcher = rclpy.create_node('watcher', context=ros_context)
    for each in (node, watcher):
        spinning.add_node(each)

    def subscribers_within(count: int, seconds: float = 5.0) -> bool:
        deadline = time.monotonic() + seconds
        while not all(watcher.count_subscribers(topic) == count
                      for topic in ('/image_raw', '/dobot/pose')):
            if time.monotonic() > deadline:
                return False
            time.sleep(0.05)
        return True

    time.sleep(0.5)
    assert subscribers_within(0, 0.0)
    with page_open(node):
        assert subscribers_within(1)
    assert subscribers_within(0)


def test_the_library_is_listed_renamed_and_forgotten_through_the_localizer(
        ros_context, spinning, tmp_path, tiny_model):
    library = ObjectLibrary(tmp_path / 'objects')
    seed(library, tiny_model, 'cup')
    node = console(ros_context)
    spinning.add_node(node)
    spinning.add_node(localizer_of(ros_context, library, tiny_model))
    node.library.refresh()
    assert node.state()['library_problems'] == []
    [cup] = node.state()['library']
    assert cup['id'] == 'cup'
    exemplar = library.directory / library.listing().objects[0].exemplar
    assert node.library.exemplar_png('cup') == exemplar.read_bytes()

    assert node.library.rename('cup', 'mug') == 'mug: renamed from cup'
    [mug] = node.state()['library']  # listed anew with the answer
    assert mug == {'id': 'mug', 'label': 'mug', 'taught_at': cup['taught_at']}
    assert library.ids() == ['mug']
    assert node.library.exemplar_png('mug').startswith(b'\x89PNG')
    with pytest.raises(ValueError, match="object id '../x' is not allowed"):
        node.library.rename('mug', '../x')
    with pytest.raises(ValueError, match="no taught object 'cup'"):
        node.library.forget('cup')
    assert node.library.forget('mug') == 'mug: forgotten'
    assert node.state()['library'] == [] and library.ids() == []


def test_without_a_localizer_the_library_says_so_in_one_line(ros_context, spinning):
    node = console(ros_context)
    spinning.add_node(node)
    started = time.monotonic()
    node.library.refresh()
    assert node.state()['library'] == []
    assert node.state()['library_problems'] == [
        '/library/list is not available: is the localizer node running?']
    with pytest.raises(ValueError) as refused:
        node.library.forget('cup')
    assert str(refused.value) == ('/localizer/set_parameters is not available: is the localizer '
                                  'node running?')
    assert time.monotonic() - started < 5.0


def test_the_page_is_shown_the_last_listing_without_waiting_for_the_localizer(
        ros_context, spinning, tmp_path, tiny_model):
    library = ObjectLibrary(tmp_path / 'objects')
    seed(library, tiny_model, 'cup')
    node = console(ros_context, library_period_s=0.3)
    localizer = localizer_of(ros_context, library, tiny_model)
    for each in (node, localizer):
        spinning.add_node(each)

    def shown(received, ids, seconds=10.0) -> bool:
        deadline = time.monotonic() + seconds
        while received_library(received) != ids and time.monotonic() < deadline:
            time.sleep(0.05)
        return received_library(received) == ids

    with page_open(node) as received:
        assert shown(received, ['cup'])  # listed when the page opened
        seed(library, tiny_model, 'bowl')  # a change the console did not make
        assert shown(received, ['cup', 'bowl'])  # listed again within library_period_s
        # The localizer busy (as a teach holds its library services): the page state is the
        # last listing, at once, while the console's own listing waits.
        hold = threading.Event()

        def busy():
            timer.cancel()
            hold.wait(5.0)
        timer = localizer.create_timer(0.01, busy, callback_group=localizer.inference_group)
        time.sleep(0.7)  # a periodic listing is on its way
        started = time.monotonic()
        assert [entry['id'] for entry in node.state()['library']] == ['cup', 'bowl']
        assert time.monotonic() - started < 0.5
        hold.set()
