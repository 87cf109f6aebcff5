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

"""The one-process ``cell``: it starts each node from the package's parameter files."""

import os

import rclpy
from rclpy.context import Context

from pointing_teach.nodes.cell import (HARDWARE_NODES, package_config_dir,
                                       with_package_parameters)


def test_hardware_nodes_start_from_the_package_files_and_the_user_wins() -> None:
    folder = package_config_dir()
    assert folder is not None and os.path.isfile(os.path.join(folder, 'camera.yaml'))
    args = with_package_parameters(['cell', '--hardware', '--ros-args', '-p',
                                    'dobot:port:=/dev/ttyACM0'], hardware=True)
    assert args[:2] == ['cell', '--ros-args'] and args[-4:] == [
        '--hardware', '--ros-args', '-p', 'dobot:port:=/dev/ttyACM0']
    assert [os.path.basename(a) for a in args if a.endswith('.yaml')] == [
        name + '.yaml' for name in HARDWARE_NODES]
    context = Context()
    rclpy.init(args=args, context=context)
    try:
        nodes = {name: rclpy.create_node(
            name, context=context, automatically_declare_parameters_from_overrides=True)
            for name in ('camera', 'dobot')}
        assert nodes['camera'].get_parameter('source').value == '0'  # config/camera.yaml
        assert nodes['dobot'].get_parameter('port').value == '/dev/ttyACM0'  # the user's
        for node in nodes.values():
            node.destroy_node()
    finally:
        context.try_shutdown()
