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

"""Child processes started together and stopped together: what ``ros2 launch`` does for a cell.

``cell --processes`` gives every node a process of its own (a Python interpreter, and so a GIL,
of its own) on machines without ``ros2 launch``. The group starts its children in order, and
:meth:`ProcessGroup.supervise` waits until one of them ends or the group is asked to stop (a
signal). Then it stops the others: each gets SIGINT, as Ctrl-C gives a node, and whatever still
runs after ``stop_timeout_s`` is killed. A child that ends by itself is reported with its exit
status, and the group's status is that child's. A child started with ``respawn``, as launch's
``respawn=True``, is started again instead, if it had run ``respawn_after_s`` (a node that
fails as it starts would fail again at once), ``respawn_delay_s`` later, as launch's
``respawn_delay``. Every wait is bounded.
"""

import dataclasses
import signal
import subprocess
import threading
import time
from typing import Callable, Dict, List, Optional, Sequence

POLL_S = 0.05
# Exit statuses of a child stopped on request: done, Ctrl-C (130, as a shell reports it), or
# ended by the signal itself.
STOPPED = (0, 130, -signal.SIGINT, -signal.SIGTERM)


class GroupError(RuntimeError):
    """A child could not start, or what it had to wait for did not come; says which and why."""


@dataclasses.dataclass
class Child:
    """A started child: its name, command and process, and how often it was started again."""

    name: str
    command: List[str]
    env: Optional[Dict[str, str]]
    process: subprocess.Popen
    respawn: bool = False
    started_at: float = dataclasses.field(default_factory=time.monotonic)
    respawns: int = 0
    restart_at: Optional[float] = None  # set while it waits to be started again


