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

"""A call whose ROS is shut down under it says so, however far into rcl the shutdown meets it."""

import pytest
import rclpy
from rclpy.impl.implementation_singleton import rclpy_implementation
from std_srvs.srv import Trigger

from pointing_teach.nodes.trigger_client import call_trigger, shutdown_raises_shut_down, ShutDown


def test_an_rcl_call_on_a_context_shut_down_after_its_check_is_a_shut_down(ros_context):
    node = rclpy.create_node('caller', context=ros_context)
    client = node.create_client(Trigger, 'anything')
    assert ros_context.ok()  # the caller's check passes; the signal comes right after it
    ros_context.shutdown()
    with pytest.raises(ShutDown, match='interrupted while asking: ROS was shut down'):
        with shutdown_raises_shut_down(ros_context, 'asking'):
            client.service_is_ready()


def test_an_rcl_error_on_a_live_context_is_not_taken_for_a_shut_down(ros_context):
    with pytest.raises(rclpy_implementation.RCLError, match='the middleware failed'):
        with shutdown_raises_shut_down(ros_context, 'asking'):
            raise rclpy_implementation.RCLError('the middleware failed')


def test_a_call_after_the_shutdown_raises_shut_down_naming_the_service(ros_context):
    node = rclpy.create_node('caller', context=ros_context)
    ros_context.shutdown()
    with pytest.raises(ShutDown, match='calling teach_object'):
        call_trigger(node, 'teach_object', timeout_s=1.0)
