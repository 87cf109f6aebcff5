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

"""A top-down view of the table at the model's trained scale, made from the calibration (ROS-free).

The network only finds objects that appear at the size it was trained at (22-30 px). A camera
clamped at an angle, with a wide lens, at whatever height, shows them at other sizes and
perspective-skewed; so the localizer and the finder look at the table through this view instead:
the part of the table plane the camera sees, resampled at ``px_per_mm`` (the trained size over the
typical object size in mm), undistorted, seen straight down. Image up is robot +x, image right is
robot -y, as the simulated camera shows the table (:mod:`pointing_teach.sim.camera`).

One ``cv2.remap`` per frame: the map from each view pixel to the camera pixel it shows (lens
distortion and homography in one) is computed once. Pixels follow the cell's convention on both
sides: continuous, the centre of pixel (column c, row r) at (c + 0.5, r + 0.5).
"""

import dataclasses
import math
from typing import Optional, Sequence, Tuple, Union

import cv2
import numpy as np

from pointing_teach.robot.calibration import Calibration

DEFAULT_MAX_SIDE_PX = 1024
# Points sampled along each image edge to trace the footprint (a distorted edge is curved).
_EDGE_SAMPLES = 64
# A view point whose ideal-pinhole pixel lies this far outside the image (as a fraction of its
# size) is not seen: a polynomial lens model folds points far outside back into the image.
_OUTSIDE_MARGIN = 0.1

Region = Tuple[int, int, int, int]  # x0, y0, x1, y1 view pixels, x1 and y1 exclusive
TableBox = Tuple[float, float, float, float]  # x_min, x_max, y_min, y_max robot mm


def view_scale(object_size_px: Sequence[float], object_size_mm: float) -> float:
    """Return the view's px/mm: the middle of the trained object sizes over the typical size."""
    if not object_size_mm > 0:
        raise ValueError('object_size_mm must be positive, not %r' % object_size_mm)
    return (float(object_size_px[0]) + float(object_size_px[-1])) / 2.0 / float(object_size_mm)


