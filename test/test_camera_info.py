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

"""The camera_info_manager YAML without ROS: read, write, check, locate."""

import dataclasses
import pathlib

import numpy as np
import pytest

from pointing_teach import camera_info
from pointing_teach.camera_info import CameraCalibration, CameraInfoError

# As camera_calibration's cameracalibrator writes ost.yaml for a 640x480 webcam.
OST_YAML = '''\
image_width: 640
image_height: 480
camera_name: narrow_stereo
camera_matrix:
  rows: 3
  cols: 3
  data: [612.5, 0, 321.25, 0, 611.75, 238.5, 0, 0, 1]
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data: [-0.31, 0.095, 0.0012, -0.0008, 0]
rectification_matrix:
  rows: 3
  cols: 3
  data: [1, 0, 0, 0, 1, 0, 0, 0, 1]
projection_matrix:
  rows: 3
  cols: 4
  data: [540.25, 0, 322.5, 0, 0, 575.5, 237.75, 0, 0, 0, 1, 0]
'''


def test_a_camera_calibration_file_is_read():
    calibration = camera_info.parse(OST_YAML)
    assert (calibration.width, calibration.height, calibration.camera_name) == (
        640, 480, 'narrow_stereo')
    assert calibration.k == (612.5, 0, 321.25, 0, 611.75, 238.5, 0, 0, 1)
    assert calibration.distortion_model == 'plumb_bob'
    assert calibration.d == (-0.31, 0.095, 0.0012, -0.0008, 0)
    assert calibration.p[5] == 575.5


def test_what_is_written_reads_back_and_keeps_the_layout(tmp_path):
    calibration = camera_info.parse(OST_YAML)
    text = camera_info.dump(calibration)
    assert [line.split(':')[0] for line in text.splitlines() if not line.startswith(' ')] == [
        line.split(':')[0] for line in OST_YAML.splitlines() if not line.startswith(' ')]
    assert '  data: [612.5, 0.0, 321.25,' in text
    camera_info.save(calibration, tmp_path / 'sub' / 'webcam.yaml')
    assert camera_info.load(tmp_path / 'sub' / 'webcam.yaml') == calibration
    assert list((tmp_path / 'sub').iterdir()) == [tmp_path / 'sub' / 'webcam.yaml']


def test_a_name_that_yaml_would_turn_into_a_number_stays_a_name():
    calibration = CameraCalibration.ideal(64, 48, 100.0, camera_name='123')
    assert camera_info.parse(camera_info.dump(calibration)).camera_name == '123'


def test_the_ideal_camera_has_its_principal_point_at_the_centre_of_the_pixels():
    calibration = CameraCalibration.ideal(640, 480, 1120.0)
    assert calibration.k[2] == 319.5 and calibration.k[5] == 239.5
    assert calibration.p[2] == 319.5 and calibration.d == (0.0,) * 5


@pytest.mark.parametrize('change,message', [
    (('image_width: 640', 'image_width: -1'), 'positive integers'),
    (('camera_matrix:\n  rows: 3', 'camera_matrix:\n  rows: 2'), 'camera_matrix must be 3 x 3'),
    (('321.25, 0, 611.75', '321.25, 611.75'), 'holds 8 values'),
    (('cols: 5\n  data: [-0.31, 0.095, 0.0012, -0.0008, 0]', 'cols: 4\n  data: [0, 0, 0, 0]'),
     'plumb_bob needs 5 distortion_coefficients'),
    (('plumb_bob', 'fisheye'), "distortion_model 'fisheye' is not one of"),
    (('[612.5,', '[0,'), 'positive focal lengths'),
    (('[1, 0, 0, 0, 1', '[one, 0, 0, 0, 1'), 'not a number'),
    (('projection_matrix:\n  rows: 3\n  cols: 4\n', 'projection_matrix:\n'),
     r'projection_matrix must be 3 x 4, not None x None'),
    (('  data: [540.25, 0, 322.5, 0, 0, 575.5, 237.75, 0, 0, 0, 1, 0]', '  data: 5'),
     'projection_matrix must be a mapping with rows, cols and a data list'),
    (('image_height: 480\n', ''), 'lacks image_height'),
    (('camera_matrix:\n', 'camera_matrix: [\n'), 'not valid YAML at line'),
])
def test_a_bad_file_is_refused_with_the_reason(change, message):
    old, new = change
    assert old in OST_YAML
    with pytest.raises(CameraInfoError, match=message):
        camera_info.parse(OST_YAML.replace(old, new))


def test_a_file_of_something_else_is_refused(tmp_path):
    path = tmp_path / 'list.yaml'
    path.write_text('- 1\n- 2\n')
    with pytest.raises(CameraInfoError, match='list.yaml: the file holds no calibration'):
        camera_info.load(path)
    with pytest.raises(CameraInfoError, match='cannot read .*missing.yaml'):
        camera_info.load(tmp_path / 'missing.yaml')


def test_urls_resolve_as_camera_info_manager_resolves_them(monkeypatch, tmp_path):
    monkeypatch.setenv('ROS_HOME', str(tmp_path))
    assert camera_info.resolve_url('file://${ROS_HOME}/camera_info/${NAME}.yaml', 'webcam') == (
        tmp_path / 'camera_info' / 'webcam.yaml')
    assert camera_info.resolve_url('/etc/cam.yaml') == pathlib.Path('/etc/cam.yaml')
    assert camera_info.resolve_url('file:///etc/cam.yaml') == pathlib.Path('/etc/cam.yaml')
    with pytest.raises(CameraInfoError, match='only file:// URLs and plain paths'):
        camera_info.resolve_url('package://my_camera/calibration.yaml')


WEBCAM = dataclasses.replace(CameraCalibration.ideal(640, 480, 520.0),
                             d=(-0.32, 0.12, 0.0012, -0.0008, 0.0))


def test_distorting_an_undistorted_pixel_gives_it_back_across_the_whole_image():
    corners_and_inside = np.array([[0.5, 0.5], [639.5, 0.5], [0.5, 479.5], [639.5, 479.5],
                                   [320.0, 240.0], [101.0, 377.0]])
    ideal = WEBCAM.undistort_pixels(corners_and_inside)
    assert np.abs(ideal[0] - corners_and_inside[0]).max() > 30  # the lens bends the corners
    assert np.allclose(WEBCAM.distort_pixels(ideal), corners_and_inside, atol=1e-3)


def test_the_principal_point_is_where_the_lens_bends_nothing():
    # K's principal point is in OpenCV's convention; the cell's pixel centres sit at +0.5.
    centre = np.array([[WEBCAM.k[2] + 0.5, WEBCAM.k[5] + 0.5]])
    assert np.allclose(WEBCAM.undistort_pixels(centre), centre, atol=1e-9)


def test_without_distortion_pixels_pass_unchanged():
    ideal = CameraCalibration.ideal(640, 480, 520.0)
    points = np.array([[3.25, 470.0], [600.0, 2.0]])
    assert not ideal.has_distortion()
    assert np.array_equal(ideal.undistort_pixels(points), points)
    assert np.array_equal(ideal.distort_pixels(points), points)
