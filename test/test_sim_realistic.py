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

"""The realistic world: the lens, objects of a size in mm at any yaw, the light, board views."""

import dataclasses
import math

import numpy as np
import pytest

from pointing_teach.robot.calibration import apply_homography
from pointing_teach.sim.camera import Mount, VirtualCamera
from pointing_teach.sim.optics import expose, gain_map, Lens, Light, NoiseBank, Sensor
from pointing_teach.sim.world import Realism, SimWorld, TableLayout
from pointing_teach.vision import assets

CAMERA = VirtualCamera.mounted(Mount())
# No drift, vignetting or noise: what is left to see is the geometry.
STILL = Realism(exposure_drift=0.0, white_balance_drift=0.0, vignetting=0.0, shot_noise=0.0)


@pytest.fixture(scope='module')
def sprites():
    return assets.load_object_sprites('test'), assets.load_hand_sprites('test')


def realistic(sprites, realism=Realism(), **kwargs) -> SimWorld:
    return SimWorld(*sprites, camera=CAMERA, realism=realism, **kwargs)


def test_the_mounted_camera_is_tilted_and_its_camera_info_has_the_lens():
    calibration = CAMERA.calibration()
    assert calibration.d == Mount().distortion and calibration.has_distortion()
    assert CAMERA.tilt_deg == 30.0
    # 350 mm above the table where the axis meets it: the camera sits 350 mm over the table.
    rotation, translation = CAMERA.robot_to_camera()
    assert (-rotation.T @ translation)[2] - CAMERA.table_z_mm == pytest.approx(350.0)
    # A 30 degree tilt: the table near the camera is drawn at almost twice the far side's scale.
    assert CAMERA.scale_at(380.0, 0.0) / CAMERA.scale_at(60.0, 0.0) > 1.7
    with pytest.raises(ValueError, match='cannot see the table'):
        Mount(tilt_deg=75.0)


def test_the_lens_puts_an_ideal_pixel_where_distort_pixels_says():
    lens = Lens(CAMERA.calibration())
    width, height = lens.canvas_size
    rows, columns = np.mgrid[0:height, 0:width] + 0.5
    for ideal in [(40.0, 30.0), (600.0, 70.0), (320.0, 240.0), (90.0, 450.0), (610.0, 455.0)]:
        u, v = np.array(ideal) + lens.pad
        blob = np.exp(-((columns - u) ** 2 + (rows - v) ** 2) / (2 * 1.5 ** 2))
        frame = lens.form(blob.astype(np.float32))
        frame_rows, frame_columns = np.mgrid[0:frame.shape[0], 0:frame.shape[1]] + 0.5
        weight = frame * (frame > 0.02)
        centroid = np.array([(weight * frame_columns).sum(), (weight * frame_rows).sum()]) \
            / weight.sum()
        expected = CAMERA.calibration().distort_pixels([ideal])[0]
        assert np.linalg.norm(centroid - expected) < 0.1, (ideal, centroid, expected)
        assert np.allclose(lens.to_image([ideal])[0], expected)
    # The canvas covers every ray the frame sees (barrel: beyond the pinhole's corners).
    assert lens.pad[0] > 20 and lens.pad[1] > 20


def test_objects_have_a_size_in_mm_a_yaw_and_the_camera_sets_their_pixels(sprites):
    world = realistic(sprites, STILL, seed=3, noise_sigma=0.0, layout=TableLayout(n_objects=1))
    empty_table = SimWorld(*sprites, camera=CAMERA, realism=STILL, seed=3, noise_sigma=0.0,
                           layout=TableLayout(n_objects=1))
    yaws = []
    for _ in range(6):
        (obj,) = world.objects()
        yaws.append(obj.yaw_deg)
        assert 25.0 <= obj.size_mm <= 40.0 and 0.0 <= obj.yaw_deg < 360.0
        u, v = world.true_pixel(obj.name)
        assert np.allclose((u, v), CAMERA.robots_to_image(np.array([obj.xy_mm]))[0])
        # What the object changes in the frame lies within its size, at the camera's scale.
        empty_table._objects = []
        changed = np.abs(world.render().astype(int) - empty_table.render()).max(axis=2) > 30
        rows, columns = np.nonzero(changed)
        reach = np.hypot(columns + 0.5 - u, rows + 0.5 - v).max()
        half_size_px = obj.size_mm * CAMERA.scale_at(*obj.xy_mm) / 2
        assert 0.6 * half_size_px < reach < 1.6 * half_size_px, (reach, half_size_px)
        world.shuffle()
    assert len(set(np.round(yaws))) == len(yaws) and np.ptp(yaws) > 90.0


def test_the_light_drifts_between_scenes_within_its_bounds(sprites):
    world = realistic(sprites, seed=2)
    lights, means = [], []
    for _ in range(8):
        lights.append(world.light)
        means.append(world.render().reshape(-1, 3).mean(axis=0))
        world.shuffle()
    exposures = np.array([light.exposure for light in lights])
    balances = np.array([light.white_balance for light in lights])
    assert np.all(np.abs(exposures - 1) <= 0.3) and np.ptp(exposures) > 0.15
    assert np.all(np.abs(balances - 1) <= 0.1) and np.ptp(balances) > 0.05
    # The frame's brightness follows the exposure (the table fills most of it).
    brightness = np.array(means).mean(axis=1)
    assert np.corrcoef(brightness, exposures)[0, 1] > 0.9
    assert world.truth()['light'] == dataclasses.asdict(world.light)
    assert world.truth()['world'] == 'realistic'
    # The light stays for the scene: pointing at an object is not a new scene.
    light = world.light
    world.point_at()
    assert world.light == light


