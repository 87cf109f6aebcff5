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

"""What a webcam does to the ideal image: its lens, the room's light, its sensor and its codec.

ROS-free. The simulated world draws an ideal pinhole image on a canvas a little larger than the
camera's frame (a barrel lens sees beyond the pinhole's frame at its corners); :class:`Lens`
turns that into the frame the lens forms, with one ``cv2.remap`` whose maps come from
:meth:`CameraCalibration.undistort_pixels` of the frame's pixel grid, computed once.
:class:`Light` is one scene's exposure and white balance; :func:`expose` applies it with the
lens's vignetting (:func:`gain_map`), sensor noise (:class:`NoiseBank`) and an optional JPEG
round trip (a UVC camera's MJPEG stream).
Pixels follow the cell's convention: pixel centres at +0.5.
"""

import dataclasses
import math
from typing import Tuple

import cv2
import numpy as np

from pointing_teach.camera_info import CameraCalibration

# Canvas pixels kept beyond the farthest ray the lens sees, so that bilinear sampling never
# reaches the canvas edge.
_CANVAS_SLACK_PX = 2


class Lens:
    """The remap from the ideal pinhole canvas to the frame the lens forms.

    ``pad`` is (left/right, top/bottom) canvas pixels around the pinhole frame: canvas pixel
    (u + pad_x, v + pad_y) is ideal pinhole pixel (u, v).
    """

    def __init__(self, calibration: CameraCalibration) -> None:
        """Compute the maps for ``calibration``'s frame size and distortion."""
        self.calibration = calibration
        width, height = calibration.width, calibration.height
        columns, rows = np.meshgrid(np.arange(width) + 0.5, np.arange(height) + 0.5)
        grid = np.stack([columns.ravel(), rows.ravel()], axis=1)
        ideal = calibration.undistort_pixels(grid)
        overshoot_x = max(0.0, -ideal[:, 0].min(), ideal[:, 0].max() - width)
        overshoot_y = max(0.0, -ideal[:, 1].min(), ideal[:, 1].max() - height)
        self.pad: Tuple[int, int] = (int(math.ceil(overshoot_x)) + _CANVAS_SLACK_PX,
                                     int(math.ceil(overshoot_y)) + _CANVAS_SLACK_PX)
        self.canvas_size: Tuple[int, int] = (width + 2 * self.pad[0], height + 2 * self.pad[1])
        # cv2.remap reads source pixel centres at integers, the cell's sit at +0.5. Float maps:
        # fixed-point ones (cv2.convertMaps) save 1.5 ms a frame, but their 1/32 px steps
        # doubled benchmark intrinsics' table error (0.18 to 0.35 mm RMS).
        source = ideal + np.array(self.pad) - 0.5
        self._map_x = source[:, 0].reshape(height, width).astype(np.float32)
        self._map_y = source[:, 1].reshape(height, width).astype(np.float32)

    def form(self, canvas: np.ndarray) -> np.ndarray:
        """Return the frame the lens forms of an ideal ``canvas`` (canvas_size, any channels)."""
        return cv2.remap(canvas, self._map_x, self._map_y, cv2.INTER_LINEAR,
                         borderMode=cv2.BORDER_REPLICATE)

    def to_image(self, ideal: np.ndarray) -> np.ndarray:
        """Map (N, 2) ideal pinhole pixels to (N, 2) frame pixels: where the lens puts them."""
        return self.calibration.distort_pixels(ideal)


@dataclasses.dataclass(frozen=True)
class Light:
    """One scene's light as the camera's automatic exposure leaves it.

    ``exposure``: a factor on every channel; ``white_balance``: factors on R, G, B.
    """

    exposure: float = 1.0
    white_balance: Tuple[float, float, float] = (1.0, 1.0, 1.0)

    @classmethod
    def draw(cls, rng: np.random.Generator, exposure_drift: float,
             white_balance_drift: float) -> 'Light':
        """Return a light drawn uniformly within +-``exposure_drift`` and +-``..._drift``."""
        exposure = 1.0 + float(rng.uniform(-exposure_drift, exposure_drift))
        balance = 1.0 + rng.uniform(-white_balance_drift, white_balance_drift, 3)
        return cls(exposure, tuple(float(value) for value in balance))


