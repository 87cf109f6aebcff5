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

"""``--help`` on every executable: says what it does and exits 0 before anything starts.

A node executable that started anyway would initialise rclpy (and write its log under
ROS_LOG_DIR), load the model or open /dev/ttyUSB0 and keep running: the timeout, the exit
status and the empty ROS_HOME catch each.
"""

import ast
import os
import pathlib
import subprocess
import sys

import pytest
import rclpy
from rclpy.parameter import Parameter

from pointing_teach.nodes import (calibration_node, camera_node, console_node, dobot_node,
                                  finder_node, localizer_node, sim_cell_node)

ROOT = pathlib.Path(__file__).resolve().parents[1]
NODE_MODULES = {'camera': camera_node, 'localizer': localizer_node, 'finder': finder_node,
                'calibration': calibration_node, 'dobot': dobot_node, 'sim_cell': sim_cell_node,
                'console': console_node}


def executables():
    """Return the names of setup.py's EXECUTABLES, read without running setup()."""
    tree = ast.parse((ROOT / 'setup.py').read_text())
    for node in tree.body:
        if isinstance(node, ast.Assign) and node.targets[0].id == 'EXECUTABLES':
            return [name for name, _ in ast.literal_eval(node.value)]
    raise AssertionError('setup.py defines no EXECUTABLES')


def run_help(name: str, flag: str, tmp_path: pathlib.Path) -> str:
    """Run ``name flag`` with its own HOME and ROS_HOME; check that nothing was written."""
    home, ros_home = tmp_path / 'home', tmp_path / 'ros'
    home.mkdir(parents=True)
    ros_home.mkdir()
    env = dict(os.environ, HOME=str(home), ROS_HOME=str(ros_home),
               ROS_LOG_DIR=str(ros_home / 'log'))
    script = pathlib.Path(sys.executable).with_name(name)
    result = subprocess.run([str(script), flag], env=env, capture_output=True, text=True,
                            timeout=120, cwd=tmp_path)
    assert result.returncode == 0, result.stdout + result.stderr
    assert list(home.iterdir()) == [] and list(ros_home.iterdir()) == [], (
        '%s %s wrote %s' % (name, flag, list(home.rglob('*')) + list(ros_home.rglob('*'))))
    return result.stdout


def test_every_executable_is_covered():
    assert set(executables()) >= set(NODE_MODULES)


@pytest.mark.parametrize('name', executables())
def test_help_says_what_it_does_and_starts_nothing(name, tmp_path):
    text = run_help(name, '--help', tmp_path)
    assert text.startswith('usage: %s' % name), text
    if name in NODE_MODULES:
        usage = NODE_MODULES[name].USAGE
        assert usage.doc.strip().splitlines()[0] in text
        for parameter, (default, description, _) in usage.parameters.items():
            assert '\n  %s (' % parameter in text, parameter
            assert description.split()[0] in text


@pytest.mark.parametrize('name', sorted(NODE_MODULES))
def test_short_help_flag_too(name, tmp_path):
    assert run_help(name, '-h', tmp_path).startswith('usage: %s' % name)


def test_node_help_gives_types_units_defaults_and_the_config_file(tmp_path):
    text = run_help('dobot', '--help', tmp_path)
    assert ('tool_offset_mm (double, unit mm, read-only: set at start, range 0 to 150), '
            'default 59.7') in text
    assert 'velocity_mm_s (double, unit mm/s, range 1 to 500), default 100.0' in text
    assert 'config/dobot.yaml' in text
    camera = run_help('camera', '--help', tmp_path / 'camera')
    assert "source (string, read-only: set at start), default 'synthetic', camera.yaml sets " \
        "'0'" in camera


def test_cell_help_points_to_the_nodes_help(tmp_path):
    text = run_help('cell', '--help', tmp_path)
    assert '--hardware' in text and 'localizer --help' in text and 'dobot --help' in text


def test_a_ros_argument_named_help_is_not_a_help_request(tmp_path):
    from pointing_teach.nodes.parameters import wants_help

    assert wants_help(['finder', '--help'])
    assert not wants_help(['finder', '--ros-args', '-p', 'object:=--help'])
    assert not wants_help(['finder', '--ros-args', '-r', '__node:=help'])


def _declared(node, rclpy_own) -> dict:
    return {name: node.describe_parameter(name).description
            for name in node._parameters if name not in rclpy_own}


def test_help_lists_exactly_what_the_nodes_declare(ros_context, tiny_model, tmp_path):
    """The table that --help prints is the one each node declares, with its descriptions."""
    from pointing_teach.nodes.calibration_node import CalibrationNode
    from pointing_teach.nodes.camera_node import CameraNode
    from pointing_teach.nodes.console_node import ConsoleNode
    from pointing_teach.nodes.dobot_node import DobotNode
    from pointing_teach.nodes.finder_node import FinderNode
    from pointing_teach.nodes.localizer_node import LocalizerNode
    from pointing_teach.nodes.sim_cell_node import SimCellNode

    library = Parameter('library_dir', value=str(tmp_path / 'objects'))
    makers = {
        'camera': lambda: CameraNode(context=ros_context),
        'localizer': lambda: LocalizerNode(model=tiny_model, context=ros_context,
                                           parameter_overrides=[library]),
        'finder': lambda: FinderNode(model=tiny_model, context=ros_context,
                                     parameter_overrides=[library]),
        'calibration': lambda: CalibrationNode(context=ros_context, parameter_overrides=[
            Parameter('calibration_file', value=str(tmp_path / 'calibration.yaml')),
            Parameter('camera_info_file', value=str(tmp_path / 'camera.yaml'))]),
        'dobot': lambda: DobotNode(context=ros_context, parameter_overrides=[
            Parameter('port', value=str(tmp_path / 'no-such-port'))]),
        'sim_cell': lambda: SimCellNode(context=ros_context, parameter_overrides=[
            Parameter('emulator_link', value=str(tmp_path / 'sim_magician'))]),
        'console': lambda: ConsoleNode(context=ros_context, parameter_overrides=[
            Parameter('port', value=0)]),
    }
    assert set(makers) == set(NODE_MODULES)
    bare = rclpy.create_node('bare', context=ros_context)
    rclpy_own = set(bare._parameters)  # use_sim_time and the like, declared by rclpy itself
    bare.destroy_node()
    for name, make in makers.items():
        node = make()
        try:
            table = NODE_MODULES[name].USAGE.parameters
            expected = {key: description for key, (_, description, _) in table.items()}
            assert _declared(node, rclpy_own) == expected, name
        finally:
            node.destroy_node()
