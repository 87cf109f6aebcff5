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

"""What the localizer and the finder share: the model, the library, the latest image, the view.

With a camera-to-robot calibration (the calibration node's file) both run the model on the same
top-down view of the table at the model's trained scale (:mod:`pointing_teach.table_view`), so
teach and find see objects alike wherever and however the camera is mounted; the pixels they
publish are camera pixels. Without one they run on the raw frame, as the model was trained.
"""

import os
from typing import Callable, Optional, Sequence, Tuple

from geometry_msgs.msg import PointStamped
import numpy as np
from rcl_interfaces.msg import FloatingPointRange, IntegerRange
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from std_msgs.msg import Header
import torch

from pointing_teach.library import default_library_dir, LibraryError, ObjectLibrary
from pointing_teach.nodes.guard import GuardedNode
from pointing_teach.nodes.image_publisher import ImagePublisher
from pointing_teach.nodes.latest_image import LatestImage, MAX_STILL_FRAMES, NoImage, \
    StampedImage
from pointing_teach.nodes.parameters import declare_parameters, ParameterTable
from pointing_teach.nodes.runtime import StartupError
from pointing_teach.robot.calibration import Calibration, CalibrationError, \
    default_calibration_path
from pointing_teach.still_frames import DEFAULT_STILL_FRAMES
from pointing_teach.table_view import DEFAULT_MAX_SIDE_PX, RawView, TableView, View, view_scale
from pointing_teach.vision.devices import DEFAULT_DEVICE, describe
from pointing_teach.vision.inference import check_image, ImageTooSmall, PointingModel
from pointing_teach.vision.model import RECEPTIVE_FIELD
from pointing_teach.vision.weights_io import WeightsError


READ_ONLY = {'read_only': True}
MODEL_PARAMETERS: ParameterTable = {
    'weights': ('', 'Model weights file (empty = the weights shipped with the package)',
                READ_ONLY),
    'precision': ('auto', "The model backbone's arithmetic: auto (bfloat16 where the CPU "
                  'or GPU computes it natively, else float32), float32 or bfloat16', READ_ONLY),
    'device': (DEFAULT_DEVICE, 'Where the model runs: auto (the first CUDA GPU if torch sees '
               'one, else the CPU), cpu, cuda or cuda:N', READ_ONLY),
    'turns': (0, 'Turns each object is taught at, so that find sees it lying any way round: a '
              'number the weights file has a rule for (the shipped: 1 or 12), 0 for its first; '
              'the localizer and the finder need the same', {
                  **READ_ONLY, 'integer_range': [IntegerRange(from_value=0, to_value=360)]}),
    'threads': (0, "Torch's CPU threads for the model, 0 for torch's choice (one a core); on a "
                '2-core machine 1 lets the finder track every frame of a 30 fps camera (the '
                'tracking window and the whole-view check then each keep a core), and makes a '
                'whole-view find about 1.5 times slower', {
                    **READ_ONLY, 'integer_range': [IntegerRange(from_value=0, to_value=1024)]}),
    'library_dir': ('', 'Directory of taught objects (empty = $ROS_HOME/pointing_teach/objects, '
                    'ROS_HOME defaulting to ~/.ros)', READ_ONLY),
    'max_image_age_s': (2.0, 'A latest image older than this (seconds since it arrived) is '
                        'refused', {}),
    'still_frames': (DEFAULT_STILL_FRAMES, 'Teach and find look at the mean of this many of '
                     'the newest frames, pixel by pixel where they agree: a still scene keeps '
                     'one over the square root of their number of the sensor noise, what moved '
                     "keeps the newest frame's pixels (1: the newest frame alone; tracking "
                     'always uses it)', {
                         'integer_range': [IntegerRange(from_value=1,
                                                        to_value=MAX_STILL_FRAMES)]}),
    'table_view': (True, 'With a calibration, run the model on a top-down view of the table at '
                   'its trained scale; false: on the raw camera frame', {}),
    'calibration_file': ('', 'The camera-to-robot calibration the table view is made from '
                         '(empty = $ROS_HOME/pointing_teach/calibration.yaml, where the '
                         'calibration node writes it); read again when it changes', {}),
    # The ideal simulated world's objects: 22-30 px at its camera's 1.6 px/mm.
    'object_size_mm': (16.25, 'Typical size (longer side) of the objects on the table, mm: the '
                       'table view shows it at the size the model was trained at', {
                           'floating_point_range': [
                               FloatingPointRange(from_value=1.0, to_value=1000.0)]}),
    'view_box_mm': ([0.0, 0.0, 0.0, 0.0], 'The table view shows at most this box of the table, '
                    'robot x_min, x_max, y_min, y_max (where objects lie and hands point; less '
                    'table is less to search and to mistake); an empty box: all the camera '
                    'sees', {}),
    'max_view_px': (DEFAULT_MAX_SIDE_PX, 'Longest side of the table view, px; a larger '
                    'footprint is cut around what the image centre sees', {
                        'integer_range': [IntegerRange(from_value=64, to_value=8192)]}),
}


