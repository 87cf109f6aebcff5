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

import contextlib
import faulthandler
import os
import random
import sys
import threading
import time
from typing import Any, Callable, Iterator, List, Optional, Sequence, Tuple

import rclpy
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.exceptions import (InvalidHandle, InvalidParameterTypeException,
                              InvalidParameterValueException)
from rclpy.executors import (Executor, ExternalShutdownException, MultiThreadedExecutor,
                             SingleThreadedExecutor)
from rclpy.impl.implementation_singleton import rclpy_implementation
from rclpy.node import Node
from rclpy.task import Task

from pointing_teach.nodes.parameters import format_usage, NodeUsage, wants_help

SHUTDOWN_WAIT_S = 10.0
STALL_LIMIT_S = 30.0
# How long a thread waiting for the GIL waits before the holder is asked to let go, s, in a
# process that spins nodes (Python's own is 5 ms). Where several nodes' callbacks run on
# threads of one process, a 30 fps camera's timer callback waited for it several times a
# frame and missed frames: `demo --rounds 3 --world realistic --track`, the camera gave
# 18.5-27.4 fps at 5 ms (three runs), 20.5-26.3 at 2 ms (one run), 29.1-30.0 at 1 ms (three).
GIL_SWITCH_INTERVAL_S = 0.001


def default_to_localhost() -> None:
    """Keep DDS discovery on this machine unless the user chose otherwise.

    Left at its default, discovery multicasts on every interface. A cell whose nodes run on one
    computer needs no more than localhost; set ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET to reach
    other machines.
    """
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')


def use_own_domain() -> str:
    """Give a self-contained run (demo, benchmarks) a ROS_DOMAIN_ID of its own; return it.

    Left at the default domain, its simulated camera and nodes would talk with a cell the user
    runs beside it. A ROS_DOMAIN_ID set by the user is kept; the node processes it starts
    inherit it.
    """
    return os.environ.setdefault('ROS_DOMAIN_ID', str(random.Random().randint(1, 101)))


FASTDDS_PROFILE = os.path.join(os.path.dirname(os.path.abspath(__file__)), 'fastdds_profile.xml')
PROFILE_VARIABLES = ('FASTRTPS_DEFAULT_PROFILES_FILE', 'FASTDDS_DEFAULT_PROFILES_FILE')


def configure_middleware() -> None:
    """Set this process's middleware defaults, before rclpy is initialised.

    Discovery stays on this machine (:func:`default_to_localhost`), and Fast DDS (the default
    RMW) gets the package's profile, whose larger shared-memory segment lets best-effort
    cameras deliver their frames (see fastdds_profile.xml). A profile, or another RMW, that
    the user chose is left alone.
    """
    default_to_localhost()
    if os.environ.get('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp').startswith('rmw_fastrtps') \
            and not any(os.environ.get(name) for name in PROFILE_VARIABLES):
        os.environ['FASTRTPS_DEFAULT_PROFILES_FILE'] = FASTDDS_PROFILE


class InlineCallbackGroup(MutuallyExclusiveCallbackGroup):
    """Short callbacks, run one at a time on the thread that spins the executor.

    :class:`InlineMultiThreadedExecutor` (the one :func:`run_nodes` makes) runs them there
    instead of handing each to its worker pool, whose hand-over costs more than a callback
    that only stores a message (the arm driver's 30 Hz ``object_position`` while the finder
    tracks). A callback in this group must never block: while it runs, nothing else starts.
    Other executors treat the group as any mutually exclusive one.
    """


class InlineMultiThreadedExecutor(MultiThreadedExecutor):
    """A MultiThreadedExecutor that runs :class:`InlineCallbackGroup` callbacks where it spins.

    Measured on the 2-core AMD EPYC: the arm driver alone with ``object_position`` at 30 Hz
    took 8.5-9.3 % of a core on Jazzy's MultiThreadedExecutor, 6.3 % on this one and 4.9 % on
    a SingleThreadedExecutor. Every other callback still goes to the pool.
    """

    def wait_for_ready_callbacks(self, *args: Any, **kwargs: Any) -> Tuple[Task, Any, Node]:
        """Return the next callback for the pool, running the inline ones met before it.

        The same arguments keep the base class's generator, and so its timeout, from one
        callback to the next.
        """
        while True:
            handler, entity, node = super().wait_for_ready_callbacks(*args, **kwargs)
            if not isinstance(getattr(entity, 'callback_group', None), InlineCallbackGroup):
                return handler, entity, node
            handler()
            handler.result()  # raises what the callback raised, as SingleThreadedExecutor does


