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

"""A virtual pinhole camera over the table: a known homography robot mm <-> ideal pixels.

The camera looks down at the table plane from ``distance_mm`` away, tilted by ``tilt_deg`` about
its image x axis: the table maps to the ideal pinhole image through a homography with
perspective (a few percent across the image at the ideal world's 6 degrees, a factor of two or so
at a clamped webcam's 30). ``distortion`` (plumb_bob k1, k2, p1, p2, k3) is the lens, applied
after the pinhole (:mod:`pointing_teach.sim.optics`): ``robot_to_pixel`` and the homographies are
the ideal pinhole's, ``robots_to_image`` goes through the lens. At zero tilt image up is robot +x
(away from the base), image right is robot -y, so the view is unmirrored. Pixel coordinates follow
:mod:`pointing_teach.vision.scenes` (the whole cell does): continuous, (0, 0) is the top-left
corner of the top-left pixel, the centre of pixel (column c, row r) is (c + 0.5, r + 0.5).
"""

import dataclasses
import math
from typing import List, Tuple

import cv2
import numpy as np

from pointing_teach.camera_info import CameraCalibration
from pointing_teach.robot.calibration import (apply_homography, BoardPose, BoardSpec,
                                              render_chessboard)

# Board pixels are supersampled this many times per axis so that its edges are anti-aliased.
_BOARD_SUPERSAMPLING = 4


@dataclasses.dataclass(frozen=True)
class Mount:
    """A webcam as a person clamps it over the table; the defaults are a typical wide-angle one.

    ``height_mm`` above the table where the optical axis meets it, at ``centre_mm`` (robot x, y),
    ``tilt_deg`` off vertical; ``fov_deg`` the pinhole's horizontal field of view (the barrel
    lens sees more at the corners); ``distortion`` plumb_bob k1, k2, p1, p2, k3.
    """

    size: Tuple[int, int] = (640, 480)
    height_mm: float = 350.0
    tilt_deg: float = 30.0
    fov_deg: float = 65.0
    centre_mm: Tuple[float, float] = (250.0, 0.0)
    distortion: Tuple[float, ...] = (-0.3, 0.1, 0.001, -0.0015, 0.0)

    def __post_init__(self) -> None:
        """Refuse a mount from which the camera cannot see the table as a pinhole."""
        if not (0.0 <= self.tilt_deg <= 60.0 and 10.0 <= self.fov_deg <= 120.0
                and self.height_mm > 0.0 and min(self.size) >= 42):
            raise ValueError('a %dx%d camera %.0f mm above the table, tilted %.0f deg (0-60), '
                             'with a %.0f deg field of view (10-120) cannot see the table'
                             % (*self.size, self.height_mm, self.tilt_deg, self.fov_deg))
        if len(self.distortion) != 5:
            raise ValueError('the lens distortion needs 5 plumb_bob coefficients (k1, k2, p1, p2, '
                             'k3), not %d' % len(self.distortion))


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
    distortion: Tuple[float, ...] = (0.0, 0.0, 0.0, 0.0, 0.0)

    @classmethod
    def mounted(cls, mount: 'Mount', table_z_mm: float = -40.0) -> 'VirtualCamera':
        """Return the camera a person clamped over the table as ``mount`` says."""
        focal = mount.size[0] / 2 / math.tan(math.radians(mount.fov_deg) / 2)
        distance = mount.height_mm / math.cos(math.radians(mount.tilt_deg))
        return cls(size=tuple(mount.size), centre_mm=tuple(mount.centre_mm),
                   px_per_mm=focal / distance, distance_mm=distance, tilt_deg=mount.tilt_deg,
                   table_z_mm=table_z_mm, distortion=tuple(mount.distortion))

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
        """Return the camera's true intrinsics and lens distortion as camera_info holds them.

        CameraInfo puts pixel centres at integers, the cell at +0.5: its principal point is
        half a pixel up and left of the image centre the cell's homography uses.
        """
        return dataclasses.replace(
            CameraCalibration.ideal(*self.size, self.focal_px(), camera_name=camera_name),
            d=tuple(float(value) for value in self.distortion))

    def intrinsics(self) -> np.ndarray:
        """Return K in the cell's pixel convention (principal point at the image centre)."""
        width, height = self.size
        focal = self.focal_px()
        return np.array([[focal, 0, width / 2], [0, focal, height / 2], [0, 0, 1]])

    def plane_to_pixel_matrix(self, rotation: np.ndarray, origin_mm: np.ndarray) -> np.ndarray:
        """Return the homography from a plane's (X, Y) mm to ideal pixels.

        The plane's frame is ``rotation`` (3x3, its axes in robot coordinates as columns) at
        ``origin_mm`` (robot x, y, z): a tilted calibration board, or the table.
        """
        camera_rotation, translation = self.robot_to_camera()
        axes = camera_rotation @ np.asarray(rotation, np.float64)
        offset = camera_rotation @ np.asarray(origin_mm, np.float64) + translation
        matrix = self.intrinsics() @ np.column_stack([axes[:, 0], axes[:, 1], offset])
        return matrix / matrix[2, 2]

    def robots_to_image(self, points_mm: np.ndarray) -> np.ndarray:
        """Return the (N, 2) frame pixels of (N, 2) table points: the pinhole, then the lens."""
        ideal = apply_homography(self.robot_to_pixel_matrix(), points_mm)
        return self.calibration().distort_pixels(ideal)

    def robot_to_pixel_matrix(self) -> np.ndarray:
        """Return the 3x3 homography from table-plane robot (x, y) mm to pixels (u, v)."""
        rotation, translation = self.robot_to_camera()
        # A table point (x, y, z_table) is x * column 0 + y * column 1 + z_table * column 2.
        offset = translation + self.table_z_mm * rotation[:, 2]
        matrix = self.intrinsics() @ np.column_stack([rotation[:, 0], rotation[:, 1], offset])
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
    """Return how the camera's pinhole sees the printed board flat on the table at ``pose``.

    See :func:`sheet_view` for what is returned.
    """
    yaw = math.radians(pose.yaw_deg)
    board_to_robot = np.array([[math.cos(yaw), -math.sin(yaw), pose.origin_mm[0]],
                               [math.sin(yaw), math.cos(yaw), pose.origin_mm[1]], [0, 0, 1]])
    return sheet_view(board, camera.robot_to_pixel_matrix() @ board_to_robot, camera.size,
                      camera.px_per_mm)


