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

"""Magician geometry: forward and inverse kinematics, joint limits, motion paths, workspace check.

Millimetres and degrees throughout, as the arm speaks them. The same path planner serves the
emulator (to move) and the driver (to refuse a motion before anything is sent), so both agree on
what is reachable.
"""

from dataclasses import dataclass
import math
from typing import List, Sequence, Tuple

from pointing_teach.robot import protocol

REAR_ARM = 135.0
FOREARM = 147.0
BASE_HEIGHT = 138.0  # base plate to shoulder axis; z = 0 is at the shoulder
SUCTION_CUP_OFFSET = 59.7  # Dobot's xBias for the suction cup and the gripper

# (min, max) degrees of j1..j4.
JOINT_LIMITS = ((-125.0, 125.0), (-5.0, 90.0), (-15.0, 70.0), (-150.0, 150.0))
# The parallelogram couples j2 and j3 (measured): j3 >= j2 - 55 once j2 > 40, and
# j2 >= j3 - 70 once j3 > 65.
COUPLING_J2 = 40.0
COUPLING_J3_MIN_BELOW_J2 = 55.0
COUPLING_J3 = 65.0
COUPLING_J2_MIN_BELOW_J3 = 70.0

Pose = Tuple[float, float, float, float]  # x, y, z, r (tool tip, mm and degrees)
Joints = Tuple[float, float, float, float]  # j1..j4 in degrees

# Path sampling step for the checks, mm or degrees: fine enough to catch a dip into a limit.
SAMPLE_STEP = 2.0


class WorkspaceError(ValueError):
    """A target or path the arm cannot reach; ``alarm`` is the code the firmware would raise."""

    def __init__(self, message: str, alarm: int = protocol.ALARM_IK_LIMIT) -> None:
        super().__init__(message)
        self.alarm = alarm


def forward(joints: Sequence[float], tool_offset: float = SUCTION_CUP_OFFSET) -> Pose:
    """Return the tool pose (x, y, z, r) of joint angles j1..j4."""
    j1, j2, j3, j4 = (math.radians(angle) for angle in joints)
    radius = FOREARM * math.cos(j3) + REAR_ARM * math.sin(j2) + tool_offset
    z = REAR_ARM * math.cos(j2) - FOREARM * math.sin(j3)
    return (radius * math.cos(j1), radius * math.sin(j1), z, math.degrees(j1 + j4))


def joint_limit_violation(joints: Sequence[float]) -> str:
    """Return why ``joints`` break a limit or the j2/j3 coupling, or '' when they do not."""
    for axis, (angle, (low, high)) in enumerate(zip(joints, JOINT_LIMITS)):
        if not low - 1e-6 <= angle <= high + 1e-6:
            return 'j%d = %.1f deg is outside %.0f..%.0f deg' % (axis + 1, angle, low, high)
    j2, j3 = joints[1], joints[2]
    if j2 > COUPLING_J2 and j3 < j2 - COUPLING_J3_MIN_BELOW_J2 - 1e-6:
        return ('j3 = %.1f deg is below j2 - %.0f = %.1f deg (the parallelogram folds: target too '
                'far out and low)' % (j3, COUPLING_J3_MIN_BELOW_J2, j2 - COUPLING_J3_MIN_BELOW_J2))
    if j3 > COUPLING_J3 and j2 < j3 - COUPLING_J2_MIN_BELOW_J3 - 1e-6:
        return ('j2 = %.1f deg is below j3 - %.0f = %.1f deg (the parallelogram folds: target too '
                'close and low)' % (j2, COUPLING_J2_MIN_BELOW_J3, j3 - COUPLING_J2_MIN_BELOW_J3))
    return ''


