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

"""What every executable shares: localhost discovery by default, a clean start and shutdown."""

import gc
import os
import signal
import subprocess
import sys
import threading
import time

import pytest
import rclpy
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.executors import MultiThreadedExecutor
from rclpy.task import Task
from std_msgs.msg import String

from pointing_teach.nodes.runtime import (configure_middleware, default_to_localhost,
                                          FASTDDS_PROFILE, GIL_SWITCH_INTERVAL_S,
                                          InlineCallbackGroup, InlineMultiThreadedExecutor,
                                          quiet_half_built_futures, shutdown_executor,
                                          spin_until_shutdown, use_own_domain)


def test_discovery_defaults_to_localhost_and_respects_a_choice(monkeypatch):
    monkeypatch.delenv('ROS_AUTOMATIC_DISCOVERY_RANGE', raising=False)
    default_to_localhost()
    assert os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST'
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'SUBNET')
    default_to_localhost()
    assert os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'SUBNET'


def test_a_self_contained_run_gets_a_domain_of_its_own_unless_the_user_chose(monkeypatch):
    monkeypatch.delenv('ROS_DOMAIN_ID', raising=False)
    chosen = use_own_domain()
    assert os.environ['ROS_DOMAIN_ID'] == chosen and 1 <= int(chosen) <= 101
    monkeypatch.setenv('ROS_DOMAIN_ID', '42')
    assert use_own_domain() == '42' and os.environ['ROS_DOMAIN_ID'] == '42'


def test_fast_dds_gets_the_package_profile_unless_the_user_chose(monkeypatch, tmp_path):
    for name in ('FASTRTPS_DEFAULT_PROFILES_FILE', 'FASTDDS_DEFAULT_PROFILES_FILE',
                 'RMW_IMPLEMENTATION'):
        monkeypatch.delenv(name, raising=False)
    configure_middleware()
    assert os.environ['FASTRTPS_DEFAULT_PROFILES_FILE'] == FASTDDS_PROFILE
    assert '<segment_size>16777216</segment_size>' in open(FASTDDS_PROFILE).read()
    own = str(tmp_path / 'mine.xml')
    monkeypatch.setenv('FASTRTPS_DEFAULT_PROFILES_FILE', own)
    configure_middleware()
    assert os.environ['FASTRTPS_DEFAULT_PROFILES_FILE'] == own
    monkeypatch.delenv('FASTRTPS_DEFAULT_PROFILES_FILE')
    monkeypatch.setenv('RMW_IMPLEMENTATION', 'rmw_cyclonedds_cpp')
    configure_middleware()
    assert 'FASTRTPS_DEFAULT_PROFILES_FILE' not in os.environ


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


def test_shutdown_waits_for_a_running_callback_before_nodes_go(ros_context):
    node = rclpy.create_node('slow_timer', context=ros_context)
    publisher = node.create_publisher(String, 'slow', 1)
    started, outcome = threading.Event(), []

    def slow_callback() -> None:
        started.set()
        time.sleep(0.5)
        try:
            publisher.publish(String(data='after the sleep'))
            outcome.append('published')
        except Exception as error:  # what a destroyed node raises here
            outcome.append(repr(error))
    node.create_timer(0.01, slow_callback)
    executor = MultiThreadedExecutor(num_threads=2, context=ros_context)
    executor.add_node(node)
    spinner = threading.Thread(target=executor.spin, daemon=True)
    spinner.start()
    assert started.wait(5.0)
    assert shutdown_executor(executor, spinner, timeout_s=5.0)
    node.destroy_node()
    assert outcome[:1] == ['published'] and not spinner.is_alive()


