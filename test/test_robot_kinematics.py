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

"""Magician geometry: kinematics, joint limits and their coupling, the workspace check."""

import math

from hypothesis import given, settings, strategies as st
import pytest

from pointing_teach.robot import kinematics, protocol
from pointing_teach.robot.kinematics import Workspace, WorkspaceError


def _in_limits(joints):
    return not kinematics.joint_limit_violation(joints)


def test_forward_at_zero_joints_is_forearm_plus_tool_ahead_rear_arm_up():
    assert kinematics.forward((0, 0, 0, 0), 0.0) == pytest.approx((147.0, 0.0, 135.0, 0.0))
    assert kinematics.forward((90, 0, 0, 10), 59.7) == pytest.approx((0.0, 206.7, 135.0, 100.0))


@settings(max_examples=300, deadline=None)
@given(st.tuples(st.floats(-125, 125), st.floats(-5, 90), st.floats(-15, 70),
                 st.floats(-150, 150)).filter(_in_limits),
       st.sampled_from([0.0, 59.7]))
def test_inverse_undoes_forward_inside_the_limits(joints, tool):
    pose = kinematics.forward(joints, tool)
    assert kinematics.inverse(pose, tool) == pytest.approx(joints, abs=1e-6)


@pytest.mark.parametrize('z, inner, outer', [(0, 46, 269), (50, 108, 264), (100, 131, 250)])
def test_flange_envelope_matches_the_reference(z, inner, outer):
    reachable = []
    for tenth in range(3000):
        try:
            kinematics.inverse((tenth / 10.0, 0.0, z, 0.0), 0.0)
            reachable.append(tenth / 10.0)
        except WorkspaceError:
            pass
    # The reference's figures are "about"; allow a few millimetres.
    assert min(reachable) == pytest.approx(inner, abs=5)
    assert max(reachable) == pytest.approx(outer, abs=2)


def test_out_of_reach_says_why_with_the_ik_calculation_alarm():
    with pytest.raises(WorkspaceError, match='out of reach') as caught:
        kinematics.inverse((400.0, 0.0, 0.0, 0.0))
    assert caught.value.alarm == protocol.ALARM_IK_CALCULATION
    with pytest.raises(WorkspaceError, match='out of reach'):
        kinematics.inverse((30.0, 0.0, 0.0, 0.0))  # inside the tool offset


def test_joint_limits_and_coupling_are_refused_with_the_ik_limit_alarm():
    with pytest.raises(WorkspaceError, match='j1 = -135.0') as caught:
        kinematics.inverse((-200.0, -200.0, 0.0, 0.0))
    assert caught.value.alarm == protocol.ALARM_IK_LIMIT
    with pytest.raises(WorkspaceError, match='j4'):
        kinematics.inverse((250.0, 0.0, 0.0, 170.0))
    assert 'parallelogram' in kinematics.joint_limit_violation((0, 80, 20, 0))
    assert 'parallelogram' in kinematics.joint_limit_violation((0, -4, 68, 0))
    assert kinematics.joint_limit_violation((0, 80, 26, 0)) == ''


def test_workspace_refuses_z_outside_its_range():
    workspace = Workspace(z_min=-50.0, z_max=100.0)
    with pytest.raises(WorkspaceError, match='z is outside'):
        workspace.check_pose((250.0, 0.0, -60.0, 0.0))
    assert workspace.check_pose((250.0, 0.0, -40.0, 0.0))


def test_movl_through_the_dead_zone_is_refused_but_movj_around_it_is_not():
    workspace = Workspace()
    start = kinematics.inverse((100.0, -200.0, 0.0, 0.0))
    target = (100.0, 200.0, 0.0, 0.0)
    with pytest.raises(WorkspaceError, match='leaves the workspace'):
        workspace.plan(protocol.PTP_MOVL_XYZ, start, target, 20.0, 100.0)
    legs = workspace.plan(protocol.PTP_MOVJ_XYZ, start, target, 20.0, 100.0)
    assert kinematics.forward(legs[-1].end) == pytest.approx(target)


def test_jump_lifts_travels_and_lowers_within_the_z_limit():
    start = kinematics.inverse((200.0, -50.0, -40.0, 0.0))
    legs = kinematics.plan_ptp(protocol.PTP_JUMP_XYZ, start, (200.0, 50.0, -30.0, 0.0), 59.7,
                               jump_height=20.0, z_limit=60.0)
    assert [leg.linear for leg in legs] == [True, False, True]
    assert legs[0].end_pose[2] == pytest.approx(-10.0)  # 20 above the higher end
    assert kinematics.jump_top(-40.0, -30.0, 200.0, 60.0) == 60.0
    assert kinematics.jump_top(80.0, 0.0, 20.0, 60.0) == 80.0  # never below an end


def test_jump_over_a_table_too_low_is_refused_on_the_path():
    workspace = Workspace(z_min=-50.0)
    start = kinematics.inverse((200.0, 0.0, 0.0, 0.0))
    with pytest.raises(WorkspaceError, match='z is outside'):
        workspace.plan(protocol.PTP_JUMP_XYZ, start, (200.0, 100.0, -80.0, 0.0), 20.0, 100.0)


def test_incremental_and_angle_modes_resolve_their_targets():
    start = kinematics.inverse((200.0, 0.0, 0.0, 0.0))
    legs = kinematics.plan_ptp(protocol.PTP_MOVL_XYZ_INC, start, (10.0, 0.0, 5.0, 0.0), 59.7)
    assert legs[-1].end_pose == pytest.approx((210.0, 0.0, 5.0, 0.0))
    legs = kinematics.plan_ptp(protocol.PTP_MOVJ_ANGLE, start, (10.0, 20.0, 30.0, 0.0), 59.7)
    assert legs[-1].end == (10.0, 20.0, 30.0, 0.0)
    with pytest.raises(WorkspaceError, match='j2'):
        kinematics.plan_ptp(protocol.PTP_MOVJ_ANGLE, start, (0.0, 95.0, 30.0, 0.0), 59.7)


def test_segment_time_follows_distance_and_speed():
    assert kinematics.trapezoid_time(0.0, 100.0, 100.0) == 0.0
    # Long move: cruise plus one ramp; short move: a triangle.
    assert kinematics.trapezoid_time(300.0, 100.0, 100.0) == pytest.approx(4.0)
    assert kinematics.trapezoid_time(25.0, 100.0, 100.0) == pytest.approx(1.0)
    start = kinematics.inverse((200.0, 0.0, 0.0, 0.0))
    leg, = kinematics.plan_ptp(protocol.PTP_MOVL_XYZ, start, (200.0, 0.0, 50.0, 0.0), 59.7)
    slow = kinematics.segment_time(leg, (100.0,) * 8, (50.0, 50.0, 100.0, 100.0), (100.0, 100.0))
    fast = kinematics.segment_time(leg, (100.0,) * 8, (50.0, 50.0, 100.0, 100.0), (50.0, 100.0))
    assert slow == pytest.approx(kinematics.trapezoid_time(50.0, 50.0, 100.0))
    assert fast > slow  # the common velocity ratio halves the speed
    assert math.isfinite(fast)
