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


"""``benchmark console``: the operator console's three targets on the simulated cell.

- frames: two browsers (Debian's chromium, driven by Playwright) show the page for
  ``--seconds``; each page's own timestamps give the frames it showed per second and how long
  after its publication (the header stamp) each frame was on screen; beside them the rate at
  which the camera published.
- stop: with the emulated arm moving through a pick at real-time speed, STOP is clicked in the
  page; the figure is the time from the click (the page's clock) to the moment the emulator's
  joints stopped moving (polled every millisecond; one clock, one machine).
- idle CPU: the simulated cell and a separate ``console`` process run with no browser open; the
  console's CPU time over ``--seconds`` (its own rclpy executor and DDS participant, the
  diagnostics it follows, the idle server) bounds what it adds to the cell, where it shares
  the cell's executor. With no page open it does not subscribe to the camera or the pose.
"""

import argparse
import os
import subprocess
import sys
import tempfile
import threading
import time
from typing import Optional, TYPE_CHECKING

import numpy as np

from pointing_teach.benchmarks.timing import cpu_seconds

if TYPE_CHECKING:  # both need ROS or the test extra, imported when the benchmark runs
    from playwright.sync_api import Playwright

    from pointing_teach.benchmarks.console_cell import ConsoleCell

TARGETS_M = ((0.24, -0.05), (0.18, 0.12))  # table points the arm reaches, magician_base
DESCRIPTION = 'operator console: frame rate and latency in two browsers, STOP latency, idle CPU'


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add this benchmark's options."""
    parser.add_argument('--seconds', type=float, default=60.0,
                        help='how long the frames and the idle CPU are measured (default 60)')
    parser.add_argument('--stops', type=int, default=10, help='STOP clicks to time (default 10)')
    parser.add_argument('--fps', type=float, default=10.0,
                        help="the simulated camera's rate (default 10, the cell's)")
    parser.add_argument('--only', choices=('frames', 'stop', 'cpu'),
                        help='run one of the three measurements')


def _percentiles(values) -> str:
    values = np.asarray(values, dtype=float)
    if values.size == 0:
        return 'none'
    return 'median %.0f, p95 %.0f, max %.0f' % (
        np.median(values), np.percentile(values, 95), values.max())


def measure_frames(cell: 'ConsoleCell', playwright: 'Playwright', seconds: float) -> None:
    """Print frames shown per second and their latency in two browsers over ``seconds``."""
    from pointing_teach.benchmarks.console_cell import launch_chromium
    browsers = [launch_chromium(playwright) for _ in range(2)]
    try:
        pages = [browser.new_page() for browser in browsers]
        for page in pages:
            page.goto(cell.url)
            page.wait_for_function('consoleStats.streams.camera.shown > 5', timeout=30000)
        before = [page.evaluate('consoleStats.streams.camera.shown') for page in pages]
        first = len(cell.camera_delays_ms)
        started = time.monotonic()
        time.sleep(seconds)
        elapsed = time.monotonic() - started
        delays = cell.camera_delays_ms[first:]
        print('camera published %.1f frames/s over %.0f s; stamp to arrival at a ROS node, ms: %s'
              % (len(delays) / elapsed, elapsed, _percentiles(delays)))
        for index, (page, shown_before) in enumerate(zip(pages, before), 1):
            shown = page.evaluate('consoleStats.streams.camera.shown') - shown_before
            latencies = page.evaluate(
                'consoleStats.streams.camera.latencies_ms.slice(-%d)' % max(shown, 1))
            print('browser %d showed %.1f frames/s; publication to shown, ms: %s'
                  % (index, shown / elapsed, _percentiles(latencies)))
    finally:
        for browser in browsers:
            browser.close()


def _stopped_at(samples, clicked_s: float) -> Optional[float]:
    """Return the last time the joints changed in ``samples`` [(time, joints)], after a click."""
    changed = [now for (now, joints), (_, previous) in zip(samples[1:], samples)
               if joints != previous]
    if not changed or changed[-1] < clicked_s:
        return None
    return changed[-1]


