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

"""The ``sim_cell`` node: a simulated top-down camera and an emulated Magician sharing one world.

It replaces both pieces of hardware: ``image_raw`` shows the simulated table, ``camera_info``
beside it the simulated camera's true intrinsics, and the emulated arm's pty (symlinked at
``emulator_link``) is what the ``dobot`` node opens as its port. When the emulated cup switches
on over an object the object is attached and moves with the tool.
"""

import json
import os
from typing import List, Optional

from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import CameraInfo, Image
from std_srvs.srv import SetBool, Trigger

from pointing_teach.library import ros_home
from pointing_teach.nodes.camera_info_message import to_camera_info
from pointing_teach.nodes.guard import GuardedNode
from pointing_teach.nodes.image_codec import array_to_image
from pointing_teach.nodes.parameters import declare_parameters, NodeUsage, ParameterTable
from pointing_teach.nodes.runtime import run_node, StartupError
from pointing_teach.robot.emulator import MagicianEmulator
from pointing_teach.sim.world import SimWorld


READ_ONLY = {'read_only': True}
PARAMETERS: ParameterTable = {
    'fps': (10.0, 'Rate of the simulated camera, Hz', READ_ONLY),
    'frame_id': ('camera_optical', 'frame_id of the published images', READ_ONLY),
    'seed': (0, 'Seed of the world: layout, pointing, shuffles, noise', READ_ONLY),
    'split': ('test', "Emoji split on the table: 'test' (held out from training) or 'train'",
              READ_ONLY),
    'noise_sigma': (2.0, 'Camera pixel noise, grey levels', READ_ONLY),
    'emulator_link': ('', "Symlink to the emulated arm's pty, the dobot node's port (empty = "
                      '$ROS_HOME/pointing_teach/sim_magician)', READ_ONLY),
    'emulator_time_scale': (1.0, 'Emulated motion time factor (1.0 real time, 0.1 ten times '
                            'faster)', READ_ONLY),
}
USAGE = NodeUsage('sim_cell', __doc__, PARAMETERS)


def default_emulator_link() -> str:
    """Return where the emulated arm's port is linked by default: under ROS_HOME."""
    return str(ros_home() / 'pointing_teach' / 'sim_magician')


class SimCellNode(GuardedNode):
    """Publish the simulated camera, host the emulated arm, and serve the ``sim/*`` services."""

    def __init__(self, **kwargs) -> None:
        super().__init__('sim_cell', **kwargs)
        declare_parameters(self, PARAMETERS)

        split = str(self.get_parameter('split').value)
        if split not in ('test', 'train'):
            raise StartupError("split must be 'test' or 'train', not %r" % split)
        try:
            self.emulator = MagicianEmulator(
                time_scale=float(self.get_parameter('emulator_time_scale').value),
                link=self._prepare_link(str(self.get_parameter('emulator_link').value)
                                        or default_emulator_link()))
            self.world = SimWorld.from_font(
                split, seed=int(self.get_parameter('seed').value),
                noise_sigma=float(self.get_parameter('noise_sigma').value), draw_tool=True,
                tool_pose_source=lambda: self.emulator.pose)
            self.emulator.suction_listeners.append(self.world.on_suction_change)
            self.port = self.emulator.start()
        except (OSError, ValueError, RuntimeError) as error:
            raise StartupError('cannot start the simulated cell: %s' % error) from None
        self._frame_id = str(self.get_parameter('frame_id').value)
        qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=2,
                         reliability=ReliabilityPolicy.RELIABLE)
        self._publisher = self.create_publisher(Image, 'image_raw', qos)
        self._info_publisher = self.create_publisher(CameraInfo, 'camera_info', qos)
        self._calibration = self.world.camera.calibration()
        group = MutuallyExclusiveCallbackGroup()
        self.create_timer(1.0 / float(self.get_parameter('fps').value), self._publish,
                          callback_group=group)
        services = MutuallyExclusiveCallbackGroup()
        self.create_service(Trigger, 'sim/point_at', self._point_at, callback_group=services)
        self.create_service(Trigger, 'sim/shuffle', self._shuffle, callback_group=services)
        self.create_service(SetBool, 'sim/show_board', self._show_board,
                            callback_group=services)
        self.create_service(Trigger, 'sim/truth', self._truth, callback_group=services)
        self.get_logger().info('simulated cell up: camera on %s, emulated Magician on %s' % (
            self._publisher.topic_name, self.port))

    @staticmethod
    def _prepare_link(link: str) -> str:
        """Return the link path after removing a stale link a previous run left behind."""
        os.makedirs(os.path.dirname(os.path.abspath(link)), exist_ok=True)
        if os.path.islink(link):
            os.unlink(link)
        return link

    def _publish(self) -> None:
        # Stamped when the world is read, as a camera stamps its exposure: a frame stamped
        # after a change to the world (sim/show_board, sim/shuffle) shows it.
        stamp = self.get_clock().now().to_msg()
        msg = array_to_image(self.world.render(), 'rgb8')
        msg.header.stamp = stamp
        msg.header.frame_id = self._frame_id
        self._publisher.publish(msg)
        self._info_publisher.publish(to_camera_info(self._calibration, msg.header))

    def _point_at(self, request: Trigger.Request, response: Trigger.Response):
        try:
            name = self.world.point_at()
        except RuntimeError as error:
            response.success, response.message = False, str(error)
            return response
        response.success = True
        response.message = '%s: a hand points at it' % name
        return response

    def _shuffle(self, request: Trigger.Request, response: Trigger.Response):
        try:
            self.world.shuffle()
        except RuntimeError as error:
            response.success, response.message = False, str(error)
            return response
        response.success = True
        response.message = 'rearranged: %s' % ', '.join(self.world.names())
        return response

    def _show_board(self, request: SetBool.Request, response: SetBool.Response):
        self.world.show_board(request.data)
        response.success = True
        response.message = 'chessboard %s' % ('on the table' if request.data else 'taken away')
        return response

    def _truth(self, request: Trigger.Request, response: Trigger.Response):
        response.success = True
        response.message = json.dumps(self.world.truth())
        return response

    def destroy_node(self) -> None:
        """Stop the emulated arm with the node."""
        self.emulator.stop()
        super().destroy_node()


def main(args: Optional[List[str]] = None) -> int:
    """Run the simulated cell."""
    return run_node(SimCellNode, args, USAGE)
