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

"""Camera-to-robot calibration: a homography from image pixels to the table plane, robot mm.

ROS-free. Two sources: a chessboard seen by the top-down camera (its inner corners, square size
and pose in ``magician_base`` given), or four or more manual pixel/robot point pairs.

The board's orientation rule (see docs/calibration.md): the board has an odd number of inner
corners along one side and an even number along the other, so its four corner squares are two
black and two white and a half turn swaps them. The board frame has its origin at the inner corner
of a black corner square, X along the side with ``cols`` inner corners, Y along the other, and is
right-handed seen from above (Y is X turned 90 degrees counter-clockwise). On the image rendered by
:func:`render_chessboard`, printed face up, that is the bottom-left corner: X to the right, Y up.
Colour fixes which end of the board is which; handedness fixes which of the two black corners is
the origin, assuming an unmirrored camera image (a camera seen from above, not a mirror view).

Units: pixels in images, millimetres and degrees in the robot frame ``magician_base``. Pixel
coordinates are those of :mod:`pointing_teach.vision.scenes`, used throughout the cell:
continuous, (0, 0) is the top-left corner of the top-left pixel, the centre of pixel (column c,
row r) is (c + 0.5, r + 0.5). OpenCV puts pixel centres at integers; corners are shifted to match.
"""

import dataclasses
import datetime
import math
import os
import pathlib
from typing import Optional, Sequence, Tuple

import cv2
import numpy as np
import yaml

from pointing_teach.camera_info import CameraCalibration, CameraInfoError
from pointing_teach.library import atomic_write_bytes, ros_home

FORMAT = 'pointing_teach/calibration'
VERSION = 1
FRAME = 'magician_base'
DEFAULT_MAX_RMS_MM = 5.0

# A homography whose null space is not one-dimensional is degenerate: the second-smallest singular
# value of the normalised DLT system relative to the largest one measures how far it is from that.
_MIN_DLT_CONDITION = 1e-4
# Points whose spread across their thinnest direction is this small a fraction of their widest
# spread are treated as collinear.
_MIN_SPREAD_RATIO = 1e-2


class CalibrationError(RuntimeError):
    """Calibration is impossible or its result unusable; the message says why and what to do."""


@dataclasses.dataclass(frozen=True)
class BoardSpec:
    """A printed chessboard: inner corners along X (``cols``) and Y (``rows``), square side in mm.

    One of ``cols``, ``rows`` must be odd and the other even (see the module's orientation rule).
    """

    cols: int = 9
    rows: int = 6
    square_mm: float = 20.0

    def __post_init__(self) -> None:
        """Check the board can be oriented unambiguously."""
        if self.cols < 2 or self.rows < 2 or (self.cols + self.rows) % 2 == 0:
            raise CalibrationError(
                'a %dx%d inner-corner board cannot be oriented unambiguously: use a board with an '
                'odd number of inner corners on one side and an even number on the other, e.g. '
                '9x6' % (self.cols, self.rows))
        if not self.square_mm > 0:
            raise CalibrationError('the square size must be positive, got %r mm' % self.square_mm)

    def corner_points_mm(self) -> np.ndarray:
        """Return the inner corners in the board frame, (rows*cols, 2) mm, X fastest."""
        xs, ys = np.meshgrid(np.arange(self.cols), np.arange(self.rows))
        return np.stack([xs.ravel(), ys.ravel()], axis=1).astype(np.float64) * self.square_mm


@dataclasses.dataclass(frozen=True)
class BoardPose:
    """Where the board lies in ``magician_base``.

    ``origin_mm``: the (x, y) of the board's reference corner (the origin of the orientation rule)
    in robot mm; ``yaw_deg``: the angle from robot +x to board +X, counter-clockwise seen from
    above.
    """

    origin_mm: Tuple[float, float] = (280.0, -80.0)
    yaw_deg: float = 90.0

    def board_to_robot(self, points_mm: np.ndarray) -> np.ndarray:
        """Map (N, 2) board-frame mm to (N, 2) robot mm."""
        yaw = math.radians(self.yaw_deg)
        rotation = np.array([[math.cos(yaw), -math.sin(yaw)], [math.sin(yaw), math.cos(yaw)]])
        return np.asarray(points_mm, np.float64) @ rotation.T + np.asarray(self.origin_mm)


