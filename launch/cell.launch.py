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

"""Launch the cell as separate processes: ``ros2 launch pointing_teach cell.launch.py``.

``hardware:=false`` (the default) runs the simulated cell; ``hardware:=true`` the camera and the
Magician; ``console:=false`` leaves out the operator's web console. Each node reads its parameter
file from the package's config/ folder; pass your own
with ``<node>_params:=/path/to/file.yaml``. As ``cell`` does, the simulated cell keeps its objects,
calibration and camera intrinsics under ``$ROS_HOME/pointing_teach/sim``, apart from a real cell's,
so a simulation never overwrites a real calibration.
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.conditions import IfCondition, UnlessCondition
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

PACKAGE = 'pointing_teach'
# The nodes of both cells, and when they run: 'sim' only simulated, 'hw' only hardware,
# 'console' unless console:=false.
NODES = [('sim_cell', 'sim'), ('camera', 'hw'), ('dobot', None), ('localizer', None),
         ('finder', None), ('calibration', None), ('console', 'console')]
STATE = os.path.join(os.environ.get('ROS_HOME') or os.path.expanduser('~/.ros'), PACKAGE)
SIM_ARM_PORT = os.path.join(STATE, 'sim_magician')
# The simulated cell's files, relative to STATE/sim (cell.sim_state_overrides has the same).
SIM_STATE_FILES = {
    'localizer': {'library_dir': 'objects', 'calibration_file': 'calibration.yaml'},
    'finder': {'library_dir': 'objects', 'calibration_file': 'calibration.yaml'},
    'calibration': {'calibration_file': 'calibration.yaml',
                    'camera_info_file': 'camera_info/${NAME}.yaml'},
}


def generate_launch_description() -> LaunchDescription:
    """Declare the arguments and the nodes of the cell."""
    config = os.path.join(get_package_share_directory(PACKAGE), 'config')
    hardware = LaunchConfiguration('hardware')
    actions = [DeclareLaunchArgument('hardware', default_value='false',
                                     description='true: real camera and Magician'),
               DeclareLaunchArgument('console', default_value='true',
                                     description="false: no operator's web console")]
    for name, only in NODES:
        params = LaunchConfiguration(name + '_params')
        actions.append(DeclareLaunchArgument(
            name + '_params', default_value=os.path.join(config, name + '.yaml'),
            description='parameter file of the %s node' % name))
        condition = {'sim': UnlessCondition(hardware), 'hw': IfCondition(hardware),
                     'console': IfCondition(LaunchConfiguration('console'))}.get(only)
        in_simulation = {key: os.path.join(STATE, 'sim', path)
                         for key, path in SIM_STATE_FILES.get(name, {}).items()}
        if name == 'dobot':
            in_simulation['port'] = SIM_ARM_PORT  # the emulator behind sim_cell's link
        if in_simulation:
            actions.append(Node(package=PACKAGE, executable=name, name=name,
                                parameters=[params, in_simulation],
                                condition=UnlessCondition(hardware), output='screen'))
            condition = IfCondition(hardware)
        actions.append(Node(package=PACKAGE, executable=name, name=name, parameters=[params],
                            condition=condition, output='screen'))
    return LaunchDescription(actions)