class ProcessGroup:
    """Children that live and end together; use as a context manager, which stops them."""

    def __init__(self, stop_timeout_s: float = 20.0,
                 report: Callable[[str], None] = print, respawn_after_s: float = 10.0,
                 respawn_delay_s: float = 0.0) -> None:
        """Stop children within ``stop_timeout_s``; ``report`` gets a line per start and end.

        A respawning child is started again only if it had run ``respawn_after_s``, and
        ``respawn_delay_s`` after it ended.
        """
        self.stop_timeout_s = float(stop_timeout_s)
        self.respawn_after_s = float(respawn_after_s)
        self.respawn_delay_s = float(respawn_delay_s)
        self.children: List[Child] = []
        self._report = report
        self._stop_requested = threading.Event()

    def __enter__(self) -> 'ProcessGroup':
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.stop()

    def start(self, name: str, command: Sequence[str], env: Optional[Dict[str, str]] = None,
              respawn: bool = False) -> Child:
        """Start ``command`` as the child ``name``; its output goes where this process's goes."""
        child = Child(name, list(command), env, _spawn(name, command, env), respawn)
        self.children.append(child)
        self._report('started %s (pid %d)' % (name, child.process.pid))
        return child

    def request_stop(self) -> None:
        """Ask :meth:`supervise` (or :meth:`wait_for`) to return; safe in a signal handler."""
        self._stop_requested.set()

    @property
    def stop_requested(self) -> bool:
        """Whether :meth:`request_stop` was called."""
        return self._stop_requested.is_set()

    def ended(self) -> Optional[Child]:
        """Return the first child that has ended, or None while all run or wait to."""
        return next((c for c in self.children
                     if c.restart_at is None and c.process.poll() is not None), None)

    def wait_for(self, condition: Callable[[], bool], timeout_s: float, what: str) -> bool:
        """Wait until ``condition()`` holds; False if a stop was requested first.

        Raises GroupError when ``timeout_s`` passes, or a child ends, before it holds; the
        message says ``what`` was waited for.
        """
        deadline = time.monotonic() + timeout_s
        while not condition():
            if self.stop_requested:
                return False
            child = self.ended()
            if child is not None:
                raise GroupError('%s ended (%s) while waiting for %s'
                                 % (child.name, describe_status(child.process.returncode), what))
            if time.monotonic() > deadline:
                raise GroupError('%s did not come within %g s' % (what, timeout_s))
            time.sleep(POLL_S)
        return True

    def supervise(self) -> int:
        """Wait until a child ends or a stop is requested; stop the rest; return the status.

        The status is 0 after a requested stop that every child obeyed, else the first
        ending child's (1 if it was 0: a child may not end by itself), or 1 where a child had
        to be killed.
        """
        ended = None
        while ended is None and not self.stop_requested:
            self._start_due()
            ended = self.ended()
            if ended is not None and ended.respawn and self._will_respawn(ended):
                ended = None
            time.sleep(POLL_S)
        status = 0
        if ended is not None:
            code = ended.process.returncode
            self._report('%s ended (%s): stopping the others'
                         % (ended.name, describe_status(code)))
            status = code if code > 0 else 1
        return self.stop() or status

    def _will_respawn(self, child: Child) -> bool:
        """Whether ``child``, which ended, is to be started again; if so, say when.

        It is if it failed after running long enough. One that ended as a stopped node does (a
        Ctrl-C from the terminal reaches every child at once) is not.
        """
        ran_s = time.monotonic() - child.started_at
        code = child.process.returncode
        if ran_s < self.respawn_after_s or code in STOPPED or self.stop_requested:
            return False
        child.restart_at = time.monotonic() + self.respawn_delay_s
        self._report('%s ended (%s) after %.0f s: starting it again%s'
                     % (child.name, describe_status(code), ran_s,
                        ' in %g s' % self.respawn_delay_s if self.respawn_delay_s else ''))
        return True

    def _start_due(self) -> None:
        """Start again the children whose restart is due; one that cannot start has ended."""
        for child in self.children:
            if child.restart_at is None or time.monotonic() < child.restart_at:
                continue
            child.restart_at = None
            try:
                child.process = _spawn(child.name, child.command, child.env)
            except GroupError as error:
                self._report(str(error))
                child.respawn = False  # so it counts as ended, and the group stops
                continue
            child.started_at, child.respawns = time.monotonic(), child.respawns + 1
            self._report('started %s again (pid %d)' % (child.name, child.process.pid))

    def stop(self) -> int:
        """Stop every child still running; return 1 if one had to be killed, else 0.

        A Ctrl-C in a terminal reaches the children too, so each first gets a moment to end
        by itself before it is sent SIGINT, and a node is not interrupted twice in its
        shutdown.
        """
        deadline = time.monotonic() + self.stop_timeout_s
        grace = time.monotonic() + min(1.0, self.stop_timeout_s / 2)
        signalled = set()
        while time.monotonic() < deadline:
            running = [c for c in self.children if c.process.poll() is None]
            if not running:
                break
            if time.monotonic() >= grace:
                for child in running:
                    if child.process.pid not in signalled:
                        signalled.add(child.process.pid)
                        child.process.send_signal(signal.SIGINT)
            time.sleep(POLL_S)
        killed = 0
        for child in self.children:
            if child.process.poll() is None:
                self._report('%s did not stop within %g s: killed'
                             % (child.name, self.stop_timeout_s))
                child.process.kill()
                child.process.wait()
                killed = 1
        return killed


def _spawn(name: str, command: Sequence[str], env: Optional[Dict[str, str]]) -> subprocess.Popen:
    try:
        return subprocess.Popen(list(command), env=env)
    except OSError as error:
        raise GroupError('cannot start %s (%s): %s' % (name, command[0], error)) from None


def describe_status(code: int) -> str:
    """Return a process's exit status in words: 'status 1', 'signal SIGKILL'."""
    if code is not None and code < 0:
        try:
            return 'signal %s' % signal.Signals(-code).name
        except ValueError:
            return 'signal %d' % -code
    return 'status %s' % code


def install_stop_handlers(group: ProcessGroup) -> None:
    """Make SIGINT and SIGTERM ask ``group`` to stop (call from the main thread)."""
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda *_: group.request_stop())
