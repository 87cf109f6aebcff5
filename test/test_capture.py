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

"""Frame sources of the camera node, without ROS."""

import cv2
import numpy as np
import pytest

from pointing_teach.capture import open_source, resize, SourceError


def _frames(count: int, height: int = 24, width: int = 32):
    rng = np.random.default_rng(3)
    return [rng.integers(0, 256, (height, width, 3), dtype=np.uint8) for _ in range(count)]


def _read_all(source):
    frames = []
    while (frame := source.read()) is not None:
        frames.append(frame)
    return frames


def test_folder_in_name_order_skips_corrupt_files_with_a_warning(tmp_path):
    frames = _frames(3)
    for index, frame in zip((2, 0, 1), frames):
        cv2.imwrite(str(tmp_path / ('frame%02d.png' % index)), frame)
    (tmp_path / 'frame01b.png').write_bytes(b'\x89PNG not really')
    (tmp_path / 'notes.txt').write_text('ignored')
    warnings = []
    source = open_source(str(tmp_path), warn=warnings.append)
    got = _read_all(source)
    assert [f.tolist() for f in got] == [frames[i].tolist() for i in (1, 2, 0)]
    assert len(warnings) == 1 and 'frame01b.png' in warnings[0]
    source.rewind()
    np.testing.assert_array_equal(source.read(), frames[1])


def test_video_file_frames_equal_the_written_pixels(tmp_path):
    path = str(tmp_path / 'clip.avi')
    frames = _frames(4)
    writer = cv2.VideoWriter(path, cv2.VideoWriter_fourcc(*'FFV1'), 10, (32, 24))
    for frame in frames:
        writer.write(frame)
    writer.release()
    source = open_source(path)
    assert [f.tolist() for f in _read_all(source)] == [f.tolist() for f in frames]
    source.rewind()
    np.testing.assert_array_equal(source.read(), frames[0])
    source.close()


def test_still_image_is_one_frame_per_pass(tmp_path):
    frame = _frames(1)[0]
    cv2.imwrite(str(tmp_path / 'still.png'), frame)
    source = open_source(str(tmp_path / 'still.png'))
    assert len(_read_all(source)) == 1
    source.rewind()
    np.testing.assert_array_equal(source.read(), frame)


@pytest.mark.parametrize('spec,message', [
    ('/no/such/file.avi', 'does not exist'),
    ('/dev/video-none', 'cannot open camera'),
])
def test_sources_that_cannot_be_opened_say_why(spec, message):
    with pytest.raises(SourceError, match=message):
        open_source(spec)


def test_empty_folder_and_unreadable_image_are_refused(tmp_path):
    with pytest.raises(SourceError, match='holds no images'):
        open_source(str(tmp_path))
    (tmp_path / 'bad.png').write_bytes(b'broken')
    with pytest.raises(SourceError, match='not a readable image'):
        open_source(str(tmp_path / 'bad.png'))


def test_synthetic_pattern_has_the_requested_size_and_moves():
    source = open_source('synthetic', 64, 48)
    first, second = source.read(), source.read()
    assert first.shape == (48, 64, 3) and first.dtype == np.uint8
    assert not np.array_equal(first, second)


def test_resize_keeps_the_aspect_when_one_side_is_zero():
    frame = np.zeros((48, 64, 3), np.uint8)
    assert resize(frame, 32, 0).shape == (24, 32, 3)
    assert resize(frame, 0, 24).shape == (24, 32, 3)
    assert resize(frame, 0, 0) is frame
    assert resize(frame, 10, 10).shape == (10, 10, 3)
