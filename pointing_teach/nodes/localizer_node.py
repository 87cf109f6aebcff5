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

"""The ``localizer`` node: ``teach_object`` finds the object the hand points at and stores it."""

from typing import List, Optional

from geometry_msgs.msg import PointStamped
from std_srvs.srv import Trigger

from pointing_teach.library import LibraryError, validate_id
from pointing_teach.nodes.latest_image import NoImage
from pointing_teach.nodes.model_node import MODEL_PARAMETERS, ModelNode
from pointing_teach.nodes.parameters import declare_parameters, NodeUsage, ParameterTable
from pointing_teach.nodes.runtime import run_node
from pointing_teach.overlays import crop_around, draw_teach_overlay


PARAMETERS: ParameterTable = {
    'label': ('', 'Id under which the next teach stores the object (empty = object-N)', {}),
    'exemplar_crop_px': (48, 'Side of the exemplar crop stored with the object, in pixels', {}),
}
USAGE = NodeUsage('localizer', __doc__, {**MODEL_PARAMETERS, **PARAMETERS})


class LocalizerNode(ModelNode):
    """Serve ``teach_object``: localize the pointed-at object in the latest image and store it."""

    def __init__(self, model=None, **kwargs) -> None:
        super().__init__('localizer', model=model, **kwargs)
        declare_parameters(self, PARAMETERS)
        self._taught = self.create_publisher(PointStamped, 'taught_object', 10)
        self._overlay = self.create_overlay_publisher('localizer/attention')
        self.create_service(Trigger, 'teach_object', self._teach,
                            callback_group=self.inference_group)

    def _teach(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        label = str(self.get_parameter('label').value).strip()
        try:
            if label:
                validate_id(label)
            image = self.latest.get(self.max_image_age_s)
        except (NoImage, ValueError) as error:
            response.success, response.message = False, str(error)
            return response
        result = self.model.teach(image.rgb)
        try:
            taught = self.library.save(
                result.feature, self.model.weights_sha256,
                crop_around(image.rgb, result.pixel, self.get_parameter('exemplar_crop_px').value),
                result.pixel, object_id=label, confidence=result.confidence)
        except (LibraryError, OSError, ValueError) as error:
            response.success = False
            response.message = 'could not store the object in %s: %s' % (
                self.library.directory, error)
            return response
        self._taught.publish(self.pixel_message(image.header, result.pixel))
        self.publish_overlay(self._overlay, lambda: draw_teach_overlay(image.rgb, result),
                             image.header)
        response.success = True
        response.message = '%s: taught at pixel (%.1f, %.1f), confidence %.2f' % (
            taught.id, result.pixel[0], result.pixel[1], result.confidence)
        self.get_logger().info(response.message)
        return response


def main(args: Optional[List[str]] = None) -> int:
    """Run the localizer node."""
    return run_node(LocalizerNode, args, USAGE)
