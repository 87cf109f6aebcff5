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

"""GuardedNode over rclpy: an unforeseen error in a callback is one line, and the node runs on."""

import rclpy
from std_srvs.srv import Trigger

from pointing_teach.nodes.guard import GuardedNode


class Flaky(GuardedNode):
    """Every callback fails the first time it runs."""

    def __init__(self, context) -> None:
        super().__init__('flaky', context=context)
        self.calls = {'service': 0, 'timer': 0, 'guard': 0}
        self.create_service(Trigger, 'flaky', self._serve)
        self.create_timer(0.01, self._tick)
        self.wake = self.create_guard_condition(self._woken)

    def _serve(self, request, response):
        self.calls['service'] += 1
        if self.calls['service'] == 1:
            raise ZeroDivisionError('division by zero\nsecond line')
        response.success, response.message = True, 'fine'
        return response

    def _tick(self) -> None:
        self.calls['timer'] += 1
        if self.calls['timer'] == 1:
            raise KeyError('missing')

    def _woken(self) -> None:
        self.calls['guard'] += 1
        if self.calls['guard'] == 1:
            raise RuntimeError('woken too early')


def test_a_failing_callback_answers_one_line_and_the_node_keeps_running(
        ros_context, executor, spin_until, call):
    node = Flaky(ros_context)
    client = rclpy.create_node('client', context=ros_context)
    executor.add_node(node)
    executor.add_node(client)
    assert spin_until(lambda: node.calls['timer'] >= 3, timeout=5.0)
    first = call(client, 'flaky')
    assert not first.success
    assert first.message.startswith('/flaky failed unexpectedly (ZeroDivisionError: division '
                                    'by zero); the node keeps running')
    assert '\n' not in first.message
    second = call(client, 'flaky')
    assert second.success and second.message == 'fine'
    node.wake.trigger()
    assert spin_until(lambda: node.calls['guard'] == 1, timeout=5.0)
    # rclpy may drop a trigger that comes while the failed callback is still being finished
    # (about 1 run in 40 under load): wake it until the node answers, as a new frame would.
    assert spin_until(lambda: node.calls['guard'] >= 2 or node.wake.trigger(), timeout=5.0)
    # rclpy's own services (parameters) still answer through the guard.
    assert node.get_parameter('use_sim_time').value is False
