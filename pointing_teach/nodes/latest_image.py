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

"""The newest ``image_raw`` frame, kept for services that work on "the latest image".

The subscription takes the reliability of the topic's publishers, as ``ros2 topic echo`` does
(ros2cli's QoS adaptation): reliable when every publisher is reliable, best effort otherwise.
A best-effort subscription would match a reliable publisher too, but then the middleware never
repeats a lost fragment: a large frame whose fragment is dropped is lost, and a very large one
(5000x5000) never arrives at all. The publishers are looked at every ``MATCH_PERIOD_S``, so a
camera started (or restarted with other QoS) later is matched too.

The subscription is made only once a publisher is known, not beforehand at a guessed
reliability: replacing a subscription that frames already reach, right after a node started,
was followed by the node's spin thread blocking for good inside ``take_message`` (with the GIL
held) in about 1 of 20 starts of the cell's processes on a loaded machine.
"""

import collections
import threading
from typing import Callable, Deque, List, NamedTuple, Optional, Tuple

import cv2
import numpy as np
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.time import Time
from sensor_msgs.msg import Image
from std_msgs.msg import Header

from pointing_teach.nodes.image_codec import image_to_array
from pointing_teach.still_frames import still_mean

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


MATCH_PERIOD_S = 0.25  # a graph query: the first frame waits at most this after discovery
QUEUE_DEPTH = 10  # frames queued while the executor is busy (a third of a second at 30 fps)
MAX_STILL_FRAMES = 8  # the most frames get() averages: kept as the messages that came


def matching_reliability(publishers: List[ReliabilityPolicy],
                         current: Optional[ReliabilityPolicy]) -> Optional[ReliabilityPolicy]:
    """Return the reliability that receives every frame of ``publishers``.

    Reliable when all of them are reliable, best effort when any is not (a reliable
    subscription cannot match a best-effort publisher); ``current`` when there are none.
    """
    if not publishers:
        return current
    if all(policy == ReliabilityPolicy.RELIABLE for policy in publishers):
        return ReliabilityPolicy.RELIABLE
    return ReliabilityPolicy.BEST_EFFORT


def _policy_name(policy: ReliabilityPolicy) -> str:
    return 'reliable' if policy == ReliabilityPolicy.RELIABLE else 'best effort'


