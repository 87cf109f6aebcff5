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

"""Serial client and device API against the emulator over a real pty: faults, waits, safety."""

import threading
import time

import pytest

from pointing_teach.robot import protocol
from pointing_teach.robot.emulator import MagicianEmulator
from pointing_teach.robot.kinematics import WorkspaceError
from pointing_teach.robot.magician import (
    DobotAlarmError, DobotConnectionError, DobotNoReplyError, DobotStoppedError,
    DobotTimeoutError, Magician, MotionSettings)
from pointing_teach.robot.serial_client import SerialClient

FAST = 0.02
REPLY_TIMEOUT = 0.3  # short, so fault tests that wait for a lost reply stay quick
READY = (200.0, 0.0, 50.0, 0.0)


@pytest.fixture
def emulator(tmp_path):
    with MagicianEmulator(time_scale=FAST, link=str(tmp_path / 'ttyDOBOT')) as emulator:
        yield emulator


@pytest.fixture
def client(emulator):
    client = SerialClient(emulator.port, reply_timeout=REPLY_TIMEOUT)
    client.open()
    yield client
    client.close()


@pytest.fixture
def arm(emulator):
    arm = Magician(emulator.port, reply_timeout=REPLY_TIMEOUT, home_pose=READY)
    arm.connect()
    yield arm
    arm.close()


def _motions(emulator):
    return sum(name in ('SetPTPCmd', 'SetHOMECmd') for name in emulator.received)


# -- client ------------------------------------------------------------------------------

def test_open_keeps_dtr_and_rts_low_and_the_port_8n1(client):
    port = client._serial  # the settings live on the pyserial object this client owns
    assert (port.dtr, port.rts) == (False, False)
    assert (port.baudrate, port.bytesize, port.parity, port.stopbits) == (115200, 8, 'N', 1)
    assert port.timeout is not None


def test_a_dropped_reply_is_retried_once(client, emulator):
    emulator.drop_replies(1)
    assert client.request('GetDeviceSN') == ('EMU-0001',)
    assert client.retried == 1


def test_two_dropped_replies_give_a_clear_error_then_it_recovers(client, emulator):
    emulator.drop_replies(2)
    started = time.monotonic()
    with pytest.raises(DobotNoReplyError, match='GetPose .*no valid reply.*2 tries'):
        client.request('GetPose')
    assert time.monotonic() - started < 10 * REPLY_TIMEOUT  # bounded, not a hang
    assert client.request('GetDeviceSN') == ('EMU-0001',)


def test_a_corrupt_checksum_is_dropped_and_retried(client, emulator):
    emulator.corrupt_replies(1)
    assert client.request('GetDeviceVersion') == (3, 7, 0)
    assert client.retried == 1


def test_garbage_before_a_reply_is_skipped_without_a_retry(client, emulator):
    emulator.insert_garbage(b'\x00\xff\xaa\x13\x55')
    emulator.insert_garbage()
    assert client.request('GetDeviceSN') == ('EMU-0001',)
    assert client.request('GetQueuedCmdLeftSpace') == (emulator.queue_capacity,)
    assert client.retried == 0


def test_hang_up_is_a_connection_error_and_the_port_reopens(client, emulator):
    emulator.hang_up()
    with pytest.raises(DobotConnectionError, match='lost|not open'):
        client.request('GetPose')
    assert not client.is_open
    with pytest.raises(DobotConnectionError, match='not open'):
        client.request('GetPose')
    emulator.plug_in()
    client.open()
    assert client.request('GetDeviceSN') == ('EMU-0001',)


def test_a_missing_port_says_what_to_check(tmp_path):
    client = SerialClient(str(tmp_path / 'ttyUSB9'))
    with pytest.raises(DobotConnectionError, match='cannot open .*dialout.*brltty'):
        client.open()
    assert not client.is_open


def test_threads_share_the_client_and_each_gets_its_own_reply(client):
    errors, names = [], ('GetPose', 'GetDeviceSN', 'GetQueuedCmdLeftSpace', 'GetAlarmsState')
    expected = {name: len(protocol.COMMANDS[name].decode_reply(
        protocol.COMMANDS[name].reply_frame(*_zeros(name)))) for name in names}

    def worker(name):
        for _ in range(100):
            reply = client.request(name)
            if len(reply) != expected[name]:
                errors.append((name, reply))

    threads = [threading.Thread(target=worker, args=(name,)) for name in names]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join(timeout=30)
    assert not errors and not any(thread.is_alive() for thread in threads)


