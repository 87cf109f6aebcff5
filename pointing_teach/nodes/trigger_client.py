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

"""One bounded call of a cell's Trigger or SetBool service, from a client node spun elsewhere."""

import contextlib
import threading
import time
from typing import Callable, Iterator, Optional, Tuple

from rclpy.context import Context
from rclpy.impl.implementation_singleton import rclpy_implementation
from rclpy.node import Node
from std_srvs.srv import SetBool, Trigger

READY_TIMEOUT_S = 10.0
# How often a wait looks whether ROS was shut down under it (SIGINT, SIGTERM).
POLL_S = 0.1


class ShutDown(RuntimeError):
    """ROS was shut down (Ctrl-C or SIGTERM) while a call waited."""

    def __init__(self, doing: str) -> None:
        super().__init__('interrupted while %s: ROS was shut down (Ctrl-C or SIGTERM)' % doing)


@contextlib.contextmanager
def shutdown_raises_shut_down(context: Context, doing: str) -> Iterator[None]:
    """Turn the middleware's error on a context shut down mid-call into :class:`ShutDown`.

    A signal shuts the context down from rclpy's handler, between any two lines of the
    caller: a call into rcl that follows a ``context.ok()`` check by a microsecond raises
    RCLError ("rcl node's context is invalid"), which is the same shutdown, not a failure
    (a SIGTERM to the demo mid-round met it once in CI, and the demo exited 1, not 130).
    """
    try:
        yield
    except rclpy_implementation.RCLError:
        if context.ok():
            raise
        raise ShutDown(doing) from None


def call_trigger(node: Node, name: str, data: Optional[bool] = None,
                 timeout_s: float = 60.0) -> Tuple[object, float]:
    """Call service ``name`` (Trigger, or SetBool with ``data``); return (response, seconds).

    The seconds run from the request to its answer. ``node`` must be spun by an executor on
    another thread; a service that is not there within 10 s, or an answer that does not come
    within ``timeout_s``, raises RuntimeError naming the service; a shutdown of ROS during
    either wait raises :class:`ShutDown` at once.
    """
    if not node.context.ok():
        raise ShutDown('calling ' + name)
    kind = Trigger if data is None else SetBool
    with shutdown_raises_shut_down(node.context, 'calling ' + name):
        client = node.create_client(kind, name)
        try:
            if not _wait(lambda: client.service_is_ready(), READY_TIMEOUT_S, node, name):
                raise RuntimeError('service %s is not available' % name)
            request = kind.Request()
            if data is not None:
                request.data = data
            start = time.perf_counter()
            future = client.call_async(request)
            done = threading.Event()
            future.add_done_callback(lambda _: done.set())
            # The event's own wait is the pause, so the answer is seen the moment it arrives.
            if not _wait(lambda: done.wait(POLL_S), timeout_s, node, name, pause_s=0.0):
                raise RuntimeError('%s gave no answer within %.0f s' % (name, timeout_s))
            return future.result(), time.perf_counter() - start
        finally:
            node.destroy_client(client)


def _wait(condition: Callable[[], bool], timeout_s: float, node: Node, name: str,
          pause_s: float = POLL_S) -> bool:
    """Poll ``condition`` until it holds (True) or ``timeout_s`` passes (False)."""
    deadline = time.monotonic() + timeout_s
    while not condition():
        if not node.context.ok():
            raise ShutDown('calling ' + name)
        if time.monotonic() > deadline:
            return False
        time.sleep(pause_s)
    return True
