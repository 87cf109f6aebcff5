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

"""Calibration on rendered boards (plain and rotated, none at all), manual pairs, YAML files."""

import dataclasses
import math

import cv2
import numpy as np
import pytest
import yaml

from pointing_teach.camera_info import CameraCalibration
from pointing_teach.robot import calibration
from pointing_teach.robot.calibration import (apply_homography, BoardPose, BoardSpec,
                                              CalibrationError)
from pointing_teach.sim.camera import board_view, VirtualCamera
from pointing_teach.vision import assets

CAMERA = VirtualCamera()
SMALL_BOARD = BoardSpec(9, 6, 15.0)  # fits the view at any yaw


def centred_pose(board: BoardSpec, yaw_deg: float, centre=(250.0, 0.0)) -> BoardPose:
    """Return the pose that puts the board's inner-corner centre at ``centre`` (robot mm)."""
    half = np.array([(board.cols - 1) / 2, (board.rows - 1) / 2]) * board.square_mm
    offset = BoardPose((0.0, 0.0), yaw_deg).board_to_robot(half[None])[0]
    return BoardPose(tuple(np.array(centre) - offset), yaw_deg)


def camera_image(board: BoardSpec, pose: BoardPose, camera: VirtualCamera = CAMERA,
                 noise: float = 2.0, seed: int = 0) -> np.ndarray:
    """Return the board lying on a plain grey table as the virtual camera sees it."""
    grey, cover = board_view(camera, board, pose)
    rng = np.random.default_rng(seed)
    image = 110 * (1 - cover) + grey * cover + rng.normal(0, noise, grey.shape)
    return np.repeat(np.clip(image, 0, 255).astype(np.uint8)[:, :, None], 3, axis=2)


def expected_corners(board: BoardSpec, pose: BoardPose) -> np.ndarray:
    robot = pose.board_to_robot(board.corner_points_mm())
    return apply_homography(CAMERA.robot_to_pixel_matrix(), robot)


def test_simulated_board_reprojection_error_within_1mm():
    from pointing_teach.sim.world import SimWorld
    world = SimWorld.from_font(seed=1)
    world.show_board(True)
    result = calibration.calibrate_from_image(world.render(), world.board, world.board_pose)
    # The fit's own residual, and the true error against the simulated camera over the table.
    x, y = np.meshgrid(np.linspace(200, 300, 11), np.linspace(-110, 110, 12))
    table = np.stack([x.ravel(), y.ravel()], axis=1)
    pixels = apply_homography(world.camera.robot_to_pixel_matrix(), table)
    truth = np.linalg.norm(result.pixels_to_robot(pixels) - table, axis=1)
    print('simulated 9x6 board, 20 mm squares: reprojection RMS %.3f mm, max %.3f mm over %d '
          'corners; true error over the workspace RMS %.3f mm, max %.3f mm'
          % (result.rms_error_mm, result.max_error_mm, len(result.pixel_points),
             np.sqrt(np.mean(truth ** 2)), truth.max()))
    assert result.source == 'chessboard' and len(result.pixel_points) == 54
    assert result.rms_error_mm <= 1.0 and result.max_error_mm <= 1.0
    assert truth.max() <= 1.0


@pytest.mark.parametrize('yaw_deg', [0.0, 35.0, 90.0, 160.0, 200.0, 270.0, 315.0])
def test_rotated_board_gives_corners_in_board_order(yaw_deg):
    pose = centred_pose(SMALL_BOARD, yaw_deg)
    found = calibration.find_board_corners(camera_image(SMALL_BOARD, pose), SMALL_BOARD)
    # Corner k is board corner k: a half-turned or mirrored order would be off by whole squares.
    assert np.abs(found - expected_corners(SMALL_BOARD, pose)).max() < 1.0
    result = calibration.calibrate_from_image(camera_image(SMALL_BOARD, pose), SMALL_BOARD, pose)
    origin_px = CAMERA.robot_to_pixel(*pose.origin_mm)
    assert np.allclose(result.pixel_to_robot(*origin_px), pose.origin_mm, atol=0.5)


def test_orientation_rule_is_needed_for_these_views():
    """OpenCV's own order differs from the board's for some yaws, so the rule above does work."""
    disagreements = 0
    for yaw_deg in (0.0, 90.0, 200.0, 270.0):
        pose = centred_pose(SMALL_BOARD, yaw_deg)
        grey = cv2.cvtColor(camera_image(SMALL_BOARD, pose), cv2.COLOR_RGB2GRAY)
        found, raw = cv2.findChessboardCornersSB(grey, (SMALL_BOARD.cols, SMALL_BOARD.rows))
        assert found
        disagreements += np.abs(raw.reshape(-1, 2) + 0.5
                                - expected_corners(SMALL_BOARD, pose)).max() > 1.0
    assert disagreements >= 1


