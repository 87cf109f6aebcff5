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

"""Every parameter file in config/ names parameters its node declares, with fitting values."""

import pathlib

import pytest
from rclpy.parameter import Parameter
import yaml

from pointing_teach.nodes.calibration_node import CalibrationNode
from pointing_teach.nodes.camera_node import CameraNode
from pointing_teach.nodes.console_node import ConsoleNode
from pointing_teach.nodes.finder_node import FinderNode
from pointing_teach.nodes.localizer_node import LocalizerNode
from pointing_teach.nodes.sim_cell_node import SimCellNode

CONFIG = pathlib.Path(__file__).resolve().parents[1] / 'config'


def _make(name, context, model, tmp_path, overrides):
    kwargs = {'context': context, 'parameter_overrides': overrides,
              'cli_args': ['--ros-args', '--params-file', str(CONFIG / (name + '.yaml'))]}
    if name in ('localizer', 'finder'):
        return {'localizer': LocalizerNode, 'finder': FinderNode}[name](model=model, **kwargs)
    return {'camera': CameraNode, 'calibration': CalibrationNode, 'sim_cell': SimCellNode,
            'console': ConsoleNode}[name](**kwargs)


# Values a test machine cannot use as they are (a real device, the user's home).
OVERRIDES = {
    'camera': {'source': 'synthetic'},
    'sim_cell': {'emulator_link': 'LINK'},
    'localizer': {'library_dir': 'LIBRARY'},
    'finder': {'library_dir': 'LIBRARY'},
    'calibration': {'calibration_file': 'CALIBRATION', 'camera_info_file': 'CAMERA_INFO'},
    'console': {'port': 0},  # 0: the tests may run beside a cell
}


@pytest.mark.parametrize('name', sorted(OVERRIDES))
def test_parameter_file_matches_the_node(name, ros_context, tiny_model, tmp_path):
    document = yaml.safe_load((CONFIG / (name + '.yaml')).read_text())
    assert list(document) == [name]
    values = document[name]['ros__parameters']
    overrides = {key: str(tmp_path / value) if str(value).isupper() else value
                 for key, value in OVERRIDES[name].items()}
    node = _make(name, ros_context, tiny_model, tmp_path,
                 [Parameter(key, value=value) for key, value in overrides.items()])
    try:
        for key, value in values.items():
            assert node.has_parameter(key), '%s.yaml sets undeclared %s' % (name, key)
            if key not in overrides:
                assert node.get_parameter(key).value == value, key
    finally:
        node.destroy_node()
