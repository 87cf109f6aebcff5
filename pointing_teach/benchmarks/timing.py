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

"""Timing helpers shared by the benchmarks: repeated runs, median and p95, a printed table."""

import os
import platform
import time
from typing import Callable, List, NamedTuple, Sequence

import numpy as np


def cpu_model() -> str:
    """Return the CPU's model name (from /proc/cpuinfo where there is one)."""
    try:
        with open('/proc/cpuinfo', encoding='utf-8') as stream:
            for line in stream:
                if line.startswith('model name'):
                    return line.split(':', 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def cpu_seconds(pid: int) -> float:
    """Return the CPU time (user and system) that process ``pid`` has used so far, s."""
    with open('/proc/%d/stat' % pid) as stat:
        fields = stat.read().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


class Timing(NamedTuple):
    """Wall times of repeated runs of one operation, in milliseconds."""

    name: str
    median_ms: float
    p95_ms: float
    runs: int


def time_runs(name: str, operation: Callable[[], object], runs: int, warmup: int = 5) -> Timing:
    """Run ``operation`` ``warmup`` times untimed, then ``runs`` times timed."""
    for _ in range(warmup):
        operation()
    samples: List[float] = []
    for _ in range(runs):
        start = time.perf_counter()
        operation()
        samples.append(time.perf_counter() - start)
    ms = np.array(samples) * 1e3
    return Timing(name, float(np.median(ms)), float(np.percentile(ms, 95)), runs)


def print_table(title: str, timings: Sequence[Timing]) -> None:
    """Print ``timings`` as an aligned table under ``title``."""
    width = max(len(t.name) for t in timings)
    print(title)
    print('%-*s  %10s  %10s  %6s' % (width, 'operation', 'median ms', 'p95 ms', 'runs'))
    for t in timings:
        print('%-*s  %10.3f  %10.3f  %6d' % (width, t.name, t.median_ms, t.p95_ms, t.runs))
