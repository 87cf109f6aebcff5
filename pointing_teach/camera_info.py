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

"""Camera intrinsics in the YAML that camera_calibration writes and camera_info_manager reads.

The file (``ost.yaml``, ``~/.ros/camera_info/<camera_name>.yaml``) holds image_width,
image_height, camera_name, and camera_matrix, distortion_coefficients, rectification_matrix and
projection_matrix each as ``{rows, cols, data}``, with distortion_model between them. The values
follow sensor_msgs/CameraInfo: pixel centres at integer coordinates (OpenCV's convention), so
the principal point of an ideal 640x480 camera is (319.5, 239.5).

A location is given as camera_info_manager takes it: ``file:///abs/path.yaml`` or a plain path,
with ``${ROS_HOME}`` and ``${NAME}`` (the camera name) expanded.
"""

import dataclasses
import os
import pathlib
from typing import Any, Dict, Sequence, Tuple

import cv2
import numpy as np
import yaml

from pointing_teach.library import ros_home

# Coefficients per model, as image_geometry's PinholeCameraModel reads them.
DISTORTION_MODELS = {'plumb_bob': 5, 'rational_polynomial': 8, 'equidistant': 4}
# Field name, (rows, cols) of each matrix; distortion_coefficients' cols follow the model.
_MATRICES = (('camera_matrix', (3, 3)), ('rectification_matrix', (3, 3)),
             ('projection_matrix', (3, 4)))


class CameraInfoError(ValueError):
    """A calibration file cannot be read or holds no valid calibration; the message says why."""


