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

"""The calibration node over rclpy, on boards rendered by the simulated camera."""

from geometry_msgs.msg import PointStamped
import numpy as np
import pytest
import rclpy
from rclpy.parameter import Parameter
from sensor_msgs.msg import Image
from std_srvs.srv import Trigger
import yaml

from pointing_teach.nodes.calibration_node import CalibrationNode
from pointing_teach.nodes.image_codec import array_to_image
from pointing_teach.robot.calibration import BoardPose
from pointing_teach.sim.world import SimWorld


class Rig:
    """A calibration node, a camera stand-in and a client on one executor."""

    def __init__(self, context, executor, spin_until, call, calibration_file, **parameters):
        self.spin_until = spin_until
        self._call = call
        parameters.setdefault('camera_info_file', str(calibration_file.parent / 'camera.yaml'))
        overrides = [Parameter('calibration_file', value=str(calibration_file))] + [
            Parameter(name, value=value) for name, value in parameters.items()]
        self.node = CalibrationNode(context=context, parameter_overrides=overrides)
        self.client = rclpy.create_node('client', context=context)
        self.camera = self.client.create_publisher(Image, 'image_raw', 1)
        self.pixels = self.client.create_publisher(PointStamped, 'object_pixel', 10)
        self.positions = []
        self._requests = 0
        self._position_subscription = self.client.create_subscription(
            PointStamped, 'object_position', self.positions.append, 10)
        executor.add_node(self.node)
        executor.add_node(self.client)

    def matched(self, *endpoints, timeout: float = 30.0) -> None:
        """Wait until each endpoint has met its other side: what is sent before is lost.

        Discovery takes a moment, much longer on a loaded machine.
        """
        def count(endpoint) -> int:
            return (endpoint.get_subscription_count() if hasattr(endpoint, 'publish')
                    else endpoint.get_publisher_count())
        assert self.spin_until(lambda: all(count(each) > 0 for each in endpoints), timeout), (
            'the calibration node and the client never discovered each other')

    def show(self, rgb) -> None:
        """Publish a frame until the node holds it."""
        self.matched(self.camera)
        before = self.node.latest.received_at
        for _ in range(50):
            self.camera.publish(array_to_image(rgb, 'rgb8'))
            if self.spin_until(lambda: self.node.latest.received_at != before, timeout=0.2):
                return
        raise AssertionError('the node never received the frame')

    def calibrate(self) -> Trigger.Response:
        """Call the calibrate service."""
        return self._call(self.client, 'calibrate')

    def convert(self, u: float, v: float, wait: float = 10.0):
        """Publish an object pixel; return the object_position it became (None if none).

        The pixel is republished until an answer comes, so each request carries its own stamp
        (nanosec) and only the answer with that stamp counts: a late answer to an earlier
        request must not be taken for this one's.
        """
        self.matched(self.pixels, self._position_subscription)
        self._requests += 1
        msg = PointStamped()
        msg.header.stamp.sec = 42
        msg.header.stamp.nanosec = self._requests
        msg.header.frame_id = 'camera_optical'
        msg.point.x, msg.point.y = u, v

        def answered():
            return [p for p in self.positions if p.header.stamp.nanosec == self._requests]

        for _ in range(int(wait / 0.2)):
            self.pixels.publish(msg)
            if self.spin_until(lambda: bool(answered()), timeout=0.2):
                return answered()[0]
        return None


def _world(yaw_deg: float = 90.0, origin=(280.0, -80.0)) -> SimWorld:
    world = SimWorld.from_font(seed=3, board_pose=BoardPose(origin, yaw_deg))
    world.show_board(True)
    return world


def _check_positions(rig: Rig, world: SimWorld, table_z_mm: float = -40.0) -> None:
    for x_mm, y_mm in [(220.0, -60.0), (270.0, 40.0), (240.0, 90.0)]:
        u, v = world.camera.robot_to_pixel(x_mm, y_mm)
        position = rig.convert(u, v)
        assert position is not None, 'no object_position published'
        assert position.header.frame_id == 'magician_base'
        assert position.header.stamp.sec == 42
        assert position.point.x == pytest.approx(x_mm / 1000.0, abs=0.001)
        assert position.point.y == pytest.approx(y_mm / 1000.0, abs=0.001)
        assert position.point.z == pytest.approx(table_z_mm / 1000.0)


