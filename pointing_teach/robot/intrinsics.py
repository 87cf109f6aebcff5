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

"""Camera intrinsics and lens distortion from views of the chessboard, as camera_calibration does.

ROS-free. Views are collected one by one (:meth:`BoardViews.add`: a view without the board, of
another image size, or too like an earlier one is refused, by name), then
:meth:`BoardViews.calibrate` runs OpenCV's ``calibrateCamera`` (Zhang's method) for K and the
plumb_bob coefficients k1, k2, p1, p2 with k3 held at 0, camera_calibration's default. The
result is a :class:`~pointing_teach.camera_info.CameraCalibration` with no rectification and P =
[K | 0]; :func:`pointing_teach.camera_info.save` writes it where camera_info_manager reads it.
Corners are in the cell's pixel convention (centres at +0.5) and converted at OpenCV's door.
"""

import dataclasses
from typing import List, Optional, Tuple

import cv2
import numpy as np

from pointing_teach.camera_info import CameraCalibration, CameraInfoError
from pointing_teach.robot.calibration import BoardSpec, CalibrationError, refined_board_corners

DEFAULT_MIN_VIEWS = 8
DEFAULT_MIN_CHANGE_PX = 20.0
DEFAULT_MAX_RMS_PX = 1.0


@dataclasses.dataclass(frozen=True)
class IntrinsicsResult:
    """What a calibration found: the camera, its RMS reprojection error (px) and per view."""

    camera: CameraCalibration
    rms_px: float
    view_rms_px: Tuple[float, ...]


class BoardViews:
    """The views collected for one intrinsics calibration."""

    def __init__(self, board: BoardSpec, min_views: int = DEFAULT_MIN_VIEWS,
                 min_change_px: float = DEFAULT_MIN_CHANGE_PX) -> None:
        """Collect views of ``board``; ``min_change_px``: how far a new view must move it."""
        self.board = board
        self.min_views = min_views
        self.min_change_px = min_change_px
        self.views: List[np.ndarray] = []
        self.image_size: Optional[Tuple[int, int]] = None

    def __len__(self) -> int:
        """Return how many views are held."""
        return len(self.views)

    def add(self, image: np.ndarray) -> int:
        """Add the board's view in ``image``; return how many views are held now.

        Raises CalibrationError when no board is found, the image size differs from the earlier
        views', or the board has hardly moved since one of them.
        """
        height, width = np.asarray(image).shape[:2]
        if self.image_size is not None and (width, height) != self.image_size:
            raise CalibrationError('this image is %dx%d but the earlier views are %dx%d: one '
                                   'calibration is for one image size (clear the views to start '
                                   'over)' % (width, height, *self.image_size))
        corners = refined_board_corners(image, self.board)
        for index, earlier in enumerate(self.views):
            moved = float(np.linalg.norm(corners - earlier, axis=1).mean())
            if moved < self.min_change_px:
                raise CalibrationError(
                    'this view is too like view %d (the corners moved %.1f px on average, less '
                    'than %.1f): move the board to another part of the image, turn or tilt it'
                    % (index + 1, moved, self.min_change_px))
        self.views.append(corners)
        self.image_size = (width, height)
        return len(self.views)

    def clear(self) -> None:
        """Forget every view."""
        self.views, self.image_size = [], None

    def calibrate(self, camera_name: str = 'camera',
                  max_rms_px: float = DEFAULT_MAX_RMS_PX) -> IntrinsicsResult:
        """Return K and the distortion that explain the views best.

        Raises CalibrationError with fewer than ``min_views`` views, when OpenCV finds no
        solution, or when the RMS reprojection error exceeds ``max_rms_px``.
        """
        if len(self.views) < self.min_views:
            raise CalibrationError(
                '%d view%s of the board, at least %d are needed: add views with the board at '
                'other places of the image, turned and tilted' % (
                    len(self.views), '' if len(self.views) == 1 else 's', self.min_views))
        board_points = np.hstack([self.board.corner_points_mm(),
                                  np.zeros((self.board.rows * self.board.cols, 1))])
        objects = [board_points.astype(np.float32)] * len(self.views)
        images = [(view - 0.5).astype(np.float32).reshape(-1, 1, 2) for view in self.views]
        try:
            rms, k, d, rotations, translations = cv2.calibrateCamera(
                objects, images, self.image_size, None, None, flags=cv2.CALIB_FIX_K3)
        except cv2.error as error:
            raise CalibrationError('OpenCV found no camera model for these views (%s): add '
                                   'views with the board tilted and at other places'
                                   % str(error).strip().splitlines()[-1]) from None
        d = np.ravel(d)[:5]
        if not (np.all(np.isfinite(k)) and np.all(np.isfinite(d))):
            raise CalibrationError('the camera model is not finite: add views with the board '
                                   'tilted and at other places')
        per_view = []
        for points, image, rotation, translation in zip(objects, images, rotations,
                                                        translations):
            projected, _ = cv2.projectPoints(points, rotation, translation, k, d)
            per_view.append(float(np.sqrt(np.mean(np.sum((projected - image) ** 2, axis=2)))))
        if rms > max_rms_px:
            worst = int(np.argmax(per_view))
            raise CalibrationError(
                'the fit is poor: RMS reprojection error %.2f px exceeds %.2f px (worst view %d, '
                '%.2f px): clear the views and take them again, the board flat and still'
                % (rms, max_rms_px, worst + 1, per_view[worst]))
        try:
            camera = CameraCalibration(
                width=self.image_size[0], height=self.image_size[1], camera_name=camera_name,
                k=tuple(float(v) for v in k.ravel()), distortion_model='plumb_bob',
                d=tuple(float(v) for v in d), r=(1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0),
                p=tuple(float(v) for v in np.hstack([k, np.zeros((3, 1))]).ravel()))
        except CameraInfoError as error:
            raise CalibrationError('the camera model is unusable (%s): add views with the board '
                                   'tilted and at other places' % error) from None
        return IntrinsicsResult(camera, float(rms), tuple(per_view))
