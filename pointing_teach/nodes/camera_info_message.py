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

"""sensor_msgs/CameraInfo from a :class:`~pointing_teach.camera_info.CameraCalibration`."""

from sensor_msgs.msg import CameraInfo
from std_msgs.msg import Header

from pointing_teach.camera_info import CameraCalibration


def to_camera_info(calibration: CameraCalibration, header: Header) -> CameraInfo:
    """Return the calibration as CameraInfo with ``header``, unbinned and without an ROI.

    A camera publishes it with the header of the image it describes, as image_geometry and
    image_proc pair them by stamp.
    """
    return CameraInfo(header=header, width=calibration.width, height=calibration.height,
                      distortion_model=calibration.distortion_model, d=list(calibration.d),
                      k=calibration.k, r=calibration.r, p=calibration.p)


def from_camera_info(msg: CameraInfo, camera_name: str = 'camera') -> CameraCalibration:
    """Return the calibration a CameraInfo carries; CameraInfoError when it holds none.

    An uncalibrated camera publishes K all zeros, which CameraCalibration refuses.
    """
    return CameraCalibration(width=int(msg.width), height=int(msg.height),
                             camera_name=camera_name, k=tuple(float(v) for v in msg.k),
                             distortion_model=str(msg.distortion_model),
                             d=tuple(float(v) for v in msg.d), r=tuple(float(v) for v in msg.r),
                             p=tuple(float(v) for v in msg.p))
