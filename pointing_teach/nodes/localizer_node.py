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

"""The ``localizer`` node: ``teach_object`` finds the object the hand points at and stores it.

It also manages the library it writes, with standard interfaces only (std_srvs/Trigger): the
object parameters say which object, as ``label`` does for teach.

- ``library/list``: ``message`` is JSON, ``{"library": dir, "objects": [{"id", "label",
  "taught_at", "weights_sha256", "weights_match", "feature_dim", "confidence", "pixel",
  "exemplar"}...], "problems": [{"file", "reason"}...]}``, objects oldest first, ``exemplar``
  an absolute PNG path, ``weights_match`` whether the loaded model can find it.
- ``library/forget``: deletes the object named by ``library_object``.
- ``library/rename``: gives the object ``library_object`` the id ``library_new_id``.

Their answers start with the object id, like teach's; a bad or unknown id is refused with the
same message as teach gives.
"""

import json
import math
from typing import Callable, List, Optional

from geometry_msgs.msg import PointStamped
from rcl_interfaces.msg import FloatingPointRange, SetParametersResult
from rclpy.parameter import Parameter
from std_srvs.srv import Trigger

from pointing_teach.library import LibraryError, validate_id
from pointing_teach.nodes.hands_free import HandsFreeTeaching
from pointing_teach.nodes.hands_free import PARAMETERS as HANDS_FREE_PARAMETERS
from pointing_teach.nodes.latest_image import NoImage
from pointing_teach.nodes.model_node import MODEL_PARAMETERS, ModelNode
from pointing_teach.nodes.parameters import declare_parameters, NodeUsage, ParameterTable
from pointing_teach.nodes.runtime import run_node
from pointing_teach.overlays import crop_around, draw_teach_overlay
from pointing_teach.relight import frame_light
from pointing_teach.vision import pointing_tests


PARAMETERS: ParameterTable = {
    'label': ('', 'Id under which the next teach stores the object (empty = object-N)', {}),
    'exemplar_crop_px': (48, 'Side of the exemplar crop stored with the object, in pixels', {}),
    'require_hand': (True, 'Refuse to teach when no pointing hand is seen (hand score below '
                     'hand_threshold; weights without a threshold teach from any image)', {}),
    'hand_threshold': (None, "The hand score a teach needs (default: the weights file's; lower "
                       'it where a noisy camera has hands refused, at the cost of teaching '
                       'from more scenes without one)',
                       {'additional_constraints': 'double; NaN: no hand test'}),
    'max_attention_elsewhere': (None, 'Refuse to teach when more than this share of the '
                                'attention lies off the object found (the hand points between '
                                "two objects); 1.0: never refuse (default: the weights file's, "
                                '0.45 for the shipped, else 1.0; docs/vision.md)', {
                                    'floating_point_range': [
                                        FloatingPointRange(from_value=0.0, to_value=1.0)]}),
    'hand_reach_px': (None, 'Refuse to teach when the object found lies nearer the hand than '
                      "the first value or farther than the second, in the model's view pixels "
                      '(the hand as the network places it); [0.0, 0.0]: never refuse '
                      "(default: the weights file's, [30.0, 100.0] for the shipped, else "
                      '[0.0, 0.0])', {}),
    'library_object': ('', 'Id of the object that library/forget and library/rename act on', {}),
    'library_new_id': ('', 'The id that library/rename gives to library_object', {}),
}
USAGE = NodeUsage('localizer', __doc__,
                  {**MODEL_PARAMETERS, **PARAMETERS, **HANDS_FREE_PARAMETERS})