def test_board_of_the_wrong_size_and_no_board_are_clear_errors():
    pose = centred_pose(SMALL_BOARD, 90.0)
    with pytest.raises(CalibrationError, match='no 7x4 inner-corner chessboard found'):
        calibration.find_board_corners(camera_image(SMALL_BOARD, pose), BoardSpec(7, 4, 15.0))
    table = np.full((480, 640, 3), 120, np.uint8)
    cv2.circle(table, (300, 200), 40, (20, 200, 30), -1)
    with pytest.raises(CalibrationError, match='whole board with its white margin in view'):
        calibration.calibrate_from_image(table, SMALL_BOARD, pose)
    for empty in (np.zeros((0, 0, 3), np.uint8), np.zeros((0, 640), np.uint8)):
        with pytest.raises(CalibrationError, match='the image is empty'):
            calibration.calibrate_from_image(empty, SMALL_BOARD, pose)


def test_board_without_a_black_and_a_white_end_is_refused():
    with pytest.raises(CalibrationError, match='odd number of inner corners'):
        BoardSpec(8, 6, 20.0)
    with pytest.raises(CalibrationError, match='odd number of inner corners'):
        BoardSpec(7, 5, 20.0)


@pytest.mark.parametrize('size, cut', [((300, 220), False), ((276, 200), True)])
def test_board_cut_off_by_the_image_edge(size, cut):
    # The inner corners are in view in both; the outer squares are partly cut off, then mostly.
    board = BoardSpec(9, 6, 20.0)
    camera = VirtualCamera(size=size, tilt_deg=0.0)
    pose = centred_pose(board, 90.0)
    image = camera_image(board, pose, camera=camera)
    if cut:
        with pytest.raises(CalibrationError, match='in view'):
            calibration.calibrate_from_image(image, board, pose)
    else:
        assert calibration.calibrate_from_image(image, board, pose).max_error_mm < 1.0


def test_printable_board_has_its_origin_at_the_bottom_left_black_square():
    board = BoardSpec(9, 6, 20.0)
    image, image_to_board = calibration.render_chessboard(board, px_per_mm=2.0)
    assert image.shape == (2 * (2 * 20 + 7 * 20), 2 * (2 * 20 + 10 * 20))
    inner = image[40:-40, 40:-40]
    assert inner[-5, 5] == 0 and inner[5, 5] == 0  # bottom-left and top-left squares black
    assert inner[-5, -5] == 255 and inner[5, -5] == 255  # the right-hand end is white
    # The inner corner one square in from the bottom-left of the squares is board (0, 0).
    corner = [40 + 40, image.shape[0] - 40 - 40]
    assert np.allclose(apply_homography(image_to_board, corner), [[0.0, 0.0]])


def test_manual_pairs_from_yaml(tmp_path):
    robot = np.array([[220.0, -90.0], [280.0, -80.0], [290.0, 95.0], [210.0, 80.0],
                      [250.0, 5.0]])
    pixels = apply_homography(CAMERA.robot_to_pixel_matrix(), robot)
    path = tmp_path / 'pairs.yaml'
    path.write_text(yaml.safe_dump({'pairs': [{'pixel': p.tolist(), 'robot_mm': r.tolist()}
                                              for p, r in zip(pixels, robot)]}))
    result = calibration.calibrate_from_pairs(*calibration.load_point_pairs(path))
    assert result.source == 'manual' and result.rms_error_mm < 1e-4
    for u, v in [(10.0, 10.0), (630.0, 470.0), (320.0, 240.0)]:
        assert np.allclose(result.pixel_to_robot(u, v), CAMERA.pixel_to_robot(u, v), atol=1e-4)
        assert np.allclose(result.robot_to_pixel(*result.pixel_to_robot(u, v)), (u, v))
    path.write_text('pairs:\n  - {pixel: [1, 2]}\n')
    with pytest.raises(CalibrationError, match='robot_mm'):
        calibration.load_point_pairs(path)


