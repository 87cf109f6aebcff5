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

"""The ``dobot`` node: the Magician driver on ROS (thin adapter over robot.magician).

Topics and services use metres and radians; the arm speaks millimetres and degrees, converted
here. The node owns the serial port through one :class:`Magician`. A missing or vanished port
never stops the node: it reports on /diagnostics and in every service answer, and reconnects.
"""

import math
import threading
import time
from typing import Callable, List, Optional, Sequence

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PointStamped, PoseStamped
from rcl_interfaces.msg import FloatingPointRange, IntegerRange
from rcl_interfaces.msg import SetParametersResult
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup, ReentrantCallbackGroup
from rclpy.exceptions import InvalidParameterValueException
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from std_srvs.srv import SetBool, Trigger

from pointing_teach.nodes.guard import GuardedNode
from pointing_teach.nodes.parameters import declare_parameters, NodeUsage, ParameterTable
from pointing_teach.nodes.runtime import InlineCallbackGroup, run_node, StartupError
from pointing_teach.robot import protocol
from pointing_teach.robot.kinematics import WorkspaceError
from pointing_teach.robot.magician import (
    DobotAlarmError, DobotConnectionError, DobotError, DobotStoppedError, Magician,
    MotionSettings, TOOLS)

FRAME = 'magician_base'
JOINT_NAMES = ['magician_joint_%d' % axis for axis in range(1, 5)]
TICK_S = 0.25  # how often the connection keeper looks; attempts are spaced by reconnect_period_s


def _range(low: float, high: float) -> dict:
    return {'floating_point_range': [FloatingPointRange(from_value=low, to_value=high)]}


# read_only ones are fixed at start.
PARAMETERS: ParameterTable = {
    'port': ('/dev/ttyUSB0', 'Serial port of the arm (CP210x/CH340: /dev/ttyUSB0, CH9102: '
             '/dev/ttyACM0, or the pty of dobot_emulator); a change reconnects', {}),
    'baudrate': (115200, 'Serial speed; the Magician uses 115200', {'read_only': True}),
    'tool': ('suction_cup', 'End effector: suction_cup, gripper or none', {'read_only': True}),
    'tool_offset_mm': (59.7, 'Radial offset of the tool tip from the flange (xBias), mm; '
                       'suction cup and gripper 59.7', dict(read_only=True, **_range(0.0, 150.0))),
    'velocity_mm_s': (100.0, 'Cartesian PTP velocity, mm/s', _range(1.0, 500.0)),
    'acceleration_mm_s2': (100.0, 'Cartesian PTP acceleration, mm/s^2', _range(1.0, 500.0)),
    'joint_velocity_deg_s': (100.0, 'Joint PTP velocity, deg/s', _range(1.0, 320.0)),
    'joint_acceleration_deg_s2': (100.0, 'Joint PTP acceleration, deg/s^2', _range(1.0, 320.0)),
    'velocity_ratio_percent': (100.0, 'Scales every velocity, percent', _range(1.0, 100.0)),
    'acceleration_ratio_percent': (100.0, 'Scales every acceleration, percent',
                                   _range(1.0, 100.0)),
    'travel_z_mm': (80.0, 'Safe travel height: a JUMP never travels higher, and a pick lifts '
                    'the object to it, mm', _range(-50.0, 170.0)),
    'jump_height_mm': (20.0, 'How far a JUMP rises above the higher of its ends (capped by '
                       'travel_z_mm), mm', _range(0.0, 150.0)),
    'pick_z_mm': (-40.0, 'Height of the tool tip when picking, robot frame, mm (x, y come from '
                  'object_position)', _range(-100.0, 170.0)),
    'place_z_mm': (-30.0, 'Height of the tool tip when releasing at the drop pose, mm',
                   _range(-100.0, 170.0)),
    'drop_pose_mm': ([150.0, 150.0, 0.0], 'Drop pose [x, y, r] (mm, mm, deg) at place_z_mm', {}),
    'home_pose_mm': ([200.0, 0.0, 50.0, 0.0], 'Home pose [x, y, z, r] (mm, deg): where homing '
                     'ends and where a pick returns to', {}),
    'home_on_start': (False, 'Home the arm after every (re)connect (needed after power-up; takes '
                      'up to 30 s)', {'read_only': True}),
    'z_min_mm': (-100.0, 'Lowest z the driver allows (the table), mm', dict(
        read_only=True, **_range(-150.0, 170.0))),
    'z_max_mm': (170.0, 'Highest z the driver allows, mm', dict(read_only=True,
                                                                **_range(-150.0, 250.0))),
    'vacuum_ms': (300, 'Pause after switching the suction on or off, ms', {
        'integer_range': [IntegerRange(from_value=0, to_value=5000)]}),
    'target_max_age_s': (5.0, 'An object_position older than this is stale: pick refuses it, s',
                         _range(0.0, 3600.0)),
    'publish_rate_hz': (10.0, 'Rate of joint_states and dobot/pose, Hz', dict(
        read_only=True, **_range(0.1, 100.0))),
    'reconnect_period_s': (2.0, 'Pause between connection attempts, s', _range(0.1, 60.0)),
    'reply_timeout_s': (1.0, 'How long to wait for each reply frame (one retry follows), s',
                        dict(read_only=True, **_range(0.05, 10.0))),
}
USAGE = NodeUsage('dobot', __doc__, PARAMETERS)
ARRAY_LENGTHS = {'drop_pose_mm': 3, 'home_pose_mm': 4}


