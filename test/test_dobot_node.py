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

"""The dobot node end to end over rclpy, against the emulator on a real pty."""

import math
import pathlib
import signal
import subprocess
import sys

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PointStamped, PoseStamped
import pytest
from rcl_interfaces.msg import Log
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile
from sensor_msgs.msg import JointState
from std_srvs.srv import SetBool, Trigger

from pointing_teach.nodes.dobot_node import DobotNode, PARAMETERS
from pointing_teach.nodes.runtime import StartupError
from pointing_teach.robot.emulator import MagicianEmulator

CONFIG = pathlib.Path(__file__).resolve().parents[1] / 'config' / 'dobot.yaml'
FAST = 0.02
REACHABLE = (0.24, -0.05)  # metres, magician_base


@pytest.fixture
def link(tmp_path):
    return str(tmp_path / 'ttyDOBOT')


@pytest.fixture
def arm(link):
    with MagicianEmulator(time_scale=FAST, link=link) as emulator:
        yield emulator


@pytest.fixture
def peer(ros_context, executor):
    node = Node('dobot_test_peer', context=ros_context)
    executor.add_node(node)
    return node


def _start(ros_context, executor, port, **parameters):
    # The node's own reply timeout: a 0.3 s one, then a 1 s one, timed the emulator's pty
    # out (a write timeout, the driver reconnecting) on a loaded 2-core CI machine.
    values = {'port': port, 'reconnect_period_s': 0.2, 'reply_timeout_s': 3.0}
    values.update(parameters)
    node = DobotNode(context=ros_context, parameter_overrides=[
        Parameter(name, value=value) for name, value in values.items()])
    executor.add_node(node)
    return node


@pytest.fixture
def dobot(ros_context, executor, spin_until, arm, link):
    node = _start(ros_context, executor, link)
    assert spin_until(lambda: node.connected, 10.0), node.status
    return node


def _call(spin_until, peer, kind, name, timeout=30.0, data=None):
    client = peer.create_client(kind, name)
    assert client.wait_for_service(timeout_sec=10.0), name
    request = kind.Request()
    if data is not None:
        request.data = data
    future = client.call_async(request)
    assert spin_until(future.done, timeout), 'no answer from %s' % name
    peer.destroy_client(client)
    return future.result()


def _send_target(spin_until, peer, node, x, y, frame='magician_base'):
    publisher = peer.create_publisher(PointStamped, 'object_position', 10)
    msg = PointStamped()
    msg.header.frame_id = frame
    msg.point.x, msg.point.y = x, y
    before = node.target_age

    def arrived():
        publisher.publish(msg)
        age = node.target_age
        return age is not None and (before is None or age < before)
    assert spin_until(arrived, 10.0)


def _collect(peer, kind, topic):
    messages = []
    peer.create_subscription(kind, topic, messages.append, 10)
    return messages


def test_state_topics_are_in_metres_and_radians_and_diagnostics_are_ok(dobot, arm, peer,
                                                                       spin_until):
    poses = _collect(peer, PoseStamped, 'dobot/pose')
    joints = _collect(peer, JointState, 'joint_states')
    diagnostics = _collect(peer, DiagnosticArray, '/diagnostics')
    assert spin_until(lambda: poses and joints and diagnostics, 10.0)
    pose = poses[-1]
    assert pose.header.frame_id == 'magician_base'
    x, y, z, r = arm.pose
    assert (pose.pose.position.x, pose.pose.position.y, pose.pose.position.z) == pytest.approx(
        (x / 1000.0, y / 1000.0, z / 1000.0), abs=1e-6)
    assert 2.0 * math.atan2(pose.pose.orientation.z, pose.pose.orientation.w) == pytest.approx(
        math.radians(r), abs=1e-6)
    assert list(joints[-1].position) == pytest.approx([math.radians(a) for a in arm.joints],
                                                      abs=1e-6)
    status = diagnostics[-1].status[0]
    values = {kv.key: kv.value for kv in status.values}
    assert status.level == DiagnosticStatus.OK
    assert values['connected'] == 'True' and values['alarms'] == 'none'
    assert values['tool_offset_mm'] == '59.7'


