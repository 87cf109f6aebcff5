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

"""The ``calibration`` node: ``calibrate`` on a chessboard; object pixels to robot positions.

Parameters are in the core's units (mm, degrees, named with their unit); ``object_position`` is
in metres in ``magician_base`` (REP-103).
"""

import threading
from typing import List, Optional

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PointStamped
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from std_srvs.srv import Trigger

from pointing_teach.nodes.guard import GuardedNode
from pointing_teach.nodes.latest_image import LatestImage, NoImage
from pointing_teach.nodes.parameters import declare_parameters, NodeUsage, ParameterTable
from pointing_teach.nodes.runtime import run_node
from pointing_teach.robot.calibration import (
    BoardPose, BoardSpec, Calibration, calibrate_from_image, calibrate_from_pairs,
    CalibrationError, default_calibration_path, FRAME, load_point_pairs)


_BOARD, _POSE = BoardSpec(), BoardPose()
PARAMETERS: ParameterTable = {
    'board_inner_corners': ([_BOARD.cols, _BOARD.rows], 'Inner corners of the chessboard along '
                            'its X and Y sides; one count odd, the other even (that tells the '
                            'board orientation)', {}),
    'square_mm': (_BOARD.square_mm, 'Side of one chessboard square in mm', {}),
    'board_origin_mm': (list(_POSE.origin_mm), 'Robot-frame (x, y) mm of the board origin: the '
                        'inner corner of a black corner square, see docs/calibration.md', {}),
    'board_yaw_deg': (_POSE.yaw_deg, 'Angle from robot +x to board +X in degrees, '
                      'counter-clockwise seen from above', {}),
    'point_pairs_file': ('', 'YAML of >= 4 manual pixel/robot pairs; when set, calibrate uses '
                         'it instead of the chessboard', {}),
    'calibration_file': ('', 'Where the calibration is saved and loaded at start (empty = '
                         '$ROS_HOME/pointing_teach/calibration.yaml)', {'read_only': True}),
    'max_rms_mm': (2.0, 'A fit with a larger RMS reprojection error is refused, mm', {}),
    'table_z_mm': (-40.0, 'Height of the table plane in magician_base, mm: z of '
                   'object_position', {}),
    'max_image_age_s': (2.0, 'A latest image older than this is refused, s', {}),
}
USAGE = NodeUsage('calibration', __doc__, PARAMETERS)


class CalibrationNode(GuardedNode):
    """Hold the pixel -> robot calibration, make it on request, and apply it to object pixels."""

    def __init__(self, **kwargs) -> None:
        super().__init__('calibration', **kwargs)
        declare_parameters(self, PARAMETERS)

        self._path = str(self.get_parameter('calibration_file').value) or str(
            default_calibration_path())
        self._lock = threading.Lock()
        self._calibration: Optional[Calibration] = None
        self._warned_uncalibrated = False
        try:
            self._calibration = Calibration.load(self._path)
            self.get_logger().info('loaded %s (RMS %.2f mm)' % (
                self._path, self._calibration.rms_error_mm))
        except CalibrationError as error:
            self.get_logger().warning(str(error))

        group = MutuallyExclusiveCallbackGroup()
        self.latest = LatestImage(self)
        self._position = self.create_publisher(PointStamped, 'object_position', 10)
        self.create_subscription(PointStamped, 'object_pixel', self._convert, 10)
        self.create_service(Trigger, 'calibrate', self._calibrate, callback_group=group)
        self._diagnostics = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        self.create_timer(1.0, self._publish_diagnostics)

    @property
    def calibration(self) -> Optional[Calibration]:
        """The calibration in force (None until one is loaded or made)."""
        with self._lock:
            return self._calibration

    def _board(self):
        cols, rows = (int(v) for v in self.get_parameter('board_inner_corners').value)
        origin = tuple(float(v) for v in self.get_parameter('board_origin_mm').value)
        return (BoardSpec(cols, rows, float(self.get_parameter('square_mm').value)),
                BoardPose(origin, float(self.get_parameter('board_yaw_deg').value)))

    def _make_calibration(self) -> Calibration:
        max_rms = float(self.get_parameter('max_rms_mm').value)
        pairs_file = str(self.get_parameter('point_pairs_file').value)
        if pairs_file:
            return calibrate_from_pairs(*load_point_pairs(pairs_file), max_rms_mm=max_rms)
        try:
            image = self.latest.get(float(self.get_parameter('max_image_age_s').value))
        except NoImage as error:
            raise CalibrationError(str(error)) from None
        board, pose = self._board()
        return calibrate_from_image(image.rgb, board, pose, max_rms_mm=max_rms)

    def _calibrate(self, request: Trigger.Request, response: Trigger.Response):
        try:
            calibration = self._make_calibration()
            calibration.save(self._path)
        except (CalibrationError, ValueError, OSError) as error:
            response.success = False
            response.message = 'calibration failed, the previous one stays in force: %s' % error
            return response
        with self._lock:
            self._calibration = calibration
        response.success = True
        response.message = (
            'calibrated from %s (%d points): reprojection error RMS %.2f mm, max %.2f mm; '
            'saved to %s' % (calibration.source, len(calibration.pixel_points),
                             calibration.rms_error_mm, calibration.max_error_mm, self._path))
        self.get_logger().info(response.message)
        return response

    def _publish_diagnostics(self) -> None:
        calibration = self.calibration
        status = DiagnosticStatus(name='calibration', hardware_id=self._path)
        if calibration is None:
            status.level = DiagnosticStatus.WARN
            status.message = ('not calibrated: put the chessboard in view and call calibrate; '
                              'object_position is not published until then')
        else:
            status.level = DiagnosticStatus.OK
            status.message = 'calibrated from %s: RMS %.2f mm, max %.2f mm' % (
                calibration.source, calibration.rms_error_mm, calibration.max_error_mm)
        array = DiagnosticArray(status=[status])
        array.header.stamp = self.get_clock().now().to_msg()
        self._diagnostics.publish(array)

    def _convert(self, msg: PointStamped) -> None:
        calibration = self.calibration
        if calibration is None:
            if not self._warned_uncalibrated:
                self._warned_uncalibrated = True
                self.get_logger().error(
                    'object_pixel received but there is no calibration: put the chessboard in '
                    'view and call /calibrate; object_position is not published until then')
            return
        x_mm, y_mm = calibration.pixel_to_robot(msg.point.x, msg.point.y)
        out = PointStamped()
        out.header.stamp = msg.header.stamp
        out.header.frame_id = FRAME
        out.point.x, out.point.y = x_mm / 1000.0, y_mm / 1000.0
        out.point.z = float(self.get_parameter('table_z_mm').value) / 1000.0
        self._position.publish(out)


def main(args: Optional[List[str]] = None) -> int:
    """Run the calibration node."""
    return run_node(CalibrationNode, args, USAGE)
