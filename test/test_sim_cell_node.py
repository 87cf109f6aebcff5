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

"""The sim_cell node over rclpy: its camera, its services and its emulated arm's port."""

import json
import os
import stat

import cv2
import numpy as np
import pytest
import rclpy
from rclpy.parameter import Parameter
from sensor_msgs.msg import CameraInfo, Image

from pointing_teach.nodes.image_codec import image_to_array
from pointing_teach.nodes.sim_cell_node import SimCellNode
from pointing_teach.nodes.runtime import StartupError


@pytest.fixture
def sim(ros_context, executor, tmp_path):
    """Return a running sim_cell node whose arm port is linked in tmp_path."""
    node = SimCellNode(context=ros_context, parameter_overrides=[
        Parameter('emulator_link', value=str(tmp_path / 'arm')), Parameter('fps', value=20.0),
        Parameter('seed', value=4)])
    executor.add_node(node)
    return node


@pytest.fixture
def client(ros_context, executor):
    """Return a client node that keeps the images it receives."""
    node = rclpy.create_node('client', context=ros_context)
    node.images = []
    node.create_subscription(Image, 'image_raw', node.images.append, 2)
    executor.add_node(node)
    return node


def _next_image(client, spin_until) -> np.ndarray:
    count = len(client.images)
    assert spin_until(lambda: len(client.images) > count + 1, timeout=10.0)
    msg = client.images[-1]
    assert (msg.width, msg.height, msg.encoding) == (640, 480, 'rgb8')
    assert msg.header.frame_id == 'camera_optical'
    return image_to_array(msg).astype(int)


def test_arm_port_is_a_pty_behind_the_link(sim, tmp_path):
    link = tmp_path / 'arm'
    assert sim.port == str(link) and os.path.islink(link)
    assert stat.S_ISCHR(os.stat(link).st_mode)


def test_point_at_shows_a_hand_at_a_named_object(sim, client, spin_until, call):
    before = _next_image(client, spin_until)
    response = call(client, 'sim/point_at')
    assert response.success
    name = response.message.split(': a hand points at it')[0]
    assert name == sim.world.target and name in sim.world.names()
    hand = sim.world.hand
    after = _next_image(client, spin_until)
    x0, y0, x1, y1 = (int(v) for v in hand.box_px)
    changed = np.abs(after[y0:y1, x0:x1] - before[y0:y1, x0:x1]).mean()
    elsewhere = np.abs(after[:40, :40] - before[:40, :40]).mean()
    assert changed > 4 * elsewhere + 5, 'the hand does not show in the image'


def test_point_again_points_anew_at_the_same_object(sim, client, spin_until, call):
    name = call(client, 'sim/point_at').message.split(':')[0]
    tip = sim.world.hand.fingertip_px
    response = call(client, 'sim/point_again')
    assert response.success and response.message.startswith(name + ': ')
    assert sim.world.target == name and sim.world.hand.fingertip_px != tip


def test_shuffle_keeps_the_target_and_removes_the_hand(sim, client, spin_until, call):
    target = call(client, 'sim/point_at').message.split(':')[0]
    response = call(client, 'sim/shuffle')
    assert response.success and target in response.message
    assert sim.world.hand is None and target in sim.world.names()


def test_board_and_truth(sim, client, spin_until, call):
    assert call(client, 'sim/show_board', True).success
    assert sim.world.board_shown
    truth = json.loads(call(client, 'sim/truth').message)
    assert truth['board_shown'] and len(truth['objects']) == len(sim.world.names())
    assert call(client, 'sim/show_board', False).success
    assert not sim.world.board_shown


def test_camera_info_is_the_true_camera_with_each_frame(sim, client, spin_until):
    infos = []
    client.create_subscription(CameraInfo, 'camera_info', infos.append, 10)
    assert spin_until(lambda: len(infos) >= 3 and len(client.images) >= 3, timeout=10.0)
    stamps = {(m.header.stamp.sec, m.header.stamp.nanosec) for m in client.images}
    info = infos[-1]
    assert (info.header.stamp.sec, info.header.stamp.nanosec) in stamps
    assert info.header.frame_id == 'camera_optical'
    assert (info.width, info.height, info.distortion_model) == (640, 480, 'plumb_bob')
    # Table points across the view, projected through camera_info's K and D, land where the
    # simulated camera draws them (half a pixel apart: camera_info's pixel centres are integers).
    camera = sim.world.camera
    rotation, translation = camera.robot_to_camera()
    table = np.array([[x, y, camera.table_z_mm] for x in (130.0, 250.0, 360.0)
                      for y in (-180.0, 0.0, 150.0)])
    projected, _ = cv2.projectPoints(table, cv2.Rodrigues(rotation)[0], translation,
                                     np.reshape(info.k, (3, 3)), np.array(info.d))
    drawn = np.array([camera.robot_to_pixel(x, y) for x, y, _ in table]) - 0.5
    np.testing.assert_allclose(projected.reshape(-1, 2), drawn, atol=1e-6)
    np.testing.assert_allclose(np.reshape(info.p, (3, 4))[:, :3], np.reshape(info.k, (3, 3)))


def test_bad_split_is_refused(ros_context, tmp_path):
    with pytest.raises(StartupError, match="split must be 'test' or 'train'"):
        SimCellNode(context=ros_context, parameter_overrides=[
            Parameter('split', value='validation'),
            Parameter('emulator_link', value=str(tmp_path / 'arm'))])


def test_the_realistic_world_publishes_its_lens_and_moves_the_board(
        ros_context, executor, spin_until, call, tmp_path):
    node = SimCellNode(context=ros_context, parameter_overrides=[
        Parameter('emulator_link', value=str(tmp_path / 'arm')),
        Parameter('world', value='realistic'), Parameter('camera_tilt_deg', value=25.0),
        Parameter('lens_distortion', value=[-0.25, 0.08, 0.0, 0.0, 0.0])])
    executor.add_node(node)
    client = rclpy.create_node('client', context=ros_context)
    infos = []
    client.create_subscription(CameraInfo, 'camera_info', infos.append, 10)
    executor.add_node(client)
    assert spin_until(lambda: len(infos) >= 2, timeout=10.0)
    assert list(infos[-1].d) == [-0.25, 0.08, 0.0, 0.0, 0.0]
    assert node.world.camera.tilt_deg == 25.0
    # 30 frames a second: the timer's period (a loaded machine may not keep it up).
    assert node.timer_period_s == pytest.approx(1 / 30)
    response = call(client, 'sim/move_board')
    assert response.success and response.message.startswith('chessboard held at view 1 of 15')
    truth = json.loads(call(client, 'sim/truth').message)
    assert truth['world'] == 'realistic' and truth['board_placement']['index'] == 0
    assert set(truth['light']) == {'exposure', 'white_balance'}
    assert all(25.0 <= o['size_mm'] <= 40.0 and 0.0 <= o['yaw_deg'] < 360.0
               for o in truth['objects'])
    assert call(client, 'sim/show_board', True).success
    assert json.loads(call(client, 'sim/truth').message)['board_placement'] is None


def test_an_unknown_world_is_refused(ros_context, tmp_path):
    with pytest.raises(StartupError, match="world must be 'ideal' or 'realistic'"):
        SimCellNode(context=ros_context, parameter_overrides=[
            Parameter('world', value='mars'),
            Parameter('emulator_link', value=str(tmp_path / 'arm'))])
