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

"""The ``calibration`` node: the camera's intrinsics and the table plane from a chessboard.

``calibration/add_view`` takes the latest frame's view of the board and
``calibration/calibrate_camera`` computes K and the lens distortion from the views, as
camera_calibration's capture and calibrate buttons do, and writes camera_info_manager's YAML
(``camera_info_file``, which the camera node's ``camera_info_url`` reads). ``calibrate`` fits the
table plane to the board lying at its pose, on undistorted corners when intrinsics are known
(this node's own, else the ``camera_info`` topic's with ``use_camera_info``), and
``object_pixel`` becomes ``object_position`` through it. Parameters are in the core's units
(mm, degrees, px, named with their unit); ``object_position`` is in metres in ``magician_base``
(REP-103).
"""

import dataclasses
import os
import threading
from typing import List, Optional, Tuple

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PointStamped
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import CameraInfo
from std_srvs.srv import Trigger

from pointing_teach import camera_info
from pointing_teach.camera_info import CameraCalibration, CameraInfoError
from pointing_teach.nodes.camera_info_message import from_camera_info
from pointing_teach.nodes.guard import GuardedNode
from pointing_teach.nodes.latest_image import LatestImage, NoImage
from pointing_teach.nodes.parameters import declare_parameters, NodeUsage, ParameterTable
from pointing_teach.nodes.runtime import run_node, StartupError
from pointing_teach.robot.calibration import (
    BoardPose, BoardSpec, Calibration, calibrate_from_image, calibrate_from_pairs,
    CalibrationError, default_calibration_path, FRAME, load_point_pairs)