def test_home_then_pick_a_reachable_target(dobot, arm, peer, spin_until):
    sucked = []
    arm.on_suction_change = lambda on, pose: sucked.append((on, pose))
    answer = _call(spin_until, peer, Trigger, 'home')
    assert answer.success, answer.message
    assert arm.homed and arm.pose == pytest.approx((200.0, 0.0, 50.0, 0.0), abs=1e-3)
    _send_target(spin_until, peer, dobot, *REACHABLE)
    answer = _call(spin_until, peer, Trigger, 'pick')
    assert answer.success, answer.message
    assert answer.message.startswith('picked at (240.0, -50.0, -40.0) mm')
    assert [on for on, _ in sucked] == [True, False]
    assert sucked[0][1] == pytest.approx((240.0, -50.0, -40.0, 0.0), abs=1e-3)
    assert sucked[1][1] == pytest.approx((150.0, 150.0, -30.0, 0.0), abs=1e-3)
    assert arm.pose == pytest.approx((200.0, 0.0, 50.0, 0.0), abs=1e-3)


def test_pick_refuses_a_missing_stale_or_foreign_target(dobot, arm, peer, spin_until):
    answer = _call(spin_until, peer, Trigger, 'pick')
    assert not answer.success and 'no object_position' in answer.message
    _send_target(spin_until, peer, dobot, *REACHABLE, frame='camera_optical')
    answer = _call(spin_until, peer, Trigger, 'pick')
    assert not answer.success and "frame 'camera_optical'" in answer.message
    _send_target(spin_until, peer, dobot, *REACHABLE)
    assert dobot.set_parameters([Parameter('target_max_age_s', value=0.0)])[0].successful
    answer = _call(spin_until, peer, Trigger, 'pick')
    assert not answer.success and 'stale' in answer.message
    assert 'SetPTPCmd' not in arm.received


def test_an_unreachable_target_is_refused_and_nothing_is_sent(dobot, arm, peer, spin_until):
    _send_target(spin_until, peer, dobot, 0.5, 0.0)
    answer = _call(spin_until, peer, Trigger, 'pick')
    assert not answer.success
    assert 'nothing was sent' in answer.message and 'out of reach' in answer.message
    assert 'SetPTPCmd' not in arm.received and not arm.suction_on


def test_stop_during_a_pick_and_a_second_pick_is_refused(ros_context, executor, spin_until, arm,
                                                         link, peer):
    node = _start(ros_context, executor, link, velocity_ratio_percent=5.0)
    assert spin_until(lambda: node.connected, 10.0), node.status
    _send_target(spin_until, peer, node, *REACHABLE)
    client = peer.create_client(Trigger, 'pick')
    assert client.wait_for_service(timeout_sec=10.0)
    start = arm.pose
    first = client.call_async(Trigger.Request())
    assert spin_until(lambda: arm.pose != start, 10.0)
    second = _call(spin_until, peer, Trigger, 'pick')
    assert not second.success and 'busy (picking at' in second.message
    stop = _call(spin_until, peer, Trigger, 'dobot/stop')
    assert stop.success, stop.message
    assert spin_until(first.done, 10.0)
    assert not first.result().success and 'stopped' in first.result().message
    stopped = arm.pose
    assert not arm.busy and stopped[2] > -40.0 and not arm.suction_on
    answer = _call(spin_until, peer, Trigger, 'home')  # usable again
    assert answer.success, answer.message


def test_suction_and_clear_alarms_services(dobot, arm, peer, spin_until):
    answer = _call(spin_until, peer, SetBool, 'dobot/suction', data=True)
    assert answer.success and arm.suction_on
    answer = _call(spin_until, peer, SetBool, 'dobot/suction', data=False)
    assert answer.success and not arm.suction_on
    diagnostics = _collect(peer, DiagnosticArray, '/diagnostics')
    arm.raise_alarm(0x42)
    assert spin_until(lambda: diagnostics and 'joint limit, axis 2 positive'
                      in diagnostics[-1].status[0].message, 10.0)
    assert diagnostics[-1].status[0].level == DiagnosticStatus.ERROR
    answer = _call(spin_until, peer, SetBool, 'dobot/suction', data=True)
    assert not answer.success and '0x42 joint limit' in answer.message
    assert 'nothing was sent' in answer.message and 'dobot/clear_alarms' in answer.message
    answer = _call(spin_until, peer, Trigger, 'dobot/clear_alarms')
    assert answer.success and '0x42' in answer.message and arm.alarms == []