def inverse(pose: Sequence[float], tool_offset: float = SUCTION_CUP_OFFSET) -> Joints:
    """Return j1..j4 that put the tool at ``pose``; raise :class:`WorkspaceError` if none can."""
    x, y, z, r = pose
    j1 = math.atan2(y, x)
    radius = math.hypot(x, y) - tool_offset
    distance = math.hypot(radius, z)
    if radius <= 0.0 or distance > REAR_ARM + FOREARM or distance < abs(FOREARM - REAR_ARM):
        raise WorkspaceError(
            'target (%.1f, %.1f, %.1f) mm is out of reach: the wrist would be %.1f mm from the '
            'shoulder, the arms span %.0f..%.0f mm'
            % (x, y, z, distance if radius > 0.0 else -radius, FOREARM - REAR_ARM,
               REAR_ARM + FOREARM), protocol.ALARM_IK_CALCULATION)
    # Elbow-up solution: the rear arm above the shoulder-wrist line; the other one breaks j2.
    cos_inner = (REAR_ARM ** 2 + distance ** 2 - FOREARM ** 2) / (2 * REAR_ARM * distance)
    rear = math.atan2(z, radius) + math.acos(max(-1.0, min(1.0, cos_inner)))
    fore = math.atan2(z - REAR_ARM * math.sin(rear), radius - REAR_ARM * math.cos(rear))
    j1_deg = math.degrees(j1)
    joints = (j1_deg, 90.0 - math.degrees(rear), -math.degrees(fore), r - j1_deg)
    why = joint_limit_violation(joints)
    if why:
        raise WorkspaceError('target (%.1f, %.1f, %.1f, r %.1f) mm is beyond a joint limit: %s'
                             % (x, y, z, r, why))
    return joints


@dataclass(frozen=True)
class Segment:
    """One leg of a motion: a straight line in space or a straight line in joint space."""

    linear: bool
    start: Joints
    end: Joints
    start_pose: Pose
    end_pose: Pose

    def at(self, fraction: float, tool_offset: float) -> Joints:
        """Return the joints ``fraction`` (0..1) of the way along the leg."""
        if self.linear:
            pose = tuple(a + (b - a) * fraction for a, b in zip(self.start_pose, self.end_pose))
            return inverse(pose, tool_offset)
        return tuple(a + (b - a) * fraction for a, b in zip(self.start, self.end))

    def samples(self) -> int:
        """Return how many steps of :data:`SAMPLE_STEP` the leg needs for a check."""
        span = max(math.dist(self.start_pose[:3], self.end_pose[:3]),
                   max(abs(a - b) for a, b in zip(self.start, self.end)))
        return max(1, math.ceil(span / SAMPLE_STEP))


# ptpMode -> (target given as angles, incremental, path): see the protocol reference.
PTP_MODES = {
    protocol.PTP_JUMP_XYZ: (False, False, 'jump'),
    protocol.PTP_MOVJ_XYZ: (False, False, 'movj'),
    protocol.PTP_MOVL_XYZ: (False, False, 'movl'),
    protocol.PTP_JUMP_ANGLE: (True, False, 'jump'),
    protocol.PTP_MOVJ_ANGLE: (True, False, 'movj'),
    protocol.PTP_MOVL_ANGLE: (True, False, 'movl'),
    protocol.PTP_MOVJ_ANGLE_INC: (True, True, 'movj'),
    protocol.PTP_MOVL_XYZ_INC: (False, True, 'movl'),
    protocol.PTP_MOVJ_XYZ_INC: (False, True, 'movj'),
    protocol.PTP_JUMP_MOVL_XYZ: (False, False, 'jump_movl'),
}


def jump_top(start_z: float, end_z: float, jump_height: float, z_limit: float) -> float:
    """Return the travel height of a JUMP: ``jump_height`` above the higher end, capped.

    The cap is ``z_limit``, but the arm never travels below either end of the jump.
    """
    high = max(start_z, end_z)
    return max(high, min(high + jump_height, z_limit))


def plan_ptp(mode: int, start: Joints, target: Sequence[float], tool_offset: float,
             jump_height: float = 20.0, z_limit: float = 150.0) -> List[Segment]:
    """Return the legs of SetPTPCmd ``mode`` from joints ``start`` to ``target``.

    Raise :class:`WorkspaceError` when the target cannot be reached (the path itself is checked
    by :func:`check_path`). A JUMP is lift, a move at the travel height, and lower; its middle
    leg is joint-interpolated (linear for JUMP_MOVL_XYZ).
    """
    if mode not in PTP_MODES:
        raise WorkspaceError('unknown ptpMode %r' % (mode,), protocol.ALARM_UNDEFINED_INSTRUCTION)
    angles, incremental, path = PTP_MODES[mode]
    start_pose = forward(start, tool_offset)
    base = start if angles else start_pose
    goal = tuple(target)
    if incremental:
        goal = tuple(a + b for a, b in zip(base, goal))
    end = goal if angles else inverse(goal, tool_offset)
    if angles:
        why = joint_limit_violation(end)
        if why:
            raise WorkspaceError('target joints are beyond a limit: %s' % why)
    end_pose = forward(end, tool_offset)
    if path in ('movj', 'movl'):
        return [Segment(path == 'movl', start, end, start_pose, end_pose)]
    top = jump_top(start_pose[2], end_pose[2], jump_height, z_limit)
    up_pose = start_pose[:2] + (top, start_pose[3])
    down_pose = end_pose[:2] + (top, end_pose[3])
    up, down = inverse(up_pose, tool_offset), inverse(down_pose, tool_offset)
    return [Segment(True, start, up, start_pose, up_pose),
            Segment(path == 'jump_movl', up, down, up_pose, down_pose),
            Segment(True, down, end, down_pose, end_pose)]


