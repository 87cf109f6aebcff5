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


"""The simulated cell and its console in one process, with a driver node and the chromium.

What ``benchmark console`` and the browser tests share.
"""

import os
import threading
import time
from typing import List, Optional, Tuple, TYPE_CHECKING

from geometry_msgs.msg import PointStamped
import rclpy
from rclpy.context import Context
from rclpy.parameter import Parameter
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import Image

from pointing_teach.nodes.cell import build_cell, sim_state_overrides
from pointing_teach.nodes.console_node import stamp_seconds
from pointing_teach.nodes.runtime import (InlineMultiThreadedExecutor, shutdown_executor,
                                          spin_until_shutdown)
from pointing_teach.nodes.trigger_client import call_trigger
from pointing_teach.robot.emulator import MagicianEmulator

if TYPE_CHECKING:  # playwright comes with the test extra alone
    from playwright.sync_api import Browser, Playwright

CHROMIUM = '/usr/bin/chromium'
CHROMIUM_FLAGS = ['--headless', '--no-sandbox', '--disable-gpu', '--disable-background-networking',
                  '--disable-component-update', '--disable-sync', '--no-first-run']
CALL_TIMEOUT_S = 60.0


def launch_chromium(playwright: 'Playwright') -> 'Browser':
    """Start Debian's chromium headless with a fresh profile (Playwright cannot fetch its own)."""
    if not os.path.exists(CHROMIUM):
        raise RuntimeError('%s is missing: apt-get install chromium' % CHROMIUM)
    return playwright.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_FLAGS)


class ConsoleCell:
    """The simulated cell with its console in this process, and a client node to drive it."""

    def __init__(self, state_dir: str, seed: int = 0, time_scale: float = 1.0,
                 token: str = '', fps: float = 10.0) -> None:
        self.context = Context()
        rclpy.init(context=self.context)
        overrides = sim_state_overrides(state_dir)
        overrides['sim_cell'] = [
            Parameter('seed', value=seed), Parameter('fps', value=fps),
            Parameter('emulator_time_scale', value=time_scale),
            Parameter('emulator_link', value=os.path.join(state_dir, 'sim_magician'))]
        overrides['console'] = [Parameter('port', value=0), Parameter('token', value=token)]
        self.nodes = {node.get_name(): node for node in build_cell(
            overrides=overrides, console=True, context=self.context)}
        self.client = rclpy.create_node('console_driver', context=self.context)
        self.camera_delays_ms: List[float] = []  # stamp to arrival here, one per frame
        self.client.create_subscription(Image, 'image_raw', self._count_frame,
                                        qos_profile_sensor_data)
        self._position = self.client.create_publisher(PointStamped, 'object_position', 10)
        self.executor = InlineMultiThreadedExecutor(num_threads=8, context=self.context)
        for node in list(self.nodes.values()) + [self.client]:
            self.executor.add_node(node)
        self._spinner = threading.Thread(target=spin_until_shutdown, args=(self.executor,),
                                         daemon=True)
        self._spinner.start()

    @property
    def url(self) -> str:
        """The console page's address (with its token)."""
        return self.nodes['console'].server.url

    @property
    def emulator(self) -> MagicianEmulator:
        """The emulated Magician behind the dobot node."""
        return self.nodes['sim_cell'].emulator

    def _count_frame(self, msg: Image) -> None:
        self.camera_delays_ms.append((time.time() - stamp_seconds(msg)) * 1000.0)

    def call(self, name: str, data: Optional[bool] = None) -> object:
        """Call a Trigger (or, with ``data``, SetBool) service of the cell; return the answer."""
        return call_trigger(self.client, name, data, CALL_TIMEOUT_S)[0]

    def fresh_frame(self) -> None:
        """Wait until the localizer, finder and calibration hold a frame rendered after now."""
        since = self.nodes['sim_cell'].get_clock().now()
        viewers = [self.nodes[name] for name in ('localizer', 'finder', 'calibration')]
        deadline = time.monotonic() + 10.0
        while time.monotonic() < deadline:
            if all(node.latest.stamp is not None and node.latest.stamp >= since
                   for node in viewers):
                return
            time.sleep(0.01)
        raise RuntimeError('the simulated camera stopped publishing')

    def place_target(self, xy_m: Tuple[float, float]) -> None:
        """Publish an ``object_position`` in magician_base, as the calibration node would."""
        msg = PointStamped()
        msg.header.frame_id = 'magician_base'
        msg.header.stamp = self.client.get_clock().now().to_msg()
        msg.point.x, msg.point.y = xy_m
        self._position.publish(msg)

    def close(self) -> None:
        """Stop spinning and destroy every node."""
        shutdown_executor(self.executor, self._spinner)
        for node in [self.client] + list(reversed(list(self.nodes.values()))):
            node.destroy_node()
        self.context.try_shutdown()