def sheet_view(board: BoardSpec, board_to_pixel: np.ndarray, size: Tuple[int, int],
               px_per_mm: float) -> Tuple[np.ndarray, np.ndarray]:
    """Return the board's sheet seen through a homography: (grey, coverage), (H, W) float.

    ``board_to_pixel`` maps board-frame mm to pixels of an image of ``size`` (width, height);
    ``px_per_mm`` is the sheet's largest scale there. ``grey`` is the sheet's grey level where
    ``coverage`` (0..1, the fraction of the pixel the sheet covers) is above 0. The sheet is
    warped onto an image ``_BOARD_SUPERSAMPLING`` times finer, then averaged down, so each pixel
    is the mean of n x n samples.
    """
    n = _BOARD_SUPERSAMPLING
    # The texture is a little finer than the fine image so that the warp never skips its pixels.
    texture, texture_to_board = render_chessboard(board, 1.25 * n * px_per_mm)
    # The cell's pixel centres sit at +0.5, OpenCV's at integers.
    to_opencv = np.array([[1, 0, -0.5], [0, 1, -0.5], [0, 0, 1]])
    matrix = (to_opencv @ np.diag([n, n, 1]) @ board_to_pixel
              @ texture_to_board @ np.linalg.inv(to_opencv))
    width, height = size
    texture = texture.astype(np.float32)
    fine = cv2.warpPerspective(texture, matrix, (width * n, height * n), flags=cv2.INTER_LINEAR)
    on_sheet = cv2.warpPerspective(np.ones_like(texture), matrix, (width * n, height * n),
                                   flags=cv2.INTER_LINEAR)
    grey = cv2.resize(fine, (width, height), interpolation=cv2.INTER_AREA)
    cover = cv2.resize(on_sheet, (width, height), interpolation=cv2.INTER_AREA)
    # A white sheet is a little grey under room light; black squares are not pitch black.
    return 30 + 200 / 255 * grey / np.maximum(cover, 1e-6), cover


@dataclasses.dataclass(frozen=True)
class BoardPlacement:
    """The board held anywhere in view, as a person shows it for intrinsics calibration.

    ``rotation`` (3x3, the board's X, Y and normal in robot axes as columns) and ``origin_mm``
    (robot x, y, z of the board origin); ``yaw_deg`` and ``tilt_deg`` say how it was drawn.
    """

    rotation: Tuple[Tuple[float, ...], ...]
    origin_mm: Tuple[float, float, float]
    yaw_deg: float
    tilt_deg: float

    def board_to_pixel(self, camera: VirtualCamera) -> np.ndarray:
        """Return the homography from board-frame mm to the camera's ideal pixels."""
        return camera.plane_to_pixel_matrix(np.array(self.rotation), np.array(self.origin_mm))


