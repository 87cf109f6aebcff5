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

"""Callbacks that cannot bring a node down: an unforeseen error becomes one line, not an exit.

rclpy's executor re-raises what a callback raises, so one bad request or one bad frame would end
the process (and in ``cell`` every node in it, the arm driver included). Each node refuses the
input it knows to be bad with its own message; these wrappers are the last line behind that:
a service answers ``success=False`` with one line naming the error, a timer or subscription
logs it (throttled), and the node keeps serving. Every node of the package is a
:class:`GuardedNode`, so no executor callback can be created unguarded.
"""

import functools
import time
from typing import Any, Callable, TypeVar

from rclpy.guard_condition import GuardCondition
from rclpy.node import Node
from rclpy.service import Service
from rclpy.subscription import Subscription
from rclpy.timer import Timer

Response = TypeVar('Response')
LOG_THROTTLE_S = 5.0


def describe(error: BaseException) -> str:
    """Return one line naming an unforeseen error: its type and its first line."""
    text = str(error).strip().splitlines()
    return '%s: %s' % (type(error).__name__, text[0]) if text else type(error).__name__


def guard_service(node: Node, service: str,
                  callback: Callable[[object, Response], Response]
                  ) -> Callable[[object, Response], Response]:
    """Return ``callback`` answering ``success=False`` and one line if it raises.

    A response without ``success`` and ``message`` (rclpy's own parameter services) goes back
    as it is, the error logged.
    """
    @functools.wraps(callback)
    def answer(request: object, response: Response) -> Response:
        try:
            return callback(request, response)
        except Exception as error:  # noqa: B902 - the last line: any error, one answer
            if node.context.ok():
                message = ('%s failed unexpectedly (%s); the node keeps running: report this '
                           'with the request and the node log' % (service, describe(error)))
                node.get_logger().error(message)
            else:  # shut down under the callback: nothing failed, and no answer can go out
                message = '%s: the node is shutting down' % service
            if hasattr(response, 'success') and hasattr(response, 'message'):
                response.success, response.message = False, message
            return response
    return answer


def guard_callback(node: Node, what: str, callback: Callable[..., None]) -> Callable[..., None]:
    """Return a timer or subscription ``callback`` that logs one line if it raises.

    A callback failing at every tick logs once per ``LOG_THROTTLE_S``; the throttle is this
    callback's own (rclpy throttles per call site, which would be this module's for all).
    """
    last_logged = [float('-inf')]

    @functools.wraps(callback)
    def run(*args: object) -> None:
        try:
            callback(*args)
        except Exception as error:  # noqa: B902 - the last line: any error, one log line
            if not node.context.ok():
                return  # shut down under the callback (a publish fails then): no fault
            now = time.monotonic()
            if now - last_logged[0] >= LOG_THROTTLE_S:
                last_logged[0] = now
                node.get_logger().error(
                    '%s failed (%s); the node keeps running and tries again on the next one'
                    % (what, describe(error)))
    return run


class GuardedNode(Node):
    """A Node whose services, timers, subscriptions and guard conditions are created guarded."""

    def interrupt(self) -> None:
        """End the waits of callbacks still running, because the process is shutting down.

        :func:`pointing_teach.nodes.runtime.run_nodes` calls it once, right after SIGINT or
        SIGTERM and before it waits for the running callbacks; a node whose callbacks wait on
        hardware cuts that wait short here. By default there is nothing to cut short.
        """

    def create_service(self, srv_type: Any, srv_name: str, callback: Callable[..., Any],
                       **kwargs: Any) -> Service:
        """Create a service whose callback answers any unforeseen error (:func:`guard_service`)."""
        name = self.resolve_service_name(srv_name)
        return super().create_service(srv_type, srv_name, guard_service(self, name, callback),
                                      **kwargs)

    def create_timer(self, timer_period_sec: float, callback: Callable[[], Any], *args: Any,
                     **kwargs: Any) -> Timer:
        """Create a timer whose callback logs any unforeseen error (:func:`guard_callback`)."""
        what = 'the %s timer' % getattr(callback, '__name__', 'a').strip('_')
        return super().create_timer(timer_period_sec, guard_callback(self, what, callback),
                                    *args, **kwargs)

    def create_subscription(self, msg_type: Any, topic: str, callback: Callable[..., Any],
                            *args: Any, **kwargs: Any) -> Subscription:
        """Create a subscription whose callback logs any unforeseen error."""
        return super().create_subscription(
            msg_type, topic, guard_callback(self, 'handling a message on %s' % topic, callback),
            *args, **kwargs)

    def create_guard_condition(self, callback: Callable[[], Any], *args: Any,
                               **kwargs: Any) -> GuardCondition:
        """Create a guard condition whose callback logs any unforeseen error."""
        what = 'the %s callback' % getattr(callback, '__name__', 'a').strip('_')
        return super().create_guard_condition(guard_callback(self, what, callback),
                                              *args, **kwargs)