def test_calibrate_on_the_board_saves_and_maps_pixels(ros_context, executor, spin_until, call,
                                                      tmp_path):
    path = tmp_path / 'calibration.yaml'
    rig = Rig(ros_context, executor, spin_until, call, path)
    world = _world()
    rig.show(world.render())
    response = rig.calibrate()
    assert response.success, response.message
    rms = float(response.message.split('RMS ')[1].split(' mm')[0])
    assert rms <= 1.0
    assert yaml.safe_load(path.read_text())['source'] == 'chessboard'
    _check_positions(rig, world)


def test_a_rotated_board_is_oriented_by_its_pose(ros_context, executor, spin_until, call,
                                                 tmp_path):
    rig = Rig(ros_context, executor, spin_until, call, tmp_path / 'c.yaml', board_yaw_deg=60.0,
              board_origin_mm=[190.0, -40.0], table_z_mm=-35.0)
    world = _world(60.0, (190.0, -40.0))
    rig.show(world.render())
    assert rig.calibrate().success
    _check_positions(rig, world, table_z_mm=-35.0)


def test_without_a_board_the_previous_calibration_stays(ros_context, executor, spin_until, call,
                                                        tmp_path):
    rig = Rig(ros_context, executor, spin_until, call, tmp_path / 'c.yaml')
    world = _world()
    rig.show(world.render())
    assert rig.calibrate().success
    world.show_board(False)
    rig.show(world.render())
    response = rig.calibrate()
    assert not response.success
    assert 'previous one stays in force' in response.message
    assert 'board' in response.message
    _check_positions(rig, world)


def test_before_any_calibration_nothing_is_published(ros_context, executor, spin_until, call,
                                                     tmp_path):
    rig = Rig(ros_context, executor, spin_until, call, tmp_path / 'missing.yaml')
    assert rig.node.calibration is None
    assert rig.convert(320.0, 240.0, wait=1.0) is None
    response = rig.calibrate()
    assert not response.success and 'no image received' in response.message


def test_a_saved_calibration_is_loaded_at_start(ros_context, executor, spin_until, call,
                                                tmp_path):
    path = tmp_path / 'c.yaml'
    first = Rig(ros_context, executor, spin_until, call, path)
    world = _world()
    first.show(world.render())
    assert first.calibrate().success
    executor.remove_node(first.node)
    first.node.destroy_node()
    second = CalibrationNode(context=ros_context, parameter_overrides=[
        Parameter('calibration_file', value=str(path)),
        Parameter('camera_info_file', value=str(tmp_path / 'camera.yaml'))])
    assert second.calibration is not None
    assert second.calibration.rms_error_mm <= 1.0
    second.destroy_node()


def test_manual_point_pairs(ros_context, executor, spin_until, call, tmp_path):
    world = _world()
    robot = [(200.0, -100.0), (300.0, -100.0), (300.0, 100.0), (200.0, 100.0), (250.0, 0.0)]
    pairs = [{'pixel': list(world.camera.robot_to_pixel(*xy)), 'robot_mm': list(xy)}
             for xy in robot]
    pairs_file = tmp_path / 'pairs.yaml'
    pairs_file.write_text(yaml.safe_dump({'pairs': pairs}))
    rig = Rig(ros_context, executor, spin_until, call, tmp_path / 'c.yaml',
              point_pairs_file=str(pairs_file))
    response = rig.calibrate()
    assert response.success and 'manual (5 points)' in response.message
    _check_positions(rig, world)
    pairs_file.write_text(yaml.safe_dump({'pairs': pairs[:3]}))
    response = rig.calibrate()
    assert not response.success and 'too few' in response.message


