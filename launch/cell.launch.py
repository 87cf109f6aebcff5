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
Magician; ``console:=false`` leaves out the operator's web console. The simulated cell is the
realistic world (``world:=realistic``: a tilted wide-angle webcam, objects at any yaw, drifting
light), whose table view and turns the localizer and the finder are given, as ``cell`` gives
them; ``world:=ideal`` is the easy world the model was trained for. Each node reads its parameter
file from the package's config/ folder; pass your own
with ``<node>_params:=/path/to/file.yaml``. As ``cell`` does, the simulated cell keeps its objects,
calibration and camera intrinsics under ``$ROS_HOME/pointing_teach/sim``, apart from a real cell's,
so a simulation never overwrites a real calibration.
"""

import os
from typing import Dict, List

from ament_index_python.packages import get_package_share_directory
from launch import LaunchContext, LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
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
# Each simulated world's parameters, per node (cell.WORLDS has the same).
_REALISTIC_MODEL = {'object_size_mm': 32.5, 'view_box_mm': [50.0, 400.0, -200.0, 200.0],
                    'turns': 12}
WORLDS = {
    'ideal': {'sim_cell': {'world': 'ideal'}},
    'realistic': {'sim_cell': {'world': 'realistic'}, 'localizer': _REALISTIC_MODEL,
                  'finder': _REALISTIC_MODEL},
}
DEFAULT_WORLD = 'realistic'


def generate_launch_description() -> LaunchDescription:
    """Declare the arguments; the nodes follow from them."""
    config = os.path.join(get_package_share_directory(PACKAGE), 'config')
    actions = [DeclareLaunchArgument('hardware', default_value='false',
                                     description='true: real camera and Magician'),
               DeclareLaunchArgument('console', default_value='true',
                                     description="false: no operator's web console"),
               DeclareLaunchArgument('world', default_value=DEFAULT_WORLD, choices=sorted(WORLDS),
                                     description='the simulated world (hardware:=false)')]
    for name, _ in NODES:
        actions.append(DeclareLaunchArgument(
            name + '_params', default_value=os.path.join(config, name + '.yaml'),
            description='parameter file of the %s node' % name))
    actions.append(OpaqueFunction(function=cell_nodes))
    return LaunchDescription(actions)


def is_true(text: str) -> bool:
    """Read a launch argument as IfCondition does; raise ValueError for anything else."""
    if text.lower() not in ('true', 'false', '1', '0'):
        raise ValueError("expected 'true' or 'false', got %r" % text)
    return text.lower() in ('true', '1')


def cell_nodes(context: LaunchContext) -> List[Node]:
    """Return the nodes of the cell that the launch arguments ask for."""
    def argument(name: str) -> str:
        return LaunchConfiguration(name).perform(context)

    hardware, console = is_true(argument('hardware')), is_true(argument('console'))
    nodes = []
    for name, only in NODES:
        if {'sim': hardware, 'hw': not hardware, 'console': not console}.get(only, False):
            continue
        parameters: List[object] = [argument(name + '_params')]
        if not hardware:
            parameters.append(in_simulation(name, argument('world')))
        nodes.append(Node(package=PACKAGE, executable=name, name=name, parameters=parameters,
                          output='screen'))
    return nodes


def in_simulation(name: str, world: str) -> Dict[str, object]:
    """Return what node ``name`` is given over its file in the simulated ``world``."""
    parameters = {key: os.path.join(STATE, 'sim', path)
                  for key, path in SIM_STATE_FILES.get(name, {}).items()}
    if name == 'dobot':
        parameters['port'] = SIM_ARM_PORT  # the emulator behind sim_cell's link
    parameters.update(WORLDS[world].get(name, {}))
    return parameters