def apply_homography(matrix: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Map (N, 2) points (or one (2,) point) through a 3x3 homography; returns (N, 2)."""
    points = np.asarray(points, np.float64).reshape(-1, 2)
    homogeneous = np.hstack([points, np.ones((len(points), 1))]) @ np.asarray(matrix).T
    return homogeneous[:, :2] / homogeneous[:, 2:3]


@dataclasses.dataclass(frozen=True)
class Calibration:
    """A pixel -> table-plane homography in robot mm, with how well it fits.

    ``homography`` maps homogeneous pixels (u, v, 1) to robot (x, y, 1) mm on the table plane;
    ``rms_error_mm`` / ``max_error_mm`` are the residuals over ``pixel_points`` /
    ``robot_points`` (both (N, 2)); ``source`` is ``'chessboard'`` or ``'manual'``; ``board`` and
    ``board_pose`` are set for a chessboard; ``created`` is ISO 8601 UTC.

    ``camera``, when set, holds the camera's intrinsics and lens distortion: then ``homography``
    and ``pixel_points`` are on undistorted pixels (an ideal pinhole with the same K), and the
    methods that take or give image pixels undistort or distort them.
    """

    homography: np.ndarray
    rms_error_mm: float
    max_error_mm: float
    pixel_points: np.ndarray
    robot_points: np.ndarray
    source: str
    created: str
    board: Optional[BoardSpec] = None
    board_pose: Optional[BoardPose] = None
    image_size: Optional[Tuple[int, int]] = None
    camera: Optional[CameraCalibration] = None

    def undistort(self, pixels: np.ndarray) -> np.ndarray:
        """Map (N, 2) image pixels to the undistorted pixels the homography takes."""
        if self.camera is None:
            return np.asarray(pixels, np.float64).reshape(-1, 2)
        return self.camera.undistort_pixels(pixels)

    def distort(self, pixels: np.ndarray) -> np.ndarray:
        """Map (N, 2) undistorted pixels to image pixels (inverse of :meth:`undistort`)."""
        if self.camera is None:
            return np.asarray(pixels, np.float64).reshape(-1, 2)
        return self.camera.distort_pixels(pixels)

    def pixel_to_robot(self, u: float, v: float) -> Tuple[float, float]:
        """Map an image pixel (u right, v down) to robot (x_mm, y_mm) on the table plane."""
        x, y = self.pixels_to_robot(np.array([[u, v]]))[0]
        return float(x), float(y)

    def robot_to_pixel(self, x_mm: float, y_mm: float) -> Tuple[float, float]:
        """Map a robot table-plane point (x_mm, y_mm) to the image pixel (u, v)."""
        u, v = self.robots_to_pixels(np.array([[x_mm, y_mm]]))[0]
        return float(u), float(v)

    def pixels_to_robot(self, pixels: np.ndarray) -> np.ndarray:
        """Map (N, 2) image pixels to (N, 2) robot mm."""
        return apply_homography(self.homography, self.undistort(pixels))

    def robots_to_pixels(self, points_mm: np.ndarray) -> np.ndarray:
        """Map (N, 2) robot table-plane mm to (N, 2) image pixels."""
        return self.distort(apply_homography(np.linalg.inv(self.homography), points_mm))

    def to_dict(self) -> dict:
        """Return the YAML document (plain lists and numbers) of this calibration."""
        document = {
            'format': FORMAT,
            'version': VERSION,
            'created': self.created,
            'source': self.source,
            'frame': FRAME,
            'units': {'pixel': 'px', 'robot': 'mm'},
            'homography_pixel_to_robot': [[float(value) for value in row]
                                          for row in self.homography],
            'reprojection_error_mm': {'rms': float(self.rms_error_mm),
                                      'max': float(self.max_error_mm),
                                      'points': int(len(self.pixel_points))},
            'image_size': list(self.image_size) if self.image_size else None,
            'board': None,
            'pairs': [{'pixel': [float(u), float(v)], 'robot_mm': [float(x), float(y)]}
                      for (u, v), (x, y) in zip(self.pixel_points, self.robot_points)],
        }
        if self.board is not None and self.board_pose is not None:
            document['board'] = {
                'inner_corners': [self.board.cols, self.board.rows],
                'square_mm': float(self.board.square_mm),
                'origin_mm': [float(value) for value in self.board_pose.origin_mm],
                'yaw_deg': float(self.board_pose.yaw_deg),
            }
        document['camera'] = self.camera.to_dict() if self.camera is not None else None
        return document

    def save(self, path: os.PathLike) -> None:
        """Write the calibration as YAML, atomically (an old file stays whole on a crash)."""
        path = pathlib.Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        text = ('# Camera-to-robot calibration of pointing_teach: pixel -> table plane in %s mm\n'
                % FRAME) + yaml.safe_dump(self.to_dict(), sort_keys=False,
                                          default_flow_style=None)
        atomic_write_bytes(path, text.encode('utf-8'))

    @classmethod
    def load(cls, path: os.PathLike) -> 'Calibration':
        """Read a file written by :meth:`save`; CalibrationError says what is wrong with it."""
        path = pathlib.Path(path)
        redo = 'calibrate again (call the calibrate service with the board in view)'
        try:
            document = yaml.safe_load(path.read_text(encoding='utf-8'))
        except FileNotFoundError:
            raise CalibrationError('no calibration file at %s: %s' % (path, redo)) from None
        except (OSError, UnicodeDecodeError, yaml.YAMLError) as error:
            raise CalibrationError('cannot read %s (%s): %s' % (path, error, redo)) from None
        if not isinstance(document, dict) or document.get('format') != FORMAT:
            raise CalibrationError('%s is not a pointing_teach calibration file: %s'
                                   % (path, redo))
        if document.get('version') != VERSION:
            raise CalibrationError('%s has version %r, this code reads version %d: %s'
                                   % (path, document.get('version'), VERSION, redo))
        try:
            matrix = np.array(document['homography_pixel_to_robot'], dtype=np.float64)
            pairs = document['pairs']
            pixels = np.array([pair['pixel'] for pair in pairs], np.float64).reshape(-1, 2)
            robots = np.array([pair['robot_mm'] for pair in pairs], np.float64).reshape(-1, 2)
            errors = document['reprojection_error_mm']
            board, pose = None, None
            if document.get('board'):
                entry = document['board']
                board = BoardSpec(int(entry['inner_corners'][0]), int(entry['inner_corners'][1]),
                                  float(entry['square_mm']))
                pose = BoardPose(tuple(float(v) for v in entry['origin_mm']),
                                 float(entry['yaw_deg']))
            size = document.get('image_size')
            camera = (CameraCalibration.from_dict(document['camera'])
                      if document.get('camera') else None)
            calibration = cls(matrix, float(errors['rms']), float(errors['max']), pixels, robots,
                              str(document['source']), str(document['created']), board, pose,
                              tuple(int(v) for v in size) if size else None, camera)
        except (KeyError, TypeError, ValueError, IndexError, CameraInfoError) as error:
            raise CalibrationError('%s is incomplete or malformed (%s): %s'
                                   % (path, error, redo)) from None
        if (matrix.shape != (3, 3) or not np.all(np.isfinite(matrix))
                or abs(np.linalg.det(matrix)) < 1e-12):
            raise CalibrationError('%s holds no usable 3x3 homography: %s' % (path, redo))
        return calibration


def default_calibration_path() -> pathlib.Path:
    """Return the default calibration file, ``<ROS_HOME>/pointing_teach/calibration.yaml``."""
    return ros_home() / 'pointing_teach' / 'calibration.yaml'


def _utc_now() -> str:
    return datetime.datetime.now(datetime.timezone.utc).isoformat(timespec='seconds')


def _normaliser(points: np.ndarray) -> np.ndarray:
    """Return Hartley's similarity: centroid to 0, mean distance to sqrt(2)."""
    centre = points.mean(axis=0)
    spread = np.sqrt(((points - centre) ** 2).sum(axis=1)).mean()
    scale = math.sqrt(2) / spread if spread > 0 else 1.0
    return np.array([[scale, 0, -scale * centre[0]], [0, scale, -scale * centre[1]], [0, 0, 1]])


def _check_geometry(pixels: np.ndarray, robots: np.ndarray) -> None:
    """Raise CalibrationError unless the pairs determine a homography well."""
    for name, points in (('pixel', pixels), ('robot', robots)):
        singular = np.linalg.svd(points - points.mean(axis=0), compute_uv=False)
        if singular[0] == 0 or singular[1] / singular[0] < _MIN_SPREAD_RATIO:
            raise CalibrationError(
                'the %d %s points are (nearly) collinear or coincide, so they do not fix a '
                'plane: use points spread over the table, at least 4 not on one line'
                % (len(points), name))
    # Normalised DLT: the homography spans the null space of this system; a second (near-)zero
    # singular value means a family of homographies fits, e.g. all points but one on a line.
    source, target = _normaliser(pixels), _normaliser(robots)
    p = apply_homography(source, pixels)
    r = apply_homography(target, robots)
    rows = []
    for (u, v), (x, y) in zip(p, r):
        rows.append([-u, -v, -1, 0, 0, 0, x * u, x * v, x])
        rows.append([0, 0, 0, -u, -v, -1, y * u, y * v, y])
    singular = np.linalg.svd(np.array(rows), compute_uv=False)
    if len(singular) < 9 or singular[7] / singular[0] < _MIN_DLT_CONDITION:
        raise CalibrationError(
            'the point pairs do not determine a homography (ill-conditioned: e.g. three of four '
            'points on one line, or all but one): add points spread over the table, no three of '
            'any four on one line')


def calibrate_from_pairs(pixel_points: Sequence[Sequence[float]],
                         robot_points: Sequence[Sequence[float]],
                         max_rms_mm: float = DEFAULT_MAX_RMS_MM, source: str = 'manual',
                         image_size: Optional[Tuple[int, int]] = None) -> Calibration:
    """Fit the pixel -> robot mm homography to >= 4 pairs (pixels (u, v), robot (x, y) mm).

    Raises CalibrationError for too few pairs, non-finite values, collinear or otherwise
    degenerate points, and a fit whose RMS residual exceeds ``max_rms_mm`` (usually a pair typed
    wrong or points not on one plane).
    """
    pixels = np.asarray(pixel_points, np.float64).reshape(-1, 2)
    robots = np.asarray(robot_points, np.float64).reshape(-1, 2)
    if len(pixels) != len(robots):
        raise CalibrationError('%d pixel points but %d robot points: give one robot point per '
                               'pixel point' % (len(pixels), len(robots)))
    if len(pixels) < 4:
        raise CalibrationError('%d point pairs are too few: a homography needs at least 4, no '
                               'three on one line' % len(pixels))
    if not (np.all(np.isfinite(pixels)) and np.all(np.isfinite(robots))):
        raise CalibrationError('the point pairs hold NaN or infinite values: check the input')
    _check_geometry(pixels, robots)
    matrix, _ = cv2.findHomography(pixels, robots, 0)
    if matrix is None or not np.all(np.isfinite(matrix)):
        raise CalibrationError('OpenCV found no homography for these point pairs: add points '
                               'spread over the table')
    # The table must lie wholly on one side of the homography's horizon; points on both sides
    # mean the fit folded the plane, which no camera produces.
    denominators = np.hstack([pixels, np.ones((len(pixels), 1))]) @ matrix[2]
    if not (np.all(denominators > 0) or np.all(denominators < 0)):
        raise CalibrationError('the fitted homography folds the table plane: the point pairs are '
                               'inconsistent (check that each pixel matches its robot point)')
    residuals = np.linalg.norm(apply_homography(matrix, pixels) - robots, axis=1)
    rms, worst = float(np.sqrt(np.mean(residuals ** 2))), float(residuals.max())
    if rms > max_rms_mm:
        raise CalibrationError(
            'the fit is poor: RMS error %.2f mm (worst pair %d, %.2f mm) exceeds %.2f mm: check '
            'that each pixel matches its robot point and all points lie on the table plane'
            % (rms, int(residuals.argmax()), worst, max_rms_mm))
    return Calibration(matrix / matrix[2, 2], rms, worst, pixels, robots, source, _utc_now(),
                       image_size=image_size)


def load_point_pairs(path: os.PathLike) -> Tuple[np.ndarray, np.ndarray]:
    """Read manual pairs from YAML: ``pairs: [{pixel: [u, v], robot_mm: [x, y]}, ...]``.

    Returns (pixels (N, 2), robot mm (N, 2)); CalibrationError when the file is unusable.
    """
    example = 'expected "pairs:" with entries like "{pixel: [u, v], robot_mm: [x, y]}"'
    try:
        document = yaml.safe_load(pathlib.Path(path).read_text(encoding='utf-8'))
        pairs = document['pairs']
        pixels = np.array([pair['pixel'] for pair in pairs], np.float64)
        robots = np.array([pair['robot_mm'] for pair in pairs], np.float64)
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as error:
        raise CalibrationError('cannot read point pairs from %s (%s)' % (path, error)) from None
    except (KeyError, TypeError, ValueError, IndexError):
        raise CalibrationError('%s holds no valid point pairs: %s' % (path, example)) from None
    if pixels.ndim != 2 or pixels.shape[1:] != (2,) or robots.shape != pixels.shape:
        raise CalibrationError('%s holds no valid point pairs: %s' % (path, example))
    return pixels, robots


def _grey(image: np.ndarray) -> np.ndarray:
    image = np.asarray(image)
    if image.dtype != np.uint8 or image.ndim not in (2, 3):
        raise CalibrationError('expected an (H, W) or (H, W, 3) uint8 image, got %s %s'
                               % (image.dtype, image.shape))
    # The board is black and white, so the channel order does not matter.
    return cv2.cvtColor(image, cv2.COLOR_RGB2GRAY) if image.ndim == 3 else image


def _detect(grey: np.ndarray, board: BoardSpec) -> Optional[np.ndarray]:
    """Return OpenCV's corners, (rows, cols, 2) in its own order, or None when none are found."""
    size = (board.cols, board.rows)
    flags = cv2.CALIB_CB_NORMALIZE_IMAGE | cv2.CALIB_CB_EXHAUSTIVE | cv2.CALIB_CB_ACCURACY
    found, corners = cv2.findChessboardCornersSB(grey, size, flags=flags)
    if not found:
        return None
    # OpenCV puts pixel centres at integer coordinates; the cell puts them at +0.5.
    return corners.reshape(board.rows, board.cols, 2).astype(np.float64) + 0.5


def _square_brightness(grey: np.ndarray, corner: np.ndarray, step_x: np.ndarray,
                       step_y: np.ndarray) -> float:
    """Mean grey level at the centre of the square behind ``corner`` (along -step_x - step_y)."""
    centre = corner - 0.5 * step_x - 0.5 * step_y
    radius = max(1, int(0.2 * min(np.linalg.norm(step_x), np.linalg.norm(step_y))))
    u, v = int(centre[0]), int(centre[1])
    height, width = grey.shape
    if not (radius <= u < width - radius and radius <= v < height - radius):
        raise CalibrationError("the board's outer squares are cut off by the image edge: move "
                               'the board or the camera so the whole board with its white margin '
                               'is in view')
    return float(grey[v - radius:v + radius + 1, u - radius:u + radius + 1].mean())


def find_board_corners(image: np.ndarray, board: BoardSpec) -> np.ndarray:
    """Find the board's inner corners, ordered by the orientation rule of this module.

    Returns (rows*cols, 2) pixels; entry ``i + j*cols`` is the corner at board (i, j) squares,
    i.e. :meth:`BoardSpec.corner_points_mm` row for row. Raises CalibrationError when no board is
    found or its orientation cannot be told.
    """
    if np.asarray(image).size == 0:  # OpenCV asserts on an empty image
        raise CalibrationError('the image is empty (%s): no board can be in it'
                               % 'x'.join(str(side) for side in np.shape(image)[1::-1]))
    grey = _grey(image)
    grid = _detect(grey, board)
    if grid is None:
        raise CalibrationError(
            'no %dx%d inner-corner chessboard found in the %dx%d image: put the whole board with '
            'its white margin in view, flat and evenly lit, and check the inner-corner count'
            % (board.cols, board.rows, grey.shape[1], grey.shape[0]))
    step_x, step_y = grid[0, -1] - grid[0, 0], grid[-1, 0] - grid[0, 0]
    # Seen from above the board frame is right-handed; in image coordinates (v down) that shows as
    # a negative cross product. Flipping one axis fixes OpenCV's mirrored orderings.
    if step_x[0] * step_y[1] - step_x[1] * step_y[0] > 0:
        grid = grid[::-1]
    # Two right-handed orderings remain, a half turn apart: their origins' outer squares are one
    # black and one white. The black one is the board's origin.
    brightness = [_square_brightness(grey, g[0, 0], g[0, 1] - g[0, 0], g[1, 0] - g[0, 0])
                  for g in (grid, grid[::-1, ::-1])]
    # Two neighbouring squares inside the board give the contrast to expect between colours.
    step_x, step_y = grid[0, 1] - grid[0, 0], grid[1, 0] - grid[0, 0]
    contrast = abs(_square_brightness(grey, grid[1, 1], step_x, step_y)
                   - _square_brightness(grey, grid[0, 1], step_x, step_y))
    if abs(brightness[0] - brightness[1]) < 0.5 * contrast:
        raise CalibrationError(
            "the board's orientation cannot be told: its corner squares do not show one black "
            'and one white end (%.0f vs %.0f grey levels); use an odd x even board as printed by '
            'render_chessboard, fully in view and evenly lit' % tuple(brightness))
    if brightness[1] < brightness[0]:
        grid = grid[::-1, ::-1]
    return grid.reshape(-1, 2).copy()


def refined_board_corners(image: np.ndarray, board: BoardSpec) -> np.ndarray:
    """Return :func:`find_board_corners` refined to subpixel by ``cv2.cornerSubPix``.

    findChessboardCornersSB is good to ~0.1 px, with outliers near 1 px on a steeply seen board;
    refined, the simulated views' corners are within ~0.07 px RMS of the truth.
    """
    corners = find_board_corners(image, board)
    grid = corners.reshape(board.rows, board.cols, 2)
    side = min(np.linalg.norm(np.diff(grid, axis=0), axis=2).min(),
               np.linalg.norm(np.diff(grid, axis=1), axis=2).min())
    half = int(max(2, min(5, side // 5)))  # the search window stays inside one square
    criteria = (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 50, 1e-4)
    refined = cv2.cornerSubPix(_grey(image), (corners - 0.5).astype(np.float32).reshape(-1, 1, 2),
                               (half, half), (-1, -1), criteria)
    return refined.reshape(-1, 2).astype(np.float64) + 0.5


def calibrate_from_image(image: np.ndarray, board: BoardSpec, pose: BoardPose,
                         max_rms_mm: float = DEFAULT_MAX_RMS_MM,
                         camera: Optional[CameraCalibration] = None) -> Calibration:
    """Calibrate from one image of the board lying flat on the table at ``pose``.

    ``image`` is (H, W) or (H, W, 3) uint8, any channel order. With ``camera`` (the intrinsics
    and lens distortion) the corners are refined to subpixel and undistorted before the fit, and
    the calibration keeps the camera (see :class:`Calibration`). Raises CalibrationError when no
    board is found, its orientation cannot be told, the camera is for another image size, or the
    fit is degenerate or poor.
    """
    height, width = np.asarray(image).shape[:2]
    if camera is None:
        pixels = find_board_corners(image, board)
    elif (camera.width, camera.height) != (width, height):
        raise CalibrationError('the camera intrinsics are for %dx%d images but this one is %dx%d: '
                               'calibrate the camera at this size'
                               % (camera.width, camera.height, width, height))
    else:
        pixels = camera.undistort_pixels(refined_board_corners(image, board))
    robots = pose.board_to_robot(board.corner_points_mm())
    calibration = calibrate_from_pairs(pixels, robots, max_rms_mm, 'chessboard', (width, height))
    return dataclasses.replace(calibration, board=board, board_pose=pose, camera=camera)


def render_chessboard(board: BoardSpec, px_per_mm: float = 4.0,
                      margin_mm: Optional[float] = None) -> Tuple[np.ndarray, np.ndarray]:
    """Draw the board's sheet as a grey image, to print (or to look at).

    The board-frame origin is the bottom-left inner corner (the bottom-left square is black), X
    to the right, Y up. Returns (image (H, W) uint8, image_to_board (3, 3)): the second maps
    homogeneous image coordinates to board-frame mm. To print at 300 dpi use
    ``px_per_mm=300 / 25.4`` and print at 100 % scale.
    """
    margin = board.square_mm if margin_mm is None else margin_mm
    width_mm = 2 * margin + (board.cols + 1) * board.square_mm
    height_mm = 2 * margin + (board.rows + 1) * board.square_mm
    width, height = int(round(width_mm * px_per_mm)), int(round(height_mm * px_per_mm))
    offset = margin + board.square_mm
    image_to_board = np.array([[1 / px_per_mm, 0, -offset],
                               [0, -1 / px_per_mm, height / px_per_mm - offset],
                               [0, 0, 1]])
    # Board mm of every pixel centre; square (i, j) spans (i - 1) to i squares along X, so square
    # 0 is the outer row, and it is black where i + j is even.
    x_mm = (np.arange(width) + 0.5) / px_per_mm - offset
    y_mm = (height - np.arange(height) - 0.5) / px_per_mm - offset
    i = np.floor(x_mm / board.square_mm) + 1
    j = np.floor(y_mm / board.square_mm) + 1
    on_x, on_y = (i >= 0) & (i <= board.cols), (j >= 0) & (j <= board.rows)
    black = on_y[:, None] & on_x[None, :] & ((j[:, None] + i[None, :]) % 2 == 0)
    return np.where(black, 0, 255).astype(np.uint8), image_to_board
