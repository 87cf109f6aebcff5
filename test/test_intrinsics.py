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

"""Intrinsics from board views of the realistic simulated camera; the table fit through them."""

import numpy as np
import pytest

from pointing_teach import camera_info
from pointing_teach.robot import calibration
from pointing_teach.robot.calibration import CalibrationError
from pointing_teach.robot.intrinsics import BoardViews
from pointing_teach.sim.camera import Mount, VirtualCamera
from pointing_teach.sim.world import BOARD_PLACEMENTS, Realism, SimWorld

CAMERA = VirtualCamera.mounted(Mount())


@pytest.fixture(scope='module')
def world():
    return SimWorld.from_font(seed=1, camera=CAMERA, realism=Realism())


@pytest.fixture(scope='module')
def views(world):
    """Every board placement of the realistic world, added as a view."""
    views = BoardViews(world.board)
    for _ in range(BOARD_PLACEMENTS):
        world.move_board()
        views.add(world.render())
    return views


def test_intrinsics_from_the_simulated_views_are_the_true_ones(views, tmp_path):
    result = views.calibrate('sim_camera')
    truth = CAMERA.calibration()
    k, true_k = result.camera.camera_matrix(), truth.camera_matrix()
    print('intrinsics from %d views: RMS %.3f px; fx %.2f fy %.2f cx %.2f cy %.2f (true %.2f, '
          '%.2f, %.2f, %.2f); d %s (true %s)' % (
              len(views), result.rms_px, k[0, 0], k[1, 1], k[0, 2], k[1, 2], true_k[0, 0],
              true_k[1, 1], true_k[0, 2], true_k[1, 2], np.round(result.camera.d, 4), truth.d))
    assert result.rms_px <= 0.5 and max(result.view_rms_px) <= 0.5
    assert np.allclose(np.diag(k)[:2], np.diag(true_k)[:2], rtol=0.02)
    assert np.allclose(k[:2, 2], true_k[:2, 2], atol=0.02 * CAMERA.size[0])
    assert np.allclose(result.camera.d[:2], truth.d[:2], atol=0.02)
    # Where the lens puts pixels across the frame, as the truth does, within half a pixel.
    grid = np.stack(np.meshgrid(np.linspace(20, 620, 7), np.linspace(20, 460, 5)), -1)
    grid = grid.reshape(-1, 2)
    assert np.abs(result.camera.undistort_pixels(grid) - truth.undistort_pixels(grid)).max() < 0.5
    camera_info.save(result.camera, tmp_path / 'sim_camera.yaml')
    assert camera_info.load(tmp_path / 'sim_camera.yaml') == result.camera


def test_the_table_fit_through_the_intrinsics_is_within_1mm_over_the_workspace(views, world):
    intrinsics = views.calibrate('sim_camera').camera
    world.show_board(True)
    fit = calibration.calibrate_from_image(world.render(), world.board, world.board_pose,
                                           camera=intrinsics)
    assert fit.camera == intrinsics
    from pointing_teach.benchmarks.intrinsics import table_error_mm, workspace_points
    points = workspace_points(CAMERA)
    errors = table_error_mm(fit, CAMERA, points)
    rms = float(np.sqrt(np.mean(errors ** 2)))
    print('table error over %d reachable points: RMS %.3f mm, max %.3f mm'
          % (len(points), rms, errors.max()))
    assert rms <= 1.0 and errors.max() <= 2.0
    # Without the lens model the same board gives errors of many millimetres at the edges.
    raw = calibration.calibrate_from_image(world.render(), world.board, world.board_pose,
                                           max_rms_mm=50.0)
    assert table_error_mm(raw, CAMERA, points).max() > 10.0


def test_views_are_refused_by_name(world):
    views = BoardViews(world.board, min_views=3)
    world.show_board(False)
    with pytest.raises(CalibrationError, match='no 9x6 inner-corner chessboard found'):
        views.add(world.render())
    world.move_board()
    assert views.add(world.render()) == 1
    with pytest.raises(CalibrationError, match='too like view 1'):
        views.add(world.render())
    with pytest.raises(CalibrationError, match='1 view of the board, at least 3 are needed'):
        views.calibrate()
    with pytest.raises(CalibrationError, match='640x480'):
        views.add(world.render()[:240, :320])
    views.clear()
    assert len(views) == 0 and views.image_size is None


def test_the_camera_must_match_the_image_size(world):
    world.show_board(True)
    small = CAMERA.calibration()
    with pytest.raises(CalibrationError, match='for 640x480 images but this one is 320x240'):
        calibration.calibrate_from_image(world.render()[:240, :320], world.board,
                                         world.board_pose, camera=small)


def test_the_benchmark_refuses_too_few_views(capsys):
    from pointing_teach.benchmarks import cli

    assert cli.main(['intrinsics', '--views', '3']) == 2
    assert '--views must be 8 to 15' in capsys.readouterr().out