def shutdown_executor(executor: Executor, spinner: Optional[threading.Thread] = None,
                      timeout_s: float = SHUTDOWN_WAIT_S) -> bool:
    """Stop ``executor`` and wait up to ``timeout_s`` for the callbacks it is still running.

    Call it before destroying the nodes. Jazzy's ``Executor.shutdown`` returns without waiting
    (its wait is skipped once the shutdown flag is set) and destroys its guard condition at
    once, and its MultiThreadedExecutor leaves the worker pool running (rclpy#1309 added the
    wait after the Jazzy wheels were built). A node destroyed under a running callback ends in
    "cannot use Destroyable because destruction was requested", and so does every callback
    still queued in the pool when the guard condition goes: each triggers it before running
    ("The following exception was never retrieved"). So the spin loops are stopped first, the
    pool is drained, and the executor is shut down last. ``spinner`` is the thread running
    ``executor.spin()``, if not this one. Returns whether everything stopped in time.
    """
    deadline = time.monotonic() + timeout_s
    stop_spinning(executor)
    waiters = [spinner] if spinner is not None else []
    pool = getattr(executor, '_executor', None)  # MultiThreadedExecutor's ThreadPoolExecutor
    for waiter in waiters:
        waiter.join(max(0.0, deadline - time.monotonic()))
    if pool is not None and not any(waiter.is_alive() for waiter in waiters):
        drain = threading.Thread(target=pool.shutdown, daemon=True)
        drain.start()
        drain.join(max(0.0, deadline - time.monotonic()))
        waiters.append(drain)
    executor.shutdown()
    return not any(waiter.is_alive() for waiter in waiters)


def interrupt_nodes(nodes: Sequence[Node]) -> None:
    """Let each node cut short what its callbacks wait for, before they are waited for.

    See :meth:`pointing_teach.nodes.guard.GuardedNode.interrupt` (the arm driver stops a
    motion there); a node without the method is left as it is.
    """
    for node in nodes:
        interrupt = getattr(node, 'interrupt', None)
        if interrupt is not None:
            interrupt()


def stop_spinning(executor: Executor) -> None:
    """Make ``executor``'s spin loops return, keeping the guard condition its callbacks trigger.

    What Jazzy's ``Executor.shutdown`` does before it destroys that guard condition; an rclpy
    without these attributes is left to its own ``shutdown``.
    """
    lock, guard = getattr(executor, '_shutdown_lock', None), getattr(executor, '_guard', None)
    if lock is None or guard is None or not hasattr(executor, '_is_shutdown'):
        return
    with lock:
        executor._is_shutdown = True
    guard.trigger()


class StallWatchdog:
    """End the process, printing every thread's stack, once no Python code could run for a while.

    A spin thread blocked inside the middleware while it holds the GIL stops every thread of
    the process, the signal handlers included: the node then neither answers nor exits, and
    says nothing. It happened a few times in a hundred runs of the test that starts the cell's
    nodes as processes, in the localizer and in the finder, each time inside rclpy's
    ``take_message`` (which keeps the GIL across the rmw's locks: ros2/rclpy#1722, #1025),
    each time just after ``LatestImage`` had replaced its subscription, which it no longer does.
    faulthandler's timer thread needs no GIL; a Python thread re-arms it ten times per limit, so it
    fires only when that thread could not run for ``limit_s``. It then writes "Timeout" and the
    stacks to stderr and exits with status 1, so that the user sees why and a supervisor (launch's
    ``respawn``, systemd) can start the node again. Waits that release the GIL, as rclpy's
    ``wait``, torch, OpenCV and ``time.sleep`` do, never trip it; a process stopped (Ctrl-Z)
    for longer than the limit exits when it is continued.
    """

    def __init__(self, limit_s: float = STALL_LIMIT_S) -> None:
        self._limit_s, self._beat_s = limit_s, limit_s / 10
        self._stopped = threading.Event()
        self._thread = threading.Thread(target=self._beat, name='stall-watchdog', daemon=True)

    def _beat(self) -> None:
        while True:
            faulthandler.dump_traceback_later(self._limit_s, exit=True, file=sys.__stderr__)
            if self._stopped.wait(self._beat_s):
                return

    def __enter__(self) -> 'StallWatchdog':
        if sys.__stderr__ is not None:  # faulthandler writes to a file descriptor
            self._thread.start()
        return self

    def __exit__(self, *exc_info: object) -> None:
        self._stopped.set()
        if self._thread.is_alive():
            self._thread.join()
        faulthandler.cancel_dump_traceback_later()