class _Refused(Exception):
    """A service cannot run now; the message says why and what to do."""


class DobotNode(GuardedNode):
    """Drive a Dobot Magician: state topics, diagnostics, pick/home/suction/stop services."""

    def __init__(self, **kwargs) -> None:
        super().__init__('dobot', **kwargs)
        self.add_on_set_parameters_callback(self._check_parameters)
        try:
            declare_parameters(self, PARAMETERS)
        except InvalidParameterValueException as error:
            self.destroy_node()
            raise StartupError('dobot: %s' % error) from None
        self._device = self._make_device()
        self._busy = threading.Lock()  # one moving service at a time; a second one is refused
        self._activity = 'idle'
        self._shutting_down = False
        self._problem = 'not connected yet'
        self._next_attempt = 0.0
        self._target: Optional[PointStamped] = None
        self._target_time = 0.0
        self._target_lock = threading.Lock()
        self._alarms: List[int] = []

        # Moving services share a reentrant group, so a second pick is answered (refused) at
        # once instead of queueing behind the first; stop and the rest have their own.
        moving = ReentrantCallbackGroup()
        control = ReentrantCallbackGroup()
        self._joint_pub = self.create_publisher(JointState, 'joint_states', 10)
        self._pose_pub = self.create_publisher(PoseStamped, 'dobot/pose', 10)
        self._diag_pub = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        # Only stores the message: 30 a second while the finder tracks, too many for the pool.
        self.create_subscription(PointStamped, 'object_position', self._on_target, 10,
                                 callback_group=InlineCallbackGroup())
        self.create_service(Trigger, 'pick', self._on_pick, callback_group=moving)
        self.create_service(Trigger, 'home', self._on_home, callback_group=moving)
        self.create_service(SetBool, 'dobot/suction', self._on_suction, callback_group=moving)
        self.create_service(Trigger, 'dobot/clear_alarms', self._on_clear_alarms,
                            callback_group=control)
        self.create_service(Trigger, 'dobot/stop', self._on_stop, callback_group=control)
        self.create_timer(1.0 / self._value('publish_rate_hz'), self._publish_state,
                          callback_group=MutuallyExclusiveCallbackGroup())
        self.create_timer(1.0, self._publish_diagnostics,
                          callback_group=MutuallyExclusiveCallbackGroup())
        # Connecting (and homing on start) can take long: its own group keeps topics flowing.
        self.create_timer(TICK_S, self._keep_connected,
                          callback_group=MutuallyExclusiveCallbackGroup())

    # -- parameters ------------------------------------------------------------------------

    def _value(self, name: str):
        return self.get_parameter(name).value

    def _check_parameters(self, parameters: List[Parameter]) -> SetParametersResult:
        for parameter in parameters:
            problem = _parameter_problem(parameter.name, parameter.value)
            if problem:
                return SetParametersResult(successful=False,
                                           reason='%s: %s' % (parameter.name, problem))
        return SetParametersResult(successful=True)

    def _make_device(self) -> Magician:
        return Magician(self._value('port'), tool=self._value('tool'),
                        tool_offset=self._value('tool_offset_mm'),
                        settings=self._settings(), home_pose=self._home_pose(),
                        z_min=self._value('z_min_mm'), z_max=self._value('z_max_mm'),
                        baudrate=self._value('baudrate'),
                        reply_timeout=self._value('reply_timeout_s'))

    def _settings(self) -> MotionSettings:
        return MotionSettings(
            velocity=self._value('velocity_mm_s'),
            acceleration=self._value('acceleration_mm_s2'),
            joint_velocity=self._value('joint_velocity_deg_s'),
            joint_acceleration=self._value('joint_acceleration_deg_s2'),
            velocity_ratio=self._value('velocity_ratio_percent'),
            acceleration_ratio=self._value('acceleration_ratio_percent'),
            jump_height=self._value('jump_height_mm'), travel_z=self._value('travel_z_mm'))

    def _home_pose(self) -> tuple:
        return tuple(self._value('home_pose_mm'))

    # -- connection ------------------------------------------------------------------------

    @property
    def connected(self) -> bool:
        """Whether the arm is connected and set up."""
        return self._device.connected

    @property
    def status(self) -> str:
        """One line: what the driver is doing or what is wrong."""
        if not self._device.connected:
            return 'not connected to %s: %s; retrying every %.1f s' % (
                self._device.port, self._problem, self._value('reconnect_period_s'))
        return self._activity

    @property
    def target_age(self) -> Optional[float]:
        """Seconds since the latest object_position arrived, or None before the first."""
        with self._target_lock:
            if self._target is None:
                return None
            return time.monotonic() - self._target_time

    def _keep_connected(self) -> None:
        if self._value('port') != self._device.port:
            with self._busy:
                self._device.close()
                self._device = self._make_device()
                self._problem = 'the port parameter changed'
        if self._device.connected or time.monotonic() < self._next_attempt:
            return
        if not self._busy.acquire(blocking=False):
            return
        try:
            self._activity = 'connecting'
            self._device.home_pose = self._home_pose()
            self._device.settings = self._settings()
            info = self._device.connect()
            self.get_logger().info('connected to %s on %s' % (info, self._device.port))
            if self._value('home_on_start'):
                self._activity = 'homing'
                self._device.home()
        except DobotError as error:
            self._lost(error)
        finally:
            self._activity = 'idle'
            self._next_attempt = time.monotonic() + self._value('reconnect_period_s')
            self._busy.release()

    def _lost(self, error: Exception) -> None:
        """Remember why the arm is not usable; a connection error closes it for a reconnect."""
        if isinstance(error, DobotConnectionError) or not self._device.connected:
            if str(error) != self._problem:  # said once, not at every attempt
                self.get_logger().warning('%s; retrying every %.1f s' % (
                    error, self._value('reconnect_period_s')))
            self._problem = str(error)
            self._alarms = []  # unknown until the arm answers again
            self._device.close()

    # -- topics ----------------------------------------------------------------------------

    def _on_target(self, msg: PointStamped) -> None:
        with self._target_lock:
            self._target, self._target_time = msg, time.monotonic()

    def _publish_state(self) -> None:
        if not self._device.connected:
            return
        try:
            state = self._device.state()
        except DobotError as error:
            self._lost(error)
            return
        stamp = self.get_clock().now().to_msg()
        joints = JointState()
        joints.header.stamp = stamp
        joints.name = JOINT_NAMES
        joints.position = [math.radians(angle) for angle in state.joints]
        self._joint_pub.publish(joints)
        pose = PoseStamped()
        pose.header.stamp = stamp
        pose.header.frame_id = FRAME
        x, y, z, r = state.pose
        pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = (
            x / 1000.0, y / 1000.0, z / 1000.0)
        pose.pose.orientation.z = math.sin(math.radians(r) / 2.0)
        pose.pose.orientation.w = math.cos(math.radians(r) / 2.0)
        self._pose_pub.publish(pose)

    def _publish_diagnostics(self) -> None:
        status = DiagnosticStatus(name='dobot: Magician', hardware_id=self._device.port)
        values = {'port': self._device.port, 'connected': str(self._device.connected),
                  'activity': self._activity, 'tool': self._device.tool,
                  'tool_offset_mm': '%.1f' % self._device.workspace.tool_offset,
                  'replies_retried': str(self._device.client.retried)}
        if self._device.connected:
            try:
                self._alarms = self._device.alarms()
            except DobotError as error:
                self._lost(error)
        if not self._device.connected:
            status.level, status.message = DiagnosticStatus.ERROR, self.status
        elif self._alarms:
            status.level = DiagnosticStatus.ERROR
            status.message = 'alarm: %s' % '; '.join(map(protocol.describe_alarm, self._alarms))
        else:
            status.level, status.message = DiagnosticStatus.OK, self.status
        if self._device.info is not None:
            values['device'] = str(self._device.info)
        age = self.target_age
        values['object_position_age_s'] = 'none received' if age is None else '%.1f' % age
        values['alarms'] = '; '.join(map(protocol.describe_alarm, self._alarms)) or 'none'
        status.values = [KeyValue(key=key, value=value) for key, value in values.items()]
        array = DiagnosticArray(status=[status])
        array.header.stamp = self.get_clock().now().to_msg()
        self._diag_pub.publish(array)

    # -- services --------------------------------------------------------------------------

    def _moving(self, response, doing: str, action: Callable[[Magician], str]):
        """Run ``action`` as the one motion in progress; fill ``response`` either way."""
        if not self._busy.acquire(blocking=False):
            response.success = False
            response.message = 'busy (%s); wait for it to finish or call dobot/stop' % (
                self._activity)
            return response
        try:
            device = self._ready_device()
            self._activity = doing
            device.settings = self._settings()
            device.home_pose = self._home_pose()
            response.message = action(device)
            response.success = True
        except _Refused as error:
            response.success, response.message = False, str(error)
        except WorkspaceError as error:
            response.success = False
            response.message = 'refused, nothing was sent to the arm: %s' % error
        except DobotStoppedError as error:
            response.success = False
            response.message = '%s (%s)' % (
                error, 'the driver is shutting down' if self._shutting_down else 'dobot/stop')
        except DobotAlarmError as error:
            response.success = False
            response.message = '%s with dobot/clear_alarms' % error
        except DobotError as error:
            self._lost(error)
            response.success, response.message = False, str(error)
        finally:
            self._activity = 'idle'
            self._busy.release()
        if not response.success:
            self.get_logger().warning('%s: %s' % (doing, response.message))
        return response

    def _ready_device(self) -> Magician:
        if not self._device.connected:
            raise _Refused(self.status)
        return self._device

    def _fresh_target(self) -> tuple:
        with self._target_lock:
            target, received = self._target, self._target_time
        if target is None:
            raise _Refused('no object_position received yet; find the object first')
        age, limit = time.monotonic() - received, self._value('target_max_age_s')
        if age > limit:
            raise _Refused('object_position is stale (%.1f s old, limit target_max_age_s = '
                           '%.1f s); find the object again' % (age, limit))
        if target.header.frame_id not in (FRAME, ''):
            raise _Refused('object_position is in frame %r; it must be in %s (metres)'
                           % (target.header.frame_id, FRAME))
        x, y = target.point.x * 1000.0, target.point.y * 1000.0
        if not (math.isfinite(x) and math.isfinite(y)):
            raise _Refused('object_position is not a finite point: (%r, %r)' % (x, y))
        return x, y

    def _on_pick(self, request: Trigger.Request, response: Trigger.Response):
        def pick(device: Magician) -> str:
            x, y = self._fresh_target()
            started = time.monotonic()
            drop_x, drop_y, drop_r = self._value('drop_pose_mm')
            place_z = self._value('place_z_mm')
            pick_z = self._value('pick_z_mm')
            self._activity = 'picking at (%.1f, %.1f, %.1f) mm' % (x, y, pick_z)
            device.pick_and_place((x, y), pick_z, (drop_x, drop_y, place_z, drop_r),
                                  ready=self._home_pose(), vacuum_ms=self._value('vacuum_ms'))
            return ('picked at (%.1f, %.1f, %.1f) mm, placed at (%.1f, %.1f, %.1f) mm in %.1f s'
                    % (x, y, pick_z, drop_x, drop_y, place_z, time.monotonic() - started))
        return self._moving(response, 'picking', pick)

    def _on_home(self, request: Trigger.Request, response: Trigger.Response):
        def home(device: Magician) -> str:
            device.home()
            return 'homed; at (%.1f, %.1f, %.1f) mm' % device.state().pose[:3]
        return self._moving(response, 'homing', home)

    def _on_suction(self, request: SetBool.Request, response: SetBool.Response):
        word = 'on' if request.data else 'off'

        def suction(device: Magician) -> str:
            device.set_effector(request.data)
            return '%s %s' % (device.tool.replace('_', ' '), word)
        return self._moving(response, 'switching the suction %s' % word, suction)

    def _on_clear_alarms(self, request: Trigger.Request, response: Trigger.Response):
        def clear(device: Magician) -> str:
            cleared = device.clear_alarms()
            self._alarms = []
            return 'cleared: %s' % (
                '; '.join(map(protocol.describe_alarm, cleared)) or 'no alarm was active')
        return self._control(response, 'clearing the alarms', clear)

    def _on_stop(self, request: Trigger.Request, response: Trigger.Response):
        def stop(device: Magician) -> str:
            device.stop()
            return 'stopped; the queue is cleared'
        return self._control(response, 'stopping', stop)

    def _control(self, response, doing: str, action: Callable[[Magician], str]):
        """Run ``action`` now, whatever else runs (no busy check); fill ``response``."""
        try:
            response.message = action(self._ready_device())
            response.success = True
        except (_Refused, DobotError) as error:
            if isinstance(error, DobotError):
                self._lost(error)
            response.success, response.message = False, '%s failed: %s' % (doing, error)
        return response

    def interrupt(self) -> None:
        """Stop a motion in progress: the node is going, and the arm must not go on unwatched.

        Without it the Magician would run the rest of its queue after the driver had quit, and
        the process would wait for the motion before it could exit.
        """
        self._shutting_down = True
        if self._busy.locked() and self._device.connected:
            self.get_logger().warning('shutting down while %s: stopping the arm' % self._activity)
            try:
                self._device.stop()
            except DobotError as error:
                self.get_logger().error('could not stop the arm on shutdown: %s' % error)

    def destroy_node(self) -> None:
        """Close the port with the node."""
        device = getattr(self, '_device', None)
        if device is not None:
            device.close()
        super().destroy_node()


def _parameter_problem(name: str, value: object) -> str:
    """Return what is wrong with a parameter value, or '' (ranges are in the descriptors)."""
    if name == 'port' and not str(value).strip():
        return 'must name a serial port, e.g. /dev/ttyUSB0'
    if name == 'tool' and value not in TOOLS:
        return 'must be one of %s, not %r' % (', '.join(TOOLS), value)
    if name in ARRAY_LENGTHS:
        values: Sequence = list(value) if value is not None else []
        if len(values) != ARRAY_LENGTHS[name] or not all(math.isfinite(v) for v in values):
            return 'must be %d finite numbers, got %r' % (ARRAY_LENGTHS[name], values)
    return ''


def main(args: Optional[List[str]] = None) -> int:
    """Run the dobot node."""
    return run_node(DobotNode, args, USAGE)
