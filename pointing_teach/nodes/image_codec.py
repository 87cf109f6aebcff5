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

"""sensor_msgs/Image <-> numpy without cv_bridge.

Decoding is a zero-copy view of the message buffer (rows strided by ``step``, so padded rows
need no copy); only data in the other byte order than the host's is copied, into native order.
Encoding hands the array's bytes to the message in one piece, never element by element.
Multi-channel images are (height, width, channels); single-channel ones are (height, width).
"""

import sys
from typing import Dict, NamedTuple, Optional

import numpy as np
from sensor_msgs.msg import Image
from std_msgs.msg import Header


class PixelFormat(NamedTuple):
    """How one ROS image encoding lays out a pixel."""

    dtype: np.dtype
    channels: int


ENCODINGS: Dict[str, PixelFormat] = {
    'rgb8': PixelFormat(np.dtype(np.uint8), 3),
    'bgr8': PixelFormat(np.dtype(np.uint8), 3),
    'rgba8': PixelFormat(np.dtype(np.uint8), 4),
    'bgra8': PixelFormat(np.dtype(np.uint8), 4),
    'mono8': PixelFormat(np.dtype(np.uint8), 1),
    'mono16': PixelFormat(np.dtype(np.uint16), 1),
    '8UC1': PixelFormat(np.dtype(np.uint8), 1),
    '8UC3': PixelFormat(np.dtype(np.uint8), 3),
    '8UC4': PixelFormat(np.dtype(np.uint8), 4),
    '16UC1': PixelFormat(np.dtype(np.uint16), 1),
    '16SC1': PixelFormat(np.dtype(np.int16), 1),
    '32FC1': PixelFormat(np.dtype(np.float32), 1),
    '64FC1': PixelFormat(np.dtype(np.float64), 1),
}

_HOST_IS_BIGENDIAN = sys.byteorder == 'big'


def pixel_format(encoding: str) -> PixelFormat:
    """Return the layout of ``encoding``, or raise ValueError naming the supported ones."""
    try:
        return ENCODINGS[encoding]
    except KeyError:
        raise ValueError(
            'unsupported image encoding %r: use one of %s'
            % (encoding, ', '.join(sorted(ENCODINGS)))) from None


def image_to_array(msg: Image) -> np.ndarray:
    """Return the pixels of ``msg`` as an array viewing its buffer.

    The view is only valid while the message is alive: copy it to keep it past a callback.
    Raises ValueError when the encoding is unknown, ``step`` is shorter than a row, or the data
    is shorter than ``step * height``.
    """
    fmt = pixel_format(msg.encoding)
    pixel_bytes = fmt.dtype.itemsize * fmt.channels
    row_bytes = msg.width * pixel_bytes
    if msg.step < row_bytes:
        raise ValueError(
            'image step %d is smaller than one row (%d px x %d bytes = %d bytes) for %s: '
            'the publisher filled step wrongly' % (
                msg.step, msg.width, pixel_bytes, row_bytes, msg.encoding))
    needed = msg.step * msg.height
    if len(msg.data) < needed:
        raise ValueError(
            'image data holds %d bytes but step x height = %d x %d needs %d: the message is '
            'truncated' % (len(msg.data), msg.step, msg.height, needed))
    dtype = fmt.dtype.newbyteorder('>' if msg.is_bigendian else '<')
    shape = (msg.height, msg.width, fmt.channels)
    strides = (msg.step, pixel_bytes, fmt.dtype.itemsize)
    if msg.height == 0 or msg.width == 0:
        array = np.zeros(shape, dtype)
    else:
        buffer = np.frombuffer(msg.data, dtype=np.uint8, count=needed)
        array = np.ndarray(shape, dtype=dtype, buffer=buffer, strides=strides)
    if fmt.dtype.itemsize > 1 and bool(msg.is_bigendian) != _HOST_IS_BIGENDIAN:
        array = array.astype(fmt.dtype.newbyteorder('='))
    return array[:, :, 0] if fmt.channels == 1 else array


def array_to_image(array: np.ndarray, encoding: str,
                   header: Optional[Header] = None) -> Image:
    """Return an Image holding ``array`` in ``encoding``, with ``header`` copied when given.

    Raises ValueError when the array's dtype or shape does not fit the encoding.
    """
    fmt = pixel_format(encoding)
    if array.dtype.newbyteorder('=') != fmt.dtype:
        raise ValueError('%s needs %s pixels, got %s' % (encoding, fmt.dtype, array.dtype))
    channels = 1 if array.ndim == 2 else array.shape[2] if array.ndim == 3 else -1
    if channels != fmt.channels:
        raise ValueError(
            '%s needs an array of shape (height, width%s), got %s' % (
                encoding, '' if fmt.channels == 1 else ', %d' % fmt.channels, array.shape))
    array = np.ascontiguousarray(array, dtype=fmt.dtype.newbyteorder('='))
    msg = Image()
    if header is not None:
        msg.header = header
    msg.height, msg.width = int(array.shape[0]), int(array.shape[1])
    msg.encoding = encoding
    msg.is_bigendian = _HOST_IS_BIGENDIAN
    msg.step = msg.width * fmt.channels * fmt.dtype.itemsize
    msg.data = array.tobytes()
    return msg