@contextlib.contextmanager
def short_gil_switch_interval(seconds: float = GIL_SWITCH_INTERVAL_S) -> Iterator[None]:
    """Within the block, a thread waiting for the GIL gets it after ``seconds`` (see above)."""
    previous = sys.getswitchinterval()
    sys.setswitchinterval(seconds)
    try:
        yield
    finally:
        sys.setswitchinterval(previous)


def run_node(make_node: Callable[[], Node], args: Optional[List[str]] = None,
             usage: Optional[NodeUsage] = None, one_at_a_time: bool = False) -> int:
    """Run the one node built by ``make_node``; see :func:`run_nodes`.

    With ``one_at_a_time`` its callbacks run one after the other on a SingleThreadedExecutor,
    for a node that needs no callback to run beside another: the localizer and the finder,
    which take the latest image before inference starts, the calibration node and sim_cell,
    whose callbacks never wait. On rclpy Jazzy a
    MultiThreadedExecutor hands every event to its pool and costs a 30 fps 640x480 camera a
    third of a core, which the model then lacks; the single-threaded one costs a twentieth.
    (rclpy.experimental's EventsExecutor hung in its shutdown while a callback ran.) The
    executor spins on a worker thread, not the main thread: there, under load, torch's OpenMP
    threads spin-waiting made the model several times slower.
    """
    return run_nodes(lambda: [make_node()], args, usage=usage,
                     executor=SingleThreadedExecutor if one_at_a_time else None)


def run_nodes(make_nodes: Callable[[], Sequence[Node]], args: Optional[List[str]] = None,
              threads: int = 4, usage: Optional[NodeUsage] = None,
              executor: Optional[Callable[[], Executor]] = None,
              stall_limit_s: float = STALL_LIMIT_S) -> int:
    """Initialise rclpy, spin the nodes built by ``make_nodes`` until shutdown, clean up.

    With ``-h`` or ``--help`` (outside ``--ros-args``) it prints ``usage`` and returns 0
    before anything starts.

    The executor is multithreaded so that slow callbacks (inference, arm motion) in their own
    callback groups never stall subscriptions or a stop service; callbacks of an
    :class:`InlineCallbackGroup` run on its spinning thread. It gets at least ``threads``
    threads, not one per core: on a 2-core machine a pick and an inference would otherwise hold
    every thread. ``executor``, if given, makes the executor instead, which then spins on a
    worker thread (see :func:`run_node`).

    Errors raised while building the nodes (a port or a source that cannot be opened, bad
    parameters) are reported on one line and turned into exit status 1, not a traceback.
    From start to end a :class:`StallWatchdog` ends the process if it stalls ``stall_limit_s``,
    and threads switch as :func:`short_gil_switch_interval` has them.
    """
    if usage is not None and wants_help(args):
        return print_usage(usage)
    configure_middleware()
    sys.unraisablehook = quiet_half_built_futures(sys.unraisablehook)
    with StallWatchdog(stall_limit_s), short_gil_switch_interval():
        return _spin_nodes(make_nodes, args, threads, executor)