def _zeros(name):
    layout = protocol.COMMANDS[name].reply_layout
    if layout == protocol.TEXT:
        return ('',)
    return protocol.unpack(layout, bytes(protocol.struct.calcsize('<' + layout)))


# -- device ------------------------------------------------------------------------------

def test_connect_clears_the_reset_alarm_sets_the_tool_and_starts_the_queue(emulator):
    arm = Magician(emulator.port, reply_timeout=REPLY_TIMEOUT, home_pose=READY)
    assert emulator.alarms == [protocol.ALARM_RESET]
    info = arm.connect()
    assert info.name == 'Dobot Magician (emulated)' and info.version == (3, 7, 0)
    assert emulator.alarms == [] and arm.alarms() == []
    assert emulator.tool_offset[0] == pytest.approx(59.7)
    assert arm.connected
    arm.move_to((220.0, 30.0, 20.0, 0.0))  # the queue runs
    assert emulator.pose == pytest.approx((220.0, 30.0, 20.0, 0.0), abs=1e-3)
    arm.close()


def test_connect_to_a_missing_port_fails_clearly(tmp_path):
    arm = Magician(str(tmp_path / 'nothing'))
    with pytest.raises(DobotConnectionError, match='cannot open'):
        arm.connect()
    assert not arm.connected


def test_home_and_moves_reach_their_poses(arm, emulator):
    arm.home()
    assert emulator.homed
    assert arm.state().pose == pytest.approx(READY, abs=1e-3)
    for mode, pose in (('movj', (250.0, -60.0, 0.0, 10.0)), ('movl', (250.0, -60.0, -30.0, 10.0)),
                       ('jump', (180.0, 120.0, -20.0, 0.0))):
        arm.move_to(pose, mode)
        state = arm.state()
        assert state.pose == pytest.approx(pose, abs=1e-3)
        assert emulator.joints == pytest.approx(state.joints, abs=1e-3)


@pytest.mark.parametrize('pose, reason', [
    ((400.0, 0.0, 0.0, 0.0), 'out of reach'),
    ((-200.0, -200.0, 0.0, 0.0), 'j1'),
    ((250.0, 0.0, -120.0, 0.0), 'z is outside'),
])
def test_a_target_outside_the_workspace_is_refused_and_nothing_is_sent(arm, emulator, pose,
                                                                       reason):
    before = _motions(emulator)
    with pytest.raises(WorkspaceError, match=reason):
        arm.move_to(pose)
    assert _motions(emulator) == before


def test_an_alarm_during_a_wait_ends_it_with_the_decoded_alarm(arm, emulator, client):
    # Bypass the workspace check, as a second program would, to make the firmware refuse.
    client.request('SetPTPCmd', protocol.PTP_MOVJ_XYZ, 400.0, 0.0, 0.0, 0.0)
    with pytest.raises(DobotAlarmError, match='0x11 planning') as caught:
        arm.move_to((220.0, 0.0, 0.0, 0.0), timeout=5.0)
    assert caught.value.alarms == [protocol.ALARM_IK_CALCULATION]
    assert emulator.queue_length == 0  # the failed sequence was cancelled
    assert arm.clear_alarms() == [protocol.ALARM_IK_CALCULATION]
    time.sleep(0.05)
    assert not emulator.busy  # nothing left over runs once the alarm is gone
    arm.move_to((230.0, 0.0, 10.0, 0.0))
    assert emulator.pose == pytest.approx((230.0, 0.0, 10.0, 0.0), abs=1e-3)


def test_nothing_is_queued_while_an_alarm_is_active(arm, emulator):
    emulator.raise_alarm(0x50)
    before = _motions(emulator)
    with pytest.raises(DobotAlarmError, match='nothing was sent.*0x50 lost step, axis 1'):
        arm.pick_and_place((240.0, -50.0), -40.0, (150.0, 160.0, -30.0, 0.0))
    assert _motions(emulator) == before and emulator.queue_length == 0


def test_a_queued_setting_sent_without_the_queue_bit_applies_at_once(client, emulator):
    command = protocol.COMMANDS['SetEndEffectorParams']
    port = client._serial  # raw: the table always sets the queue bit
    port.write(protocol.encode_frame(command.id, protocol.CTRL_WRITE,
                                     protocol.pack('3f', (42.0, 0.0, 0.0))))
    deadline = time.monotonic() + 2.0
    while emulator.tool_offset[0] != 42.0 and time.monotonic() < deadline:
        time.sleep(0.005)
    assert emulator.tool_offset == (42.0, 0.0, 0.0)