def test_inline_callbacks_run_on_the_spinning_thread_and_others_in_the_pool(ros_context):
    node = rclpy.create_node('inline_and_pooled', context=ros_context)
    publisher = node.create_publisher(String, 'inline', 10)
    threads, inline_during_slow, slow_running = {'inline': set(), 'pooled': set()}, [], []

    def inline(_: String) -> None:
        threads['inline'].add(threading.current_thread().name)
        if slow_running:
            inline_during_slow.append(True)

    def slow() -> None:  # holds a pool thread, as a pick does
        threads['pooled'].add(threading.current_thread().name)
        slow_running.append(True)
        time.sleep(0.3)
        slow_running.clear()
    node.create_subscription(String, 'inline', inline, 10, callback_group=InlineCallbackGroup())
    node.create_timer(0.05, slow, callback_group=MutuallyExclusiveCallbackGroup())
    executor = InlineMultiThreadedExecutor(num_threads=2, context=ros_context)
    executor.add_node(node)
    spinner = threading.Thread(target=executor.spin, daemon=True, name='spinner')
    spinner.start()
    try:
        deadline = time.monotonic() + 10.0
        while not inline_during_slow and time.monotonic() < deadline:
            publisher.publish(String(data='target'))
            time.sleep(0.02)
    finally:
        assert shutdown_executor(executor, spinner, timeout_s=5.0)
        node.destroy_node()
    assert threads['inline'] == {'spinner'}
    assert threads['pooled'] and 'spinner' not in threads['pooled']
    assert inline_during_slow  # a pooled callback that blocks does not hold the inline ones


def test_a_subscription_destroyed_while_the_executor_builds_its_wait_set_ends_no_spin(
        ros_context):
    # What LatestImage does when its publishers' QoS changes, here as fast as a thread can:
    # Jazzy's executor raised InvalidHandle from a destroyed subscription's QoS event handler
    # (ros2/rclpy#1284), which ended the spin, within 35-80 of these in scratch runs.
    node = rclpy.create_node('resubscribing', context=ros_context)
    publisher = node.create_publisher(String, 'churn', 10)
    node.create_timer(0.001, lambda: publisher.publish(String(data='x')))
    executor = MultiThreadedExecutor(num_threads=4, context=ros_context)
    executor.add_node(node)
    failures = []

    def spin() -> None:
        try:
            spin_until_shutdown(executor)
        except Exception as error:
            failures.append(error)
    spinner = threading.Thread(target=spin, daemon=True)
    spinner.start()
    made, deadline = 0, time.monotonic() + 30.0
    while made < 150 and not failures and time.monotonic() < deadline:
        subscription = node.create_subscription(String, 'churn', lambda msg: None, 10)
        time.sleep(0.001)
        node.destroy_subscription(subscription)
        made += 1
    assert not failures and spinner.is_alive() and made == 150
    assert shutdown_executor(executor, spinner, timeout_s=5.0)
    node.destroy_node()


@pytest.mark.filterwarnings('ignore:MultiThreadedExecutor is used with a single thread')
def test_callbacks_still_queued_at_shutdown_run_without_a_destroyed_guard_condition(
        ros_context, capsys):
    node = rclpy.create_node('queued_timers', context=ros_context)
    started, ran = threading.Event(), []

    def slow() -> None:
        started.set()
        time.sleep(0.3)
        ran.append('slow')
    # Two callback groups and one worker thread: the fast timer's callback waits in the pool
    # while the slow one runs, and is still queued when the executor is shut down.
    node.create_timer(0.01, slow, callback_group=MutuallyExclusiveCallbackGroup())
    node.create_timer(0.01, lambda: ran.append('fast'),
                      callback_group=MutuallyExclusiveCallbackGroup())
    executor = MultiThreadedExecutor(num_threads=1, context=ros_context)
    executor.add_node(node)
    spinner = threading.Thread(target=executor.spin, daemon=True)
    spinner.start()
    assert started.wait(5.0)
    time.sleep(0.05)  # the fast timer is due: its callback is queued behind the slow one
    assert shutdown_executor(executor, spinner, timeout_s=5.0)
    node.destroy_node()
    del executor
    gc.collect()  # a task that failed says so when it is collected
    assert 'slow' in ran and 'fast' in ran
    assert 'never retrieved' not in capsys.readouterr().err


