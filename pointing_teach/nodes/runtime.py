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

"""What every node executable shares: a safe discovery default and the Jazzy-safe spin."""

import os
import threading
from typing import Callable, List, Optional, Sequence

import rclpy
from rclpy.executors import Executor, ExternalShutdownException, MultiThreadedExecutor
from rclpy.node import Node

SHUTDOWN_WAIT_S = 10.0


def default_to_localhost() -> None:
    """Keep DDS discovery on this machine unless the user chose otherwise.

    Left at its default, discovery multicasts on every interface. A cell whose nodes run on one
    computer needs no more than localhost; set ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET to reach
    other machines.
    """
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')


def shutdown_executor(executor: Executor, spinner: Optional[threading.Thread] = None,
                      timeout_s: float = SHUTDOWN_WAIT_S) -> bool:
    """Stop ``executor`` and wait up to ``timeout_s`` for the callbacks it is still running.

    Call it before destroying the nodes. Jazzy's ``Executor.shutdown`` returns without waiting
    (its wait is skipped once the shutdown flag is set), and its MultiThreadedExecutor leaves
    the worker pool running (rclpy#1309 added the wait after the Jazzy wheels were built); a node
    destroyed under a running callback ends in "cannot use Destroyable because destruction was
    requested". ``spinner`` is the thread running ``executor.spin()``, if not this one. Returns
    whether everything stopped in time.
    """
    executor.shutdown()
    waiters = [spinner] if spinner is not None else []
    pool = getattr(executor, '_executor', None)  # MultiThreadedExecutor's ThreadPoolExecutor
    if pool is not None:
        waiter = threading.Thread(target=pool.shutdown, daemon=True)
        waiter.start()
        waiters.append(waiter)
    for waiter in waiters:
        waiter.join(timeout_s)
    return not any(waiter.is_alive() for waiter in waiters)


def run_node(make_node: Callable[[], Node], args: Optional[List[str]] = None) -> int:
    """Run the one node built by ``make_node``; see :func:`run_nodes`."""
    return run_nodes(lambda: [make_node()], args)


def run_nodes(make_nodes: Callable[[], Sequence[Node]], args: Optional[List[str]] = None,
              threads: int = 4) -> int:
    """Initialise rclpy, spin the nodes built by ``make_nodes`` until shutdown, clean up.

    The executor is multithreaded so that slow callbacks (inference, arm motion) in their own
    callback groups never stall subscriptions or a stop service. It gets at least ``threads``
    threads, not one per core: on a 2-core machine a pick and an inference would otherwise hold
    every thread.

    Errors raised while building the nodes (a port or a source that cannot be opened, bad
    parameters) are reported on one line and turned into exit status 1, not a traceback.
    """
    default_to_localhost()
    rclpy.init(args=args)
    nodes: List[Node] = []
    executor: Optional[Executor] = None
    try:
        nodes = list(make_nodes())
        executor = MultiThreadedExecutor(num_threads=max(threads, os.cpu_count() or 1))
        for node in nodes:
            executor.add_node(node)
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except StartupError as error:
        print('error: %s' % error, flush=True)
        return 1
    finally:
        if executor is not None:
            shutdown_executor(executor)
        for node in reversed(nodes):
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


class StartupError(RuntimeError):
    """A node cannot start; the message says what is wrong and what to do."""
