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

"""The table view: pixels map both ways within 0.5 px, and a warped scene lands where expected."""

import cv2
import numpy as np
import pytest

from pointing_teach.benchmarks.track import camera_calibration, WIDE_LENS
from pointing_teach.sim.camera import VirtualCamera
from pointing_teach.table_view import RawView, TableView, view_scale

CAMERAS = {
    'six degrees, no distortion': (VirtualCamera(), None),
    'thirty degrees, wide lens': (VirtualCamera(px_per_mm=1.5, distance_mm=520.0,
                                                tilt_deg=30.0), WIDE_LENS),
}
DISC_MM = ((262.0, 31.0), (205.0, -60.0), (300.0, 75.0))
DISC_RADIUS_MM = 6.0


def render_discs(calibration, size, fine=2):
    """Render the camera's image of a grey table with white discs at DISC_MM, supersampled."""
    width, height = size
    grid = np.stack(np.meshgrid((np.arange(width * fine) + 0.5) / fine,
                                (np.arange(height * fine) + 0.5) / fine), -1)
    table = calibration.pixels_to_robot(grid.reshape(-1, 2))
    inside = np.zeros(len(table), bool)
    for centre in DISC_MM:
        inside |= np.hypot(*(table - centre).T) <= DISC_RADIUS_MM
    image = np.where(inside, 250.0, 60.0).reshape(height * fine, width * fine)
    image = cv2.resize(image, size, interpolation=cv2.INTER_AREA)
    return np.repeat(image[:, :, None], 3, axis=2).astype(np.uint8)


def centroid(grey, around, radius):
    """Return the brightness-weighted centroid (cell pixels) of the bright disc near ``around``."""
    x0, y0 = (int(max(0, round(value - radius))) for value in around)
    patch = grey[y0:y0 + 2 * int(radius), x0:x0 + 2 * int(radius)].astype(np.float64) - 60.0
    patch = np.clip(patch, 0, None)
    ys, xs = np.mgrid[0:patch.shape[0], 0:patch.shape[1]]
    return (x0 + (xs * patch).sum() / patch.sum() + 0.5,
            y0 + (ys * patch).sum() / patch.sum() + 0.5)


@pytest.mark.parametrize('name', sorted(CAMERAS))
def test_pixels_round_trip_within_half_a_pixel(name):
    camera, lens = CAMERAS[name]
    calibration = camera_calibration(camera, lens)
    view = TableView.build(calibration, camera.size, 1.6)
    rng = np.random.default_rng(3)
    image = rng.uniform((0, 0), camera.size, (2000, 2))
    assert np.abs(view.view_to_image(view.image_to_view(image)) - image).max() < 0.5
    in_view = rng.uniform((0, 0), view.size, (2000, 2))
    seen = view.view_to_image(in_view)
    inside = np.all((seen >= 0) & (seen <= camera.size), axis=1)
    assert inside.mean() > 0.7  # the view is the image's footprint, not far more
    assert np.abs(view.image_to_view(seen[inside]) - in_view[inside]).max() < 0.5


@pytest.mark.parametrize('name', sorted(CAMERAS))
def test_a_warped_scene_shows_each_disc_where_its_robot_point_maps(name):
    camera, lens = CAMERAS[name]
    calibration = camera_calibration(camera, lens)
    scale = view_scale((22, 30), 16.25)
    assert scale == pytest.approx(1.6)
    view = TableView.build(calibration, camera.size, scale)
    warped = view.warp(render_discs(calibration, camera.size))
    assert warped.shape == (view.size[1], view.size[0], 3)
    radius = DISC_RADIUS_MM * scale
    for centre_mm in DISC_MM:
        expected = view.robot_to_view([centre_mm])[0]
        found = centroid(warped[:, :, 0], expected, 2 * radius)
        assert np.hypot(*(np.array(found) - expected)) < 0.5, (centre_mm, found, expected)
        # Seen straight down: round, at the view's scale, whatever the camera's tilt.
        bright = (warped[:, :, 0] > 155)[int(expected[1] - 2 * radius):
                                         int(expected[1] + 2 * radius),
                                         int(expected[0] - 2 * radius):
                                         int(expected[0] + 2 * radius)]
        assert bright.sum() == pytest.approx(np.pi * radius ** 2, rel=0.1)


