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

"""An image topic and its JPEG twin ``<topic>/compressed``, named as image_transport names them.

A viewer on a slow link (rqt_image_view, a web page, ``ros2 bag``) subscribes
``<topic>/compressed``: sensor_msgs/CompressedImage whose ``format`` follows
compressed_image_transport, ``"<encoding>; jpeg compressed bgr8"`` (``mono8`` for grey
images), the data a JPEG file. It is encoded only while someone subscribes, as
image_transport publishes a transport only to its subscribers.
"""

from typing import Optional

import cv2
import numpy as np
from rclpy.node import Node
from sensor_msgs.msg import CompressedImage, Image
from std_msgs.msg import Header

from pointing_teach.nodes.image_codec import array_to_image

JPEG_QUALITY = 95  # compressed_image_transport's default jpeg_quality
_TO_BGR = {'rgb8': cv2.COLOR_RGB2BGR, 'bgr8': None, 'mono8': None}


def compressed_topic(topic: str) -> str:
    """Return image_transport's name of the compressed transport of ``topic``."""
    return topic.rstrip('/') + '/compressed'


def encode_jpeg(image: np.ndarray, encoding: str, quality: int = JPEG_QUALITY) -> bytes:
    """Return ``image`` (rgb8, bgr8 or mono8) as JPEG bytes.

    Raises ValueError for another encoding or an image JPEG cannot hold.
    """
    if encoding not in _TO_BGR:
        raise ValueError('cannot JPEG-compress %s images: use one of %s'
                         % (encoding, ', '.join(_TO_BGR)))
    code = _TO_BGR[encoding]
    ok, jpeg = cv2.imencode('.jpg', image if code is None else cv2.cvtColor(image, code),
                            [cv2.IMWRITE_JPEG_QUALITY, quality])
    if not ok:
        raise ValueError('a %s image of shape %s cannot be JPEG-compressed'
                         % (encoding, image.shape))
    return jpeg.tobytes()


def to_compressed(image: np.ndarray, encoding: str, header: Optional[Header] = None,
                  quality: int = JPEG_QUALITY) -> CompressedImage:
    """Return ``image`` (rgb8, bgr8 or mono8) as a JPEG CompressedImage with ``header``.

    Raises ValueError for another encoding or an image JPEG cannot hold.
    """
    data = encode_jpeg(image, encoding, quality)
    msg = CompressedImage()
    if header is not None:
        msg.header = header
    msg.format = '%s; jpeg compressed %s' % (encoding, 'mono8' if encoding == 'mono8' else 'bgr8')
    msg.data = data
    return msg


def decode_compressed(msg: CompressedImage) -> np.ndarray:
    """Return the pixels of a JPEG or PNG CompressedImage: (H, W, 3) BGR or (H, W) grey.

    Raises ValueError when the data is not an image OpenCV can decode.
    """
    image = cv2.imdecode(np.frombuffer(msg.data, np.uint8), cv2.IMREAD_UNCHANGED)
    if image is None:
        raise ValueError('the %d bytes of this CompressedImage (format %r) are not an image'
                         % (len(msg.data), msg.format))
    return image


class ImagePublisher:
    """Publish an image topic, and ``<topic>/compressed`` while anyone subscribes to it."""

    def __init__(self, node: Node, topic: str, qos, compressed: bool = True) -> None:
        """Create the publishers; ``qos`` is a QoSProfile or a history depth, for both."""
        self.raw = node.create_publisher(Image, topic, qos)
        self.compressed = (node.create_publisher(CompressedImage,
                                                 compressed_topic(self.raw.topic_name), qos)
                           if compressed else None)

    @property
    def topic_name(self) -> str:
        """The resolved name of the raw topic."""
        return self.raw.topic_name

    def subscribed(self) -> bool:
        """Whether anyone subscribes to the raw or the compressed topic."""
        return self.raw.get_subscription_count() > 0 or (
            self.compressed is not None and self.compressed.get_subscription_count() > 0)

    def publish(self, image: np.ndarray, encoding: str, header: Header) -> None:
        """Publish ``image`` raw, and JPEG-compressed if the compressed topic has subscribers."""
        self.raw.publish(array_to_image(image, encoding, header))
        if self.compressed is not None and self.compressed.get_subscription_count() > 0:
            self.compressed.publish(to_compressed(image, encoding, header))
