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

"""Every node its own process: the README flow, and ``cell --processes``, which starts them so.

The nodes are started from their console scripts, as ``ros2 run`` would start them, with the
shipped weights; the test talks to them only over ROS, and checks through ``sim/truth`` that the
arm picked where the finder's pixel lies on the table. Whether that is the taught object depends
on the model's accuracy, which ``evaluate`` and ``demo`` measure; the finder's threshold is set
to 0 so that every step of the chain runs.
"""

import json
import math
import os
import pathlib
import re
import signal
import subprocess
import sys
import time

from geometry_msgs.msg import PointStamped
import pytest
from rcl_interfaces.srv import GetParameters
import rclpy
from rclpy.parameter import parameter_value_to_python
from rclpy.qos import qos_profile_sensor_data
from rclpy.time import Time
from sensor_msgs.msg import Image
from std_srvs.srv import Trigger

from pointing_teach.nodes import cell as cell_module
from pointing_teach.sim.camera import VirtualCamera

BIN = pathlib.Path(sys.executable).parent
CELL_NODES = ('sim_cell', 'dobot', 'localizer', 'finder', 'calibration')
DROP_MM = (150.0, 150.0)


@pytest.fixture
def processes(tmp_path):
    """Start sim_cell, dobot, localizer, finder and calibration; stop them afterwards."""
    env = dict(os.environ, ROS_HOME=str(tmp_path / 'ros_home'), PYTHONUNBUFFERED='1')
    link = str(tmp_path / 'arm')
    commands = [
        ['sim_cell', '-p', 'emulator_link:=' + link, '-p', 'emulator_time_scale:=0.05',
         '-p', 'seed:=1'],
        ['localizer'], ['finder', '-p', 'confidence_threshold:=0.0'], ['calibration'],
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
        # Shown by pytest only when the test failed.
        tail = (tmp_path / (name + '.log')).read_text()[-4000:]
        print('--- %s (exit %s)\n%s' % (name, process.returncode, tail))


def test_teach_find_pick_across_processes(processes, ros_context, executor, spin_until, call):
    user = rclpy.create_node('readme_user', context=ros_context)
    executor.add_node(user)
    stamps, pixels, positions = [], [], []
    user.create_subscription(Image, 'image_raw', lambda msg: stamps.append(
        Time.from_msg(msg.header.stamp)), qos_profile_sensor_data)
    # Subscribed from the start: a subscription made just before find may not yet have met
    # the finder when it publishes.
    user.create_subscription(PointStamped, 'object_pixel', pixels.append, 10)
    user.create_subscription(PointStamped, 'object_position', positions.append, 10)

    def fresh_frames(count: int = 2, timeout: float = 60.0) -> None:
        """Wait for ``count`` frames stamped after now: they show the world as changed.

        sim_cell stamps a frame when it reads the world; the nodes are sent each frame as this
        test is, so by the second one here they hold the first (on a loaded machine the
        simulated camera itself may take well over a second to render a frame).
        """
        since = user.get_clock().now()
        assert spin_until(lambda: sum(stamp > since for stamp in stamps) >= count, timeout), (
            'sim_cell published no frame for %.0f s' % timeout)

    def service(name, data=None, timeout=60.0):
        # Right after start a node may not have discovered the camera yet: it says so, and a
        # user would ask again.
        deadline = time.monotonic() + 60.0
        while True:
            answer = call(user, name, data, timeout, ready_timeout=90.0)
            if 'no image received' not in answer.message or time.monotonic() > deadline:
                return answer
            time.sleep(0.5)

    assert service('sim/show_board', True).success
    fresh_frames()
    calibration = service('calibrate')
    assert calibration.success, calibration.message
    assert service('sim/show_board', False).success

    target = service('sim/point_at').message.split(': a hand points at it')[0]
    fresh_frames()
    taught = service('teach_object')
    assert taught.success and taught.message.startswith('object-1: taught at pixel')

    assert service('sim/shuffle').success
    # The processes start at their own pace (the model nodes load the model first), and find's
    # object_pixel reaches only the subscribers that have met the finder by then.
    assert spin_until(lambda: user.count_publishers('object_pixel') and user.count_publishers(
        'object_position'), 60.0), 'the finder or the calibration node never met this test'
    fresh_frames()

    def position_of_last_pixel() -> bool:
        return bool(pixels) and any(
            position.header.stamp == pixels[-1].header.stamp for position in positions)

    # The pick goes to the newest object_position the dobot node holds: the one calibration
    # made of this find's pixel (same header), sent to the dobot node as to this test. Once, run
    # after the tests before it, no object_position came in 30 s for the pixel this test got:
    # the calibration node and the finder (or this test) had not yet met. The dobot would refuse
    # the pick as stale and a user would find again; so does this test, up to three times.
    for _ in range(3):
        found = service('find_object')
        assert found.success and found.message.startswith('object-1: found at pixel'), (
            found.message)
        if spin_until(position_of_last_pixel, 20.0):
            break
    assert position_of_last_pixel(), (
        'the found pixel never became an object_position: object_pixel stamps %s, '
        'object_position stamps %s' % ([str(p.header.stamp) for p in pixels],
                                       [str(p.header.stamp) for p in positions]))
    picked = service('pick', timeout=120.0)
    assert picked.success, picked.message

    truth = json.loads(service('sim/truth').message)
    assert truth['target'] == target
    grasp = truth['last_grasp']
    expected_mm = VirtualCamera().pixel_to_robot(pixels[-1].point.x, pixels[-1].point.y)
    assert math.dist(grasp['tool_pose'][:2], expected_mm) < 1.0, 'picked elsewhere'
    at_drop = [o['name'] for o in truth['objects'] if math.dist(o['xy_mm'], DROP_MM) < 10.0]
    assert at_drop == ([grasp['attached']] if grasp['attached'] else [])
    for name, _, process in processes:
        assert process.poll() is None, name + ' exited'


def start_cell(tmp_path, *ros_args, options=()):
    """Start ``cell --processes --no-console``, its output in a file; return it and the file."""
    env = dict(os.environ, ROS_HOME=str(tmp_path / 'ros_home'), PYTHONUNBUFFERED='1')
    log = tmp_path / 'cell.log'
    with open(log, 'w') as out:
        process = subprocess.Popen([str(BIN / 'cell'), '--processes', '--no-console', *options,
                                    '--ros-args', *ros_args], env=env, stdout=out,
                                   stderr=subprocess.STDOUT)
    return process, log


def child_pids(log) -> dict:
    """The children the cell reports starting: {name: pid}."""
    return {line.split()[2]: int(line.split('(pid ')[1].rstrip(')'))
            for line in log.read_text().splitlines() if line.startswith('cell: started ')}


def parameter(node, service_node: str, name: str, spin_until):
    client = node.create_client(GetParameters, '/%s/get_parameters' % service_node)
    assert client.wait_for_service(timeout_sec=90.0), service_node + ' never came up'
    future = client.call_async(GetParameters.Request(names=[name]))
    assert spin_until(future.done, 30.0)
    return parameter_value_to_python(future.result().values[0])


def test_cell_processes_gives_each_node_a_process_and_stops_them_on_ctrl_c(
        tmp_path, ros_context, executor, spin_until):
    cell, log = start_cell(tmp_path, '-p', 'finder:confidence_threshold:=0.25')
    try:
        user = rclpy.create_node('cell_user', context=ros_context)
        executor.add_node(user)
        for service in ('teach_object', 'find_object', 'pick', 'calibrate', 'sim/point_at'):
            client = user.create_client(Trigger, service)
            assert client.wait_for_service(timeout_sec=90.0), service + ' never came up'
        # The user's -p wins over the package's file; the simulated cell keeps its own files.
        assert parameter(user, 'finder', 'confidence_threshold', spin_until) == 0.25
        calibration = parameter(user, 'calibration', 'calibration_file', spin_until)
        assert calibration == str(tmp_path / 'ros_home/pointing_teach/sim/calibration.yaml')
        assert parameter(user, 'dobot', 'port', spin_until) == str(
            tmp_path / 'ros_home/pointing_teach/sim_magician')
        children = child_pids(log)
        assert sorted(children) == sorted(CELL_NODES)
        assert len(set(children.values()) | {cell.pid}) == len(CELL_NODES) + 1
    finally:
        cell.send_signal(signal.SIGINT)
        status = cell.wait(timeout=60)
    assert status == 0, log.read_text()[-3000:]
    for name, pid in child_pids(log).items():
        assert not os.path.exists('/proc/%d' % pid), name + ' still runs'


def test_cell_processes_stops_every_node_when_one_cannot_start(tmp_path):
    cell, log = start_cell(tmp_path, '-p', 'finder:weights:=%s' % (tmp_path / 'missing.pt'))
    try:
        status = cell.wait(timeout=120)
    finally:
        cell.kill()
    text = log.read_text()
    assert status == 1, text[-3000:]
    assert 'error: weights file %s not found' % (tmp_path / 'missing.pt') in text
    assert 'cell: finder ended (status 1): stopping the others' in text
    for name, pid in child_pids(log).items():
        assert not os.path.exists('/proc/%d' % pid), name + ' still runs'


def test_cell_processes_respawn_starts_a_node_that_died_again(tmp_path, ros_context, executor,
                                                              spin_until):
    cell, log = start_cell(tmp_path, options=('--respawn',))
    try:
        user = rclpy.create_node('respawn_user', context=ros_context)
        executor.add_node(user)
        deadline = time.monotonic() + 60.0
        while 'finder' not in child_pids(log):
            assert time.monotonic() < deadline and cell.poll() is None, log.read_text()[-3000:]
            time.sleep(0.05)
        started = time.monotonic()  # no earlier than the finder's start
        find = user.create_client(Trigger, 'find_object')
        assert find.wait_for_service(timeout_sec=90.0), 'the finder never came up'
        time.sleep(max(0.0, started + cell_module.RESPAWN_AFTER_S + 1.0 - time.monotonic()))
        first = child_pids(log)['finder']
        os.kill(first, signal.SIGKILL)
        deadline = time.monotonic() + 60.0
        while 'cell: finder ended (signal SIGKILL)' not in log.read_text():
            assert time.monotonic() < deadline and cell.poll() is None, log.read_text()[-3000:]
            time.sleep(0.2)
        ended = time.monotonic()
        assert re.search(r'^cell: finder ended \(signal SIGKILL\) after \d+ s: starting it again '
                         r'in %g s$' % cell_module.RESPAWN_DELAY_S, log.read_text(), re.M)
        # It waits until the other nodes have dropped the dead one from discovery.
        deadline = ended + cell_module.RESPAWN_DELAY_S + 30.0
        while 'cell: started finder again' not in log.read_text():
            assert time.monotonic() < deadline and cell.poll() is None, log.read_text()[-3000:]
            time.sleep(0.2)
        assert time.monotonic() - ended > cell_module.RESPAWN_DELAY_S - 1.0
        again = [line for line in log.read_text().splitlines()
                 if line.startswith('cell: started finder again')]
        assert len(again) == 1
        second = int(again[0].split('(pid ')[1].rstrip(')'))
        assert second != first and os.path.exists('/proc/%d' % second)
        # The new finder answers: a request sent before it is discovered is lost, so ask again;
        # on a loaded machine an answer may come after the next request went, and counts too.
        deadline, futures = time.monotonic() + 120.0, []
        while not any(future.done() for future in futures):
            assert time.monotonic() < deadline, (
                'the started-again finder answered none of %d requests in 120 s:\n%s' % (
                    len(futures), log.read_text()[-3000:]))
            futures.append(find.call_async(Trigger.Request()))
            spin_until(lambda: any(future.done() for future in futures), 5.0)
        answer = next(future for future in futures if future.done()).result()
        assert 'no object has been taught yet' in answer.message
    finally:
        cell.send_signal(signal.SIGINT)
        status = cell.wait(timeout=60)
    text = log.read_text()
    # Once in a loaded CI run, after the SIGKILL, another node did not end within the 20 s
    # after its SIGINT (not met in runs alone); the cell then kills it, says so and gives 1.
    assert status == 0 or (status == 1 and 'did not stop within 20 s: killed' in text), (
        text[-3000:])
    for name, pid in child_pids(log).items():
        assert not os.path.exists('/proc/%d' % pid), name + ' still runs'
    assert not os.path.exists('/proc/%d' % second), 'the started-again finder still runs'
