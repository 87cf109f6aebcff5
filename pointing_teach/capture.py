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

"""Frame sources for the camera node: a V4L2 device, a video file, an image folder, a still image.

ROS-free: every source yields BGR uint8 frames (OpenCV's order) from ``read()``, and ``None`` at
the end of a finite stream. ``open_source`` picks the kind from the source string.
"""

import os
import time
from typing import Callable, Optional, Union

import cv2
import numpy as np

IMAGE_EXTENSIONS = ('.png', '.jpg', '.jpeg', '.bmp', '.tif', '.tiff', '.webp', '.pgm', '.ppm')

Warn = Callable[[str], None]


class SourceError(RuntimeError):
    """A source cannot be opened or read; the message says what to do."""


class FrameSource:
    """A stream of BGR frames."""

    description = 'source'
    # A live source (a device) has no end: no frame means a fault to recover from.
    live = False

    def read(self) -> Optional[np.ndarray]:
        """Return the next frame (H, W, 3) uint8 BGR, or None at the end of the stream."""
        raise NotImplementedError

    def rewind(self) -> None:
        """Start the stream again from its first frame (finite sources)."""

    def reopen(self) -> bool:
        """Try once to open a live source again; return whether it is open."""
        return False

    def close(self) -> None:
        """Release the underlying device or file."""


class CaptureSource(FrameSource):
    """A V4L2 device or a video file, read through cv2.VideoCapture."""

    def __init__(self, capture: cv2.VideoCapture, target, description: str, is_device: bool):
        self._capture = capture
        self._target = target
        self.description = description
        self.live = is_device

    def read(self) -> Optional[np.ndarray]:
        """Return the next frame, or None at the end of a file or when a device stops."""
        ok, frame = self._capture.read()
        if not ok or frame is None:
            return None
        if frame.ndim == 2:
            frame = cv2.cvtColor(frame, cv2.COLOR_GRAY2BGR)
        return frame

    def rewind(self) -> None:
        """Seek a video file back to its first frame; a device has no start to go back to."""
        if not self.live:
            self._capture.set(cv2.CAP_PROP_POS_FRAMES, 0)

    def reopen(self) -> bool:
        """Release a device and open it once more (an unplugged V4L2 device fails at once)."""
        if not self.live:
            return False
        self._capture.release()
        self._capture = quiet_capture(self._target)
        return self._capture.isOpened()

    def close(self) -> None:
        """Release the capture."""
        self._capture.release()


class FolderSource(FrameSource):
    """The images of a folder in name order; unreadable files are skipped with a warning."""

    def __init__(self, folder: str, warn: Warn):
        self._paths = sorted(
            os.path.join(folder, name) for name in os.listdir(folder)
            if name.lower().endswith(IMAGE_EXTENSIONS))
        if not self._paths:
            raise SourceError(
                'folder %s holds no images (%s): put frames there or choose another source'
                % (folder, ' '.join(IMAGE_EXTENSIONS)))
        self.description = 'folder %s (%d images)' % (folder, len(self._paths))
        self._next = 0
        self._warn = warn

    def read(self) -> Optional[np.ndarray]:
        """Return the next readable image of the folder, or None after the last one."""
        while self._next < len(self._paths):
            path = self._paths[self._next]
            self._next += 1
            frame = cv2.imread(path, cv2.IMREAD_COLOR)
            if frame is not None:
                return frame
            self._warn('skipping %s: not a readable image (corrupt or truncated?)' % path)
        return None

    def rewind(self) -> None:
        """Go back to the first image."""
        self._next = 0


class StillSource(FrameSource):
    """One image, returned as the only frame of the stream."""

    def __init__(self, path: str):
        self._frame = cv2.imread(path, cv2.IMREAD_COLOR)
        if self._frame is None:
            raise SourceError('%s is not a readable image: check the file' % path)
        self.description = 'image %s' % path
        self._done = False

    def read(self) -> Optional[np.ndarray]:
        """Return the image once per pass."""
        if self._done:
            return None
        self._done = True
        return self._frame.copy()

    def rewind(self) -> None:
        """Make the image available again."""
        self._done = False