@dataclasses.dataclass(frozen=True)
class Sensor:
    """The camera's sensor and codec.

    ``vignetting``: the light lost at the frame's corners (0 none, 0.4 a typical webcam), falling
    off as the square of the distance from the centre; ``noise_sigma``: read noise in grey
    levels; ``shot_noise``: the noise's growth with brightness (sigma += shot_noise * sqrt(level));
    ``jpeg_quality``: 1-100 round-trips each frame through JPEG as an MJPEG stream does, 0 off.
    """

    vignetting: float = 0.0
    noise_sigma: float = 2.0
    shot_noise: float = 0.0
    jpeg_quality: int = 0

    def __post_init__(self) -> None:
        """Refuse values no camera has."""
        if not 0.0 <= self.vignetting < 1.0:
            raise ValueError('vignetting must be in [0, 1), not %r' % self.vignetting)
        if self.noise_sigma < 0 or self.shot_noise < 0:
            raise ValueError('noise_sigma and shot_noise must not be negative')
        if not 0 <= self.jpeg_quality <= 100:
            raise ValueError('jpeg_quality must be 0 (off) or 1-100, not %r' % self.jpeg_quality)

    def falloff(self, size: Tuple[int, int]) -> np.ndarray:
        """Return the (H, W, 1) vignetting factor of a frame of ``size`` (width, height)."""
        width, height = size
        columns, rows = np.meshgrid((np.arange(width) + 0.5) / width - 0.5,
                                    (np.arange(height) + 0.5) / height - 0.5)
        radius2 = (columns ** 2 + rows ** 2) / 0.5  # 1 at the corners
        return (1.0 - self.vignetting * radius2)[:, :, None].astype(np.float32)


class NoiseBank:
    """Unit Gaussian noise fields for frames: a few drawn once, each frame a random shift of one.

    Drawing 640x480x3 normal numbers costs a 30 fps camera more than the rest of a frame; a
    random shift of one of ``fields`` stored fields is noise no detector can tell from fresh.
    """

    def __init__(self, rng: np.random.Generator, shape: Tuple[int, int, int],
                 fields: int = 4) -> None:
        """Draw ``fields`` fields of ``shape`` (H, W, C) from ``rng``."""
        self._fields = rng.standard_normal((fields,) + tuple(shape), np.float32)

    def draw(self, rng: np.random.Generator) -> np.ndarray:
        """Return one field, shifted by a random offset drawn from ``rng``."""
        index = int(rng.integers(len(self._fields)))
        height, width = self._fields.shape[1:3]
        shift = (int(rng.integers(height)), int(rng.integers(width)))
        return np.roll(self._fields[index], shift, axis=(0, 1))


def gain_map(light: Light, falloff: np.ndarray) -> np.ndarray:
    """Return the (H, W, 3) factor on each pixel: the light's exposure and balance, vignetted."""
    return falloff * (light.exposure * np.asarray(light.white_balance, np.float32))[None, None, :]


def expose(frame: np.ndarray, gain: np.ndarray, sensor: Sensor, noise: np.ndarray) -> np.ndarray:
    """Return the (H, W, 3) uint8 RGB frame the sensor records of ``frame``.

    ``gain`` is :func:`gain_map`'s, ``noise`` a unit Gaussian field of the frame's shape.
    """
    level = frame.astype(np.float32) * gain
    sigma = sensor.noise_sigma + sensor.shot_noise * np.sqrt(np.maximum(level, 0))
    image = np.clip(level + noise * sigma + 0.5, 0, 255).astype(np.uint8)
    if sensor.jpeg_quality:
        ok, encoded = cv2.imencode('.jpg', image, [cv2.IMWRITE_JPEG_QUALITY, sensor.jpeg_quality])
        image = cv2.imdecode(encoded, cv2.IMREAD_UNCHANGED) if ok else image
    return image