class LocalizerNode(ModelNode):
    """Serve ``teach_object``: localize the pointed-at object in the latest image and store it."""

    def __init__(self, model=None, **kwargs) -> None:
        super().__init__('localizer', model=model, **kwargs)
        # Before the declaration: a -p override is checked as a later set is.
        self.add_on_set_parameters_callback(self._check_parameters)
        declare_parameters(self, PARAMETERS, {
            'hand_threshold': (math.nan if self.model.hand_threshold is None
                               else self.model.hand_threshold),
            'max_attention_elsewhere': self.model.max_attention_elsewhere,
            'hand_reach_px': list(self.model.hand_reach_px)})
        self._taught = self.create_publisher(PointStamped, 'taught_object', 10)
        self._overlay = self.create_overlay_publisher('localizer/attention')
        # In teach's group: the library has one writer at a time.
        for service, callback in (('teach_object', self._teach), ('library/list', self._list),
                                  ('library/forget', self._forget),
                                  ('library/rename', self._rename)):
            self.create_service(Trigger, service, callback, callback_group=self.inference_group)
        if self.model.hand_threshold is None:
            self.get_logger().warning('these weights have no hand threshold: teach does not '
                                      'check that a hand points (python -m '
                                      'pointing_teach.vision.hand --write adds one)')
        self.hands_free = HandsFreeTeaching(self, self._teach)

    def _teach(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        label = str(self.get_parameter('label').value).strip()
        try:
            if label:
                validate_id(label)
            image = self.latest_image()
        except (NoImage, ValueError) as error:
            response.success, response.message = False, str(error)
            return response
        view = self.view_of(image.rgb)
        seen = view.warp(image.rgb)
        result = self.model.teach(seen)
        # Refused or not, the overlay shows what the model saw.
        self.publish_overlay(self._overlay, lambda: draw_teach_overlay(seen, result),
                             image.header)
        threshold = float(self.get_parameter('hand_threshold').value)
        pixel = tuple(float(value) for value in view.view_to_image([result.pixel])[0])
        if (self.get_parameter('require_hand').value and not math.isnan(threshold)
                and result.hand_score < threshold):
            refusal = (
                'no pointing hand seen in the latest image (hand score %.1f, needs %.1f): point '
                'at the object with your hand in view of the camera, clear of the object and of '
                'the image border, and teach again' % (result.hand_score, threshold))
        else:
            refusal = pointing_tests.refusal(
                result, float(self.get_parameter('max_attention_elsewhere').value),
                list(self.get_parameter('hand_reach_px').value), pixel)
        if refusal:
            response.success, response.message = False, refusal
            self.get_logger().info(response.message)
            return response
        try:
            # The exemplar as the model saw it: on the table view, at the trained scale.
            taught = self.library.save(
                result.feature, self.model.weights_sha256,
                crop_around(seen, result.pixel, self.get_parameter('exemplar_crop_px').value),
                pixel, object_id=label, confidence=result.confidence,
                light=frame_light(image.rgb))
        except (LibraryError, OSError, ValueError) as error:
            response.success = False
            response.message = 'could not store the object in %s: %s' % (
                self.library.directory, error)
            return response
        self._taught.publish(self.pixel_message(image.header, pixel))
        response.success = True
        response.message = '%s: taught at pixel (%.1f, %.1f), confidence %.2f' % (
            taught.id, pixel[0], pixel[1], result.confidence)
        self.get_logger().info(response.message)
        return response

    @staticmethod
    def _check_parameters(parameters: List[Parameter]) -> SetParametersResult:
        for parameter in parameters:
            if parameter.name == 'hand_reach_px':
                try:
                    pointing_tests.check(pointing_tests.NO_SPLIT_TEST, list(parameter.value))
                except (TypeError, ValueError) as error:
                    return SetParametersResult(
                        successful=False,
                        reason='%s; [0.0, 0.0] turns the test off' % error)
        return SetParametersResult(successful=True)

    def _list(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        listing = self.library.listing()
        objects = [{'id': summary.id, 'label': summary.label, 'taught_at': summary.taught_at,
                    'weights_sha256': summary.weights_sha256,
                    'weights_match': (summary.weights_sha256 == self.model.weights_sha256
                                      and summary.feature_dim == self.model.feature_dim),
                    'feature_dim': summary.feature_dim, 'confidence': summary.confidence,
                    'pixel': list(summary.pixel),
                    'exemplar': str((self.library.directory / summary.exemplar).resolve())}
                   for summary in listing.objects]
        response.success = True
        response.message = json.dumps({
            'library': str(self.library.directory.resolve()), 'objects': objects,
            'problems': [{'file': name, 'reason': reason} for name, reason in listing.problems]})
        return response

    def _managed(self, response: Trigger.Response,
                 action: Callable[[str], str]) -> Trigger.Response:
        """Run ``action(object_id)`` on ``library_object``; answer its line or the refusal."""
        object_id = str(self.get_parameter('library_object').value).strip()
        try:
            if not object_id:
                raise ValueError('set the library_object parameter to the id of the object to '
                                 'act on first (library/list names them)')
            response.message = action(validate_id(object_id))
        except (LibraryError, OSError, ValueError) as error:
            response.success, response.message = False, str(error)
            return response
        response.success = True
        self.get_logger().info(response.message)
        return response

    def _forget(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        def forget(object_id: str) -> str:
            self.library.remove(object_id)
            return '%s: forgotten' % object_id
        return self._managed(response, forget)

    def _rename(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        def rename(object_id: str) -> str:
            new_id = str(self.get_parameter('library_new_id').value).strip()
            if not new_id:
                raise ValueError('set the library_new_id parameter to the new id first')
            self.library.rename(object_id, new_id)
            return '%s: renamed from %s' % (new_id, object_id)
        return self._managed(response, rename)


def main(args: Optional[List[str]] = None) -> int:
    """Run the localizer node."""
    return run_node(LocalizerNode, args, USAGE, one_at_a_time=True)