class SyntheticSource(FrameSource):
    """A moving test pattern, so the camera node runs with no camera and no file."""

    description = 'synthetic test pattern'

    def __init__(self, width: int, height: int):
        self._width = width or 640
        self._height = height or 480
        self._count = 0

    def read(self) -> np.ndarray:
        """Return the next frame of the pattern: colour bars with a disc that moves."""
        w, h = self._width, self._height
        bars = np.array([[255, 255, 255], [0, 255, 255], [255, 255, 0], [0, 255, 0],
                         [255, 0, 255], [0, 0, 255], [255, 0, 0], [0, 0, 0]], np.uint8)
        frame = bars[(np.arange(w) * len(bars)) // w][np.newaxis].repeat(h, axis=0)
        x = int((self._count * 4) % w)
        cv2.circle(frame, (x, h // 2), max(4, h // 10), (40, 40, 40), -1)
        self._count += 1
        return frame


def quiet_capture(target: Union[int, str]) -> cv2.VideoCapture:
    """Return ``cv2.VideoCapture(target)`` opened without OpenCV's warnings on failure.

    A missing device makes each backend log a warning per try (ten lines for 5 s of retries);
    the caller says once, in its own words, what is wrong.
    """
    level = cv2.utils.logging.getLogLevel()
    cv2.utils.logging.setLogLevel(cv2.utils.logging.LOG_LEVEL_ERROR)
    try:
        return cv2.VideoCapture(target)
    finally:
        cv2.utils.logging.setLogLevel(level)


def _open_capture(target, description: str, is_device: bool, retry_s: float) -> CaptureSource:
    deadline = time.monotonic() + max(0.0, retry_s)
    while True:
        capture = quiet_capture(target)
        if capture.isOpened():
            return CaptureSource(capture, target, description, is_device)
        capture.release()
        if time.monotonic() >= deadline:
            break
        time.sleep(0.5)
    if is_device:
        raise SourceError(
            'cannot open camera %s%s: check that it is plugged in, that no other program holds '
            'it, and that you may read it (group "video")'
            % (description, ' after %.0f s of retries' % retry_s if retry_s > 0 else ''))
    raise SourceError('cannot decode video file %s: check the file and its codec' % description)


def open_source(source: str, width: int = 0, height: int = 0, retry_s: float = 0.0,
                warn: Warn = print) -> FrameSource:
    """Open ``source``: 'synthetic', a device index or /dev path, a folder, an image, a video.

    ``width`` and ``height`` size the synthetic pattern (other sources keep their own size;
    the node resizes). A device is retried for ``retry_s`` seconds. Raises SourceError.
    """
    source = source.strip()
    if source == 'synthetic':
        return SyntheticSource(width, height)
    if source.isdigit():
        return _open_capture(int(source), 'device %s' % source, True, retry_s)
    if source.startswith('/dev/'):
        return _open_capture(source, source, True, retry_s)
    if os.path.isdir(source):
        return FolderSource(source, warn)
    if not os.path.isfile(source):
        raise SourceError(
            'source %r does not exist: give a device index (0), a device path (/dev/video0), '
            'a video file, a folder of images, an image file, or "synthetic"' % source)
    if source.lower().endswith(IMAGE_EXTENSIONS):
        return StillSource(source)
    return _open_capture(source, source, False, 0.0)


def resize(frame: np.ndarray, width: int, height: int) -> np.ndarray:
    """Return ``frame`` at width x height; a side given as 0 follows the aspect ratio."""
    h, w = frame.shape[:2]
    if width <= 0 and height <= 0:
        return frame
    if width <= 0:
        width = round(w * height / h)
    if height <= 0:
        height = round(h * width / w)
    if (width, height) == (w, h):
        return frame
    return cv2.resize(frame, (width, height), interpolation=cv2.INTER_AREA)