def quiet_half_built_futures(previous: Callable[[Any], None]) -> Callable[[Any], None]:
    """Return an unraisable hook that drops rclpy's half-built futures and passes on the rest.

    A Ctrl-C's KeyboardInterrupt can land in the main thread's spin while rclpy builds a Task,
    before ``Future.__init__`` has set ``_exception``; the shutdown then goes on as it should,
    but the half-built Task's ``__del__`` raises AttributeError when it is collected, and
    Python prints that as a traceback ("Exception ignored in: <function Future.__del__>"; the
    camera's SIGUSR1-then-SIGINT test met it once in CI). Every other unraisable exception
    still reaches ``previous``. A ``previous`` that is already such a hook is returned as it
    is, so that a process calling :func:`run_nodes` again does not stack them.
    """
    if getattr(previous, 'quiets_half_built_futures', False):
        return previous

    def hook(unraisable: Any) -> None:
        where = unraisable.object
        if isinstance(unraisable.exc_value, AttributeError) and \
                getattr(where, '__module__', None) == 'rclpy.task' and \
                getattr(where, '__name__', None) == '__del__':
            return
        previous(unraisable)
    hook.quiets_half_built_futures = True
    return hook


def _spin_nodes(make_nodes: Callable[[], Sequence[Node]], args: Optional[List[str]],
                threads: int, executor: Optional[Callable[[], Executor]]) -> int:
    nodes: List[Node] = []
    spinning: Optional[Executor] = None
    spinner: Optional[threading.Thread] = None
    try:
        # Inside the try: a Ctrl-C while the middleware starts must still shut it down, or its
        # threads are torn down at exit ("terminate called without an active exception").
        rclpy.init(args=args)
        nodes = list(make_nodes())
        spinning = executor() if executor is not None else InlineMultiThreadedExecutor(
            num_threads=max(threads, os.cpu_count() or 1))
        for node in nodes:
            spinning.add_node(node)
        if executor is None:
            spin_until_shutdown(spinning)
        else:
            spinner = threading.Thread(target=spin_until_shutdown, args=(spinning,),
                                       name='executor')
            spinner.start()
            # Woken by the shutdown that SIGINT or SIGTERM brings (rclpy's signal handlers).
            spinner.join()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except rclpy_implementation.RCLError:
        # A signal while the nodes were being built (loading a model takes seconds) shut the
        # context down under them: that is a shutdown too, not a failure to report.
        if rclpy.ok():
            raise
    except StartupError as error:
        print('error: %s' % error, flush=True)
        return 1
    except (InvalidParameterValueException, InvalidParameterTypeException) as error:
        # A -p override that the node refuses (out of its range, of another type). rclpy's
        # message is "text[. Reason: why]: name".
        text, name = str(error).rsplit(': ', 1)
        print('error: parameter %s refused: %s; --help lists the parameters, their types and '
              'ranges' % (name, text.split('Reason: ')[-1]), flush=True)
        return 1
    finally:
        if spinning is not None:
            interrupt_nodes(nodes)
            shutdown_executor(spinning, spinner)
        for node in reversed(nodes):
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


def spin_until_shutdown(executor: Executor) -> None:
    """Spin ``executor`` until its context shuts down, which ends it quietly.

    A SIGINT or SIGTERM shuts the context down from rclpy's signal handler, on whatever the
    spin loop is doing: between two waits it raises ExternalShutdownException, but while it
    builds its wait set Jazzy raises RCLError ("the given context is not valid"), which is the
    same shutdown and no failure (1 in 15 SIGTERMs to a 30 fps camera met it).

    Jazzy's executor also raises InvalidHandle while it builds its wait set when a
    subscription is destroyed on another thread between its collecting the subscription's QoS
    event handlers and adding them (ros2/rclpy#1284): a node that re-subscribes for its
    publishers' QoS (``LatestImage``) on a multithreaded executor met it, and the exception
    ended the spin, and the node, with a traceback. The next wait set leaves the destroyed
    entity out, so the spin goes on.
    """
    while True:
        try:
            executor.spin()
            return
        except ExternalShutdownException:
            return
        except InvalidHandle:
            if not executor.context.ok():
                return
        except rclpy_implementation.RCLError:
            if executor.context.ok():
                raise
            return


def print_usage(usage: NodeUsage) -> int:
    """Print ``usage`` for ``--help`` and return exit status 0, also into a closed pipe."""
    try:
        print(format_usage(usage), flush=True)
    except BrokenPipeError:
        # `camera --help | head` closed the pipe: what was wanted has been read. Point stdout
        # at /dev/null so that the interpreter's own flush at exit does not fail again.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
    return 0


class StartupError(RuntimeError):
    """A node cannot start; the message says what is wrong and what to do."""
