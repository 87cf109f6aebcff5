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

"""``benchmark transport``, ``services``, ``track-ros`` and ``track-cell`` run end to end.

Short runs: these check that the commands work, not the figures.
"""

import pathlib
import subprocess
import sys


def _benchmark(*arguments: str, cwd: pathlib.Path) -> str:
    script = pathlib.Path(sys.executable).with_name('benchmark')
    result = subprocess.run([str(script)] + list(arguments), capture_output=True, text=True,
                            timeout=300, cwd=cwd)
    assert result.returncode == 0, result.stdout + result.stderr
    return result.stdout


def test_transport_counts_the_frames_of_both_publisher_kinds(tmp_path):
    out = _benchmark('transport', '--seconds', '1', '--fps', '10', '--width', '64',
                     '--height', '48', cwd=tmp_path)
    assert 'image_raw 64x48 bgr8 at 10 fps for 1 s' in out
    rows = {line.split()[0]: line.split() for line in out.splitlines()[2:]}
    assert rows['reliable'][1:4] == ['reliable', '10', '10']
    assert rows['best'][1:5] == ['effort', 'best', 'effort', '10']


def test_services_times_both_calls_at_both_sizes(tmp_path):
    # The shipped weights: teach must see the hand in the benchmark's frames.
    out = _benchmark('services', '--runs', '2', '--warmup', '0', '--precision', 'float32',
                     cwd=tmp_path)
    assert 'overhead ms' in out and '(float32), 2 runs' in out
    calls = [line.split()[:2] for line in out.splitlines()[2:]]
    assert calls == [['158x158', 'teach'], ['158x158', 'find'], ['640x480', 'teach'],
                     ['640x480', 'find']]


def test_track_ros_has_the_finder_process_track_from_the_find_over_ros(tmp_path):
    out = _benchmark('track-ros', '--frames', '20', '--precision', 'float32', cwd=tmp_path)
    assert 'the finder node as its own process' in out
    assert ', 12 turns, precision float32' in out  # as the realistic cell's finder
    assert 'before the sequence: tracked: found at pixel' in out
    answered = int(out.split('answered ')[1].split('(')[1].split(' of 20')[0])
    assert answered >= 5, out  # a 2-core machine under test load still keeps up with most
    assert 'lost 0 of %d answers' % answered in out, out
    assert 'track states: off, found, off' in out


def test_track_cell_tracks_in_the_cell_of_processes_and_names_them(tmp_path):
    out = _benchmark('track-cell', '--seconds', '2', '--precision', 'float32', cwd=tmp_path)
    assert out.startswith('cell one process a node, realistic world, finder threads '
                          "torch's choice, precision float32")
    for line in (out.split('object still, 2 s: ')[1].splitlines()[0],
                 out.split('while the arm picks it, ')[1].split(': ')[1].splitlines()[0]):
        answers = float(line.split()[0])
        frames = float(line.split(' of ')[1].split()[0])
        answered = float(line.split('(')[1].split(' %')[0])
        assert 0 < answers <= frames * 1.1 and frames > 5, out  # the camera runs at 30 fps
        assert abs(answered - 100 * answers / frames) < 0.5, out  # both printed rounded
    shares = out.split('share of a core while still: ')[1]
    for name in ('sim_cell', 'localizer', 'finder', 'calibration', 'dobot'):
        assert name + ' ' in shares
