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

"""The emulated Magician over a real pty, through pyserial: protocol, queue, alarms, world."""

import os
import signal
import subprocess
import sys
import threading
import time

import pytest

from pointing_teach.robot import kinematics, protocol
from pointing_teach.robot.emulator import MagicianEmulator
from pointing_teach.robot.serial_client import SerialClient
from test_robot_protocol import sample_values

FAST = 0.02  # emulator time scale for tests: fifty times faster than the arm


@pytest.fixture
def emulator():
    with MagicianEmulator(time_scale=FAST) as emulator:
        yield emulator


@pytest.fixture
def client(emulator):
    client = SerialClient(emulator.port, reply_timeout=0.5)
    client.open()
    yield client
    client.close()


def _wait_index(client, index, timeout=10.0):
    deadline = time.monotonic() + timeout
    while client.request('GetQueuedCmdCurrentIndex')[0] < index:
        assert time.monotonic() < deadline, 'queue did not reach %d' % index
        time.sleep(0.005)


def test_power_up_has_the_reset_alarm_and_the_queue_waits_for_it(client, emulator):
    alarms, = client.request('GetAlarmsState')
    assert protocol.decode_alarms(alarms) == [protocol.ALARM_RESET]
    index, = client.request('SetPTPCmd', protocol.PTP_MOVJ_XYZ, 220.0, 0.0, 30.0, 0.0)
    time.sleep(0.1)
    assert client.request('GetQueuedCmdCurrentIndex') == (0,)  # acknowledged, not run
    client.request('ClearAllAlarmsState')
    _wait_index(client, index)
    assert emulator.pose == pytest.approx((220.0, 0.0, 30.0, 0.0), abs=1e-3)


def test_every_command_in_the_table_is_answered(client, emulator):
    for command in protocol.COMMAND_LIST:
        if command.name in ('SetQueuedCmdStopExec', 'SetQueuedCmdForceStopExec'):
            continue  # would leave the queue stopped for the commands after them
        values = sample_values(command.request)
        if command.name == 'SetPTPCmd':
            values = (protocol.PTP_MOVJ_XYZ, 220.0, 0.0, 30.0, 0.0)
        reply = client.request(command.name, *values)
        assert len(reply) == len(sample_values(command.reply_layout)), command.name
    assert client.request('GetDeviceName') == ('Magician',)  # SetDeviceName took
    assert protocol.ALARM_UNDEFINED_INSTRUCTION not in emulator.alarms  # all understood


def test_unknown_command_is_answered_and_raises_undefined_instruction(client, emulator):
    port = client._serial  # the raw port: this frame is not in the table on purpose
    port.write(protocol.encode_frame(199, 0))
    frame = None
    parser = protocol.FrameParser()
    deadline = time.monotonic() + 2.0
    while frame is None and time.monotonic() < deadline:
        frames = parser.feed(port.read(max(1, port.in_waiting)))
        frame = frames[0] if frames else None
    assert frame is not None and frame.id == 199
    assert protocol.ALARM_UNDEFINED_INSTRUCTION in emulator.alarms


def test_pose_and_joints_agree_through_the_kinematics(client):
    client.request('ClearAllAlarmsState')
    for target in ((250.0, 40.0, -20.0, 15.0), (160.0, -120.0, 60.0, -30.0)):
        index, = client.request('SetPTPCmd', protocol.PTP_JUMP_XYZ, *target)
        _wait_index(client, index)
        values = client.request('GetPose')
        assert values[:4] == pytest.approx(target, abs=1e-3)
        assert kinematics.forward(values[4:]) == pytest.approx(values[:4], abs=1e-3)


def test_queue_runs_in_order_and_indices_count_up(client, emulator):
    client.request('ClearAllAlarmsState')
    seen = []
    emulator.on_suction_change = lambda on, pose: seen.append((on, pose[:3]))
    first, = client.request('SetPTPCmd', protocol.PTP_MOVJ_XYZ, 230.0, 0.0, 0.0, 0.0)
    second, = client.request('SetEndEffectorSuctionCup', 1, 1)
    third, = client.request('SetPTPCmd', protocol.PTP_MOVL_XYZ, 230.0, 0.0, 40.0, 0.0)
    fourth, = client.request('SetEndEffectorSuctionCup', 0, 0)
    assert (first, second, third, fourth) == (1, 2, 3, 4)
    assert client.request('GetQueuedCmdLeftSpace')[0] < emulator.queue_capacity
    _wait_index(client, fourth)
    assert seen == [(True, pytest.approx((230.0, 0.0, 0.0), abs=1e-3)),
                    (False, pytest.approx((230.0, 0.0, 40.0), abs=1e-3))]
    assert client.request('GetEndEffectorSuctionCup') == (0, 0)


def test_unreachable_target_raises_the_alarm_and_stalls_the_queue_until_cleared(client, emulator):
    client.request('ClearAllAlarmsState')
    client.request('SetPTPCmd', protocol.PTP_MOVJ_XYZ, 400.0, 0.0, 0.0, 0.0)
    after, = client.request('SetPTPCmd', protocol.PTP_MOVJ_XYZ, 210.0, 0.0, 10.0, 0.0)
    deadline = time.monotonic() + 2.0
    while not emulator.alarms and time.monotonic() < deadline:
        time.sleep(0.005)
    assert emulator.alarms == [protocol.ALARM_IK_CALCULATION]
    time.sleep(0.1)
    assert client.request('GetQueuedCmdCurrentIndex')[0] < after
    client.request('ClearAllAlarmsState')
    _wait_index(client, after)
    assert emulator.pose[:3] == pytest.approx((210.0, 0.0, 10.0), abs=1e-3)