@dataclasses.dataclass(frozen=True, eq=False)
class TableView:
    """A calibrated camera's table plane, resampled top-down; build it with :meth:`build`.

    ``origin_mm`` is the robot (x, y) at the view's top-left corner; view pixel (u, v) shows
    robot (x0 - v / s, y0 - u / s) with s = ``px_per_mm``. ``levels`` is how many times each
    frame is halved (``cv2.pyrDown``) before the remap, so that a view coarser than the camera
    averages its pixels instead of skipping them.
    """

    calibration: Calibration
    image_size: Tuple[int, int]
    px_per_mm: float
    origin_mm: Tuple[float, float]
    size: Tuple[int, int]
    levels: int
    map_x: np.ndarray
    map_y: np.ndarray

    @classmethod
    def build(cls, calibration: Calibration, image_size: Tuple[int, int], px_per_mm: float,
              max_side_px: int = DEFAULT_MAX_SIDE_PX,
              box_mm: Optional[TableBox] = None) -> 'TableView':
        """Return the view of what a camera of ``image_size`` (w, h) sees of the table.

        The view is the bounding box of the image's footprint on the table, within ``box_mm``
        (robot x_min, x_max, y_min, y_max) when given, cut to ``max_side_px`` per side around
        the table point at the image centre. Raises ValueError when the image centre does not
        see the table (the calibration is not of this camera) or the box misses the footprint.
        """
        if not px_per_mm > 0 or max_side_px < 1:
            raise ValueError('the view needs a positive scale and size, not %r px/mm, %r px'
                             % (px_per_mm, max_side_px))
        width, height = image_size
        side = _table_side(calibration, width, height)
        footprint = _footprint_mm(calibration, width, height, side)
        centre = calibration.pixels_to_robot(np.array([[width / 2, height / 2]]))[0]
        low, high = footprint.min(axis=0), footprint.max(axis=0)
        if box_mm is not None:
            x_min, x_max, y_min, y_max = box_mm
            low, high = np.maximum(low, [x_min, y_min]), np.minimum(high, [x_max, y_max])
            if np.any(low >= high):
                raise ValueError('the camera sees none of the table box x %g to %g, y %g to %g '
                                 'mm' % tuple(box_mm))
            centre = np.clip(centre, low, high)
        # View rows run along -x, columns along -y.
        rows, x_start = _clip(low[0], high[0], centre[0], px_per_mm, max_side_px)
        columns, y_start = _clip(low[1], high[1], centre[1], px_per_mm, max_side_px)
        view = cls(calibration, (int(width), int(height)), float(px_per_mm), (x_start, y_start),
                   (columns, rows), 0, np.empty(0), np.empty(0))
        grid = np.stack(np.meshgrid(np.arange(columns) + 0.5, np.arange(rows) + 0.5), -1)
        robot = view.view_to_robot(grid.reshape(-1, 2))
        ideal = apply_inverse(calibration, robot)
        pixels = calibration.distort(ideal)
        margin = _OUTSIDE_MARGIN * np.array([width, height])
        unseen = np.any((ideal < -margin) | (ideal > np.array([width, height]) + margin)
                        | ~np.isfinite(ideal), axis=1) | ~_on_table(calibration, pixels, side)
        levels = _pyramid_levels(pixels.reshape(rows, columns, 2), unseen.reshape(rows, columns))
        # OpenCV samples at integer pixel centres, on the frame halved ``levels`` times.
        sample = pixels / 2.0 ** levels - 0.5
        sample[unseen] = -1e4
        sample = sample.reshape(rows, columns, 2).astype(np.float32)
        return dataclasses.replace(view, levels=levels, map_x=np.ascontiguousarray(sample[..., 0]),
                                   map_y=np.ascontiguousarray(sample[..., 1]))

    def view_to_robot(self, pixels: np.ndarray) -> np.ndarray:
        """Map (N, 2) view pixels to (N, 2) robot mm on the table plane."""
        pixels = np.asarray(pixels, np.float64).reshape(-1, 2)
        x0, y0 = self.origin_mm
        return np.stack([x0 - pixels[:, 1] / self.px_per_mm,
                         y0 - pixels[:, 0] / self.px_per_mm], axis=1)

    def robot_to_view(self, points_mm: np.ndarray) -> np.ndarray:
        """Map (N, 2) robot table-plane mm to (N, 2) view pixels."""
        points = np.asarray(points_mm, np.float64).reshape(-1, 2)
        x0, y0 = self.origin_mm
        return np.stack([(y0 - points[:, 1]) * self.px_per_mm,
                         (x0 - points[:, 0]) * self.px_per_mm], axis=1)

    def view_to_image(self, pixels: np.ndarray) -> np.ndarray:
        """Map (N, 2) view pixels to the (N, 2) camera pixels that show them."""
        return self.calibration.robots_to_pixels(self.view_to_robot(pixels))

    def image_to_view(self, pixels: np.ndarray) -> np.ndarray:
        """Map (N, 2) camera pixels to (N, 2) view pixels."""
        return self.robot_to_view(self.calibration.pixels_to_robot(pixels))

    def warp(self, frame: np.ndarray, region: Optional[Region] = None) -> np.ndarray:
        """Return the view of ``frame`` (H, W, 3) uint8, or of its ``region`` only.

        Parts of the view the camera does not see are the frame's mean colour: flat, so that
        the model finds nothing there, and close to the table, so that it sees no hard edge.
        """
        height, width = frame.shape[:2]
        if (width, height) != self.image_size:
            raise ValueError('the table view was made for %dx%d frames, not %dx%d'
                             % (*self.image_size, width, height))
        x0, y0, x1, y1 = region if region is not None else (0, 0, *self.size)
        for _ in range(self.levels):
            frame = cv2.pyrDown(frame)
        fill = cv2.mean(frame)[:3]
        return cv2.remap(frame, self.map_x[y0:y1, x0:x1], self.map_y[y0:y1, x0:x1],
                         cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT, borderValue=fill)


def apply_inverse(calibration: Calibration, points_mm: np.ndarray) -> np.ndarray:
    """Map (N, 2) robot mm to (N, 2) undistorted pixels through the inverse homography."""
    points = np.asarray(points_mm, np.float64).reshape(-1, 2)
    homogeneous = np.hstack([points, np.ones((len(points), 1))]) @ \
        np.linalg.inv(calibration.homography).T
    with np.errstate(divide='ignore', invalid='ignore'):
        return homogeneous[:, :2] / homogeneous[:, 2:3]


