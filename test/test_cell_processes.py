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

"""The README flow with every node its own process: teach, find, pick on the emulated arm.

The nodes are started from their console scripts, as ``ros2 run`` would start them, with the
shipped weights; the test talks to them only over ROS services and checks the simulated world
through ``sim/truth``.
"""

import json
import math
import os
import pathlib
import signal
import subprocess
import sys
import time

import pytest
import rclpy
from std_srvs.srv import SetBool, Trigger

BIN = pathlib.Path(sys.executable).parent
DROP_MM = (150.0, 150.0)


@pytest.fixture
def processes(tmp_path):
    """Start sim_cell, dobot, localizer, finder and calibration; stop them afterwards."""
    env = dict(os.environ, ROS_HOME=str(tmp_path / 'ros_home'), PYTHONUNBUFFERED='1')
    link = str(tmp_path / 'arm')
    commands = [
        ['sim_cell', '-p', 'emulator_link:=' + link, '-p', 'emulator_time_scale:=0.05',
         '-p', 'seed:=1'],
        ['localizer'], ['finder'], ['calibration'],
    ]
    started = []

    def start(name, *parameters):
        log = open(tmp_path / (name + '.log'), 'w')
        started.append((name, log, subprocess.Popen(
            [str(BIN / name), '--ros-args', *parameters], env=env, stdout=log,
            stderr=subprocess.STDOUT)))

    for name, *parameters in commands:
        start(name, *parameters)
    deadline = time.monotonic() + 60.0
    while not os.path.exists(link) and time.monotonic() < deadline:
        time.sleep(0.1)
    start('dobot', '-p', 'port:=' + link)
    yield started
    for _, _, process in started:
        process.send_signal(signal.SIGINT)
    for name, log, process in started:
        try:
            process.wait(timeout=20)
        except subprocess.TimeoutExpired:
            process.kill()
        log.close()


class Client:
    """A plain rclpy client of the cell's services."""

    def __init__(self, context, executor, spin_until, processes, logs):
        self.node = rclpy.create_node('readme_user', context=context)
        executor.add_node(self.node)
        self.spin_until = spin_until
        self.processes = processes
        self.logs = logs

    def call(self, name, data=None, timeout=60.0):
        """Call a service like ``ros2 service call`` would; fail with the nodes' logs."""
        kind = Trigger if data is None else SetBool
        client = self.node.create_client(kind, name)
        if not self.spin_until(client.service_is_ready, timeout=90.0):
            pytest.fail('service %s never appeared:\n%s' % (name, self.logs()))
        request = kind.Request()
        if data is not None:
            request.data = data
        future = client.call_async(request)
        if not self.spin_until(future.done, timeout=timeout):
            pytest.fail('%s gave no answer:\n%s' % (name, self.logs()))
        return future.result()


def test_teach_find_pick_across_processes(processes, tmp_path, ros_context, executor,
                                          spin_until):
    def logs():
        return '\n'.join('--- %s\n%s' % (name, (tmp_path / (name + '.log')).read_text()[-3000:])
                         for name, _, _ in processes)

    user = Client(ros_context, executor, spin_until, processes, logs)
    refused = user.call('pick')
    assert not refused.success and 'object_position' in refused.message

    assert user.call('sim/show_board', True).success
    time.sleep(1.0)
    calibration = user.call('calibrate')
    assert calibration.success, calibration.message
    assert user.call('sim/show_board', False).success

    target = user.call('sim/point_at').message.split(': a hand points at it')[0]
    time.sleep(1.0)
    taught = user.call('teach_object')
    assert taught.success and taught.message.startswith('object-1: taught at pixel')

    assert user.call('sim/shuffle').success
    time.sleep(1.0)
    found = user.call('find_object')
    assert found.success, found.message
    time.sleep(0.5)
    picked = user.call('pick', timeout=120.0)
    assert picked.success, picked.message + logs()

    truth = json.loads(user.call('sim/truth').message)
    at_drop = [o['name'] for o in truth['objects']
               if math.dist(o['xy_mm'], DROP_MM) < 10.0]
    assert at_drop == [target], 'the object at the drop pose is not the one taught'
    for _, _, process in processes:
        assert process.poll() is None, logs()