def measure_stop(cell: 'ConsoleCell', playwright: 'Playwright', stops: int) -> None:
    """Print the delay from a click on STOP to the emulated arm standing still."""
    from pointing_teach.benchmarks.console_cell import launch_chromium
    browser = launch_chromium(playwright)
    delays, answered = [], []
    try:
        page = browser.new_page()
        page.goto(cell.url)
        page.wait_for_function('consoleStats.streams.camera.shown > 0', timeout=30000)
        for index in range(stops):
            # Two targets far apart, so every pick starts with a long motion.
            cell.place_target(TARGETS_M[index % 2])
            samples = []
            page.click('button[data-action=pick]')
            deadline = time.monotonic() + 10.0
            while time.monotonic() < deadline and not cell.emulator.busy:
                time.sleep(0.001)
            time.sleep(0.3)  # well into the first motion
            done = threading.Event()

            def poll() -> None:
                while not done.is_set():
                    samples.append((time.time(), cell.emulator.joints))
                    time.sleep(0.001)
            poller = threading.Thread(target=poll, daemon=True)
            poller.start()
            page.click('#stop')
            page.wait_for_function('consoleStats.stop.length > %d' % len(delays), timeout=10000)
            page.wait_for_function("!document.querySelector('#answer').textContent"
                                   ".startsWith('pick: …')", timeout=30000)
            time.sleep(0.3)
            done.set()
            poller.join()
            click = page.evaluate('consoleStats.stop[consoleStats.stop.length - 1]')
            clicked_ms = click['clicked_at_ms']
            stopped = _stopped_at(samples, clicked_ms / 1000.0)
            if stopped is None:
                print('a STOP landed while the arm stood still; not counted')
                continue
            delays.append((stopped - clicked_ms / 1000.0) * 1000.0)
            answered.append(click['round_trip_ms'])
    finally:
        browser.close()
    print('STOP click to the arm standing still, %d clicks, ms: %s'
          % (len(delays), _percentiles(delays)))
    print('STOP click to its answer on the page, ms: %s' % _percentiles(answered))


def measure_idle_cpu(seconds: float, fps: float) -> None:
    """Print the CPU a console process uses beside the simulated cell, with no browser."""
    from pointing_teach.nodes.runtime import default_to_localhost, use_own_domain

    default_to_localhost()
    use_own_domain()
    scripts = os.path.dirname(sys.executable)
    with tempfile.TemporaryDirectory() as home:
        env = dict(os.environ, ROS_HOME=home)
        cell = subprocess.Popen(
            # The world ConsoleCell simulates for the rest of this benchmark.
            [os.path.join(scripts, 'cell'), '--no-console', '--world', 'ideal', '--ros-args',
             '-p', 'sim_cell:fps:=%s' % fps], env=env, stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL)
        console = subprocess.Popen([os.path.join(scripts, 'console'), '--ros-args', '-p',
                                    'port:=0'], env=env, stdout=subprocess.DEVNULL,
                                   stderr=subprocess.DEVNULL)
        try:
            time.sleep(20.0)  # both up, the model loaded, discovery settled
            if cell.poll() is not None or console.poll() is not None:
                raise RuntimeError('the cell or the console did not start')
            used = [cpu_seconds(cell.pid), cpu_seconds(console.pid)]
            started = time.monotonic()
            time.sleep(seconds)
            elapsed = time.monotonic() - started
            used = [cpu_seconds(pid) - before for pid, before in
                    zip((cell.pid, console.pid), used)]
        finally:
            for process in (console, cell):
                process.terminate()
                try:
                    process.wait(timeout=15)
                except subprocess.TimeoutExpired:
                    process.kill()
    print('idle (no browser), %.0f s, camera %.0f frames/s: the cell used %.1f %% of one core, '
          'the console process %.1f %% (%.1f %% of the cell plus console)'
          % (elapsed, fps, 100 * used[0] / elapsed, 100 * used[1] / elapsed,
             100 * used[1] / max(sum(used), 1e-9)))


def run(args: argparse.Namespace) -> int:
    """Run the chosen measurements and print their figures."""
    from playwright.sync_api import sync_playwright

    from pointing_teach.benchmarks.console_cell import ConsoleCell

    print('%d CPU cores; simulated camera at %.0f frames/s' % (os.cpu_count() or 0, args.fps))
    if args.only in (None, 'frames', 'stop'):
        with tempfile.TemporaryDirectory() as state, sync_playwright() as playwright:
            cell = ConsoleCell(state, fps=args.fps)
            try:
                if args.only in (None, 'frames'):
                    measure_frames(cell, playwright, args.seconds)
                if args.only in (None, 'stop'):
                    measure_stop(cell, playwright, args.stops)
            finally:
                cell.close()
    if args.only in (None, 'cpu'):
        measure_idle_cpu(args.seconds, args.fps)
    return 0
