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

"""The process group behind ``cell --processes``, with plain Python children (no ROS)."""

import re
import signal
import sys
import threading
import time

import pytest

from pointing_teach.process_group import describe_status, GroupError, ProcessGroup

# A child that runs until SIGINT and then ends as a node does (status 0).
SERVING = ('import signal, sys, time\n'
           'signal.signal(signal.SIGINT, lambda *_: sys.exit(0))\n'
           'time.sleep(60)\n')
STUBBORN = 'import signal, time\nsignal.signal(signal.SIGINT, signal.SIG_IGN)\ntime.sleep(60)\n'


def python(code: str):
    return [sys.executable, '-c', code]


def group(lines):
    return ProcessGroup(stop_timeout_s=3.0, report=lines.append)


def test_a_child_that_ends_stops_the_others_and_gives_its_status():
    lines = []
    with group(lines) as children:
        children.start('finder', python('import sys, time; time.sleep(0.5); sys.exit(3)'))
        serving = children.start('localizer', python(SERVING))
        assert children.supervise() == 3
    assert serving.process.returncode == 0  # asked to stop with SIGINT, not killed
    assert 'finder ended (status 3): stopping the others' in lines


def test_a_child_that_ends_with_status_0_is_still_a_failure():
    with group([]) as children:
        children.start('camera', python('pass'))
        assert children.supervise() == 1


def test_a_requested_stop_ends_every_child_and_gives_0():
    with group([]) as children:
        started = [children.start(name, python(SERVING)) for name in ('sim_cell', 'finder')]
        time.sleep(0.5)  # their signal handlers in place
        threading.Timer(0.3, children.request_stop).start()
        assert children.supervise() == 0
    assert [child.process.returncode for child in started] == [0, 0]


def test_a_child_that_ignores_sigint_is_killed_and_the_status_says_so():
    lines = []
    with group(lines) as children:
        stubborn = children.start('dobot', python(STUBBORN))
        time.sleep(0.5)
        children.request_stop()
        started = time.monotonic()
        assert children.supervise() == 1
        assert time.monotonic() - started < 6.0
    assert stubborn.process.returncode == -signal.SIGKILL
    assert 'dobot did not stop within 3 s: killed' in lines


def test_waits_are_bounded_and_say_what_they_waited_for():
    with group([]) as children:
        children.start('sim_cell', python(SERVING))
        with pytest.raises(GroupError, match=r"^the arm's port did not come within 0.3 s$"):
            children.wait_for(lambda: False, 0.3, "the arm's port")
        children.start('localizer', python('import sys; sys.exit(1)'))
        with pytest.raises(GroupError, match=r'^localizer ended \(status 1\) while waiting'):
            children.wait_for(lambda: False, 30.0, "the arm's port")
        children.request_stop()
        assert children.wait_for(lambda: False, 30.0, "the arm's port") is False


def test_a_command_that_cannot_start_is_named():
    with group([]) as children:
        with pytest.raises(GroupError, match='^cannot start finder \\(/nonexistent/finder\\)'):
            children.start('finder', ['/nonexistent/finder'])


def stop_when(condition, timeout_s: float, stop) -> None:
    """Call ``stop`` once ``condition()`` holds, or after ``timeout_s`` in any case."""
    deadline = time.monotonic() + timeout_s
    while not condition() and time.monotonic() < deadline:
        time.sleep(0.05)
    stop()


def test_a_respawning_child_that_fails_after_running_a_while_is_started_again():
    lines = []
    with ProcessGroup(stop_timeout_s=3.0, report=lines.append, respawn_after_s=0.3) as children:
        crashing = children.start('finder', python('import sys, time; time.sleep(0.5); '
                                                   'sys.exit(1)'), respawn=True)
        # Stop once it was started again twice (or after 30 s): a loaded machine starts
        # Python slowly, so a fixed time would see fewer respawns.
        threading.Thread(target=stop_when, args=(lambda: crashing.respawns >= 2, 30.0,
                                                 children.request_stop), daemon=True).start()
        assert children.supervise() == 0
    assert crashing.respawns >= 2
    assert any(re.match(r'finder ended \(status 1\) after \d+ s: starting it again$', line)
               for line in lines), lines
    assert any(re.match(r'started finder again \(pid \d+\)$', line) for line in lines), lines


def test_a_respawning_child_is_started_again_only_after_the_delay():
    lines = []
    with ProcessGroup(stop_timeout_s=3.0, report=lines.append, respawn_after_s=0.0,
                      respawn_delay_s=1.5) as children:
        crashing = children.start('finder', python('import sys; sys.exit(1)'), respawn=True)
        ended_at = []

        def stop_once_started_again():
            while not any(line.startswith('finder ended') for line in lines):
                time.sleep(0.01)
            ended_at.append(time.monotonic())
            stop_when(lambda: crashing.respawns >= 1, 30.0, children.request_stop)

        threading.Thread(target=stop_once_started_again, daemon=True).start()
        assert children.supervise() == 0  # waiting to start again is not having ended
        started_again_after = crashing.started_at - ended_at[0]
    assert crashing.respawns == 1
    assert 'finder ended (status 1) after 0 s: starting it again in 1.5 s' in lines, lines
    assert 1.4 < started_again_after < 3.0, started_again_after


def test_a_stop_while_a_child_waits_to_start_again_does_not_start_it():
    lines = []
    with ProcessGroup(stop_timeout_s=3.0, report=lines.append, respawn_after_s=0.0,
                      respawn_delay_s=60.0) as children:
        crashing = children.start('finder', python('import sys; sys.exit(1)'), respawn=True)
        threading.Thread(target=stop_when, args=(
            lambda: any('starting it again in 60 s' in line for line in lines), 30.0,
            children.request_stop), daemon=True).start()
        started = time.monotonic()
        assert children.supervise() == 0
        assert time.monotonic() - started < 30.0
    assert crashing.respawns == 0
    assert not any(line.startswith('started finder again') for line in lines), lines


def test_a_respawning_child_that_fails_as_it_starts_ends_the_group():
    with ProcessGroup(stop_timeout_s=3.0, report=[].append, respawn_after_s=5.0) as children:
        failing = children.start('finder', python('import sys; sys.exit(4)'), respawn=True)
        children.start('localizer', python(SERVING))
        assert children.supervise() == 4
    assert failing.respawns == 0


def test_a_child_that_cannot_be_started_again_ends_the_group(tmp_path):
    script = tmp_path / 'finder'
    script.write_text('#!/bin/sh\nrm "$0"\nexit 3\n')  # gone once it ran
    script.chmod(0o755)
    lines = []
    with ProcessGroup(stop_timeout_s=3.0, report=lines.append, respawn_after_s=0.0,
                      respawn_delay_s=0.1) as children:
        crashing = children.start('finder', [str(script)], respawn=True)
        assert children.supervise() == 3
    assert crashing.respawns == 0
    assert any(line.startswith('cannot start finder (%s)' % script) for line in lines), lines
    assert lines[-1] == 'finder ended (status 3): stopping the others', lines


def test_exit_statuses_in_words():
    assert describe_status(1) == 'status 1'
    assert describe_status(-signal.SIGKILL) == 'signal SIGKILL'
