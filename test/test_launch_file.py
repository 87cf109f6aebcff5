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

"""The launch file, read statically (launch is not installable here): what it names exists."""

import ast
import importlib.metadata
import pathlib

from pointing_teach.nodes.cell import sim_state_overrides

ROOT = pathlib.Path(__file__).resolve().parents[1]
LAUNCH = ROOT / 'launch' / 'cell.launch.py'


def _launch_module() -> ast.Module:
    return ast.parse(LAUNCH.read_text())


def _table(name: str):
    for node in ast.walk(_launch_module()):
        if isinstance(node, ast.Assign) and getattr(node.targets[0], 'id', '') == name:
            return ast.literal_eval(node.value)
    raise AssertionError('cell.launch.py has no %s table' % name)


def _nodes():
    return _table('NODES')


def test_every_launched_executable_is_a_console_script():
    scripts = {ep.name for ep in importlib.metadata.distribution('pointing_teach').entry_points
               if ep.group == 'console_scripts'}
    names = [name for name, _ in _nodes()]
    assert set(names) <= scripts
    assert {'sim_cell', 'camera', 'dobot', 'localizer', 'finder', 'calibration',
            'console'} == set(names)


def test_every_parameter_file_it_names_exists():
    for name, _ in _nodes():
        assert (ROOT / 'config' / (name + '.yaml')).is_file(), name


def test_it_is_installed_and_only_uses_launch_apis_that_exist_in_jazzy():
    setup = (ROOT / 'setup.py').read_text()
    assert "glob('launch/*.launch.py')" in setup
    imported = {(node.module, alias.name) for node in ast.walk(_launch_module())
                if isinstance(node, ast.ImportFrom) for alias in node.names}
    assert imported <= {
        ('ament_index_python.packages', 'get_package_share_directory'),
        ('launch', 'LaunchDescription'), ('launch.actions', 'DeclareLaunchArgument'),
        ('launch.conditions', 'IfCondition'), ('launch.conditions', 'UnlessCondition'),
        ('launch.substitutions', 'LaunchConfiguration'), ('launch_ros.actions', 'Node')}


def test_the_simulated_cell_keeps_its_files_where_cell_keeps_them():
    files = _table('SIM_STATE_FILES')
    base = pathlib.Path('/state')
    expected = {name: {parameter.name: str(pathlib.Path(parameter.value).relative_to(base))
                       for parameter in parameters}
                for name, parameters in sim_state_overrides(str(base)).items()}
    assert files == expected
