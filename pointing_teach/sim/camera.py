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

"""A virtual top-down pinhole camera over the table: a known homography robot mm <-> pixels.

The camera looks down at the table plane from ``distance_mm`` away, tilted by ``tilt_deg`` about
its image x axis, with no lens distortion: the table maps to the image through a homography with
a little perspective (sizes change by a few percent across the image). Image up is robot +x (away
from the base), image right is robot -y, so the view is unmirrored. Pixel coordinates follow
:mod:`pointing_teach.vision.scenes` (the whole cell does): continuous, (0, 0) is the top-left
corner of the top-left pixel, the centre of pixel (column c, row r) is (c + 0.5, r + 0.5).
"""

import dataclasses
import math
from typing import Tuple

import cv2
import numpy as np

from pointing_teach.camera_info import CameraCalibration
from pointing_teach.robot.calibration import (apply_homography, BoardPose, BoardSpec,
                                              render_chessboard)

# Board pixels are supersampled this many times per axis so that its edges are anti-aliased.
_BOARD_SUPERSAMPLING = 4


@dataclasses.dataclass(frozen=True)
class VirtualCamera:
    """Intrinsics and pose of the simulated camera; the table plane is at ``table_z_mm``.

    ``centre_mm``: the robot (x, y) that the optical axis hits; ``px_per_mm``: the scale there;
    ``size``: (width, height) in pixels.
    """

    size: Tuple[int, int] = (640, 480)
    centre_mm: Tuple[float, float] = (250.0, 0.0)
    px_per_mm: float = 1.6
    distance_mm: float = 700.0
    tilt_deg: float = 6.0
    table_z_mm: float = -40.0

    def focal_px(self) -> float:
        """Return the focal length in pixels: ``px_per_mm`` at ``distance_mm``."""
        return self.px_per_mm * self.distance_mm

    def robot_to_camera(self) -> Tuple[np.ndarray, np.ndarray]:
        """Return (rotation, translation): a robot point p is rotation @ p + translation.

        The camera frame is ROS's optical frame (x right, y down, z forward).
        """
        # Rows: the camera's x (image right = robot -y), y (image down = robot -x) and optical
        # axis (down = robot -z), expressed in robot axes; then the tilt about the camera's x.
        straight_down = np.array([[0, -1, 0], [-1, 0, 0], [0, 0, -1]], np.float64)
        tilt = math.radians(self.tilt_deg)
        about_x = np.array([[1, 0, 0], [0, math.cos(tilt), -math.sin(tilt)],
                            [0, math.sin(tilt), math.cos(tilt)]])
        rotation = about_x @ straight_down
        aim = np.array([self.centre_mm[0], self.centre_mm[1], self.table_z_mm])
        position = aim - self.distance_mm * rotation[2]
        return rotation, -rotation @ position

    def calibration(self, camera_name: str = 'sim_camera') -> CameraCalibration:
        """Return the camera's true intrinsics as camera_info holds them (no distortion).

        CameraInfo puts pixel centres at integers, the cell at +0.5: its principal point is
        half a pixel up and left of the image centre the cell's homography uses.
        """
        return CameraCalibration.ideal(*self.size, self.focal_px(), camera_name=camera_name)

    def robot_to_pixel_matrix(self) -> np.ndarray:
        """Return the 3x3 homography from table-plane robot (x, y) mm to pixels (u, v)."""
        width, height = self.size
        focal = self.focal_px()
        intrinsics = np.array([[focal, 0, width / 2], [0, focal, height / 2],
                               [0, 0, 1]])
        rotation, translation = self.robot_to_camera()
        # A table point (x, y, z_table) is x * column 0 + y * column 1 + z_table * column 2.
        offset = translation + self.table_z_mm * rotation[:, 2]
        matrix = intrinsics @ np.column_stack([rotation[:, 0], rotation[:, 1], offset])
        return matrix / matrix[2, 2]

    def pixel_to_robot_matrix(self) -> np.ndarray:
        """Return the 3x3 homography from pixels (u, v) to table-plane robot (x, y) mm."""
        matrix = np.linalg.inv(self.robot_to_pixel_matrix())
        return matrix / matrix[2, 2]

    def robot_to_pixel(self, x_mm: float, y_mm: float) -> Tuple[float, float]:
        """Return the pixel (u, v) where the table point (x_mm, y_mm) appears."""
        u, v = apply_homography(self.robot_to_pixel_matrix(), [x_mm, y_mm])[0]
        return float(u), float(v)

    def pixel_to_robot(self, u: float, v: float) -> Tuple[float, float]:
        """Return the table point (x_mm, y_mm) seen at pixel (u, v)."""
        x, y = apply_homography(self.pixel_to_robot_matrix(), [u, v])[0]
        return float(x), float(y)

    def scale_at(self, x_mm: float, y_mm: float) -> float:
        """Return the local scale in px/mm at a table point (geometric mean of both axes)."""
        matrix = self.robot_to_pixel_matrix()
        step = 0.5
        points = apply_homography(matrix, [[x_mm, y_mm], [x_mm + step, y_mm],
                                           [x_mm, y_mm + step]])
        jacobian = np.column_stack([points[1] - points[0], points[2] - points[0]]) / step
        return float(math.sqrt(abs(np.linalg.det(jacobian))))


def board_view(camera: VirtualCamera, board: BoardSpec,
               pose: BoardPose) -> Tuple[np.ndarray, np.ndarray]:
    """Return how the camera sees the printed board at ``pose``: (grey, coverage), (H, W) float.

    ``grey`` is the sheet's grey level where ``coverage`` (0..1, the fraction of the pixel the
    sheet covers) is above 0. The sheet is warped onto an image ``_BOARD_SUPERSAMPLING`` times
    finer than the camera's, then averaged down, so each pixel is the mean of n x n samples.
    """
    n = _BOARD_SUPERSAMPLING
    # The texture is a little finer than the fine image so that the warp never skips its pixels.
    texture, texture_to_board = render_chessboard(board, 1.25 * n * camera.px_per_mm)
    yaw = math.radians(pose.yaw_deg)
    board_to_robot = np.array([[math.cos(yaw), -math.sin(yaw), pose.origin_mm[0]],
                               [math.sin(yaw), math.cos(yaw), pose.origin_mm[1]], [0, 0, 1]])
    # The cell's pixel centres sit at +0.5, OpenCV's at integers.
    to_opencv = np.array([[1, 0, -0.5], [0, 1, -0.5], [0, 0, 1]])
    matrix = (to_opencv @ np.diag([n, n, 1]) @ camera.robot_to_pixel_matrix() @ board_to_robot
              @ texture_to_board @ np.linalg.inv(to_opencv))
    width, height = camera.size
    texture = texture.astype(np.float32)
    fine = cv2.warpPerspective(texture, matrix, (width * n, height * n), flags=cv2.INTER_LINEAR)
    on_sheet = cv2.warpPerspective(np.ones_like(texture), matrix, (width * n, height * n),
                                   flags=cv2.INTER_LINEAR)
    grey = cv2.resize(fine, (width, height), interpolation=cv2.INTER_AREA)
    cover = cv2.resize(on_sheet, (width, height), interpolation=cv2.INTER_AREA)
    # A white sheet is a little grey under room light; black squares are not pitch black.
    return 30 + 200 / 255 * grey / np.maximum(cover, 1e-6), cover
