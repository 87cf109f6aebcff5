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

"""The ``sim_cell`` node: a simulated camera and an emulated Magician sharing one world.

It replaces both pieces of hardware: ``image_raw`` shows the simulated table, ``camera_info``
beside it the simulated camera's true intrinsics and lens distortion, and the emulated arm's pty
(symlinked at ``emulator_link``) is what the ``dobot`` node opens as its port. When the emulated
cup switches on over an object the object is attached and moves with the tool. ``world`` picks
the ideal world (a camera almost straight down at the model's training scale, upright objects,
one light) or the realistic one (a tilted wide-angle webcam, objects of a size in mm at any yaw,
drifting light); the camera_*, lens, light and object parameters shape only the realistic one.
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
from pointing_teach.sim.camera import Mount, VirtualCamera
from pointing_teach.sim.world import Realism, SimWorld

WORLDS = ('ideal', 'realistic')
# Frames per second of each world's camera: a webcam's 30, and the ideal world's lighter 10.
WORLD_FPS = {'ideal': 10.0, 'realistic': 30.0}
_MOUNT, _REALISM = Mount(), Realism()


READ_ONLY = {'read_only': True}
PARAMETERS: ParameterTable = {
    'world': ('ideal', "The simulated world: 'ideal' (today's easy one) or 'realistic'",
              READ_ONLY),
    'fps': (0.0, "Rate of the simulated camera, Hz (0 = the world's: ideal 10, realistic 30)",
            READ_ONLY),
    'frame_id': ('camera_optical', 'frame_id of the published images', READ_ONLY),
    'seed': (0, 'Seed of the world: layout, pointing, shuffles, noise', READ_ONLY),
    'split': ('test', "Emoji split on the table: 'test' (held out from training) or 'train'",
              READ_ONLY),
    'noise_sigma': (2.0, 'Camera pixel noise, grey levels', READ_ONLY),
    'emulator_link': ('', "Symlink to the emulated arm's pty, the dobot node's port (empty = "
                      '$ROS_HOME/pointing_teach/sim_magician)', READ_ONLY),
    'emulator_time_scale': (1.0, 'Emulated motion time factor (1.0 real time, 0.1 ten times '
                            'faster)', READ_ONLY),
    'image_width': (_MOUNT.size[0], 'Realistic world: frame width, px', READ_ONLY),
    'image_height': (_MOUNT.size[1], 'Realistic world: frame height, px', READ_ONLY),
    'camera_height_mm': (_MOUNT.height_mm, 'Realistic world: camera height above the table '
                         'where its optical axis meets it, mm', READ_ONLY),
    'camera_tilt_deg': (_MOUNT.tilt_deg, 'Realistic world: camera tilt off vertical, deg (0-60)',
                        READ_ONLY),
    'camera_fov_deg': (_MOUNT.fov_deg, "Realistic world: the pinhole's horizontal field of "
                       'view, deg (the barrel lens sees more at the corners)', READ_ONLY),
    'camera_centre_mm': (list(_MOUNT.centre_mm), 'Realistic world: robot (x, y) where the '
                         'optical axis meets the table, mm', READ_ONLY),
    'lens_distortion': (list(_MOUNT.distortion), 'Realistic world: plumb_bob k1, k2, p1, p2, k3 '
                        'of the lens (published on camera_info)', READ_ONLY),
    'object_size_mm': (list(_REALISM.object_size_mm), "Realistic world: range of the objects' "
                       'longer side, mm', READ_ONLY),
    'exposure_drift': (_REALISM.exposure_drift, "Realistic world: the light's exposure changes "
                       'by up to this factor between scenes (0.3 = +-30 %)', READ_ONLY),
    'white_balance_drift': (_REALISM.white_balance_drift, 'Realistic world: each colour '
                            "channel's gain changes by up to this factor between scenes",
                            READ_ONLY),
    'vignetting': (_REALISM.vignetting, 'Realistic world: light lost at the frame corners '
                   '(0-1)', READ_ONLY),
    'shot_noise': (_REALISM.shot_noise, "Realistic world: sensor noise's growth with "
                   'brightness (sigma += shot_noise * sqrt(level))', READ_ONLY),
    'hand_shadow': (_REALISM.shadow, "Realistic world: light taken by the hand's soft shadow "
                    '(0-1)', READ_ONLY),
    'jpeg_quality': (_REALISM.jpeg_quality, 'Realistic world: 1-100 compresses each frame as '
                     'an MJPEG webcam does, 0 off', READ_ONLY),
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
        world = str(self.get_parameter('world').value)
        if world not in WORLDS:
            raise StartupError('world must be %s, not %r'
                               % (' or '.join(map(repr, WORLDS)), world))
        try:
            realism = self._realism() if world == 'realistic' else None
            camera = VirtualCamera.mounted(self._mount()) if realism else VirtualCamera()
            self.emulator = MagicianEmulator(
                time_scale=float(self.get_parameter('emulator_time_scale').value),
                link=self._prepare_link(str(self.get_parameter('emulator_link').value)
                                        or default_emulator_link()))
            self.world = SimWorld.from_font(
                split, seed=int(self.get_parameter('seed').value),
                noise_sigma=float(self.get_parameter('noise_sigma').value), draw_tool=True,
                tool_pose_source=lambda: self.emulator.pose, camera=camera, realism=realism)
            self.emulator.suction_listeners.append(self.world.on_suction_change)
            self.port = self.emulator.start()
        except (OSError, ValueError, TypeError, RuntimeError) as error:
            raise StartupError('cannot start the simulated cell: %s' % error) from None
        self._frame_id = str(self.get_parameter('frame_id').value)
        qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=2,
                         reliability=ReliabilityPolicy.RELIABLE)
        self._publisher = self.create_publisher(Image, 'image_raw', qos)
        self._info_publisher = self.create_publisher(CameraInfo, 'camera_info', qos)
        self._calibration = self.world.camera.calibration()
        group = MutuallyExclusiveCallbackGroup()
        fps = float(self.get_parameter('fps').value) or WORLD_FPS[world]
        if fps < 0:
            raise StartupError("fps must be positive (or 0 for the world's rate), not %g" % fps)
        self.timer_period_s = 1.0 / fps
        self.create_timer(self.timer_period_s, self._publish, callback_group=group)
        services = MutuallyExclusiveCallbackGroup()
        self.create_service(Trigger, 'sim/point_at', self._point_at, callback_group=services)
        self.create_service(Trigger, 'sim/point_again', self._point_again,
                            callback_group=services)
        self.create_service(Trigger, 'sim/shuffle', self._shuffle, callback_group=services)
        self.create_service(SetBool, 'sim/show_board', self._show_board,
                            callback_group=services)
        self.create_service(Trigger, 'sim/truth', self._truth, callback_group=services)
        self.create_service(Trigger, 'sim/move_board', self._move_board, callback_group=services)
        self.get_logger().info('simulated cell up: the %s world, camera on %s at %g Hz, emulated '
                               'Magician on %s' % (world, self._publisher.topic_name, fps,
                                                   self.port))

    def _mount(self) -> Mount:
        value = self.get_parameter
        return Mount(size=(int(value('image_width').value), int(value('image_height').value)),
                     height_mm=float(value('camera_height_mm').value),
                     tilt_deg=float(value('camera_tilt_deg').value),
                     fov_deg=float(value('camera_fov_deg').value),
                     centre_mm=tuple(float(v) for v in value('camera_centre_mm').value),
                     distortion=tuple(float(v) for v in value('lens_distortion').value))

    def _realism(self) -> Realism:
        value = self.get_parameter
        return Realism(object_size_mm=tuple(float(v) for v in value('object_size_mm').value),
                       exposure_drift=float(value('exposure_drift').value),
                       white_balance_drift=float(value('white_balance_drift').value),
                       vignetting=float(value('vignetting').value),
                       shot_noise=float(value('shot_noise').value),
                       jpeg_quality=int(value('jpeg_quality').value),
                       shadow=float(value('hand_shadow').value))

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

    def _point_again(self, request: Trigger.Request, response: Trigger.Response):
        try:
            name = self.world.point_again()
        except (LookupError, RuntimeError) as error:
            response.success, response.message = False, str(error)
            return response
        response.success = True
        response.message = '%s: the hand points at it again, placed anew' % name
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

    def _move_board(self, request: Trigger.Request, response: Trigger.Response):
        try:
            index, placement = self.world.move_board()
        except ValueError as error:
            response.success, response.message = False, str(error)
            return response
        response.success = True
        response.message = ('chessboard held at view %d of %d: turned %.0f deg, tilted %.0f deg '
                            'out of the table' % (index + 1, len(self.world.board_placements),
                                                  placement.yaw_deg, placement.tilt_deg))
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
    """Run the simulated cell, its callbacks one at a time.

    None of them waits: a frame is rendered in 7-10 ms, and the services change the world
    under the same lock (the emulated arm serves its pty on a thread of its own). A
    multithreaded executor cost 53-56 % of a core at 30 fps, one at a time 48-50 %.
    """
    return run_node(SimCellNode, args, USAGE, one_at_a_time=True)
