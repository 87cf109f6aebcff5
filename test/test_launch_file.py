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

"""The launch file: what it names exists, and the nodes its arguments start.

launch is not installable here, so the file is read statically, and run on stand-ins of the few
launch classes it uses that keep what they are given.
"""

import ast
import importlib.metadata
import importlib.util
import pathlib
import sys
import types

import pytest

from pointing_teach.nodes import cell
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
                if isinstance(node, ast.ImportFrom) and node.module != 'typing'
                for alias in node.names}
    assert imported <= {
        ('ament_index_python.packages', 'get_package_share_directory'),
        ('launch', 'LaunchContext'), ('launch', 'LaunchDescription'),
        ('launch.actions', 'DeclareLaunchArgument'), ('launch.actions', 'OpaqueFunction'),
        ('launch.substitutions', 'LaunchConfiguration'), ('launch_ros.actions', 'Node')}


def test_the_simulated_cell_keeps_its_files_where_cell_keeps_them():
    files = _table('SIM_STATE_FILES')
    base = pathlib.Path('/state')
    expected = {name: {parameter.name: str(pathlib.Path(parameter.value).relative_to(base))
                       for parameter in parameters}
                for name, parameters in sim_state_overrides(str(base)).items()}
    assert files == expected


class _Kept:
    """A stand-in launch class: it keeps its arguments."""

    def __init__(self, *args, **kwargs):
        self.args, self.kwargs = args, kwargs


class _LaunchConfiguration(_Kept):
    def perform(self, context: dict) -> str:
        return context[self.args[0]]


@pytest.fixture
def launch_file(monkeypatch):
    """The launch file as a module, imported over stand-ins of the launch packages."""
    stand_ins = {
        'ament_index_python.packages': {'get_package_share_directory': lambda name: '/share/'
                                        + name},
        'launch': {'LaunchContext': dict, 'LaunchDescription': _Kept},
        'launch.actions': {'DeclareLaunchArgument': _Kept, 'OpaqueFunction': _Kept},
        'launch.substitutions': {'LaunchConfiguration': _LaunchConfiguration},
        'launch_ros.actions': {'Node': _Kept},
    }
    for name, members in stand_ins.items():
        monkeypatch.setitem(sys.modules, name, types.SimpleNamespace(**members))
    monkeypatch.setenv('ROS_HOME', '/home')
    spec = importlib.util.spec_from_file_location('cell_launch', LAUNCH)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_its_worlds_are_the_cells(launch_file):
    assert launch_file.WORLDS == cell.WORLDS
    assert launch_file.DEFAULT_WORLD == cell.DEFAULT_WORLD == 'realistic'


def _launched(launch_file, **arguments) -> dict:
    """Return {node name: its parameters} that the launch file starts with ``arguments``."""
    (actions,) = launch_file.generate_launch_description().args
    context = {action.args[0]: action.kwargs['default_value'] for action in actions[:-1]}
    context.update(arguments)
    nodes = actions[-1].kwargs['function'](context)
    assert all(node.kwargs['executable'] == node.kwargs['name'] for node in nodes)
    return {node.kwargs['name']: node.kwargs['parameters'] for node in nodes}


def test_by_default_it_simulates_the_realistic_world_with_the_model_nodes_view(launch_file):
    nodes = _launched(launch_file)
    assert list(nodes) == ['sim_cell', 'dobot', 'localizer', 'finder', 'calibration', 'console']
    assert nodes['sim_cell'] == ['/share/pointing_teach/config/sim_cell.yaml',
                                 {'world': 'realistic'}]
    file, given = nodes['finder']
    assert file == '/share/pointing_teach/config/finder.yaml'
    assert given == {'library_dir': '/home/pointing_teach/sim/objects',
                     'calibration_file': '/home/pointing_teach/sim/calibration.yaml',
                     'object_size_mm': 32.5, 'view_box_mm': [50.0, 400.0, -200.0, 200.0],
                     'turns': 12}
    assert nodes['dobot'][1] == {'port': '/home/pointing_teach/sim_magician'}


def test_the_ideal_world_leaves_the_model_nodes_their_files_view(launch_file):
    nodes = _launched(launch_file, world='ideal', console='False')
    assert 'console' not in nodes and nodes['sim_cell'][1] == {'world': 'ideal'}
    assert 'object_size_mm' not in nodes['localizer'][1]


def test_the_hardware_cell_runs_the_camera_on_the_files_alone(launch_file, tmp_path):
    nodes = _launched(launch_file, hardware='true', finder_params=str(tmp_path / 'mine.yaml'))
    assert list(nodes) == ['camera', 'dobot', 'localizer', 'finder', 'calibration', 'console']
    assert nodes['finder'] == [str(tmp_path / 'mine.yaml')]
    assert nodes['dobot'] == ['/share/pointing_teach/config/dobot.yaml']
    with pytest.raises(ValueError, match="expected 'true' or 'false', got 'yes'"):
        _launched(launch_file, hardware='yes')