@dataclasses.dataclass(frozen=True)
class CameraCalibration:
    """One camera's calibration, the fields of sensor_msgs/CameraInfo that the file holds.

    ``k`` (3x3), ``r`` (3x3) and ``p`` (3x4) are row-major, as CameraInfo's k, r and p.
    """

    width: int
    height: int
    camera_name: str
    k: Tuple[float, ...]
    distortion_model: str
    d: Tuple[float, ...]
    r: Tuple[float, ...]
    p: Tuple[float, ...]

    def __post_init__(self) -> None:
        """Refuse a calibration that CameraInfo cannot carry or a consumer would misread."""
        if not (isinstance(self.width, int) and isinstance(self.height, int)
                and self.width > 0 and self.height > 0):
            raise CameraInfoError('image_width and image_height must be positive integers, '
                                  'not %r x %r' % (self.width, self.height))
        expected = DISTORTION_MODELS.get(self.distortion_model)
        if expected is None:
            raise CameraInfoError('distortion_model %r is not one of %s'
                                  % (self.distortion_model, ', '.join(DISTORTION_MODELS)))
        if len(self.d) != expected:
            raise CameraInfoError('%s needs %d distortion_coefficients, not %d'
                                  % (self.distortion_model, expected, len(self.d)))
        for name, values, length in (('camera_matrix', self.k, 9),
                                     ('rectification_matrix', self.r, 9),
                                     ('projection_matrix', self.p, 12)):
            if len(values) != length:
                raise CameraInfoError('%s needs %d values, not %d' % (name, length, len(values)))
        if not (self.k[0] > 0 and self.k[4] > 0):
            raise CameraInfoError('camera_matrix must have positive focal lengths fx and fy, '
                                  'not %r and %r' % (self.k[0], self.k[4]))

    @classmethod
    def ideal(cls, width: int, height: int, focal_px: float,
              camera_name: str = 'camera') -> 'CameraCalibration':
        """Return a distortion-free pinhole with its principal point at the image centre."""
        cx, cy = (width - 1) / 2, (height - 1) / 2
        return cls(width=width, height=height, camera_name=camera_name,
                   k=(focal_px, 0.0, cx, 0.0, focal_px, cy, 0.0, 0.0, 1.0),
                   distortion_model='plumb_bob', d=(0.0,) * 5,
                   r=(1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0),
                   p=(focal_px, 0.0, cx, 0.0, 0.0, focal_px, cy, 0.0, 0.0, 0.0, 1.0, 0.0))

    def camera_matrix(self) -> np.ndarray:
        """Return K as a 3x3 array."""
        return np.array(self.k, np.float64).reshape(3, 3)

    def has_distortion(self) -> bool:
        """Return whether any distortion coefficient is non-zero."""
        return any(value != 0.0 for value in self.d)

    def undistort_pixels(self, pixels: np.ndarray) -> np.ndarray:
        """Map (N, 2) image pixels to where an ideal pinhole with the same K would see them.

        Both in the cell's convention (pixel centres at +0.5); returns (N, 2). Only plumb_bob
        and rational_polynomial are OpenCV's own models; equidistant goes through cv2.fisheye.
        """
        points = np.asarray(pixels, np.float64).reshape(-1, 1, 2) - 0.5
        k, d = self.camera_matrix(), np.array(self.d, np.float64)
        if not self.has_distortion():
            return points.reshape(-1, 2) + 0.5
        if self.distortion_model == 'equidistant':
            ideal = cv2.fisheye.undistortPoints(points, k, d, P=k)
        else:
            # The default 5 iterations leave ~0.1 px at a wide lens's corners; 30 leave < 1e-3.
            criteria = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 30, 1e-9)
            ideal = cv2.undistortPoints(points, k, d, R=None, P=k, criteria=criteria)
        return ideal.reshape(-1, 2) + 0.5

    def distort_pixels(self, pixels: np.ndarray) -> np.ndarray:
        """Map (N, 2) ideal-pinhole pixels to where the lens puts them; returns (N, 2).

        The inverse of :meth:`undistort_pixels`, in the same convention.
        """
        points = np.asarray(pixels, np.float64).reshape(-1, 2) - 0.5
        if not self.has_distortion():
            return points + 0.5
        k, d = self.camera_matrix(), np.array(self.d, np.float64)
        rays = np.hstack([(points - k[:2, 2]) / np.diag(k)[:2], np.ones((len(points), 1))])
        zero = np.zeros(3)
        if self.distortion_model == 'equidistant':
            image, _ = cv2.fisheye.projectPoints(rays.reshape(-1, 1, 3), zero, zero, k, d)
        else:
            image, _ = cv2.projectPoints(rays, zero, zero, k, d)
        return image.reshape(-1, 2) + 0.5

    def to_dict(self) -> Dict[str, Any]:
        """Return the calibration as camera_calibration writes it, keys in its order."""
        def matrix(values: Sequence[float], rows: int, cols: int) -> Dict[str, Any]:
            return {'rows': rows, 'cols': cols, 'data': [float(v) for v in values]}

        return {'image_width': self.width, 'image_height': self.height,
                'camera_name': self.camera_name, 'camera_matrix': matrix(self.k, 3, 3),
                'distortion_model': self.distortion_model,
                'distortion_coefficients': matrix(self.d, 1, len(self.d)),
                'rectification_matrix': matrix(self.r, 3, 3),
                'projection_matrix': matrix(self.p, 3, 4)}

    @classmethod
    def from_dict(cls, document: Any) -> 'CameraCalibration':
        """Return the calibration a parsed file holds; CameraInfoError names what is wrong."""
        if not isinstance(document, dict):
            raise CameraInfoError('the file holds no calibration mapping (image_width, '
                                  'camera_matrix, ...)')
        missing = [key for key in ('image_width', 'image_height', 'camera_matrix',
                                   'distortion_coefficients', 'rectification_matrix',
                                   'projection_matrix') if key not in document]
        if missing:
            raise CameraInfoError('the calibration lacks %s' % ', '.join(missing))
        values = {name: _matrix(document[name], name, shape) for name, shape in _MATRICES}
        coefficients = document['distortion_coefficients']
        d = _matrix(coefficients, 'distortion_coefficients',
                    (1, coefficients.get('cols') if isinstance(coefficients, dict) else None))
        return cls(width=document['image_width'], height=document['image_height'],
                   camera_name=str(document.get('camera_name', '')),
                   k=values['camera_matrix'],
                   distortion_model=str(document.get('distortion_model', 'plumb_bob')),
                   d=d, r=values['rectification_matrix'], p=values['projection_matrix'])


