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

"""The newest ``image_raw`` frame, kept for services that work on "the latest image"."""

import threading
from typing import NamedTuple, Optional

import cv2
import numpy as np
from rclpy.node import Node
from rclpy.qos import qos_profile_sensor_data
from rclpy.time import Time
from sensor_msgs.msg import Image
from std_msgs.msg import Header

from pointing_teach.nodes.image_codec import image_to_array

_TO_RGB = {
    'rgb8': None,
    'bgr8': cv2.COLOR_BGR2RGB,
    'rgba8': cv2.COLOR_RGBA2RGB,
    'bgra8': cv2.COLOR_BGRA2RGB,
    'mono8': cv2.COLOR_GRAY2RGB,
    '8UC1': cv2.COLOR_GRAY2RGB,
    '8UC3': cv2.COLOR_BGR2RGB,
}


class StampedImage(NamedTuple):
    """An RGB frame with the header it came with."""

    rgb: np.ndarray
    header: Header


class NoImage(RuntimeError):
    """There is no usable latest image; the message says why and what to check."""


def to_rgb(msg: Image) -> np.ndarray:
    """Return an owned (H, W, 3) uint8 RGB copy of an 8-bit colour or mono image."""
    if msg.encoding not in _TO_RGB:
        raise ValueError('cannot use %s images: publish one of %s'
                         % (msg.encoding, ', '.join(_TO_RGB)))
    array = image_to_array(msg)
    code = _TO_RGB[msg.encoding]
    if array.size == 0:  # OpenCV asserts on an empty image; its users refuse it by size
        return np.zeros((msg.height, msg.width, 3), np.uint8)
    return array.copy() if code is None else cv2.cvtColor(array, code)


class LatestImage:
    """Subscribe ``image_raw`` with sensor-data QoS and keep the newest frame.

    Sensor-data QoS (best effort) receives from reliable and best-effort publishers alike.
    The frame is converted when asked for, not on arrival, so a 30 Hz camera costs one copy.
    """

    def __init__(self, node: Node, topic: str = 'image_raw', callback_group=None):
        self._node = node
        self._lock = threading.Lock()
        self._msg: Optional[Image] = None
        self._received = None
        self.subscription = node.create_subscription(
            Image, topic, self._store, qos_profile_sensor_data, callback_group=callback_group)

    def _store(self, msg: Image) -> None:
        with self._lock:
            self._msg = msg
            self._received = self._node.get_clock().now()

    @property
    def received_at(self) -> Optional[Time]:
        """When the newest frame arrived (None before the first)."""
        with self._lock:
            return self._received

    @property
    def stamp(self) -> Optional[Time]:
        """The header stamp of the newest frame (None before the first)."""
        with self._lock:
            return None if self._msg is None else Time.from_msg(self._msg.header.stamp)

    def get(self, max_age_s: float) -> StampedImage:
        """Return the newest frame in RGB, or raise NoImage if none or older than max_age_s."""
        with self._lock:
            msg, received = self._msg, self._received
        topic = self.subscription.topic_name
        if msg is None:
            raise NoImage('no image received on %s yet: is the camera (or sim_cell) running?'
                          % topic)
        age = (self._node.get_clock().now() - received).nanoseconds * 1e-9
        if age > max_age_s:
            raise NoImage('the latest image on %s is %.1f s old (limit %.1f s): is the camera '
                          'still publishing?' % (topic, age, max_age_s))
        try:
            return StampedImage(to_rgb(msg), msg.header)
        except ValueError as error:
            raise NoImage(str(error)) from None