class LatestImage:
    """Subscribe ``image_raw`` with the publishers' reliability and keep the newest frames.

    Frames are converted when asked for, not on arrival, so a 30 Hz camera costs one copy.
    ``reliability`` fixes the subscription's instead (for comparisons); None matches.
    """

    def __init__(self, node: Node, topic: str = 'image_raw', callback_group=None,
                 reliability: Optional[ReliabilityPolicy] = None) -> None:
        self._node = node
        self._topic = topic
        self._callback_group = callback_group
        self._lock = threading.Lock()
        # The newest frames, oldest first, each with when it arrived.
        self._frames: Deque[Tuple[Image, Time]] = collections.deque(maxlen=MAX_STILL_FRAMES)
        self.frames_received = 0
        self.listeners: List[Callable[[], None]] = []  # called after each new frame
        self.subscription = None
        self.topic_name = node.resolve_topic_name(topic)
        self._reliability: Optional[ReliabilityPolicy] = None
        if reliability is not None:
            self._subscribe(reliability)
        else:
            self._match_publishers()
            node.create_timer(MATCH_PERIOD_S, self._match_publishers,
                              callback_group=callback_group)

    @property
    def reliability(self) -> Optional[ReliabilityPolicy]:
        """The reliability the subscription has now (None before a publisher is known)."""
        return self._reliability

    def _subscribe(self, reliability: ReliabilityPolicy) -> None:
        """(Re)create the subscription; the old one goes after the new one is there."""
        qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=QUEUE_DEPTH,
                         reliability=reliability, durability=DurabilityPolicy.VOLATILE)
        old, self._reliability = self.subscription, reliability
        # No QoS event callbacks: on Jazzy's MultiThreadedExecutor each one makes the spin
        # loop wake several times per frame (2 to 5 times the CPU of the subscription alone).
        self.subscription = self._node.create_subscription(
            Image, self._topic, self._store, qos, callback_group=self._callback_group)
        if old is not None:
            self._node.destroy_subscription(old)

    def _publisher_policies(self) -> List[ReliabilityPolicy]:
        return [info.qos_profile.reliability for info in
                self._node.get_publishers_info_by_topic(self.topic_name)]

    def _match_publishers(self) -> None:
        wanted = matching_reliability(self._publisher_policies(), self._reliability)
        if wanted is not None and wanted != self._reliability:
            self._node.get_logger().info('%s: subscribing %s, as its publishers publish' % (
                self.topic_name, _policy_name(wanted)))
            self._subscribe(wanted)

    def _store(self, msg: Image) -> None:
        with self._lock:
            self._frames.append((msg, self._node.get_clock().now()))
            self.frames_received += 1
        for listener in self.listeners:
            listener()

    def take_pending(self) -> int:
        """Take the frames waiting in the subscription's queue now; return how many.

        They become the newest frames. An executor takes one message per subscription
        per wake-up, so after a long callback the queue holds frames older than the newest
        one the camera sent; a consumer that wants only the newest frame takes them first.
        Listeners are not called for these frames.
        """
        taken: List[Image] = []
        subscription = self.subscription
        if subscription is None:
            return 0
        with subscription.handle:
            while True:
                pending = subscription.handle.take_message(Image, False)
                if pending is None:
                    break
                taken.append(pending[0])
        if taken:
            with self._lock:
                now = self._node.get_clock().now()
                self._frames.extend((msg, now) for msg in taken[-MAX_STILL_FRAMES:])
                self.frames_received += len(taken)
        return len(taken)

    @property
    def received_at(self) -> Optional[Time]:
        """When the newest frame arrived (None before the first)."""
        with self._lock:
            return self._frames[-1][1] if self._frames else None

    @property
    def stamp(self) -> Optional[Time]:
        """The header stamp of the newest frame (None before the first)."""
        with self._lock:
            return Time.from_msg(self._frames[-1][0].header.stamp) if self._frames else None

    def frames_since(self, since: Time) -> int:
        """Return how many of the frames kept are stamped at ``since`` or later."""
        with self._lock:
            return sum(Time.from_msg(msg.header.stamp) >= since for msg, _ in self._frames)

    def get(self, max_age_s: float, frames: int = 1) -> StampedImage:
        """Return the newest frame in RGB, or raise NoImage if none or older than max_age_s.

        ``frames`` > 1: the newest frame averaged with up to ``frames`` - 1 before it, where
        they agree (:func:`~pointing_teach.still_frames.still_mean`): those of its size and
        encoding that arrived within ``max_age_s`` too. The header is the newest frame's.
        The message of NoImage says what was last received and what can keep frames away.
        """
        with self._lock:
            kept = list(self._frames)[-max(1, min(frames, MAX_STILL_FRAMES)):]
        topic = self.topic_name
        if not kept:
            raise NoImage('no image received on %s yet: %s' % (topic, self._diagnosis()))
        msg, received = kept[-1]
        now = self._node.get_clock().now()
        age = (now - received).nanoseconds * 1e-9
        if age > max_age_s:
            raise NoImage('the latest image on %s arrived %.1f s ago (limit %.1f s; %dx%d %s, '
                          'stamped %.3f): %s' % (
                              topic, age, max_age_s, msg.width, msg.height, msg.encoding,
                              Time.from_msg(msg.header.stamp).nanoseconds * 1e-9,
                              self._diagnosis()))
        older = [other for other, at in kept[:-1]
                 if (other.width, other.height, other.encoding) == (
                     msg.width, msg.height, msg.encoding)
                 and (now - at).nanoseconds * 1e-9 <= max_age_s]
        try:
            return StampedImage(still_mean([to_rgb(other) for other in older + [msg]]),
                                msg.header)
        except ValueError as error:
            raise NoImage(str(error)) from None

    def _diagnosis(self) -> str:
        """Say who publishes the topic and what can keep its frames from arriving."""
        policies = self._publisher_policies()
        domain = self._node.context.get_domain_id()
        if not policies:
            return ('no publisher of it is visible on ROS_DOMAIN_ID %d: is the camera (or '
                    'sim_cell) running, with the same ROS_DOMAIN_ID and '
                    'ROS_AUTOMATIC_DISCOVERY_RANGE as this node?' % domain)
        if self._reliability == ReliabilityPolicy.BEST_EFFORT:
            cause = ('a best-effort publisher loses a whole frame when one fragment is lost, '
                     'large frames most often: publish reliable, or check that the publisher '
                     'runs with the Fast DDS profile of pointing_teach (see README)')
        else:
            cause = 'is the camera still publishing?'
        return '%d publisher(s) (%s) on ROS_DOMAIN_ID %d: %s' % (
            len(policies), ', '.join(_policy_name(policy) for policy in policies), domain,
            cause)
