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


"""Hands-free teaching for the localizer node (``auto_teach``, off by default).

A few times a second the node localizes the pointed-at object in the latest frame; when
:class:`~pointing_teach.hold_still.HoldStill` says the hand has held still over the same object
long enough, the node's own ``teach_object`` handler teaches it, exactly as a call would.
"""

import time
from typing import Callable

from rcl_interfaces.msg import FloatingPointRange
from rclpy.node import Node
from std_srvs.srv import Trigger

from pointing_teach.hold_still import HoldStill
from pointing_teach.nodes.latest_image import NoImage
from pointing_teach.nodes.parameters import declare_parameters, ParameterTable

PARAMETERS: ParameterTable = {
    'auto_teach': (False, 'Teach by itself when a pointing hand holds still over the same object '
                   'for auto_teach_hold_s (once per gesture)', {}),
    'auto_teach_hold_s': (2.0, 'How long the hand must hold still before a hands-free teach, s',
                          {'floating_point_range': [FloatingPointRange(from_value=0.1,
                                                                       to_value=60.0)]}),
    'auto_teach_radius_px': (12.0, 'How far the pointed-at spot may wander while holding '
                             'still, pixels', {'floating_point_range': [
                                 FloatingPointRange(from_value=1.0, to_value=200.0)]}),
    'auto_teach_min_confidence': (0.3, 'Below this localizer confidence no hand counts as '
                                  'pointing (the hand has left)', {'floating_point_range': [
                                      FloatingPointRange(from_value=0.0, to_value=1.0)]}),
    'auto_teach_period_s': (0.5, 'How often the hand is looked for while auto_teach is on, s',
                            {'read_only': True, 'floating_point_range': [
                                FloatingPointRange(from_value=0.05, to_value=10.0)]}),
}


class HandsFreeTeaching:
    """Watch the latest frame of ``node`` and call ``teach`` when the hand holds still."""

    def __init__(self, node: Node, teach: Callable[[Trigger.Request, Trigger.Response],
                                                   Trigger.Response]) -> None:
        self._node, self._teach = node, teach
        declare_parameters(node, PARAMETERS)
        self._hold = HoldStill(*self._settings())
        node.create_timer(float(node.get_parameter('auto_teach_period_s').value), self._watch,
                          callback_group=node.inference_group)

    def _settings(self) -> tuple:
        value = self._node.get_parameter
        return (float(value('auto_teach_hold_s').value),
                float(value('auto_teach_radius_px').value),
                float(value('auto_teach_min_confidence').value))

    def _watch(self) -> None:
        node = self._node
        if not node.get_parameter('auto_teach').value:
            self._hold.reset()
            return
        self._hold.hold_s, self._hold.radius_px, self._hold.min_confidence = self._settings()
        try:
            image = node.latest.get(node.max_image_age_s)
        except NoImage:
            self._hold.reset()
            return
        result = node.model.teach(node.view_of(image.rgb).warp(image.rgb))
        if self._hold.update(result.pixel, result.confidence, time.monotonic()):
            answer = self._teach(Trigger.Request(), Trigger.Response())
            node.get_logger().info('hands-free teach, the hand held still for %.1f s: %s'
                                   % (self._hold.hold_s, answer.message))