def test_the_view_has_robot_x_up_and_robot_y_left():
    camera, _ = CAMERAS['six degrees, no distortion']
    view = TableView.build(camera_calibration(camera, None), camera.size, 1.6)
    (u0, v0), (u1, v1), (u2, v2) = view.robot_to_view([(250, 0), (260, 0), (250, 10)])
    assert (u1, v1) == pytest.approx((u0, v0 - 16.0))
    assert (u2, v2) == pytest.approx((u0 - 16.0, v0))


def test_a_view_larger_than_max_side_is_cut_around_the_image_centre():
    camera, lens = CAMERAS['thirty degrees, wide lens']
    calibration = camera_calibration(camera, lens)
    view = TableView.build(calibration, camera.size, 4.0, max_side_px=300)
    assert view.size == (300, 300)
    centre = view.image_to_view([(camera.size[0] / 2, camera.size[1] / 2)])[0]
    assert centre == pytest.approx((150, 150), abs=1.0)


def test_a_box_keeps_the_view_to_that_part_of_the_table():
    camera, lens = CAMERAS['thirty degrees, wide lens']
    calibration = camera_calibration(camera, lens)
    whole = TableView.build(calibration, camera.size, 0.8)
    view = TableView.build(calibration, camera.size, 0.8, box_mm=(150.0, 350.0, -120.0, 80.0))
    assert view.size == (160, 160) and view.origin_mm == pytest.approx((350.0, 80.0))
    assert whole.size[0] > 300 and whole.size[1] > 160
    # The same table point, the same camera pixel, whichever view shows it.
    point = [(262.0, 31.0)]
    assert view.view_to_image(view.robot_to_view(point)) == pytest.approx(
        whole.view_to_image(whole.robot_to_view(point)))
    with pytest.raises(ValueError, match='sees none of the table box'):
        TableView.build(calibration, camera.size, 0.8, box_mm=(2000.0, 2100.0, 0.0, 10.0))


def test_a_camera_much_finer_than_the_view_is_halved_before_the_remap():
    camera = VirtualCamera(px_per_mm=7.0, distance_mm=700.0, size=(1280, 960))
    calibration = camera_calibration(camera, None)
    view = TableView.build(calibration, camera.size, 1.6)
    assert view.levels == 2  # 4.4 camera pixels per view pixel: halved twice
    warped = view.warp(render_discs(calibration, camera.size, fine=2))
    for centre_mm in DISC_MM:
        expected = view.robot_to_view([centre_mm])[0]
        if np.all((expected > 20) & (expected < np.array(view.size) - 20)):
            found = centroid(warped[:, :, 0], expected, 2 * DISC_RADIUS_MM * 1.6)
            assert np.hypot(*(np.array(found) - expected)) < 0.5


def test_a_region_is_the_same_pixels_as_the_whole_view_and_frames_must_fit():
    camera, lens = CAMERAS['thirty degrees, wide lens']
    calibration = camera_calibration(camera, lens)
    view = TableView.build(calibration, camera.size, 1.6)
    frame = np.random.default_rng(1).integers(0, 256, (480, 640, 3), np.uint8)
    whole = view.warp(frame)
    assert np.array_equal(view.warp(frame, (100, 50, 258, 208)), whole[50:208, 100:258])
    with pytest.raises(ValueError, match='made for 640x480 frames, not 320x240'):
        view.warp(frame[:240, :320])


def test_the_raw_view_is_the_frame_itself():
    raw = RawView((640, 480))
    frame = np.zeros((480, 640, 3), np.uint8)
    assert raw.warp(frame) is frame and raw.size == (640, 480)
    assert raw.warp(frame, (10, 20, 30, 60)).shape == (40, 20, 3)
    assert raw.view_to_image([(3.5, 4.5)]).tolist() == [[3.5, 4.5]]
    assert raw.image_to_view([(3.5, 4.5)]).tolist() == [[3.5, 4.5]]