def _sheet_outline_mm(board: BoardSpec, per_side: int = 8) -> np.ndarray:
    """Return points along the sheet's edge in board mm (the edges bow under a lens)."""
    reach = board.square_mm * 2  # render_chessboard's margin (one square) plus the outer square
    low = np.array([-reach, -reach])
    high = np.array([(board.cols - 1) * board.square_mm + reach,
                     (board.rows - 1) * board.square_mm + reach])
    steps = np.linspace(0.0, 1.0, per_side, endpoint=False)
    corners = [low, [high[0], low[1]], high, [low[0], high[1]]]
    return np.array([np.asarray(a) + t * (np.asarray(b) - np.asarray(a))
                     for a, b in zip(corners, corners[1:] + corners[:1]) for t in steps])


def board_placements(camera: VirtualCamera, board: BoardSpec, count: int,
                     rng: np.random.Generator, max_tilt_deg: float = 40.0,
                     margin_px: float = 8.0, attempts: int = 2000) -> List[BoardPlacement]:
    """Return ``count`` placements of the whole sheet in view, spread over the frame.

    Views of one plane only (the board flat on the table) leave the focal length and the
    principal point undetermined for Zhang's method (every view gives the same two constraints),
    so the board is also tilted out of the table plane, up to ``max_tilt_deg`` about a random
    axis, resting with its lowest edge on the table, as a person props it up. Board centres
    cycle through a 3 x 3 grid of the frame, so the lens's edges and corners are sampled.
    """
    calibration = camera.calibration()
    width, height = camera.size
    outline = _sheet_outline_mm(board)
    centre_board = np.array([(board.cols - 1) / 2, (board.rows - 1) / 2, 0.0]) * board.square_mm
    camera_rotation, translation = camera.robot_to_camera()
    camera_position = -camera_rotation.T @ translation
    placements: List[BoardPlacement] = []
    tries = 0
    for _ in range(attempts):
        if len(placements) == count:
            return placements
        # Aim at a cell of the grid, then ever closer to the frame's centre until it fits.
        cell = len(placements) % 9
        tries += 1
        reach = max(0.0, 1.0 - tries / 100.0)
        direction = np.array([cell % 3 - 1, cell // 3 - 1], np.float64)
        pixel = np.array([width, height]) * (0.5 + reach * (direction / 3 + rng.uniform(
            -1 / 6, 1 / 6, 2)))
        target = np.array(camera.pixel_to_robot(*calibration.undistort_pixels(pixel)[0]))
        yaw = rng.uniform(0.0, 360.0)
        # Every other view lies flat: the table-plane fit sees such views, the lens both kinds.
        tilt = rng.uniform(10.0, max_tilt_deg) if len(placements) % 2 else 0.0
        axis_angle = math.radians(rng.uniform(0.0, 360.0))
        rotation = (_about_z(math.radians(yaw))
                    @ _about_axis((math.cos(axis_angle), math.sin(axis_angle), 0.0),
                                  math.radians(tilt)))
        sheet = np.column_stack([outline, np.zeros(len(outline))]) - centre_board
        lift = -(sheet @ rotation.T)[:, 2].min() + 1.0
        centre = np.array([target[0], target[1], camera.table_z_mm + lift])
        origin = centre - rotation @ centre_board
        facing = (camera_position - centre) @ rotation[:, 2]
        if facing < 0.5 * np.linalg.norm(camera_position - centre):
            continue  # seen at more than 60 degrees off its normal, or from behind
        placement = BoardPlacement(tuple(map(tuple, rotation)), tuple(origin), yaw, tilt)
        seen = calibration.distort_pixels(
            apply_homography(placement.board_to_pixel(camera), outline))
        if (seen.min(axis=0) >= margin_px).all() and (
                seen.max(axis=0) <= np.array([width, height]) - margin_px).all():
            placements.append(placement)
            tries = 0
    raise ValueError('only %d of %d views of the %dx%d board fit the %dx%d frame: use a smaller '
                     'board or a wider view' % (len(placements), count, board.cols, board.rows,
                                                width, height))


def _about_z(angle: float) -> np.ndarray:
    return np.array([[math.cos(angle), -math.sin(angle), 0], [math.sin(angle), math.cos(angle), 0],
                     [0, 0, 1]])


def _about_axis(axis: Tuple[float, float, float], angle: float) -> np.ndarray:
    rotation, _ = cv2.Rodrigues(np.asarray(axis, np.float64) * angle)
    return rotation