def test_joint_limit_target_raises_the_ik_limit_alarm(client, emulator):
    client.request('ClearAllAlarmsState')
    client.request('SetPTPCmd', protocol.PTP_MOVJ_XYZ, -200.0, -200.0, 0.0, 0.0)
    deadline = time.monotonic() + 2.0
    while not emulator.alarms and time.monotonic() < deadline:
        time.sleep(0.005)
    assert emulator.alarms == [protocol.ALARM_IK_LIMIT]


def test_a_motion_is_seen_midway_and_force_stop_halts_it_there():
    # Real time and slow speeds: the motion takes many seconds, however loaded the machine.
    with MagicianEmulator(time_scale=1.0) as emulator:
        client = SerialClient(emulator.port, reply_timeout=0.5)
        client.open()
        client.request('ClearAllAlarmsState')
        client.request('SetPTPCommonParams', 5.0, 5.0)
        start_z = emulator.pose[2]
        index, = client.request('SetPTPCmd', protocol.PTP_MOVJ_XYZ, 240.0, 0.0, -40.0, 0.0)
        client.request('SetPTPCmd', protocol.PTP_MOVJ_XYZ, 240.0, 0.0, 40.0, 0.0)
        deadline = time.monotonic() + 5.0
        while emulator.pose[2] == start_z and time.monotonic() < deadline:
            time.sleep(0.002)
        assert emulator.busy and -40.0 < emulator.pose[2] < start_z
        assert kinematics.forward(client.request('GetPose')[4:]) == pytest.approx(
            client.request('GetPose')[:4], abs=0.5)  # consistent midway too
        for name in ('SetQueuedCmdForceStopExec', 'SetQueuedCmdClear', 'SetQueuedCmdStartExec'):
            client.request(name)
        stopped = emulator.pose
        time.sleep(0.1)
        assert emulator.pose == stopped and not emulator.busy
        assert client.request('GetQueuedCmdCurrentIndex')[0] < index
        assert -40.0 < stopped[2] < start_z
        client.close()


def test_homing_takes_its_time_and_ends_at_the_home_pose(client, emulator):
    client.request('ClearAllAlarmsState')
    client.request('SetHOMEParams', 210.0, 10.0, 20.0, 0.0)
    assert not emulator.homed
    index, = client.request('SetHOMECmd', 0)
    _wait_index(client, index, timeout=emulator.homing_seconds * FAST + 5.0)
    assert emulator.homed
    assert emulator.pose == pytest.approx((210.0, 10.0, 20.0, 0.0), abs=1e-3)


def test_suction_listeners_hear_changes_from_the_emulator_thread(client, emulator):
    client.request('ClearAllAlarmsState')
    heard = []
    emulator.suction_listeners.append(lambda on, pose: heard.append(
        (on, threading.current_thread().name)))
    index, = client.request('SetEndEffectorSuctionCup', 1, 1)
    _wait_index(client, index)
    assert emulator.suction_on
    assert heard == [(True, 'magician-emulator')]


def test_a_failing_listener_does_not_stop_the_emulator(client, emulator):
    client.request('ClearAllAlarmsState')

    def broken(on, pose):
        raise RuntimeError('the world fell over')

    emulator.on_suction_change = broken
    index, = client.request('SetEndEffectorSuctionCup', 1, 1)
    _wait_index(client, index)
    assert emulator.suction_on and client.request('GetDeviceSN') == ('EMU-0001',)


def test_a_power_cycle_drops_the_suction_and_tells_the_listeners(tmp_path):
    heard = []
    with MagicianEmulator(time_scale=FAST, link=str(tmp_path / 'tty')) as emulator:
        emulator.on_suction_change = lambda on, pose: heard.append(on)
        client = SerialClient(emulator.port, reply_timeout=0.5)
        client.open()
        client.request('ClearAllAlarmsState')
        _wait_index(client, client.request('SetEndEffectorSuctionCup', 1, 1)[0])
        client.close()
        emulator.hang_up()
        emulator.plug_in(power_cycle=True)
        deadline = time.monotonic() + 2.0
        while len(heard) < 2 and time.monotonic() < deadline:
            time.sleep(0.005)
        assert heard == [True, False] and not emulator.suction_on
        assert emulator.alarms == [protocol.ALARM_RESET] and not emulator.homed


def test_hang_up_and_plug_in_keep_a_stable_link(tmp_path):
    link = str(tmp_path / 'ttyDOBOT')
    with MagicianEmulator(time_scale=FAST, link=link) as emulator:
        assert emulator.port == link and os.path.islink(link)
        emulator.hang_up()
        assert not os.path.lexists(link)
        assert emulator.plug_in() == link
        client = SerialClient(link, reply_timeout=0.5)
        client.open()
        assert client.request('GetDeviceSN') == ('EMU-0001',)
        client.close()


def test_dobot_emulator_executable_prints_the_port_and_stops_on_sigterm():
    process = subprocess.Popen(
        [sys.executable, '-m', 'pointing_teach.robot.emulator', '--time-scale', '0.01'],
        stdout=subprocess.PIPE, text=True)
    try:
        port = process.stdout.readline().strip()
        client = SerialClient(port, reply_timeout=1.0)
        client.open()
        assert client.request('GetDeviceVersion') == (3, 7, 0)
        client.close()
        process.send_signal(signal.SIGTERM)
        assert process.wait(timeout=10) == 0
    finally:
        if process.poll() is None:
            process.kill()
            process.wait(timeout=10)


def test_time_scale_must_be_positive():
    with pytest.raises(ValueError, match='time_scale'):
        MagicianEmulator(time_scale=0.0)
