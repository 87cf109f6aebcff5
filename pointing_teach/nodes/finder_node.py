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

"""The ``finder`` node: ``find_object`` localizes a taught object in the latest image."""

from typing import List, Optional

from geometry_msgs.msg import PointStamped
from rcl_interfaces.msg import FloatingPointRange
from rclpy.parameter import Parameter
from std_srvs.srv import Trigger

from pointing_teach.library import LibraryError, TaughtObject
from pointing_teach.nodes.latest_image import NoImage, StampedImage
from pointing_teach.nodes.model_node import MODEL_PARAMETERS, ModelNode
from pointing_teach.nodes.parameters import declare_parameters, NodeUsage, ParameterTable
from pointing_teach.nodes.runtime import run_node
from pointing_teach.overlays import draw_find_overlay


PARAMETERS: ParameterTable = {
    'object': ('', 'Id of the object to find (empty = the most recently taught one)', {}),
    'confidence_threshold': (None, 'Below this confidence the object counts as not in the '
                             'image (default: the threshold shipped with the weights)',
                             {'floating_point_range': [
                                 FloatingPointRange(from_value=0.0, to_value=1.0)]}),
    'track': (False, 'Find the object in every new frame and publish object_pixel', {}),
}
USAGE = NodeUsage('finder', __doc__, {**MODEL_PARAMETERS, **PARAMETERS})


class FinderNode(ModelNode):
    """Serve ``find_object``; with ``track`` on, find the object in every new frame."""

    def __init__(self, model=None, **kwargs) -> None:
        super().__init__('finder', model=model, **kwargs)
        declare_parameters(self, PARAMETERS,
                           {'confidence_threshold': float(self.model.threshold)})
        self._pixel = self.create_publisher(PointStamped, 'object_pixel', 10)
        self._overlay = self.create_overlay_publisher('finder/attention')
        self.create_service(Trigger, 'find_object', self._find_service,
                            callback_group=self.inference_group)
        self._tracked_frame = None
        # Ticking only while tracking: each idle tick of a multithreaded executor costs CPU.
        self._track_timer = self.create_timer(1.0 / 30.0, self._track,
                                              callback_group=self.inference_group)
        self._follow_track(bool(self.get_parameter('track').value))
        self.add_post_set_parameters_callback(self._on_parameters_set)

    def _follow_track(self, track: bool) -> None:
        if track:
            self._track_timer.reset()
        else:
            self._track_timer.cancel()

    def _on_parameters_set(self, parameters: List[Parameter]) -> None:
        for parameter in parameters:
            if parameter.name == 'track':
                self._follow_track(bool(parameter.value))

    def _target(self) -> TaughtObject:
        object_id = str(self.get_parameter('object').value).strip()
        if object_id:
            return self.library.load(object_id, self.model.weights_sha256,
                                     self.model.feature_dim)
        return self.library.load_most_recent(self.model.weights_sha256, self.model.feature_dim)

    def _find(self, target: TaughtObject, image: StampedImage):
        result = self.model.find(image.rgb, target.feature)
        threshold = float(self.get_parameter('confidence_threshold').value)
        found = result.confidence >= threshold
        if found:
            self._pixel.publish(self.pixel_message(image.header, result.pixel))
        self.publish_overlay(self._overlay, lambda: draw_find_overlay(image.rgb, result, found),
                             image.header)
        return result, found, threshold

    def _find_service(self, request: Trigger.Request,
                      response: Trigger.Response) -> Trigger.Response:
        try:
            target = self._target()
            image = self.latest_image()
        except (LibraryError, ValueError, NoImage) as error:
            response.success, response.message = False, str(error)
            return response
        result, found, threshold = self._find(target, image)
        response.success = found
        if found:
            response.message = '%s: found at pixel (%.1f, %.1f), confidence %.2f' % (
                target.id, result.pixel[0], result.pixel[1], result.confidence)
        else:
            digits = distinguishing_digits(result.confidence, threshold)
            response.message = ('%s: not in the latest image (confidence %.*f is below the '
                                'threshold %.*f)' % (target.id, digits, result.confidence,
                                                     digits, threshold))
        if not str(self.get_parameter('object').value).strip():
            response.message += '; the most recently taught object, as object is empty'
        self.get_logger().info(response.message)
        return response

    def _track(self) -> None:
        arrived = self.latest.received_at
        if arrived is None or arrived == self._tracked_frame:
            return
        self._tracked_frame = arrived
        try:
            self._find(self._target(), self.latest_image())
        except (LibraryError, ValueError, NoImage) as error:
            self.get_logger().warning('tracking paused: %s' % error, throttle_duration_sec=5.0)


def distinguishing_digits(value: float, other: float, fewest: int = 2, most: int = 6) -> int:
    """Return the fewest decimals (from ``fewest``) at which two different values print apart."""
    for digits in range(fewest, most):
        if '%.*f' % (digits, value) != '%.*f' % (digits, other):
            return digits
    return most


def main(args: Optional[List[str]] = None) -> int:
    """Run the finder node."""
    return run_node(FinderNode, args, USAGE, one_at_a_time=True)