def _fresh_frame(rig: Rig, frames: int = 2) -> None:
    """Wait until the node holds a frame rendered after the last change to the world."""
    for _ in range(frames):
        before = rig.node.latest.received_at
        assert rig.spin_until(lambda: rig.node.latest.received_at != before, timeout=10.0)


def test_intrinsics_from_the_realistic_sim_cell_then_the_table_through_them(
        ros_context, executor, spin_until, call, tmp_path, monkeypatch):
    """Calibrate the realistic world's camera over rclpy; the YAML is the camera node's."""
    from pointing_teach import camera_info
    from pointing_teach.nodes.sim_cell_node import SimCellNode

    monkeypatch.setenv('ROS_HOME', str(tmp_path))
    sim = SimCellNode(context=ros_context, parameter_overrides=[
        Parameter('emulator_link', value=str(tmp_path / 'arm')),
        Parameter('world', value='realistic'), Parameter('fps', value=10.0)])
    executor.add_node(sim)
    # The default camera_info_file: where the camera node's camera_info_url points.
    rig = Rig(ros_context, executor, spin_until, call, tmp_path / 'calibration.yaml',
              camera_info_file='${ROS_HOME}/camera_info/${NAME}.yaml', min_views=8,
              use_camera_info=False)
    _fresh_frame(rig)
    refused = call(rig.client, 'calibration/add_view')
    assert not refused.success and 'no 9x6 inner-corner chessboard' in refused.message
    response = call(rig.client, 'calibration/calibrate_camera')
    assert not response.success and '0 views of the board, at least 8' in response.message
    for count in range(1, 9):
        assert call(rig.client, 'sim/move_board').success
        _fresh_frame(rig)
        response = call(rig.client, 'calibration/add_view')
        assert response.success and response.message.startswith('view %d added' % count), (
            response.message)
    assert 'enough for calibrate_camera' in response.message
    again = call(rig.client, 'calibration/add_view')
    assert not again.success and 'too like view 8' in again.message
    response = call(rig.client, 'calibration/calibrate_camera')
    assert response.success, response.message
    rms = float(response.message.split('reprojection RMS ')[1].split(' px')[0])
    assert rms <= 0.5
    path = tmp_path / 'camera_info' / 'camera.yaml'
    assert str(path) in response.message
    # The camera node's loader reads what was written, at its documented camera_info_url.
    written = camera_info.load(camera_info.resolve_url(
        'file://${ROS_HOME}/camera_info/${NAME}.yaml', 'camera'))
    truth = sim.world.camera.calibration()
    assert written.k[0] == pytest.approx(truth.k[0], rel=0.03)
    assert written.d[0] == pytest.approx(truth.d[0], abs=0.03)

    assert call(rig.client, 'sim/show_board', True).success
    _fresh_frame(rig)
    response = call(rig.client, 'calibrate')
    assert response.success and 'intrinsics: calibrated' in response.message, response.message
    assert yaml.safe_load((tmp_path / 'calibration.yaml').read_text())['camera'] is not None
    # Table points across the view, seen through the lens, come out where they are.
    for x_mm, y_mm in [(150.0, -200.0), (250.0, 0.0), (300.0, 150.0)]:
        u, v = sim.world.camera.robots_to_image([[x_mm, y_mm]])[0]
        position = rig.convert(u, v)
        assert position.point.x == pytest.approx(x_mm / 1000.0, abs=0.001)
        assert position.point.y == pytest.approx(y_mm / 1000.0, abs=0.001)
    assert call(rig.client, 'calibration/clear_views').message == '8 views forgotten'