def _matrix(field: Any, name: str, shape: Tuple[int, Any]) -> Tuple[float, ...]:
    """Return the data of one ``{rows, cols, data}`` field, checked against ``shape``."""
    if not isinstance(field, dict) or not isinstance(field.get('data'), list):
        raise CameraInfoError('%s must be a mapping with rows, cols and a data list' % name)
    rows, cols = field.get('rows'), field.get('cols')
    if (rows, cols) != shape or not isinstance(cols, int):
        raise CameraInfoError('%s must be %s x %s, not %r x %r'
                              % (name, shape[0], shape[1], rows, cols))
    data = field['data']
    if len(data) != rows * cols:
        raise CameraInfoError('%s is %d x %d but holds %d values'
                              % (name, rows, cols, len(data)))
    if not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in data):
        raise CameraInfoError('%s holds a value that is not a number' % name)
    return tuple(float(v) for v in data)


def parse(text: str) -> CameraCalibration:
    """Return the calibration in a YAML document; CameraInfoError names what is wrong."""
    try:
        document = yaml.safe_load(text)
    except yaml.YAMLError as error:
        mark = getattr(error, 'problem_mark', None)
        where = ' at line %d' % (mark.line + 1) if mark is not None else ''
        raise CameraInfoError('not valid YAML%s' % where) from None
    return CameraCalibration.from_dict(document)


def dump(calibration: CameraCalibration) -> str:
    """Return the calibration as a YAML document in camera_calibration's layout."""
    lines = []
    for key, value in calibration.to_dict().items():
        if isinstance(value, dict):
            lines.append('%s:' % key)
            lines += ['  rows: %d' % value['rows'], '  cols: %d' % value['cols'],
                      '  data: [%s]' % ', '.join(repr(v) for v in value['data'])]
        else:
            # A name such as "yes" or "123" is quoted so that it reads back as a string.
            lines.append('%s: %s' % (key, yaml.safe_dump(value, default_flow_style=True)
                                     .removesuffix('\n...\n').strip()))
    return '\n'.join(lines) + '\n'


def resolve_url(url: str, camera_name: str = 'camera') -> pathlib.Path:
    """Return the file a camera_info_url names: ``file://`` or a plain path, variables expanded.

    Raises CameraInfoError for another scheme (``package://``, ``http://``), which this node
    does not read.
    """
    expanded = url.replace('${ROS_HOME}', str(ros_home())).replace('${NAME}', camera_name)
    if expanded.startswith('file://'):
        return pathlib.Path(expanded[len('file://'):])
    if '://' in expanded:
        raise CameraInfoError('camera_info_url %r: only file:// URLs and plain paths are '
                              'read' % url)
    return pathlib.Path(os.path.expanduser(expanded))


def load(path: os.PathLike) -> CameraCalibration:
    """Return the calibration in the file at ``path``; CameraInfoError says what is wrong."""
    try:
        text = pathlib.Path(path).read_text(encoding='utf-8')
    except (OSError, UnicodeDecodeError) as error:
        raise CameraInfoError('cannot read %s: %s' % (path, getattr(error, 'strerror', None)
                                                      or error)) from None
    try:
        return parse(text)
    except CameraInfoError as error:
        raise CameraInfoError('%s: %s' % (path, error)) from None


def save(calibration: CameraCalibration, path: os.PathLike) -> None:
    """Write the calibration to ``path`` atomically, creating its folder."""
    path = pathlib.Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    partial = path.with_name(path.name + '.partial')
    partial.write_text(dump(calibration), encoding='utf-8')
    os.replace(partial, path)