ONE_AT_A_TIME_NODE = '''
import sys, threading, time
from rclpy.node import Node
from pointing_teach.nodes.runtime import run_node

class Slow(Node):
    def __init__(self):
        super().__init__('one_at_a_time')
        self.create_timer(0.01, self.tick)

    def tick(self):
        thread = 'main' if threading.current_thread() is threading.main_thread() else 'worker'
        print('%s, switch interval %g' % (thread, sys.getswitchinterval()), flush=True)
        time.sleep(0.5)

status = run_node(Slow, one_at_a_time=True)
print('after, switch interval %g' % sys.getswitchinterval(), flush=True)
sys.exit(status)
'''


@pytest.mark.parametrize('signal_name', ['SIGINT', 'SIGTERM'])
def test_a_one_at_a_time_node_spins_off_the_main_thread_and_stops_on_a_signal(signal_name):
    """Its threads switch the GIL every GIL_SWITCH_INTERVAL_S; Python's 5 ms is back after."""
    process = subprocess.Popen([sys.executable, '-c', ONE_AT_A_TIME_NODE],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        first = process.stdout.readline().strip()
        process.send_signal(getattr(signal, signal_name))  # during the callback's sleep
        stdout, stderr = process.communicate(timeout=30)
    finally:
        process.kill()
    # On the main thread torch's OpenMP threads would spin-wait; at Python's own interval a
    # camera's timer missed frames.
    assert first == 'worker, switch interval %g' % GIL_SWITCH_INTERVAL_S
    assert GIL_SWITCH_INTERVAL_S < 0.005
    assert process.returncode == 0
    assert 'Traceback' not in stderr and 'main' not in stdout
    assert stdout.splitlines()[-1] == 'after, switch interval 0.005', stdout[-300:]


STALLING_NODE = '''
import ctypes, sys, time
from rclpy.node import Node
from pointing_teach.nodes.runtime import run_nodes

HOLD_GIL = sys.argv[1] == 'hold'

class Stalling(Node):
    def __init__(self):
        super().__init__('stalling')
        self.create_timer(0.1, self.tick)

    def tick(self):
        print('tick', flush=True)
        if HOLD_GIL:  # a C call that keeps the GIL, as the blocked take_message did
            ctypes.PyDLL(None).sleep(60)
        else:  # waits that release it must never trip the watchdog
            time.sleep(4.0)
            print('slept', flush=True)

run_nodes(lambda: [Stalling()], stall_limit_s=2.0)
'''


@pytest.mark.parametrize('stall', ['hold', 'release'])
def test_a_process_stalled_with_the_gil_held_exits_1_with_its_stacks_and_a_sleep_does_not(
        stall):
    process = subprocess.Popen([sys.executable, '-c', STALLING_NODE, stall],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert process.stdout.readline() == 'tick\n'
        if stall == 'release':
            assert process.stdout.readline() == 'slept\n'
            process.send_signal(signal.SIGINT)
        stdout, stderr = process.communicate(timeout=40)
    finally:
        process.kill()
    if stall == 'hold':
        assert process.returncode == 1
        assert stderr.startswith('Timeout (0:00:02)!'), stderr
        assert 'in tick' in stderr  # where it stalled, with every thread's stack
    else:
        assert process.returncode == 0 and 'Timeout' not in stderr, stderr


def test_a_half_built_rclpy_future_is_collected_quietly_and_other_errors_still_show() -> None:
    # What a KeyboardInterrupt inside Future.__init__ leaves: a Task without _exception.
    shown = []
    previous = sys.unraisablehook
    sys.unraisablehook = quiet_half_built_futures(shown.append)
    assert quiet_half_built_futures(sys.unraisablehook) is sys.unraisablehook  # never stacked
    try:
        half_built = Task.__new__(Task)
        del half_built
        gc.collect()
        assert shown == []

        class Broken:
            def __del__(self):
                raise ValueError('still reported')
        broken = Broken()
        del broken
        gc.collect()
    finally:
        sys.unraisablehook = previous
    assert [str(each.exc_value) for each in shown] == ['still reported']
