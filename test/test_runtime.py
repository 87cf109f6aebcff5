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

"""What every executable shares: discovery stays on localhost unless the user chose otherwise."""

import os
import subprocess
import sys

from pointing_teach.nodes.runtime import default_to_localhost


def test_discovery_defaults_to_localhost_and_respects_a_choice(monkeypatch):
    monkeypatch.delenv('ROS_AUTOMATIC_DISCOVERY_RANGE', raising=False)
    default_to_localhost()
    assert os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST'
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'SUBNET')
    default_to_localhost()
    assert os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'SUBNET'


def test_a_node_that_cannot_start_exits_1_with_one_line():
    env = {k: v for k, v in os.environ.items() if k != 'ROS_AUTOMATIC_DISCOVERY_RANGE'}
    code = ('import os, sys\n'
            'from pointing_teach.nodes.camera_node import main\n'
            'status = main(["camera", "--ros-args", "-p", "source:=/no/such/dir"])\n'
            'print(os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"])\n'
            'sys.exit(status)\n')
    result = subprocess.run([sys.executable, '-c', code], env=env, capture_output=True,
                            text=True, timeout=60)
    assert result.returncode == 1
    lines = result.stdout.splitlines()
    assert lines[0].startswith("error: source '/no/such/dir' does not exist")
    assert lines[-1] == 'LOCALHOST'
    assert 'Traceback' not in result.stderr
