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

"""Round trips and refusals of the sensor_msgs/Image codec."""

import sys

import numpy as np
import pytest

from pointing_teach.nodes.image_codec import array_to_image, ENCODINGS, image_to_array


def _sample(encoding: str, height: int, width: int) -> np.ndarray:
    fmt = ENCODINGS[encoding]
    shape = (height, width) if fmt.channels == 1 else (height, width, fmt.channels)
    rng = np.random.default_rng(7)
    if fmt.dtype.kind == 'f':
        return rng.normal(size=shape).astype(fmt.dtype)
    info = np.iinfo(fmt.dtype)
    return rng.integers(info.min, info.max, size=shape, dtype=fmt.dtype, endpoint=True)


@pytest.mark.parametrize('encoding', sorted(ENCODINGS))
@pytest.mark.parametrize('height,width', [(4, 6), (3, 7), (1, 1)])
def test_round_trip_every_encoding(encoding, height, width):
    array = _sample(encoding, height, width)
    msg = array_to_image(array, encoding)
    assert (msg.height, msg.width, msg.encoding) == (height, width, encoding)
    assert msg.step * msg.height == len(msg.data)
    decoded = image_to_array(msg)
    assert decoded.dtype == array.dtype.newbyteorder('=')
    np.testing.assert_array_equal(decoded, array)


def test_decode_is_a_view_of_the_message_buffer():
    msg = array_to_image(_sample('bgr8', 5, 8), 'bgr8')
    decoded = image_to_array(msg)
    msg.data[0] = (msg.data[0] + 1) % 256
    assert decoded[0, 0, 0] == msg.data[0]


@pytest.mark.parametrize('encoding', ['rgb8', 'mono8', 'mono16', '32FC1'])
def test_padded_rows_are_cropped_to_width(encoding):
    array = _sample(encoding, 5, 7)
    msg = array_to_image(array, encoding)
    row = msg.step
    padding = 5
    rows = [bytes(msg.data[r * row:(r + 1) * row]) + b'\xee' * padding for r in range(5)]
    msg.step = row + padding
    msg.data = b''.join(rows)
    np.testing.assert_array_equal(image_to_array(msg), array)


@pytest.mark.parametrize('encoding', ['mono16', '16UC1', '32FC1'])
def test_other_byte_order_is_honoured(encoding):
    array = _sample(encoding, 3, 5)
    msg = array_to_image(array, encoding)
    foreign = '>' if sys.byteorder == 'little' else '<'
    msg.data = array.astype(array.dtype.newbyteorder(foreign)).tobytes()
    msg.is_bigendian = foreign == '>'
    decoded = image_to_array(msg)
    assert decoded.dtype.isnative
    np.testing.assert_array_equal(decoded, array)


def test_big_endian_16_bit_known_bytes():
    msg = array_to_image(np.zeros((1, 2), np.uint16), 'mono16')
    msg.is_bigendian = True
    msg.data = bytes([0x01, 0x02, 0xAB, 0xCD])
    assert image_to_array(msg).tolist() == [[0x0102, 0xABCD]]


def test_short_data_is_refused_with_the_sizes():
    msg = array_to_image(_sample('bgr8', 4, 4), 'bgr8')
    msg.data = bytes(msg.data[:-1])
    with pytest.raises(ValueError, match='truncated'):
        image_to_array(msg)


def test_step_smaller_than_a_row_is_refused():
    msg = array_to_image(_sample('rgb8', 4, 4), 'rgb8')
    msg.step = 11
    with pytest.raises(ValueError, match='smaller than one row'):
        image_to_array(msg)


def test_unknown_encoding_is_refused_with_the_supported_list():
    msg = array_to_image(_sample('rgb8', 2, 2), 'rgb8')
    msg.encoding = 'yuv422'
    with pytest.raises(ValueError, match="unsupported image encoding 'yuv422'.*bgr8"):
        image_to_array(msg)


@pytest.mark.parametrize('array,encoding', [
    (np.zeros((2, 2, 3), np.float32), 'rgb8'),
    (np.zeros((2, 2), np.uint8), 'bgr8'),
    (np.zeros((2, 2, 4), np.uint8), 'rgb8'),
    (np.zeros((2, 2, 3), np.uint8), 'mono8'),
])
def test_encode_refuses_arrays_that_do_not_fit(array, encoding):
    with pytest.raises(ValueError, match=encoding):
        array_to_image(array, encoding)


def test_encode_accepts_non_contiguous_views():
    array = _sample('bgr8', 6, 8)[:, ::2]
    np.testing.assert_array_equal(image_to_array(array_to_image(array, 'bgr8')), array)