class ModelNode(GuardedNode):
    """A node that runs the shipped model on the latest image in its own callback group.

    Inference runs in ``inference_group``, images arrive in the default group: on a
    multithreaded executor (``cell``) frames keep flowing while the model works. The node's
    own executable runs its callbacks one at a time (see ``run_node``); it takes the latest
    image before inference, so frames that wait meanwhile cost nothing.
    """

    def __init__(self, name: str, model=None, **kwargs) -> None:
        super().__init__(name, **kwargs)
        declare_parameters(self, MODEL_PARAMETERS)
        self.model = model if model is not None else self._load_model()
        library_dir = str(self.get_parameter('library_dir').value) or default_library_dir()
        try:
            self.library = ObjectLibrary(library_dir)
        except LibraryError as error:
            raise StartupError(str(error)) from None
        self.inference_group = MutuallyExclusiveCallbackGroup()
        self.latest = LatestImage(self)
        self._view_key: Optional[tuple] = None
        self._view: Optional[TableView] = None
        self._view_note = ''

    def _load_model(self) -> PointingModel:
        threads = int(self.get_parameter('threads').value)
        if threads:
            torch.set_num_threads(threads)
        path = str(self.get_parameter('weights').value) or None
        turns = int(self.get_parameter('turns').value) or None
        try:
            model = PointingModel.load(path, precision=str(self.get_parameter('precision').value),
                                       device=str(self.get_parameter('device').value),
                                       turns=turns)
        except (WeightsError, ValueError) as error:
            raise StartupError(str(error)) from None
        self.get_logger().info('model %s, %s backbone on %s, objects taught at %s%s'
                               % (model.weights_sha256[:12], model.precision,
                                  describe(model.device), model.rule.describe_bank(),
                                  ', candidates scored by a learned score'
                                  if model.rule.scorer else ''))
        return model

    @property
    def max_image_age_s(self) -> float:
        """The current ``max_image_age_s`` parameter."""
        return float(self.get_parameter('max_image_age_s').value)

    @property
    def still_frames(self) -> int:
        """The current ``still_frames`` parameter."""
        return int(self.get_parameter('still_frames').value)

    def latest_image(self, frames: Optional[int] = None) -> StampedImage:
        """Return the latest image if the model can take it, else raise NoImage saying why.

        The mean of the newest ``frames`` where they agree (default: ``still_frames``).
        """
        image = self.latest.get(self.max_image_age_s,
                                self.still_frames if frames is None else frames)
        try:
            check_image(image.rgb)
        except ImageTooSmall as error:
            raise NoImage('the latest image on %s cannot be used: %s; publish larger frames'
                          % (self.latest.topic_name, error)) from None
        return image

    def view_of(self, image: np.ndarray) -> View:
        """Return the view the model looks through at frames like ``image``.

        The table view when there is a usable calibration for frames of this size and
        ``table_view`` is on, else the raw frame. The calibration file is looked at on every
        call (one stat) and read again when it changed; what the node runs on is logged when
        it changes, so a missing calibration is said once, not per frame.
        """
        height, width = image.shape[:2]
        path = str(self.get_parameter('calibration_file').value) or str(
            default_calibration_path())
        try:
            stamp = os.stat(path).st_mtime_ns
        except OSError:
            stamp = None
        key = (bool(self.get_parameter('table_view').value), path, stamp, width, height,
               float(self.get_parameter('object_size_mm').value),
               int(self.get_parameter('max_view_px').value),
               tuple(float(v) for v in self.get_parameter('view_box_mm').value))
        if key != self._view_key:
            self._view, note, problem = self._make_view(key)
            self._view_key = key
            if note != self._view_note:
                self._view_note = note
                (self.get_logger().warning if problem else self.get_logger().info)(note)
        return self._view if self._view is not None else RawView((width, height))

    def _make_view(self, key: tuple) -> Tuple[Optional[TableView], str, bool]:
        """Return (the table view or None, the line saying what the model runs on, a problem).

        The third is whether the raw frame is used because of a problem with the calibration.
        """
        enabled, path, stamp, width, height, size_mm, max_side, box = key
        low, high = self.model.scene.object_size_px
        raw = ('the model runs on the raw camera frame, where objects must appear at the '
               '%d-%d px it was trained at' % (low, high))
        if not enabled:
            return None, 'table_view is false: ' + raw, False
        if stamp is None:
            return None, 'no calibration at %s (call /calibrate): %s' % (path, raw), False
        try:
            calibration = Calibration.load(path)
        except CalibrationError as error:
            return None, '%s; meanwhile %s' % (error, raw), True
        if calibration.image_size and tuple(calibration.image_size) != (width, height):
            return None, ('the calibration %s is of %dx%d images but the camera sends %dx%d: '
                          'calibrate again; meanwhile %s'
                          % (path, *calibration.image_size, width, height, raw)), True
        scale = view_scale(self.model.scene.object_size_px, size_mm)
        try:
            if len(box) != 4:
                raise ValueError('view_box_mm needs x_min, x_max, y_min, y_max, not %d values'
                                 % len(box))
            view = TableView.build(calibration, (width, height), scale, max_side,
                                   box if box[0] < box[1] and box[2] < box[3] else None)
        except ValueError as error:
            return None, 'no table view from %s (%s): %s' % (path, error, raw), True
        if min(view.size) < RECEPTIVE_FIELD:
            return None, ('the table view from %s would be %dx%d px, smaller than the model '
                          'takes (%d px): check object_size_mm; meanwhile %s'
                          % (path, *view.size, RECEPTIVE_FIELD, raw)), True
        lens = ('undistorted' if calibration.camera is not None
                and calibration.camera.has_distortion() else 'no lens distortion')
        note = ("table view from %s: %dx%d px at %.3f px/mm (objects of %g mm at the model's "
                '%g px), %s' % (path, view.size[0], view.size[1], scale, size_mm,
                                scale * size_mm, lens))
        return view, note, False

    def publish_overlay(self, publisher: ImagePublisher, draw: Callable[[], np.ndarray],
                        header: Header) -> None:
        """Publish the RGB overlay ``draw()`` returns, with the header of the image it explains.

        It is drawn only while someone watches: a 640x480 teach overlay costs about 20 ms of
        CPU, a find overlay 6 ms.
        """
        if publisher.subscribed():
            publisher.publish(draw(), 'rgb8', header)

    def create_overlay_publisher(self, topic: str) -> ImagePublisher:
        """Create the publishers of an overlay topic and its ``/compressed`` twin.

        Reliable, depth 1: for viewers.
        """
        return ImagePublisher(self, topic, 1)

    @staticmethod
    def pixel_message(header: Header, pixel: Sequence[float]) -> PointStamped:
        """Return a PointStamped of pixel (x, y) with ``header``."""
        msg = PointStamped(header=header)
        msg.point.x, msg.point.y = float(pixel[0]), float(pixel[1])
        return msg