def test_a_missing_port_is_reported_and_reconnected_when_it_appears(
        ros_context, executor, spin_until, link, peer):
    # /rosout keeps its history for late subscribers (transient local), as ros2 launch's
    # screen shows a node's log: the warning says the driver keeps trying.
    log = []
    peer.create_subscription(Log, '/rosout', log.append, QoSProfile(
        depth=100, durability=DurabilityPolicy.TRANSIENT_LOCAL))
    node = _start(ros_context, executor, link)
    diagnostics = _collect(peer, DiagnosticArray, '/diagnostics')
    assert spin_until(lambda: diagnostics, 10.0)
    status = diagnostics[-1].status[0]
    assert status.level == DiagnosticStatus.ERROR and 'not connected to' in status.message

    def warned():
        return [m.msg for m in log if m.name == 'dobot' and m.level == Log.WARN]
    assert spin_until(warned, 10.0)
    warnings = warned()
    assert len(warnings) == 1 and warnings[0].startswith('cannot open %s' % link), warnings
    assert warnings[0].endswith('; retrying every 0.2 s'), warnings
    # A call during one of the retries to open the port is answered 'busy (connecting)'.
    for _ in range(20):
        answer = _call(spin_until, peer, Trigger, 'home')
        if 'busy (connecting)' not in answer.message:
            break
        spin_until(lambda: False, 0.1)
    assert not answer.success and 'not connected to %s' % link in answer.message
    with MagicianEmulator(time_scale=FAST, link=link) as arm:
        assert spin_until(lambda: node.connected, 10.0), node.status
        arm.hang_up()
        assert spin_until(lambda: not node.connected, 10.0)
        answer = _call(spin_until, peer, Trigger, 'dobot/stop')
        assert not answer.success and 'not connected' in answer.message
        arm.plug_in(power_cycle=True)
        assert spin_until(lambda: node.connected, 10.0), node.status
        assert arm.alarms == []  # the reconnect ran the whole connect sequence
        answer = _call(spin_until, peer, Trigger, 'home')
        assert answer.success, answer.message


def test_home_on_start_homes_after_connecting(ros_context, executor, spin_until, arm, link):
    node = _start(ros_context, executor, link, home_on_start=True)
    assert spin_until(lambda: arm.homed and not arm.busy and node.status == 'idle', 15.0)
    assert arm.pose == pytest.approx((200.0, 0.0, 50.0, 0.0), abs=1e-3)


def test_bad_parameters_are_refused_with_the_reason(dobot, ros_context, link):
    result = dobot.set_parameters([Parameter('drop_pose_mm', value=[1.0, 2.0])])[0]
    assert not result.successful and 'must be 3 finite numbers' in result.reason
    result = dobot.set_parameters([Parameter('port', value=' ')])[0]
    assert not result.successful and 'serial port' in result.reason
    result = dobot.set_parameters([Parameter('velocity_ratio_percent', value=500.0)])[0]
    assert not result.successful
    with pytest.raises(StartupError, match='tool: must be one of suction_cup, gripper, none'):
        DobotNode(context=ros_context, parameter_overrides=[Parameter('tool', value='laser')])


def test_the_config_file_sets_every_parameter_to_its_default(ros_context, link):
    node = DobotNode(context=ros_context, cli_args=[
        '--ros-args', '--params-file', str(CONFIG), '-p', 'port:=%s' % link])
    try:
        for name, (default, _, _) in PARAMETERS.items():
            if name != 'port':
                assert node.get_parameter(name).value == default, name
        assert node.get_parameter('port').value == link
    finally:
        node.destroy_node()