def test_vignetting_darkens_the_corners_and_noise_grows_with_light():
    sensor = Sensor(vignetting=0.35)
    falloff = sensor.falloff((640, 480))
    assert falloff[240, 320, 0] == pytest.approx(1.0, abs=1e-3)
    assert falloff[0, 0, 0] == pytest.approx(0.65, abs=0.01)
    flat = np.full((480, 640, 3), 200, np.uint8)
    rng = np.random.default_rng(0)
    bank = NoiseBank(rng, flat.shape)
    unlit = gain_map(Light(), np.ones((480, 640, 1), np.float32))
    image = expose(flat, unlit, Sensor(noise_sigma=1.0, shot_noise=0.5), bank.draw(rng))
    assert image.astype(float).std() == pytest.approx(1.0 + 0.5 * math.sqrt(200), rel=0.1)
    # Each frame's noise is another: a shifted field, not the last frame's.
    assert np.abs(bank.draw(rng) - bank.draw(rng)).mean() > 1.0
    vignetted = expose(flat, gain_map(Light(exposure=0.5), falloff), Sensor(noise_sigma=0.0),
                       np.zeros(flat.shape, np.float32))
    assert vignetted[240, 320, 0] == 100 and vignetted[0, 0, 0] == 65
    compressed = expose(flat, unlit, Sensor(jpeg_quality=30), bank.draw(rng))
    assert compressed.shape == flat.shape and compressed.dtype == np.uint8


def test_the_hand_points_at_the_target_through_the_lens(sprites):
    world = realistic(sprites, seed=4)
    for _ in range(4):
        name = world.point_at()
        hand = world.hand
        target = np.array(world.true_pixel(name))
        tip = np.array(hand.fingertip_px)
        # The hand is scaled to the objects: farther from the target than in the ideal world.
        assert 24.0 * world._hand_scale - 3 < np.linalg.norm(target - tip) \
            < 64.0 * world._hand_scale + 3
        ray = (target - tip) / np.linalg.norm(target - tip)
        assert math.degrees(math.atan2(ray[1], ray[0])) == pytest.approx(
            (hand.pointing_deg + 180) % 360 - 180, abs=4.0)
        x0, y0, x1, y1 = hand.box_px
        assert 0 <= x0 < x1 <= 640 and 0 <= y0 < y1 <= 480
        world.shuffle()


def test_the_hand_keeps_its_size_in_mm_beside_the_objects_near_and_far(sprites):
    # A hand is as large on the table beside an object as in the training scenes, wherever the
    # object lies, though the camera's scale grows 1.6 times from the far objects to the near:
    # its fingertip lies as far from the target in mm on both sides (a hand of a fixed size in
    # pixels lay 1.3 times as far on the far side).
    world = realistic(sprites, seed=7, layout=TableLayout(x_range_mm=(120.0, 380.0)))
    lens = CAMERA.calibration()
    far, near = [], []
    for _ in range(60):
        name = world.point_at()
        tip_mm = apply_homography(CAMERA.pixel_to_robot_matrix(),
                                  lens.undistort_pixels([world.hand.fingertip_px]))[0]
        target_mm = np.array(world.position_mm(name))
        (far if target_mm[0] < 250 else near).append(np.linalg.norm(tip_mm - target_mm))
        world.shuffle()
    assert len(far) > 20 and len(near) > 20
    assert np.mean(far) / np.mean(near) == pytest.approx(1.0, abs=0.1)
    # On average 44 px (of 24-64) at the training scale, where objects of 32.5 mm are 26 px.
    assert np.mean(far + near) == pytest.approx(44 * 32.5 / 26, rel=0.2)


def test_move_board_holds_the_whole_board_in_view_flat_and_tilted(sprites):
    world = realistic(sprites, seed=1)
    index, first = world.move_board()
    assert index == 0 and world.board_shown
    placements = world.board_placements
    assert len(placements) == 15
    tilts = [p.tilt_deg for p in placements]
    assert sum(t == 0.0 for t in tilts) >= 7 and max(tilts) > 25.0
    corners = world.board.corner_points_mm()
    centres = []
    for placement in placements:
        seen = CAMERA.calibration().distort_pixels(
            apply_homography(placement.board_to_pixel(CAMERA), corners))
        assert seen.min() > 0 and seen[:, 0].max() < 640 and seen[:, 1].max() < 480
        centres.append(seen.mean(axis=0))
        # The board rests on the table or above it, never through it.
        rotation, origin = np.array(placement.rotation), np.array(placement.origin_mm)
        lowest = (np.column_stack([corners, np.zeros(len(corners))]) @ rotation.T + origin)[:, 2]
        assert lowest.min() >= CAMERA.table_z_mm
    centres = np.array(centres)
    assert np.ptp(centres[:, 0]) > 150 and np.ptp(centres[:, 1]) > 100
    truth = world.truth()['board_placement']
    assert truth['index'] == 0 and truth['tilt_deg'] == first.tilt_deg
    for expected in range(1, 16):
        assert world.move_board()[0] == expected % 15
    world.show_board(True)  # back at the calibration pose
    assert world.truth()['board_placement'] is None


def test_the_realistic_world_is_deterministic_by_seed(sprites):
    def run(seed):
        world = realistic(sprites, seed=seed)
        world.point_at()
        frame = world.render()
        world.shuffle()
        return frame, world.truth()

    first, truth = run(8)
    again, truth_again = run(8)
    other, _ = run(9)
    assert np.array_equal(first, again) and truth == truth_again
    assert not np.array_equal(first, other)
    assert first.shape == (480, 640, 3) and first.dtype == np.uint8
