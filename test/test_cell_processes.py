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
shipped weights; the test talks to them only over ROS, and checks through ``sim/truth`` that the
arm picked where the finder's pixel lies on the table. Whether that is the taught object depends
on the model's accuracy, which ``evaluate`` and ``demo`` measure; the finder's threshold is set
to 0 so that every step of the chain runs.
"""

import json
import math
import os
import pathlib
import signal
import subprocess
import sys
import time

from geometry_msgs.msg import PointStamped
import pytest
import rclpy
from rclpy.qos import qos_profile_sensor_data
from rclpy.time import Time
from sensor_msgs.msg import Image

from pointing_teach.sim.camera import VirtualCamera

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
    found = service('find_object')
    assert found.success and found.message.startswith('object-1: found at pixel'), found.message
    # The pick goes to the newest object_position the dobot node holds: the one calibration
    # made of this find's pixel (same header), sent to the dobot node as to this test.
    assert spin_until(lambda: pixels and any(
        position.header.stamp == pixels[-1].header.stamp for position in positions), 30.0), (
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
