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

"""``benchmark dobot`` runs end to end and prints both figures (tiny and fast here)."""

import argparse

from pointing_teach.benchmarks import dobot


def test_benchmark_prints_the_round_trip_and_the_pick(capsys):
    parser = argparse.ArgumentParser()
    dobot.add_arguments(parser)
    args = parser.parse_args(['--requests', '20', '--time-scale', '0.02', '--in-process'])
    assert dobot.run(args) == 0
    out = capsys.readouterr().out
    assert 'GetPose round trip (20 requests)' in out
    assert 'full pick at emulator time scale 0.02' in out


def test_benchmark_refuses_bad_arguments(capsys):
    parser = argparse.ArgumentParser()
    dobot.add_arguments(parser)
    assert dobot.run(parser.parse_args(['--requests', '0'])) == 2
    assert '--requests must be >= 1' in capsys.readouterr().err
