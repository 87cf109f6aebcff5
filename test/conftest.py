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

"""Shared fixtures: every test run gets its own ROS domain, and discovery stays on localhost."""

import os
import time
from typing import Callable, Iterator, Optional

import pytest

# Set at import, before any test initialises rclpy or starts a node subprocess (which inherits
# the environment). Left at its default, DDS discovery would multicast on the network.
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.setdefault('ROS_DOMAIN_ID', str(1 + os.getpid() % 100))


@pytest.fixture
def ros_context() -> Iterator[object]:
    """Yield a fresh rclpy context, initialised for this test and shut down after it."""
    import rclpy
    from rclpy.context import Context

    context = Context()
    rclpy.init(context=context)
    try:
        yield context
    finally:
        context.try_shutdown()


@pytest.fixture
def executor(ros_context: object) -> Iterator[object]:
    """Yield a multithreaded executor bound to this test's context."""
    from rclpy.executors import MultiThreadedExecutor

    from pointing_teach.nodes.runtime import shutdown_executor

    executor = MultiThreadedExecutor(context=ros_context)
    try:
        yield executor
    finally:
        nodes = list(executor.get_nodes())
        shutdown_executor(executor)  # no callback still runs when its node goes
        for node in nodes:
            node.destroy_node()


@pytest.fixture
def spin_until(executor: object) -> Callable[[Callable[[], bool], float], bool]:
    """Return ``wait(condition, timeout)``: spin the executor until the condition holds.

    It returns whether the condition held before ``timeout`` seconds passed.
    """
    def wait(condition: Callable[[], bool], timeout: float) -> bool:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if condition():
                return True
            executor.spin_once(timeout_sec=0.05)
        return condition()

    return wait


@pytest.fixture
def call(spin_until) -> Callable[..., object]:
    """Return ``call(node, service, data=None, timeout=30.0, ready_timeout=10.0)``.

    It calls a Trigger service, or a SetBool service when ``data`` is given, and returns the
    answer. The test fails when the service does not appear within ``ready_timeout`` seconds or
    does not answer within ``timeout``.
    """
    from std_srvs.srv import SetBool, Trigger

    def call_service(node, service: str, data: Optional[bool] = None, timeout: float = 30.0,
                     ready_timeout: float = 10.0):
        kind = Trigger if data is None else SetBool
        client = node.create_client(kind, service)
        try:
            assert spin_until(client.service_is_ready, timeout=ready_timeout), (
                service + ' never appeared')
            request = kind.Request()
            if data is not None:
                request.data = data
            future = client.call_async(request)
            assert spin_until(future.done, timeout=timeout), service + ' gave no answer'
            return future.result()
        finally:
            node.destroy_client(client)

    return call_service


@pytest.fixture(scope='session')
def tiny_model(tmp_path_factory):
    """Return a small untrained PointingModel loaded from its own weights file.

    For tests of the nodes' behaviour, which does not depend on what the network learned.
    """
    from pointing_teach.vision.inference import PointingModel
    from pointing_teach.vision.model import build_model, ModelConfig
    from pointing_teach.vision.scenes import SceneConfig
    from pointing_teach.vision.weights_io import save_weights

    path = str(tmp_path_factory.mktemp('weights') / 'tiny.pt')
    save_weights(path, build_model(ModelConfig(width=0.125, min_channels=4)), SceneConfig(),
                 0.5, {}, views=2)
    return PointingModel.load(path)