@pytest.mark.parametrize('pixels, robots, message', [
    ([[0, 0], [100, 0], [0, 100]], [[0, 0], [50, 0], [0, 50]], 'too few'),
    ([[0, 0], [10, 10], [20, 20], [30, 30], [40, 40]],
     [[0, 0], [5, 5], [10, 10], [15, 15], [20, 20]], 'collinear'),
    # Three of four on one line: infinitely many homographies fit.
    ([[0, 0], [50, 0], [100, 0], [30, 80]], [[0, 0], [25, 0], [50, 0], [15, 40]],
     'do not determine a homography'),
    # All points but one on a line, however many.
    ([[x, 0] for x in range(0, 200, 20)] + [[50, 90]],
     [[x / 2, 0] for x in range(0, 200, 20)] + [[25, 45]], 'do not determine a homography'),
    ([[0, 0], [100, 0], [100, 100], [0, 100]], [[0, 0], [50, 0], [50, 50], [0, math.nan]],
     'NaN'),
    ([[0, 0], [100, 0], [100, 100], [0, 100], [50, 50]],
     [[0, 0], [50, 0], [50, 50], [0, 50], [40, 10]], 'fit is poor'),
    ([[0, 0], [100, 0], [100, 100]], [[0, 0], [50, 0]], 'one robot point per pixel point'),
])
def test_degenerate_point_pairs_are_refused(pixels, robots, message):
    with pytest.raises(CalibrationError, match=message):
        calibration.calibrate_from_pairs(pixels, robots)


def test_yaml_round_trip_and_bad_files(tmp_path):
    pose = centred_pose(SMALL_BOARD, 120.0)
    result = calibration.calibrate_from_image(camera_image(SMALL_BOARD, pose), SMALL_BOARD, pose)
    path = tmp_path / 'sub' / 'calibration.yaml'
    result.save(path)
    text = path.read_text()
    assert 'homography_pixel_to_robot' in text and 'version: 1' in text
    loaded = calibration.Calibration.load(path)
    assert np.allclose(loaded.homography, result.homography, rtol=1e-12)
    assert loaded.board == SMALL_BOARD and loaded.board_pose.yaw_deg == 120.0
    assert loaded.rms_error_mm == pytest.approx(result.rms_error_mm)
    assert loaded.image_size == (640, 480) and loaded.created == result.created
    assert np.allclose(loaded.pixel_points, result.pixel_points)
    assert [p.name for p in path.parent.iterdir()] == ['calibration.yaml']  # no temporary left

    document = yaml.safe_load(text)
    document['version'] = 7
    path.write_text(yaml.safe_dump(document))
    with pytest.raises(CalibrationError, match='version 7.*calibrate again'):
        calibration.Calibration.load(path)
    path.write_text('format: pointing_teach/calibration\nversion: 1\n')
    with pytest.raises(CalibrationError, match='incomplete or malformed'):
        calibration.Calibration.load(path)
    path.write_text('{{{not yaml')
    with pytest.raises(CalibrationError, match='cannot read'):
        calibration.Calibration.load(path)
    with pytest.raises(CalibrationError, match='no calibration file'):
        calibration.Calibration.load(tmp_path / 'missing.yaml')


def test_a_calibration_with_a_lens_undistorts_and_keeps_its_camera(tmp_path):
    lens = dataclasses.replace(CameraCalibration.ideal(640, 480, 520.0),
                               d=(-0.3, 0.1, 0.001, -0.001, 0.0))
    plain = calibration.calibrate_from_pairs(
        [[100, 100], [500, 100], [500, 400], [100, 400], [300, 250]],
        [[300, 100], [300, -100], [150, -100], [150, 100], [225, 0]])
    with_lens = dataclasses.replace(plain, camera=lens)
    corner = np.array([[20.0, 15.0]])
    # The homography is fitted on undistorted pixels, so a distorted corner maps elsewhere.
    assert not np.allclose(with_lens.pixels_to_robot(corner), plain.pixels_to_robot(corner))
    assert np.allclose(with_lens.pixels_to_robot(corner),
                       plain.pixels_to_robot(lens.undistort_pixels(corner)))
    x, y = with_lens.pixel_to_robot(*corner[0])
    assert np.allclose(with_lens.robot_to_pixel(x, y), corner[0], atol=1e-3)

    path = tmp_path / 'calibration.yaml'
    with_lens.save(path)
    loaded = calibration.Calibration.load(path)
    assert loaded.camera == lens
    assert calibration.Calibration.load(_saved(plain, tmp_path / 'plain.yaml')).camera is None
    document = yaml.safe_load(path.read_text())
    document['camera']['distortion_coefficients']['data'] = [0.1]
    path.write_text(yaml.safe_dump(document))
    with pytest.raises(CalibrationError, match='malformed.*distortion_coefficients'):
        calibration.Calibration.load(path)


def _saved(result, path):
    result.save(path)
    return path


def test_default_path_is_under_ros_home(monkeypatch, tmp_path):
    monkeypatch.setenv('ROS_HOME', str(tmp_path))
    assert calibration.default_calibration_path() == (tmp_path / 'pointing_teach'
                                                      / 'calibration.yaml')


def test_font_is_available_for_the_simulated_board():
    # The simulated-board test draws emoji objects too: fail clearly if the font is missing.
    assert assets.load_hand_sprites('test')
