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

"""The ``camera`` node: frames from a device, video, folder, image or test pattern on image_raw."""

import threading
import time
from typing import List, Optional, Tuple

import cv2
from rcl_interfaces.msg import SetParametersResult
from rclpy.parameter import Parameter
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import CameraInfo
from std_msgs.msg import Header

from pointing_teach import camera_info
from pointing_teach.camera_info import CameraCalibration
from pointing_teach.capture import open_source, resize, SourceError
from pointing_teach.nodes.camera_info_message import to_camera_info
from pointing_teach.nodes.guard import GuardedNode
from pointing_teach.nodes.image_publisher import ImagePublisher
from pointing_teach.nodes.parameters import declare_parameters, NodeUsage, ParameterTable
from pointing_teach.nodes.runtime import run_node, StartupError

RELIABILITY = {'reliable': ReliabilityPolicy.RELIABLE,
               'best_effort': ReliabilityPolicy.BEST_EFFORT}
ENCODINGS = ('bgr8', 'rgb8')
REOPEN_PERIOD_S = 1.0
READ_ONLY = {'read_only': True}
PARAMETERS: ParameterTable = {
    'source': ('synthetic', "A device index ('0'), a device path (/dev/video0), a video file, a "
               "folder of images (name order), an image file, or 'synthetic'", READ_ONLY),
    'width': (0, 'Output width in px (0 = the source width; with only height set, keeps the '
              'aspect ratio)', READ_ONLY),
    'height': (0, 'Output height in px (0 = the source height)', READ_ONLY),
    'fps': (30.0, 'Publishing rate in Hz (a device delivers at most its own rate)', READ_ONLY),
    'frame_id': ('camera_optical', 'frame_id of the published images', {}),
    'loop': (True, 'At the end of a video, folder or image: start again (true) or stop '
             'publishing (false; run alone, the node then exits)', {}),
    'encoding': ('bgr8', 'Published encoding: bgr8 or rgb8', READ_ONLY),
    'reliability': ('reliable', 'QoS reliability of image_raw: reliable or best_effort',
                    READ_ONLY),
    'queue_depth': (2, 'QoS history depth of image_raw, in frames', READ_ONLY),
    'publish_compressed': (False, 'Also publish image_raw/compressed (sensor_msgs/'
                           "CompressedImage, JPEG, image_transport's naming), encoded only "
                           'while subscribed', READ_ONLY),
    'open_retry_s': (5.0, 'How long to keep retrying to open a device before giving up, s',
                     READ_ONLY),
    'camera_name': ('camera', 'Name of the camera, ${NAME} in camera_info_url', READ_ONLY),
    'camera_info_url': ('', 'Calibration published on camera_info: the YAML that '
                        'camera_calibration writes, a file:// URL or a path, ${ROS_HOME} and '
                        '${NAME} expanded (e.g. file://${ROS_HOME}/camera_info/${NAME}.yaml); '
                        'empty = publish no camera_info', READ_ONLY),
}
USAGE = NodeUsage('camera', __doc__, PARAMETERS)


