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

"""The benchmarks refuse settings that measure nothing in one line, before any work."""

import pytest

from pointing_teach.benchmarks.cli import main


@pytest.mark.parametrize('argv, message', [
    (['model', '--runs', '0'], 'benchmark model: error: --runs must be at least 1'),
    (['model', '--warmup', '-1'], 'and --warmup at least 0'),
    (['track', '--frames', '0'], 'benchmark track: error: --frames must be at least 1'),
    (['track', '--fps', '0'], '--fps above 0'),
    (['track', '--turns', '-1'], '--speed-mm-s and --turns at least 0'),
    (['track-ros', '--frames', '0'], 'benchmark track-ros: error: --frames must be at least 1'),
    (['track-ros', '--threads', '-1'], '--threads must be at least 0'),
    (['track-cell', '--seconds', '0'], 'benchmark track-cell: error: --seconds must be above 0'),
    (['track-cell', '--threads', '-1'], 'and --threads at least 0'),
])
def test_a_benchmark_of_nothing_is_refused_in_one_line(argv, message, capsys):
    assert main(argv) == 2
    error = capsys.readouterr().err
    assert message in error and error.count('\n') == 1