def test_a_wait_times_out_when_the_queue_does_not_move(arm, client):
    client.request('SetQueuedCmdStopExec')
    with pytest.raises(DobotTimeoutError, match='timed out while'):
        arm.move_to((220.0, 0.0, 0.0, 0.0), timeout=0.3)


@pytest.fixture
def slow_emulator(tmp_path):
    # Real time and slow speeds: a motion lasts many seconds, however loaded the machine.
    with MagicianEmulator(time_scale=1.0, link=str(tmp_path / 'ttySLOW')) as emulator:
        yield emulator


SLOW = MotionSettings(velocity_ratio=5.0, acceleration_ratio=5.0)


def test_stop_from_another_thread_ends_a_motion_at_once(slow_emulator):
    emulator = slow_emulator
    arm = Magician(emulator.port, reply_timeout=REPLY_TIMEOUT, settings=SLOW)
    arm.connect()
    errors = []

    def move():
        try:
            arm.move_to((250.0, 100.0, -30.0, 0.0), 'movj')
        except DobotStoppedError as error:
            errors.append(error)

    thread = threading.Thread(target=move)
    start = emulator.pose
    thread.start()
    deadline = time.monotonic() + 5.0
    while emulator.pose == start and time.monotonic() < deadline:
        time.sleep(0.005)
    arm.stop()
    thread.join(timeout=5.0)
    assert not thread.is_alive() and len(errors) == 1
    assert 'stopped while' in str(errors[0])
    stopped = emulator.pose
    assert stopped != pytest.approx((250.0, 100.0, -30.0, 0.0), abs=1.0)
    time.sleep(0.05)
    assert emulator.pose == stopped and not emulator.busy
    arm.set_effector(True)  # the queue runs again afterwards
    assert emulator.suction_on
    arm.close()


def test_pick_and_place_sucks_at_the_target_and_releases_at_the_drop(arm, emulator):
    events = []
    emulator.on_suction_change = lambda on, pose: events.append((on, pose))
    arm.pick_and_place((240.0, -50.0), -40.0, (150.0, 160.0, -30.0, 0.0), ready=READY)
    assert [on for on, _ in events] == [True, False]
    assert events[0][1] == pytest.approx((240.0, -50.0, -40.0, 0.0), abs=1e-3)
    assert events[1][1] == pytest.approx((150.0, 160.0, -30.0, 0.0), abs=1e-3)
    assert emulator.pose == pytest.approx(READY, abs=1e-3) and not emulator.suction_on


def test_the_gripper_tool_closes_and_opens_the_gripper_not_the_suction_cup(emulator):
    arm = Magician(emulator.port, tool='gripper', reply_timeout=REPLY_TIMEOUT, home_pose=READY)
    arm.connect()
    try:
        arm.set_effector(True)
        assert emulator.gripper_closed and not emulator.suction_on
        arm.set_effector(False)
        assert not emulator.gripper_closed
    finally:
        arm.close()


def test_pick_with_an_unreachable_leg_is_refused_before_anything_moves(arm, emulator):
    before = _motions(emulator)
    with pytest.raises(WorkspaceError, match='going to the drop pose'):
        arm.pick_and_place((240.0, -50.0), -40.0, (500.0, 0.0, -30.0, 0.0))
    assert _motions(emulator) == before and not emulator.suction_on


def test_a_small_queue_is_filled_only_as_space_frees(tmp_path):
    with MagicianEmulator(time_scale=FAST, queue_capacity=2) as emulator:
        arm = Magician(emulator.port, reply_timeout=REPLY_TIMEOUT)
        arm.connect()
        arm.pick_and_place((240.0, 0.0), -40.0, (150.0, 160.0, -30.0, 0.0), ready=READY)
        assert emulator.pose == pytest.approx(READY, abs=1e-3)
        arm.close()


def test_losing_the_port_during_a_wait_is_a_bounded_connection_error(slow_emulator):
    emulator = slow_emulator
    arm = Magician(emulator.port, reply_timeout=REPLY_TIMEOUT, settings=SLOW)
    arm.connect()
    timer = threading.Timer(0.2, emulator.hang_up)
    timer.start()
    with pytest.raises(DobotConnectionError):
        arm.move_to((250.0, 100.0, -30.0, 0.0))
    timer.join()
    assert not arm.connected
    emulator.plug_in()
    arm.connect()
    assert arm.connected
    arm.close()


def test_a_power_cycle_brings_back_the_reset_alarm_and_connect_clears_it(arm, emulator):
    emulator.hang_up()
    emulator.plug_in(power_cycle=True)
    assert emulator.alarms == [protocol.ALARM_RESET]
    arm.close()
    arm.connect()
    assert arm.alarms() == []