@dataclass(frozen=True)
class Workspace:
    """The envelope the driver allows: the arm's reach plus a z range (table, ceiling)."""

    tool_offset: float = SUCTION_CUP_OFFSET
    z_min: float = -100.0
    z_max: float = 170.0

    def check_pose(self, pose: Sequence[float]) -> Joints:
        """Return the joints of ``pose``; raise :class:`WorkspaceError` saying why not."""
        x, y, z, _ = pose
        if not self.z_min <= z <= self.z_max:
            raise WorkspaceError('target (%.1f, %.1f, %.1f) mm: z is outside the allowed range '
                                 '%.0f..%.0f mm' % (x, y, z, self.z_min, self.z_max))
        return inverse(pose, self.tool_offset)

    def check_path(self, segments: Sequence[Segment]) -> None:
        """Raise :class:`WorkspaceError` if any point along ``segments`` leaves the envelope."""
        for segment in segments:
            steps = segment.samples()
            for step in range(steps + 1):
                try:
                    self._check_point(segment.at(step / steps, self.tool_offset))
                except WorkspaceError as error:
                    raise WorkspaceError(
                        'the path from (%.1f, %.1f, %.1f) to (%.1f, %.1f, %.1f) mm leaves the '
                        'workspace: %s' % (segment.start_pose[:3] + segment.end_pose[:3]
                                           + (error,)), error.alarm) from None

    def _check_point(self, joints: Joints) -> None:
        why = joint_limit_violation(joints)
        if why:
            raise WorkspaceError(why)
        pose = forward(joints, self.tool_offset)
        if not self.z_min - 1e-6 <= pose[2] <= self.z_max + 1e-6:
            raise WorkspaceError('at (%.1f, %.1f, %.1f) mm z is outside %.0f..%.0f mm'
                                 % (pose[:3] + (self.z_min, self.z_max)))

    def plan(self, mode: int, start: Joints, target: Sequence[float], jump_height: float,
             z_limit: float) -> List[Segment]:
        """Plan and check a SetPTPCmd: the target first (clearer message), then the path."""
        if PTP_MODES.get(mode, (True, True, ''))[:2] == (False, False):
            self.check_pose(target)
        segments = plan_ptp(mode, start, target, self.tool_offset, jump_height, z_limit)
        self.check_path(segments)
        return segments


def trapezoid_time(distance: float, velocity: float, acceleration: float) -> float:
    """Return the time to travel ``distance`` from rest to rest at the given limits."""
    distance = abs(distance)
    if distance == 0.0:
        return 0.0
    velocity, acceleration = max(velocity, 1e-3), max(acceleration, 1e-3)
    if distance * acceleration >= velocity ** 2:
        return distance / velocity + velocity / acceleration
    return 2.0 * math.sqrt(distance / acceleration)


def segment_time(segment: Segment, joint_params: Sequence[float],
                 coordinate_params: Sequence[float], common_params: Sequence[float]) -> float:
    """Return the seconds a leg takes at the arm's PTP parameters (commands 80, 81 and 83).

    ``joint_params`` are four velocities then four accelerations (deg/s, deg/s^2);
    ``coordinate_params`` xyz velocity, r velocity, xyz acceleration, r acceleration;
    ``common_params`` the velocity and acceleration ratios in percent.
    """
    velocity_ratio, acceleration_ratio = (percent / 100.0 for percent in common_params)
    if segment.linear:
        xyz_v, r_v, xyz_a, r_a = coordinate_params
        span = math.dist(segment.start_pose[:3], segment.end_pose[:3])
        turn = segment.end_pose[3] - segment.start_pose[3]
        return max(trapezoid_time(span, xyz_v * velocity_ratio, xyz_a * acceleration_ratio),
                   trapezoid_time(turn, r_v * velocity_ratio, r_a * acceleration_ratio))
    return max(trapezoid_time(b - a, v * velocity_ratio, acc * acceleration_ratio)
               for a, b, v, acc in zip(segment.start, segment.end,
                                       joint_params[:4], joint_params[4:]))
