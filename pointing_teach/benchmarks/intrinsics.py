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

"""``benchmark intrinsics``: camera calibration in the realistic simulated world, against truth.

The world's board views (``move_board``) are calibrated as the calibration node does it; the
table plane is then fitted to the board at its calibration pose through those intrinsics, and
the table error is :meth:`Calibration.pixels_to_robot` of the true projections (pinhole, then
lens) of the reachable workspace's table points against those points.
"""

import argparse
import time

import numpy as np

from pointing_teach.robot import calibration
from pointing_teach.robot.calibration import apply_homography, Calibration, CalibrationError
from pointing_teach.robot.intrinsics import BoardViews
from pointing_teach.robot.kinematics import Workspace, WorkspaceError
from pointing_teach.sim.camera import Mount, VirtualCamera
from pointing_teach.sim.world import BOARD_PLACEMENTS, Realism, SimWorld

DESCRIPTION = ('intrinsics calibration in the realistic world: reprojection px, K and lens '
               'against the truth, table error mm over the reachable workspace')
_GRID_STEP_MM = 5.0


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the intrinsics benchmark's options."""
    mount = Mount()
    parser.add_argument('--seed', type=int, default=1, help='world seed')
    parser.add_argument('--views', type=int, default=BOARD_PLACEMENTS,
                        help='board views to calibrate from (at most %d)' % BOARD_PLACEMENTS)
    parser.add_argument('--tilt-deg', type=float, default=mount.tilt_deg)
    parser.add_argument('--height-mm', type=float, default=mount.height_mm)
    parser.add_argument('--jpeg-quality', type=int, default=0, help='0: no MJPEG compression')


def workspace_points(camera: VirtualCamera) -> np.ndarray:
    """Return (N, 2) table points on a 5 mm grid that the arm reaches and the camera sees."""
    workspace = Workspace()
    axis = np.arange(-400.0, 400.0 + _GRID_STEP_MM, _GRID_STEP_MM)
    points = []
    for x in axis:
        for y in axis:
            try:
                workspace.check_pose((x, y, camera.table_z_mm, 0.0))
            except WorkspaceError:
                continue
            points.append((x, y))
    points = np.array(points)
    ideal = apply_homography(camera.robot_to_pixel_matrix(), points)
    seen = camera.robots_to_image(points)
    width, height = camera.size
    inside = ((seen >= 0).all(axis=1) & (seen[:, 0] <= width) & (seen[:, 1] <= height)
              # Far outside the view the lens polynomial folds rays back in: not seen.
              & (np.linalg.norm(camera.calibration().undistort_pixels(seen) - ideal, axis=1)
                 < 0.01))
    return points[inside]


def table_error_mm(fit: Calibration, camera: VirtualCamera, points: np.ndarray) -> np.ndarray:
    """Return the distance (mm) from each point to where ``fit`` puts its true projection."""
    return np.linalg.norm(fit.pixels_to_robot(camera.robots_to_image(points)) - points, axis=1)


def run(args: argparse.Namespace) -> int:
    """Calibrate the realistic camera from the world's board views; print the figures."""
    if not 8 <= args.views <= BOARD_PLACEMENTS:
        print('benchmark intrinsics: --views must be 8 to %d' % BOARD_PLACEMENTS)
        return 2
    try:
        camera = VirtualCamera.mounted(Mount(tilt_deg=args.tilt_deg, height_mm=args.height_mm))
        world = SimWorld.from_font(seed=args.seed, camera=camera,
                                   realism=Realism(jpeg_quality=args.jpeg_quality))
    except ValueError as error:
        print('benchmark intrinsics: %s' % error)
        return 2
    views = BoardViews(world.board)
    start = time.perf_counter()
    try:
        for _ in range(args.views):
            world.move_board()
            views.add(world.render())
        result = views.calibrate('sim_camera')
        world.show_board(True)
        fit = calibration.calibrate_from_image(world.render(), world.board, world.board_pose,
                                               camera=result.camera)
    except CalibrationError as error:
        print('benchmark intrinsics: %s' % error)
        return 1
    elapsed = time.perf_counter() - start
    truth = camera.calibration()
    k, true_k = result.camera.camera_matrix(), truth.camera_matrix()
    points = workspace_points(camera)
    errors = table_error_mm(fit, camera, points)
    rms = float(np.sqrt(np.mean(errors ** 2)))
    print('realistic world, seed %d: %dx%d camera %.0f mm up, tilted %.0f deg, lens d %s, '
          'jpeg %s' % (args.seed, *camera.size, args.height_mm, args.tilt_deg,
                       list(truth.d), args.jpeg_quality or 'off'))
    print('intrinsics from %d views (%.1f s): reprojection RMS %.3f px, worst view %.3f px'
          % (len(views), elapsed, result.rms_px, max(result.view_rms_px)))
    for name, found, true in (('fx', k[0, 0], true_k[0, 0]), ('fy', k[1, 1], true_k[1, 1]),
                              ('cx', k[0, 2], true_k[0, 2]), ('cy', k[1, 2], true_k[1, 2])):
        print('  %s %8.2f px, true %8.2f (%+.2f %%)' % (name, found, true,
                                                        100 * (found / true - 1)))
    print('  d  %s, true %s' % (np.round(result.camera.d, 4).tolist(), list(truth.d)))
    print('table plane through them: board fit RMS %.3f mm; table error over %d reachable '
          'points (%g mm grid): RMS %.3f mm, max %.3f mm'
          % (fit.rms_error_mm, len(points), _GRID_STEP_MM, rms, errors.max()))
    print('targets: reprojection <= 0.5 px RMS %s, table <= 1 mm RMS %s'
          % ('met' if result.rms_px <= 0.5 else 'MISSED', 'met' if rms <= 1.0 else 'MISSED'))
    return 0
