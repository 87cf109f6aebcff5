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

"""The Magician as a device: connect, home, move, suction, queue waits, alarms, stop, pick.

Safety rules kept here, below any ROS node: every motion is planned and checked against the
workspace before anything is sent (a refused motion raises :class:`kinematics.WorkspaceError`
and leaves the arm untouched); every queued command checks for queue space first; every wait
ends, with the index reached, an alarm (:class:`DobotAlarmError`), a stop
(:class:`DobotStoppedError`) or a timeout (:class:`DobotTimeoutError`).
"""

from dataclasses import dataclass, field
import threading
import time
from typing import List, Optional, Sequence, Tuple

from pointing_teach.robot import kinematics, protocol
from pointing_teach.robot.serial_client import (
    BAUDRATE, DobotConnectionError, DobotError, DobotNoReplyError, DobotTimeoutError,
    SerialClient)

__all__ = ['ArmState', 'DeviceInfo', 'DobotAlarmError', 'DobotConnectionError', 'DobotError',
           'DobotNoReplyError', 'DobotStoppedError', 'DobotTimeoutError', 'Magician',
           'MotionSettings', 'TOOLS']

# Tool name -> (end-effector command, default radial offset in mm).
TOOLS = {
    'suction_cup': ('SetEndEffectorSuctionCup', kinematics.SUCTION_CUP_OFFSET),
    'gripper': ('SetEndEffectorGripper', kinematics.SUCTION_CUP_OFFSET),
    'none': ('', 0.0),
}
MOVES = {'jump': protocol.PTP_JUMP_XYZ, 'movj': protocol.PTP_MOVJ_XYZ,
         'movl': protocol.PTP_MOVL_XYZ}
HOME_TIMEOUT = 45.0  # homing takes up to about 30 s on the real arm
SETUP_TIMEOUT = 5.0
# A motion may take this many times its planned duration, plus the margin, before a wait gives up.
TIMEOUT_FACTOR = 2.0
TIMEOUT_MARGIN = 5.0
Pose = kinematics.Pose


class DobotAlarmError(DobotError):
    """An alarm is active: the arm's queue stalls until the alarms are cleared."""

    def __init__(self, alarms: Sequence[int], doing: str) -> None:
        self.alarms = list(alarms)
        super().__init__('alarm while %s: %s; fix the cause, then clear the alarms'
                         % (doing, '; '.join(protocol.describe_alarm(a) for a in self.alarms)))


class DobotStoppedError(DobotError):
    """The motion was cut short by :meth:`Magician.stop`."""


@dataclass(frozen=True)
class DeviceInfo:
    """What the arm says about itself at connect."""

    name: str
    serial_number: str
    version: Tuple[int, int, int]

    def __str__(self) -> str:
        return '%s (SN %s, firmware %d.%d.%d)' % ((self.name, self.serial_number) + self.version)


@dataclass(frozen=True)
class ArmState:
    """Tool pose (x, y, z, r; mm, degrees) and joints j1..j4 (degrees) at one instant."""

    pose: Pose
    joints: kinematics.Joints


@dataclass(frozen=True)
class MotionSettings:
    """PTP speeds and the JUMP travel height, as sent to the arm at connect and on change."""

    velocity: float = 100.0  # mm/s, and deg/s for r
    acceleration: float = 100.0  # mm/s^2, and deg/s^2 for r
    joint_velocity: float = 100.0  # deg/s, every joint
    joint_acceleration: float = 100.0  # deg/s^2
    velocity_ratio: float = 100.0  # percent
    acceleration_ratio: float = 100.0  # percent
    jump_height: float = 20.0  # mm a JUMP rises above the higher of its two ends
    travel_z: float = 80.0  # mm: a JUMP never travels higher (the arm's zLimit)

    def joint_params(self) -> Tuple[float, ...]:
        """Parameters of SetPTPJointParams."""
        return (self.joint_velocity,) * 4 + (self.joint_acceleration,) * 4

    def coordinate_params(self) -> Tuple[float, ...]:
        """Parameters of SetPTPCoordinateParams."""
        return (self.velocity, self.velocity, self.acceleration, self.acceleration)

    def jump_params(self) -> Tuple[float, float]:
        """Parameters of SetPTPJumpParams."""
        return (self.jump_height, self.travel_z)

    def common_params(self) -> Tuple[float, float]:
        """Parameters of SetPTPCommonParams."""
        return (self.velocity_ratio, self.acceleration_ratio)