from pointing_teach.robot.intrinsics import (BoardViews, DEFAULT_MAX_RMS_PX,
                                             DEFAULT_MIN_CHANGE_PX, DEFAULT_MIN_VIEWS)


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
    'camera_name': ('camera', 'Name of the camera: camera_name in the intrinsics file, ${NAME} '
                    'in camera_info_file', {'read_only': True}),
    'camera_info_file': ('${ROS_HOME}/camera_info/${NAME}.yaml', 'Where calibrate_camera '
                         "writes the intrinsics (camera_info_manager's YAML, what the camera "
                         "node's camera_info_url reads) and whence they are loaded at start; "
                         '${ROS_HOME} and ${NAME} expanded', {'read_only': True}),
    'use_camera_info': (True, 'Without intrinsics of its own (no camera_info_file yet), use '
                        "those on the camera_info topic (the camera's or sim_cell's)", {}),
    'min_views': (DEFAULT_MIN_VIEWS, 'Board views calibrate_camera needs at least', {}),
    'view_min_change_px': (DEFAULT_MIN_CHANGE_PX, 'add_view refuses a view whose corners moved '
                           'less than this on average from an earlier view, px', {}),
    'max_reprojection_px': (DEFAULT_MAX_RMS_PX, 'calibrate_camera refuses a fit with a larger '
                            'RMS reprojection error, px', {}),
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
        self._camera_name = str(self.get_parameter('camera_name').value)
        try:
            self._intrinsics_path = str(camera_info.resolve_url(
                str(self.get_parameter('camera_info_file').value), self._camera_name))
        except CameraInfoError as error:
            raise StartupError(str(error)) from None
        self._own: Optional[CameraCalibration] = self._load_intrinsics()
        self._camera_info: Optional[CameraInfo] = None
        self._intrinsics_said = ''
        self._views: Optional[BoardViews] = None

        group = MutuallyExclusiveCallbackGroup()
        self.latest = LatestImage(self)
        self._position = self.create_publisher(PointStamped, 'object_position', 10)
        self.create_subscription(PointStamped, 'object_pixel', self._convert, 10)
        # Best effort matches a camera publishing camera_info either way; the next one comes soon.
        self.create_subscription(CameraInfo, 'camera_info', self._keep_camera_info, QoSProfile(
            history=HistoryPolicy.KEEP_LAST, depth=2, reliability=ReliabilityPolicy.BEST_EFFORT))
        self.create_service(Trigger, 'calibrate', self._calibrate, callback_group=group)
        self.create_service(Trigger, 'calibration/add_view', self._add_view,
                            callback_group=group)
        self.create_service(Trigger, 'calibration/calibrate_camera', self._calibrate_camera,
                            callback_group=group)
        self.create_service(Trigger, 'calibration/clear_views', self._clear_views,
                            callback_group=group)
        self._diagnostics = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        self.create_timer(1.0, self._publish_diagnostics)

    @property
    def calibration(self) -> Optional[Calibration]:
        """The calibration in force (None until one is loaded or made)."""
        with self._lock:
            return self._calibration

    # Intrinsics.

    def _load_intrinsics(self) -> Optional[CameraCalibration]:
        """Return the intrinsics in camera_info_file, or None (said once) without a usable one."""
        if not os.path.exists(self._intrinsics_path):
            topic = ("the camera_info topic's are used" if self.get_parameter(
                'use_camera_info').value else 'none: use_camera_info is false')
            self.get_logger().info('no camera intrinsics at %s yet: calibrate_camera writes them; '
                                   'until then %s' % (self._intrinsics_path, topic))
            return None
        try:
            intrinsics = camera_info.load(self._intrinsics_path)
        except CameraInfoError as error:
            self.get_logger().warning('%s: ignored, calibrate_camera writes a new one' % error)
            return None
        self.get_logger().info('camera intrinsics loaded from %s' % self._intrinsics_path)
        return intrinsics

    def _keep_camera_info(self, msg: CameraInfo) -> None:
        with self._lock:
            self._camera_info = msg

    def intrinsics(self) -> Tuple[Optional[CameraCalibration], str]:
        """Return the intrinsics in force and where they come from; logs a change once."""
        with self._lock:
            own, message = self._own, self._camera_info
        published: Optional[CameraCalibration] = None
        problem = ''
        if message is not None:
            try:
                published = from_camera_info(message, self._camera_name)
            except CameraInfoError as error:
                problem = ' (camera_info holds no calibration: %s)' % error
        intrinsics, source = None, 'none (the table fit is on raw pixels)' + problem
        if own is not None:
            intrinsics, source = own, 'calibrated, %s' % self._intrinsics_path
            if published is not None and _differ(own, published):
                source += (' (the camera_info topic publishes another camera: %dx%d, fx %.1f; '
                           'calibrate_camera again if the camera changed)'
                           % (published.width, published.height, published.k[0]))
        elif published is not None and self.get_parameter('use_camera_info').value:
            intrinsics, source = published, 'the camera_info topic'
        with self._lock:  # the diagnostics timer asks too
            changed, self._intrinsics_said = source != self._intrinsics_said, source
        if changed:
            self.get_logger().info('camera intrinsics in use: %s' % source)
        return intrinsics, source

    def _latest_rgb(self):
        try:
            return self.latest.get(float(self.get_parameter('max_image_age_s').value)).rgb
        except NoImage as error:
            raise CalibrationError(str(error)) from None

    def _add_view(self, request: Trigger.Request, response: Trigger.Response):
        board, _ = self._board()
        needed = int(self.get_parameter('min_views').value)
        try:
            if self._views is not None and self._views.board != board and len(self._views):
                raise CalibrationError('the board parameters changed since the first view: call '
                                       'calibration/clear_views to start over with this board')
            if self._views is None or self._views.board != board:
                self._views = BoardViews(board)
            self._views.min_change_px = float(self.get_parameter('view_min_change_px').value)
            count = self._views.add(self._latest_rgb())
        except CalibrationError as error:
            response.success, response.message = False, 'view refused: %s' % error
            return response
        response.success = True
        response.message = 'view %d added: %s' % (count, (
            'enough for calibrate_camera (%d needed; more views, other places and tilts, do '
            'better)' % needed if count >= needed else
            '%d more needed for calibrate_camera' % (needed - count)))
        return response

    def _calibrate_camera(self, request: Trigger.Request, response: Trigger.Response):
        views = self._views or BoardViews(self._board()[0])
        views.min_views = int(self.get_parameter('min_views').value)
        try:
            result = views.calibrate(self._camera_name,
                                     float(self.get_parameter('max_reprojection_px').value))
            camera_info.save(result.camera, self._intrinsics_path)
        except (CalibrationError, OSError) as error:
            response.success = False
            response.message = 'camera calibration failed, the previous intrinsics stay: %s' % (
                error)
            return response
        with self._lock:
            self._own = result.camera
        k, d = result.camera.k, result.camera.d
        worst = max(range(len(result.view_rms_px)), key=result.view_rms_px.__getitem__)
        response.success = True
        response.message = (
            'camera calibrated from %d views: reprojection RMS %.3f px (worst view %d, %.3f px); '
            'fx %.1f fy %.1f cx %.1f cy %.1f px, k1 %.4f k2 %.4f p1 %.5f p2 %.5f; saved to %s; '
            'call calibrate with the board at its pose to fit the table plane through them'
            % (len(result.view_rms_px), result.rms_px, worst + 1, result.view_rms_px[worst],
               k[0], k[4], k[2], k[5], *d[:4], self._intrinsics_path))
        self.get_logger().info(response.message)
        self.intrinsics()
        return response

    def _clear_views(self, request: Trigger.Request, response: Trigger.Response):
        count = len(self._views) if self._views is not None else 0
        self._views = None
        response.success = True
        response.message = '%d view%s forgotten' % (count, '' if count == 1 else 's')
        return response

    # The table plane.

    def _board(self):
        cols, rows = (int(v) for v in self.get_parameter('board_inner_corners').value)
        origin = tuple(float(v) for v in self.get_parameter('board_origin_mm').value)
        return (BoardSpec(cols, rows, float(self.get_parameter('square_mm').value)),
                BoardPose(origin, float(self.get_parameter('board_yaw_deg').value)))

    def _make_calibration(self, camera: Optional[CameraCalibration]) -> Calibration:
        max_rms = float(self.get_parameter('max_rms_mm').value)
        pairs_file = str(self.get_parameter('point_pairs_file').value)
        if pairs_file:
            pixels, robots = load_point_pairs(pairs_file)
            if camera is None:
                return calibrate_from_pairs(pixels, robots, max_rms_mm=max_rms)
            calibration = calibrate_from_pairs(camera.undistort_pixels(pixels), robots,
                                               max_rms_mm=max_rms)
            return dataclasses.replace(calibration, camera=camera)
        board, pose = self._board()
        return calibrate_from_image(self._latest_rgb(), board, pose, max_rms_mm=max_rms,
                                    camera=camera)

    def _calibrate(self, request: Trigger.Request, response: Trigger.Response):
        camera, source = self.intrinsics()
        try:
            calibration = self._make_calibration(camera)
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
            'intrinsics: %s; saved to %s' % (
                calibration.source, len(calibration.pixel_points), calibration.rms_error_mm,
                calibration.max_error_mm, source, self._path))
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
            status.message = 'calibrated from %s: RMS %.2f mm, max %.2f mm%s' % (
                calibration.source, calibration.rms_error_mm, calibration.max_error_mm,
                ', through the camera intrinsics' if calibration.camera is not None else '')
        status.values = [KeyValue(key='intrinsics', value=self.intrinsics()[1])]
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


def _differ(own: CameraCalibration, published: CameraCalibration) -> bool:
    """Whether two intrinsics are of different cameras (size, or focal length by > 5 %)."""
    return ((own.width, own.height) != (published.width, published.height)
            or abs(own.k[0] / published.k[0] - 1) > 0.05)


def main(args: Optional[List[str]] = None) -> int:
    """Run the calibration node, its callbacks one at a time.

    No callback waits for another: a calibration works on the frame and views already held.
    A multithreaded executor cost the 30 fps camera 40 % of a core; one at a time, an
    ``object_pixel`` that comes during a calibration (no pick runs then) waits for its end.
    """
    return run_node(CalibrationNode, args, USAGE, one_at_a_time=True)