class CameraNode(GuardedNode):
    """Publish frames of one source on ``image_raw``, stamped at capture."""

    def __init__(self, shutdown_at_end: bool = False, **kwargs) -> None:
        """Open the source named by the parameters; ``shutdown_at_end`` is for the executable.

        At the end of a finite source without ``loop`` the node stops publishing; run on its
        own (``shutdown_at_end``) it also ends the process, while in the cell it leaves the
        other nodes running.
        """
        super().__init__('camera', **kwargs)
        self._shutdown_at_end = shutdown_at_end
        declare_parameters(self, PARAMETERS)

        encoding = self._string('encoding')
        reliability = self._string('reliability')
        fps = self.get_parameter('fps').value
        if encoding not in ENCODINGS:
            raise StartupError('encoding must be one of %s, not %r' % (ENCODINGS, encoding))
        if reliability not in RELIABILITY:
            raise StartupError(
                'reliability must be reliable or best_effort, not %r' % reliability)
        if not fps > 0:
            raise StartupError('fps must be positive, not %r' % fps)
        self._encoding = encoding
        self._calibration = self._load_calibration()
        self._size = (self.get_parameter('width').value, self.get_parameter('height').value)
        try:
            self._source = open_source(
                self._string('source'), *self._size,
                retry_s=self.get_parameter('open_retry_s').value,
                warn=self.get_logger().warning)
        except SourceError as error:
            raise StartupError(str(error)) from None
        self.add_on_set_parameters_callback(self._check_parameters)

        qos = QoSProfile(history=HistoryPolicy.KEEP_LAST,
                         depth=self.get_parameter('queue_depth').value,
                         reliability=RELIABILITY[reliability])
        self._publisher = ImagePublisher(self, 'image_raw', qos,
                                         compressed=self.get_parameter('publish_compressed').value)
        self._info_publisher = (self.create_publisher(CameraInfo, 'camera_info', qos)
                                if self._calibration is not None else None)
        # The timer's read and destroy_node's release never overlap: OpenCV aborts the process
        # when a capture is released under a read.
        self._source_lock = threading.Lock()
        self._closed = False
        self._timer = self.create_timer(1.0 / fps, self._publish_frame)
        self.frames_published = 0
        self.finished = False
        self._lost_since: Optional[float] = None
        self._next_reopen = 0.0
        self.get_logger().info('publishing %s on %s at %.1f Hz' % (
            self._source.description, self._publisher.topic_name, fps))

    def _load_calibration(self) -> Optional[CameraCalibration]:
        """Return the calibration camera_info_url names, or None (said once) without one."""
        url = self._string('camera_info_url')
        if not url:
            self.get_logger().info(
                'no camera_info_url: publishing no camera_info (calibrate the camera and set '
                'camera_info_url to the YAML it writes)')
            return None
        try:
            return camera_info.load(camera_info.resolve_url(url, self._string('camera_name')))
        except camera_info.CameraInfoError as error:
            raise StartupError('camera_info_url: %s' % error) from None

    def _publish_camera_info(self, frame_size: Tuple[int, int], header: Header) -> None:
        """Publish the calibration with the frame's header, if it was made at the frame's size.

        A calibration of another size would put every ray in the wrong place: camera_info_manager
        does not scale one, and neither does this node.
        """
        calibration = self._calibration
        if frame_size != (calibration.width, calibration.height):
            self.get_logger().error(
                'the calibration in camera_info_url is for %dx%d frames but the camera '
                'publishes %dx%d: publishing no camera_info (set width and height to the '
                "calibration's size, or calibrate at this one)" % (
                    calibration.width, calibration.height, *frame_size))
            self._calibration = None
            return
        self._info_publisher.publish(to_camera_info(calibration, header))

    def _string(self, name: str) -> str:
        return str(self.get_parameter(name).value)

    def _check_parameters(self, parameters: List[Parameter]) -> SetParametersResult:
        for parameter in parameters:
            if parameter.name == 'frame_id' and not str(parameter.value):
                return SetParametersResult(successful=False, reason='frame_id must not be empty')
        return SetParametersResult(successful=True)

    def _publish_frame(self) -> None:
        with self._source_lock:
            if not self._closed:
                self._publish_next()

    def _publish_next(self) -> None:
        frame = self._source.read()
        if frame is None and self._source.live:
            self._recover()
            return
        if frame is None and self.get_parameter('loop').value:
            self._source.rewind()
            frame = self._source.read()
        if frame is None:
            self._timer.cancel()
            self.finished = True
            self.get_logger().info('end of %s: stopping' % self._source.description)
            if self._shutdown_at_end:
                self.context.try_shutdown()
            return
        if self._lost_since is not None:
            self.get_logger().info('%s delivers frames again after %.1f s' % (
                self._source.description, time.monotonic() - self._lost_since))
            self._lost_since = None
        stamp = self.get_clock().now().to_msg()
        frame = resize(frame, *self._size)
        if self._encoding == 'rgb8':
            frame = cv2.cvtColor(frame, cv2.COLOR_BGR2RGB)
        header = Header(stamp=stamp, frame_id=self._string('frame_id'))
        self._publisher.publish(frame, self._encoding, header)
        if self._calibration is not None:
            self._publish_camera_info((frame.shape[1], frame.shape[0]), header)
        self.frames_published += 1

    def _recover(self) -> None:
        """Say that the device stopped delivering, and try to reopen it once a second."""
        now = time.monotonic()
        if self._lost_since is None:
            self._lost_since = now
        self.get_logger().warning(
            '%s stopped delivering frames: reopening it (check the cable and that no other '
            'program took it)' % self._source.description, throttle_duration_sec=5.0)
        if now >= self._next_reopen:
            self._next_reopen = now + REOPEN_PERIOD_S
            self._source.reopen()

    def destroy_node(self) -> None:
        """Release the source with the node, after a frame being read."""
        self._timer.cancel()
        with self._source_lock:
            self._closed = True
            self._source.close()
        super().destroy_node()


def main(args: Optional[List[str]] = None) -> int:
    """Run the camera node."""
    return run_node(lambda: CameraNode(shutdown_at_end=True), args, USAGE)