@dataclass
class _Step:
    """A queued command of a sequence, with what it is for and how long it may take."""

    doing: str
    command: str
    values: Tuple
    timeout: float
    index: int = field(default=0)


class Magician:
    """A Dobot Magician on a serial port; thread-safe, and :meth:`stop` works from any thread."""

    def __init__(self, port: str, tool: str = 'suction_cup', tool_offset: Optional[float] = None,
                 settings: MotionSettings = MotionSettings(),
                 home_pose: Pose = (200.0, 0.0, 50.0, 0.0), z_min: float = -100.0,
                 z_max: float = 170.0, baudrate: int = BAUDRATE, reply_timeout: float = 1.0,
                 poll_interval: float = 0.01) -> None:
        if tool not in TOOLS:
            raise ValueError('tool must be one of %s, got %r' % (', '.join(TOOLS), tool))
        self.tool = tool
        offset = TOOLS[tool][1] if tool_offset is None else tool_offset
        self.workspace = kinematics.Workspace(offset, z_min, z_max)
        self.settings = settings
        self.home_pose = tuple(home_pose)
        self.poll_interval = poll_interval
        self.client = SerialClient(port, baudrate, reply_timeout)
        self.info: Optional[DeviceInfo] = None
        # Stop bumps the generation; queueing and waits started under an older one give up.
        # The lock orders a stop against queueing so nothing slips in after the queue clear.
        self._generation = 0
        self._stop_lock = threading.Lock()
        self._sent_settings: Optional[Tuple] = None

    @property
    def port(self) -> str:
        """The serial port path."""
        return self.client.port

    @property
    def connected(self) -> bool:
        """Whether the port is open and the connect sequence has run."""
        return self.client.is_open and self.info is not None

    # -- connection ------------------------------------------------------------------------

    def connect(self) -> DeviceInfo:
        """Open the port and bring the arm to a known state; return what it says about itself.

        Reads name, serial number and firmware version; clears the alarms (the reset alarm is set
        at every power-up and would stall the queue); force-stops, clears and starts the queue;
        sets the tool offset explicitly (a silently zero offset misplaces every target), the PTP
        speeds and the home pose.
        """
        self.info = None
        self.client.open()
        try:
            name, = self.client.request('GetDeviceName')
            serial_number, = self.client.request('GetDeviceSN')
            version = self.client.request('GetDeviceVersion')
            self.client.request('ClearAllAlarmsState')
            self._reset_queue()
            self._sent_settings = None
            self._run([_Step('setting the tool offset', 'SetEndEffectorParams',
                             (self.workspace.tool_offset, 0.0, 0.0), SETUP_TIMEOUT),
                       _Step('setting the home pose', 'SetHOMEParams', self.home_pose,
                             SETUP_TIMEOUT)] + self._settings_steps(), self._generation)
            offset = self.client.request('GetEndEffectorParams')[0]
            if abs(offset - self.workspace.tool_offset) > 0.01:
                raise DobotError('the arm kept tool offset %.1f mm after being sent %.1f mm'
                                 % (offset, self.workspace.tool_offset))
        except DobotError:
            self.client.close()
            raise
        self.info = DeviceInfo(name, serial_number, tuple(version))
        return self.info

    def close(self) -> None:
        """Close the port."""
        self.info = None
        self.client.close()

    def _reset_queue(self) -> None:
        # The documented cancel sequence: force stop, clear, start again.
        for name in ('SetQueuedCmdForceStopExec', 'SetQueuedCmdClear', 'SetQueuedCmdStartExec'):
            self.client.request(name)

    def _settings_steps(self) -> List[_Step]:
        settings = self.settings
        params = (settings.joint_params(), settings.coordinate_params(),
                  settings.jump_params(), settings.common_params())
        if params == self._sent_settings:
            return []
        self._sent_settings = params
        names = ('SetPTPJointParams', 'SetPTPCoordinateParams', 'SetPTPJumpParams',
                 'SetPTPCommonParams')
        return [_Step('setting the PTP parameters', name, values, SETUP_TIMEOUT)
                for name, values in zip(names, params)]

    # -- reading ---------------------------------------------------------------------------

    def state(self) -> ArmState:
        """Return the current pose and joints."""
        values = self.client.request('GetPose')
        return ArmState(tuple(values[:4]), tuple(values[4:]))

    def alarms(self) -> List[int]:
        """Return the active alarm codes (see :func:`protocol.describe_alarm`)."""
        return protocol.decode_alarms(self.client.request('GetAlarmsState')[0])

    def clear_alarms(self) -> List[int]:
        """Clear all alarms; return those that were active."""
        active = self.alarms()
        self.client.request('ClearAllAlarmsState')
        return active

    # -- motion ----------------------------------------------------------------------------

    def check_move(self, pose: Sequence[float], mode: str = 'jump',
                   start: Optional[kinematics.Joints] = None) -> List[kinematics.Segment]:
        """Plan a move to ``pose`` and check it; raise :class:`WorkspaceError` saying why not."""
        if mode not in MOVES:
            raise ValueError('mode must be one of %s, got %r' % (', '.join(MOVES), mode))
        if start is None:
            start = self.state().joints
        return self.workspace.plan(MOVES[mode], start, tuple(pose), *self.settings.jump_params())

    def move_to(self, pose: Sequence[float], mode: str = 'jump', timeout: Optional[float] = None
                ) -> None:
        """Move the tool to ``pose`` (x, y, z, r) by JUMP, MOVJ or MOVL and wait until there."""
        generation = self._generation
        segments = self.check_move(pose, mode)
        self._run(self._settings_steps() + [self._move_step(pose, mode, segments, timeout)],
                  generation)

    def home(self, timeout: float = HOME_TIMEOUT) -> None:
        """Home the arm (find the reference switches, then go to the home pose) and wait."""
        self.workspace.check_pose(self.home_pose)
        self._run([_Step('setting the home pose', 'SetHOMEParams', self.home_pose,
                         SETUP_TIMEOUT),
                   _Step('homing', 'SetHOMECmd', (0,), timeout)], self._generation)

    def set_effector(self, on: bool) -> None:
        """Switch the suction cup (or close the gripper) on or off, through the queue, and wait."""
        self._run([self._effector_step(on)], self._generation)

    def pick_and_place(self, target: Sequence[float], pick_z: float, drop: Sequence[float],
                       ready: Optional[Sequence[float]] = None, r: float = 0.0,
                       vacuum_ms: int = 300, timeout: Optional[float] = None) -> None:
        """Pick at ``target`` (x, y) and ``pick_z``, place at ``drop`` (x, y, z, r), return.

        JUMP above and down to the target, suction on, lift to the travel height, JUMP to the
        drop pose, release, JUMP to ``ready`` (the pose at the start when None). The whole path
        is checked before the first command is sent.
        """
        generation = self._generation
        start = self.state()
        x, y = target[:2]
        travel = max(self.settings.travel_z, pick_z)
        legs = [('going to the target', (x, y, pick_z, r), 'jump'),
                ('lifting the object', (x, y, travel, r), 'movl'),
                ('going to the drop pose', tuple(drop), 'jump'),
                ('returning', tuple(ready) if ready is not None else start.pose, 'jump')]
        joints, moves = start.joints, []
        for doing, pose, mode in legs:
            try:
                segments = self.check_move(pose, mode, joints)
            except kinematics.WorkspaceError as error:
                raise kinematics.WorkspaceError('refused (%s): %s' % (doing, error),
                                                error.alarm) from None
            moves.append(self._move_step(pose, mode, segments, timeout, doing))
            joints = segments[-1].end
        steps = self._settings_steps() + [
            moves[0], self._effector_step(True), self._wait_step(vacuum_ms), moves[1], moves[2],
            self._effector_step(False), self._wait_step(vacuum_ms), moves[3]]
        self._run(steps, generation)

    def stop(self) -> None:
        """Stop at once: force-stop and clear the queue; any wait in progress ends stopped."""
        with self._stop_lock:
            self._generation += 1
            self._reset_queue()

    def _move_step(self, pose: Sequence[float], mode: str, segments: List[kinematics.Segment],
                   timeout: Optional[float], doing: str = '') -> _Step:
        if timeout is None:
            seconds = sum(kinematics.segment_time(
                segment, self.settings.joint_params(), self.settings.coordinate_params(),
                self.settings.common_params()) for segment in segments)
            timeout = TIMEOUT_FACTOR * seconds + TIMEOUT_MARGIN
        doing = doing or 'moving to (%.1f, %.1f, %.1f)' % tuple(pose[:3])
        return _Step(doing, 'SetPTPCmd', (MOVES[mode],) + tuple(pose), timeout)

    def _effector_step(self, on: bool) -> _Step:
        command = TOOLS[self.tool][0]
        if not command:
            raise DobotError('tool "none" has no suction cup or gripper to switch')
        return _Step('switching the %s %s' % (self.tool.replace('_', ' '), 'on' if on else 'off'),
                     command, (int(on), int(on)), SETUP_TIMEOUT)

    def _wait_step(self, milliseconds: int) -> _Step:
        return _Step('pausing', 'SetWAITCmd', (int(milliseconds),),
                     TIMEOUT_FACTOR * milliseconds / 1000.0 + TIMEOUT_MARGIN)

    # -- queue -----------------------------------------------------------------------------

    def _run(self, steps: List[_Step], generation: int) -> None:
        """Queue ``steps`` in order, then wait for each to finish.

        Nothing is queued while an alarm is active: the arm would acknowledge the commands and
        run them, unexpectedly, as soon as someone clears the alarm. For the same reason a
        sequence that fails midway is cancelled, so no rest of it runs later.
        """
        alarms = self.alarms()
        if alarms:
            raise DobotAlarmError(alarms, 'idle, before %s (nothing was sent)' % steps[0].doing)
        try:
            for step in steps:
                self._wait_for_space(step, generation)
                with self._stop_lock:
                    self._check_generation(generation, step)
                    step.index, = self.client.request(step.command, *step.values)
            for step in steps:
                self.wait_for(step.index, step.timeout, step.doing, generation)
        except (DobotAlarmError, DobotTimeoutError):
            self._cancel()
            raise

    def _cancel(self) -> None:
        with self._stop_lock:
            try:
                self._reset_queue()
            except DobotError:
                pass  # the port is failing too; the error being raised already says so

    def _check_generation(self, generation: int, step: _Step) -> None:
        if generation != self._generation:
            raise DobotStoppedError('stopped while %s' % step.doing)

    def _wait_for_space(self, step: _Step, generation: int) -> None:
        deadline = time.monotonic() + step.timeout
        while self.client.request('GetQueuedCmdLeftSpace')[0] < 1:
            self._poll(deadline, step.doing + ' (the queue is full)', generation)

    def wait_for(self, index: int, timeout: float, doing: str = 'waiting for the queue',
                 generation: Optional[int] = None) -> None:
        """Wait until queued command ``index`` has run (current index >= ``index``).

        Alarms are polled as well: the queue does not run while one is active, so an alarm ends
        the wait with :class:`DobotAlarmError` instead of letting it run into the timeout.
        """
        deadline = time.monotonic() + timeout
        while self.client.request('GetQueuedCmdCurrentIndex')[0] < index:
            self._poll(deadline, doing, generation)

    def _poll(self, deadline: float, doing: str, generation: Optional[int]) -> None:
        if generation is not None and generation != self._generation:
            raise DobotStoppedError('stopped while %s' % doing)
        alarms = self.alarms()
        if alarms:
            raise DobotAlarmError(alarms, doing)
        if time.monotonic() > deadline:
            raise DobotTimeoutError('timed out while %s; the arm did not finish in time' % doing)
        time.sleep(self.poll_interval)
