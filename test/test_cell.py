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
from rclpy.parameter import Parameter

import pytest

from pointing_teach.nodes import cell
from pointing_teach.nodes.cell import (build_cell, HARDWARE_NODES, package_config_dir,
                                       sim_state_overrides, with_package_parameters)
from pointing_teach.vision.model import build_model, ModelConfig
from pointing_teach.vision.scenes import SceneConfig
from pointing_teach.vision.weights_io import file_sha256, save_weights, SHIPPED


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


def test_the_realistic_world_gives_the_model_nodes_its_table_view_and_the_user_wins() -> None:
    args = with_package_parameters(['cell', '--world', 'realistic', '--ros-args', '-p',
                                    'finder:object_size_mm:=20.0'], False, 'realistic')
    context = Context()
    rclpy.init(args=args, context=context)
    try:
        nodes = {name: rclpy.create_node(
            name, context=context, automatically_declare_parameters_from_overrides=True)
            for name in ('sim_cell', 'localizer', 'finder')}
        assert nodes['sim_cell'].get_parameter('world').value == 'realistic'
        assert nodes['localizer'].get_parameter('object_size_mm').value == 32.5
        assert list(nodes['localizer'].get_parameter('view_box_mm').value) == [
            50.0, 400.0, -200.0, 200.0]
        assert nodes['finder'].get_parameter('object_size_mm').value == 20.0  # the user's
        assert nodes['finder'].get_parameter('turns').value == 12  # objects at any yaw
        for node in nodes.values():
            node.destroy_node()
    finally:
        context.try_shutdown()
    assert cell.world_arguments('ideal') == ['-p', 'sim_cell:world:="ideal"']


def test_the_simulated_cell_is_the_realistic_world_unless_told_otherwise() -> None:
    assert cell.simulated_world(False, None) == 'realistic'
    assert cell.simulated_world(False, 'ideal') == 'ideal'
    assert cell.simulated_world(True, None) is None


def test_a_world_for_the_hardware_is_refused(capsys) -> None:
    with pytest.raises(SystemExit) as exit_info:
        cell.main(['cell', '--hardware', '--world', 'realistic'])
    assert exit_info.value.code == 2
    assert 'not --hardware' in capsys.readouterr().err


def test_respawn_without_processes_is_refused(capsys) -> None:
    with pytest.raises(SystemExit) as exit_info:
        cell.main(['cell', '--respawn'])
    assert exit_info.value.code == 2
    assert '--respawn restarts the processes of --processes: give both' in capsys.readouterr().err


def test_the_localizer_and_finder_load_the_model_their_parameters_name(ros_context,
                                                                       tmp_path) -> None:
    weights = str(tmp_path / 'tiny.pt')
    save_weights(weights, build_model(ModelConfig(width=0.125, min_channels=4)), SceneConfig(),
                 0.5, {}, views=2)
    overrides = sim_state_overrides(str(tmp_path / 'state'))
    overrides['sim_cell'] = [Parameter('emulator_link', value=str(tmp_path / 'magician'))]
    overrides['localizer'] += [Parameter('weights', value=weights),
                               Parameter('precision', value='float32')]
    nodes = {node.get_name(): node
             for node in build_cell(overrides=overrides, context=ros_context)}
    try:
        taught_with, finds_with = nodes['localizer'].model, nodes['finder'].model
        assert taught_with.weights_sha256 == file_sha256(weights) != finds_with.weights_sha256
        assert taught_with.precision == 'float32'
        assert finds_with.weights_sha256 == file_sha256(SHIPPED)
    finally:
        for node in nodes.values():
            node.destroy_node()