def _horizon_side(calibration: Calibration, pixels: np.ndarray) -> np.ndarray:
    """Return (N,) the sign of the homography's third coordinate at each image pixel.

    It changes sign at the horizon: pixels on the image centre's side see the table.
    """
    ideal = calibration.undistort(pixels)
    return np.sign(np.hstack([ideal, np.ones((len(ideal), 1))]) @ calibration.homography[2])


def _table_side(calibration: Calibration, width: int, height: int) -> float:
    """Return the horizon side of the image centre, which looks at the table."""
    return float(_horizon_side(calibration, np.array([[width / 2, height / 2]]))[0])


def _on_table(calibration: Calibration, pixels: np.ndarray, side: float) -> np.ndarray:
    """Return (N,) bool: whether each image pixel is on the table's side of the horizon."""
    return _horizon_side(calibration, pixels) == side


def _footprint_mm(calibration: Calibration, width: int, height: int,
                  side: float) -> np.ndarray:
    """Return robot mm of points along the image border that see the table, (N, 2)."""
    steps = np.linspace(0.0, 1.0, _EDGE_SAMPLES)
    border = np.concatenate([
        np.stack([steps * width, np.zeros_like(steps)], 1),
        np.stack([steps * width, np.full_like(steps, height)], 1),
        np.stack([np.zeros_like(steps), steps * height], 1),
        np.stack([np.full_like(steps, width), steps * height], 1),
        [[width / 2, height / 2]]])
    seen = _on_table(calibration, border, side)
    return calibration.pixels_to_robot(border[seen])


def _clip(low_mm: float, high_mm: float, centre_mm: float, px_per_mm: float,
          max_side_px: int) -> Tuple[int, float]:
    """Return (pixels, start mm) of one view side: the footprint's extent, at most max_side_px.

    The view's start is its high end in robot mm (rows run along -x, columns along -y). A cut
    keeps ``centre_mm`` (what the image centre sees) in the middle, as far as the footprint
    allows.
    """
    pixels = max(1, int(math.ceil((high_mm - low_mm) * px_per_mm)))
    if pixels <= max_side_px:
        return pixels, low_mm + pixels / px_per_mm
    centre = centre_mm
    half = max_side_px / px_per_mm / 2
    start = min(high_mm, max(low_mm + 2 * half, centre + half))
    return max_side_px, start


def _pyramid_levels(pixels: np.ndarray, unseen: np.ndarray) -> int:
    """Return how many halvings bring the camera's pixels to no finer than the view's.

    The median over the seen view of the camera pixels per view pixel (square root of the
    Jacobian's determinant) decides: at 2 or more camera pixels per view pixel the frame is
    halved before the remap.
    """
    du = np.diff(pixels, axis=1)[:-1]
    dv = np.diff(pixels, axis=0)[:, :-1]
    area = np.abs(du[..., 0] * dv[..., 1] - du[..., 1] * dv[..., 0])
    seen = ~(unseen[:-1, :-1] | unseen[1:, :-1] | unseen[:-1, 1:])
    if not seen.any():
        return 0
    ratio = math.sqrt(float(np.median(area[seen])))
    return max(0, int(math.floor(math.log2(ratio)))) if ratio > 0 else 0


@dataclasses.dataclass(frozen=True)
class RawView:
    """The camera frame itself, with the interface of :class:`TableView`: no calibration."""

    image_size: Tuple[int, int]

    @property
    def size(self) -> Tuple[int, int]:
        """(width, height) of the view: the frame's."""
        return self.image_size

    def view_to_image(self, pixels: np.ndarray) -> np.ndarray:
        """Return the (N, 2) pixels unchanged."""
        return np.asarray(pixels, np.float64).reshape(-1, 2)

    image_to_view = view_to_image

    def warp(self, frame: np.ndarray, region: Optional[Region] = None) -> np.ndarray:
        """Return ``frame`` itself, or a view of its ``region``."""
        if region is None:
            return frame
        x0, y0, x1, y1 = region
        return frame[y0:y1, x0:x1]


# What the model nodes run the model on: the table's top-down view, or the raw frame.
View = Union[TableView, RawView]
