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

"""What the localizer and the finder share: the model, the library, the latest image."""

from typing import Callable

from geometry_msgs.msg import PointStamped
import numpy as np
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from std_msgs.msg import Header

from pointing_teach.library import default_library_dir, ObjectLibrary
from pointing_teach.nodes.guard import GuardedNode
from pointing_teach.nodes.image_publisher import ImagePublisher
from pointing_teach.nodes.latest_image import LatestImage, NoImage, StampedImage
from pointing_teach.nodes.parameters import declare_parameters, ParameterTable
from pointing_teach.nodes.runtime import StartupError
from pointing_teach.vision.devices import DEFAULT_DEVICE, describe
from pointing_teach.vision.inference import check_image, ImageTooSmall, PointingModel
from pointing_teach.vision.weights_io import WeightsError


READ_ONLY = {'read_only': True}
MODEL_PARAMETERS: ParameterTable = {
    'weights': ('', 'Model weights file (empty = the weights shipped with the package)',
                READ_ONLY),
    'precision': ('auto', "The model backbone's arithmetic: auto (bfloat16 where the CPU "
                  'or GPU computes it natively, else float32), float32 or bfloat16', READ_ONLY),
    'device': (DEFAULT_DEVICE, 'Where the model runs: auto (the first CUDA GPU if torch sees '
               'one, else the CPU), cpu, cuda or cuda:N', READ_ONLY),
    'library_dir': ('', 'Directory of taught objects (empty = $ROS_HOME/pointing_teach/objects, '
                    'ROS_HOME defaulting to ~/.ros)', READ_ONLY),
    'max_image_age_s': (2.0, 'A latest image older than this (seconds since it arrived) is '
                        'refused', {}),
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
        self.library = ObjectLibrary(library_dir)
        self.inference_group = MutuallyExclusiveCallbackGroup()
        self.latest = LatestImage(self)

    def _load_model(self) -> PointingModel:
        path = str(self.get_parameter('weights').value) or None
        try:
            model = PointingModel.load(path, precision=str(self.get_parameter('precision').value),
                                       device=str(self.get_parameter('device').value))
        except (WeightsError, ValueError) as error:
            raise StartupError(str(error)) from None
        self.get_logger().info('model %s, %s backbone on %s'
                               % (model.weights_sha256[:12], model.precision,
                                  describe(model.device)))
        return model

    @property
    def max_image_age_s(self) -> float:
        """The current ``max_image_age_s`` parameter."""
        return float(self.get_parameter('max_image_age_s').value)

    def latest_image(self) -> StampedImage:
        """Return the latest image if the model can take it, else raise NoImage saying why."""
        image = self.latest.get(self.max_image_age_s)
        try:
            check_image(image.rgb)
        except ImageTooSmall as error:
            raise NoImage('the latest image on %s cannot be used: %s; publish larger frames'
                          % (self.latest.subscription.topic_name, error)) from None
        return image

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
    def pixel_message(header: Header, pixel) -> PointStamped:
        """Return a PointStamped of pixel (x, y) with ``header``."""
        msg = PointStamped(header=header)
        msg.point.x, msg.point.y = float(pixel[0]), float(pixel[1])
        return msg