def test_the_executable_reports_bad_parameters_on_one_line():
    result = subprocess.run(
        [sys.executable, '-c', 'import sys; from pointing_teach.nodes.dobot_node import main; '
         'sys.exit(main(sys.argv[1:]))', '--ros-args', '-p', 'tool:=laser'],
        capture_output=True, text=True, timeout=60)
    assert result.returncode == 1
    assert result.stdout.startswith('error: dobot:') and 'tool: must be one of' in result.stdout
    assert 'Traceback' not in result.stdout + result.stderr


def test_the_executables_work_together_over_ros(tmp_path, peer, spin_until):
    link = str(tmp_path / 'ttyDOBOT')
    emulator = subprocess.Popen([sys.executable, '-m', 'pointing_teach.robot.emulator',
                                 '--time-scale', str(FAST), '--link', link],
                                stdout=subprocess.PIPE, text=True)
    node = None
    try:
        assert emulator.stdout.readline().strip() == link
        node = subprocess.Popen(
            [sys.executable, '-c', 'import sys; from pointing_teach.nodes.dobot_node import '
             'main; sys.exit(main(sys.argv[1:]))', '--ros-args', '-p', 'port:=%s' % link,
             '-p', 'reconnect_period_s:=0.2'], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
            text=True)
        diagnostics = _collect(peer, DiagnosticArray, '/diagnostics')
        assert spin_until(lambda: any(
            kv.key == 'connected' and kv.value == 'True'
            for array in diagnostics for kv in array.status[0].values), 30.0)
        answer = _call(spin_until, peer, Trigger, 'home')
        assert answer.success, answer.message
        publisher = peer.create_publisher(PointStamped, 'object_position', 10)
        msg = PointStamped()
        msg.header.frame_id = 'magician_base'
        msg.point.x, msg.point.y = REACHABLE
        # Until the target has reached the node: its diagnostics report the target's age.
        assert spin_until(lambda: publisher.publish(msg) or any(
            kv.key == 'object_position_age_s' and kv.value != 'none received'
            for array in diagnostics for kv in array.status[0].values), 30.0)
        answer = _call(spin_until, peer, Trigger, 'pick')
        assert answer.success, answer.message
    finally:
        for process in (node, emulator):
            if process is not None:
                process.terminate()
                try:
                    process.wait(timeout=10)
                except subprocess.TimeoutExpired:
                    process.kill()
                    process.wait(timeout=10)
    assert node.returncode == 0


@pytest.mark.parametrize('signal_name', ['SIGINT', 'SIGTERM'])
def test_a_signal_during_a_motion_stops_the_arm_answers_and_exits_at_once(
        tmp_path, peer, spin_until, signal_name):
    link = str(tmp_path / 'ttyDOBOT')
    with MagicianEmulator(time_scale=1.0, link=link, homing_seconds=60.0) as arm:
        node = subprocess.Popen(
            [sys.executable, '-c', 'import sys; from pointing_teach.nodes.dobot_node import '
             'main; sys.exit(main(sys.argv[1:]))', '--ros-args', '-p', 'port:=%s' % link],
            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        try:
            diagnostics = _collect(peer, DiagnosticArray, '/diagnostics')
            assert spin_until(lambda: any(
                kv.key == 'connected' and kv.value == 'True'
                for array in diagnostics for kv in array.status[0].values), 30.0)
            client = peer.create_client(Trigger, 'home')
            assert client.wait_for_service(timeout_sec=20.0)
            future = client.call_async(Trigger.Request())
            assert spin_until(lambda: arm.busy, 20.0), 'the driver never started homing'
            node.send_signal(getattr(signal, signal_name))
            # Before, the process waited 10 s for the motion, then cut the port under it.
            assert node.wait(timeout=5.0) == 0, node.stdout.read()
            assert spin_until(future.done, 5.0), 'the caller got no answer'
            answer = future.result()
            assert not answer.success
            assert 'the driver is shutting down' in answer.message
            assert spin_until(lambda: not arm.busy, 2.0), 'the arm was not stopped'
        finally:
            if node.poll() is None:
                node.kill()
                node.wait(timeout=10)
    assert 'Traceback' not in node.stdout.read()