def test_the_camera_info_topic_gives_the_intrinsics_without_an_own_calibration(
        ros_context, executor, spin_until, call, tmp_path):
    from pointing_teach.nodes.sim_cell_node import SimCellNode

    sim = SimCellNode(context=ros_context, parameter_overrides=[
        Parameter('emulator_link', value=str(tmp_path / 'arm')),
        Parameter('world', value='realistic'), Parameter('fps', value=10.0)])
    executor.add_node(sim)
    rig = Rig(ros_context, executor, spin_until, call, tmp_path / 'calibration.yaml')
    assert call(rig.client, 'sim/show_board', True).success
    _fresh_frame(rig)
    assert spin_until(lambda: rig.node.intrinsics()[0] is not None, timeout=10.0)
    response = call(rig.client, 'calibrate')
    assert response.success and 'intrinsics: the camera_info topic' in response.message
    assert rig.node.calibration.camera == sim.world.camera.calibration('camera')
    u, v = sim.world.camera.robots_to_image([[180.0, 160.0]])[0]
    position = rig.convert(u, v)
    assert position.point.x == pytest.approx(0.180, abs=0.001)
    assert position.point.y == pytest.approx(0.160, abs=0.001)
    from diagnostic_msgs.msg import DiagnosticArray

    statuses = []
    rig.client.create_subscription(DiagnosticArray, '/diagnostics', statuses.append, 10)
    assert spin_until(lambda: statuses, timeout=10.0)
    (status,) = statuses[-1].status
    assert status.message.endswith('through the camera intrinsics')
    assert [(v.key, v.value) for v in status.values] == [('intrinsics', 'the camera_info topic')]
    rig.node.set_parameters([Parameter('use_camera_info', value=False)])
    assert rig.node.intrinsics() == (None, 'none (the table fit is on raw pixels)')


def test_own_intrinsics_come_first_and_another_published_camera_is_noted(
        ros_context, executor, spin_until, call, tmp_path):
    from pointing_teach import camera_info
    from pointing_teach.camera_info import CameraCalibration
    from pointing_teach.nodes.sim_cell_node import SimCellNode

    own = CameraCalibration.ideal(640, 480, 500.0)
    camera_info.save(own, tmp_path / 'camera.yaml')
    sim = SimCellNode(context=ros_context, parameter_overrides=[
        Parameter('emulator_link', value=str(tmp_path / 'arm'))])
    executor.add_node(sim)
    rig = Rig(ros_context, executor, spin_until, call, tmp_path / 'calibration.yaml')
    assert rig.node.intrinsics()[0] == own
    assert spin_until(lambda: 'another camera' in rig.node.intrinsics()[1], timeout=10.0)
    intrinsics, source = rig.node.intrinsics()
    assert intrinsics == own and source.startswith('calibrated, %s' % (tmp_path / 'camera.yaml'))
    assert 'fx 1120.0' in source  # the ideal world's camera, as sim_cell publishes it


def test_manual_pairs_are_undistorted_through_the_intrinsics(ros_context, executor, spin_until,
                                                             call, tmp_path):
    from pointing_teach import camera_info
    from pointing_teach.sim.camera import Mount, VirtualCamera

    camera = VirtualCamera.mounted(Mount())
    camera_info.save(camera.calibration('camera'), tmp_path / 'camera.yaml')
    robot = np.array([(150.0, -200.0), (320.0, -150.0), (300.0, 180.0), (120.0, 150.0),
                      (250.0, 0.0)])
    pairs = [{'pixel': [float(v) for v in pixel], 'robot_mm': [float(v) for v in xy]}
             for pixel, xy in zip(camera.robots_to_image(robot), robot)]
    pairs_file = tmp_path / 'pairs.yaml'
    pairs_file.write_text(yaml.safe_dump({'pairs': pairs}))
    rig = Rig(ros_context, executor, spin_until, call, tmp_path / 'c.yaml',
              point_pairs_file=str(pairs_file))
    response = rig.calibrate()
    assert response.success and 'intrinsics: calibrated' in response.message, response.message
    # Exact pairs through the true lens: the fit is exact, far from the pairs too.
    assert rig.node.calibration.rms_error_mm < 0.01
    u, v = camera.robots_to_image([[200.0, 250.0]])[0]
    position = rig.convert(u, v)
    assert position.point.x == pytest.approx(0.200, abs=0.0001)
    assert position.point.y == pytest.approx(0.250, abs=0.0001)
