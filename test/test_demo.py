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

"""The demo end to end on the simulated cell: its report, its pictures, its exit status.

Whether the rounds succeed depends on the model (``demo`` and ``evaluate`` measure that); this
test checks that a round runs every step over ROS and reports what really happened.
"""

import argparse
import json
import math
import os
import signal

import pytest
import rclpy
from running import Running

from pointing_teach.nodes import demo
from pointing_teach.nodes.runtime import StartupError
from pointing_teach.robot.calibration import BoardSpec, CalibrationError, find_board_corners


def test_two_rounds_report_what_happened(tmp_path, monkeypatch):
    monkeypatch.setenv('ROS_HOME', str(tmp_path / 'ros_home'))
    report_path = tmp_path / 'report.json'
    status = demo.main(['--rounds', '2', '--time-scale', '0.05', '--seed', '2', '--world',
                        'ideal', '--output', str(tmp_path / 'out'), '--json', str(report_path)])
    report = json.loads(report_path.read_text())
    summary, rounds = report['summary'], report['rounds']
    assert [r['index'] for r in rounds] == [1, 2] and summary['world'] == 'ideal'
    assert 'calibrated from chessboard' in summary['calibration']
    assert status == (0 if summary['picked_right'] == 2 else 1)
    for r in rounds:
        assert r['taught'] and r['teach_s'] > 0
        assert math.isfinite(r['teach_pixel_error'])
        assert (tmp_path / 'out' / ('round%02d_teach.png' % r['index'])).stat().st_size > 1000
        if r['found']:
            assert (tmp_path / 'out' / ('round%02d_find.png' % r['index'])).is_file()
            assert math.isfinite(r['find_pixel_error']) and r['pick_s'] > 0
        assert not r['picked_right'] or r['picked'] == r['target']
    assert (tmp_path / 'out' / 'state' / 'calibration.yaml').is_file()
    assert not (tmp_path / 'ros_home' / 'pointing_teach' / 'calibration.yaml').exists()


def test_realistic_rounds_report_the_turn_the_light_and_the_track_rate(tmp_path, monkeypatch):
    monkeypatch.setenv('ROS_HOME', str(tmp_path / 'ros_home'))
    report_path = tmp_path / 'report.json'
    # The realistic world is the default one.
    status = demo.main(['--rounds', '2', '--time-scale', '0.05', '--seed', '5', '--track',
                        '--output', str(tmp_path / 'out'), '--json', str(report_path)])
    report = json.loads(report_path.read_text())
    summary, rounds = report['summary'], report['rounds']
    assert summary['world'] == 'realistic'
    assert status == (0 if summary['picked_right'] == 2 else 1)
    # The finder's "not here" ends a round before the pick: nothing is picked then.
    assert summary['picked_wrong'] == sum(
        r['picked'] is not None and not r['picked_right'] for r in rounds)
    for r in rounds:
        assert r['taught'] and math.isfinite(r['teach_pixel_error'])
        assert -180 < r['yaw_change_deg'] <= 180
        assert 0.6 < r['light']['exposure'] < 1.4 and len(r['light']['white_balance']) == 3
        assert math.isfinite(r['track_hz']) == (r['pick_s'] > 0)
        if r['pick_s'] > 0:  # one answer a frame at most, but for the few in flight
            answers, frames = r['track_hz'] * r['pick_s'], r['camera_hz'] * r['pick_s']
            assert 0 < answers <= frames + 3 and r['camera_hz'] > 5, r
        if not r['found']:
            assert r['picked'] is None
    # The realistic world's objects are shown at the trained scale: the teach is on the object.
    assert min(r['teach_pixel_error'] for r in rounds) < 10.0


def shows_board(rgb) -> bool:
    """Whether the default chessboard, the one the simulated cell lays down, is in the image."""
    try:
        find_board_corners(rgb, BoardSpec())
    except CalibrationError:
        return False
    return True


def test_a_fresh_frame_reaches_every_node_that_works_on_the_latest_image(tmp_path):
    rclpy.init(args=[])
    cell = None
    try:
        cell = demo.Demo(str(tmp_path / 'out'), seed=2, time_scale=0.05, world='ideal')
        names = sorted(node.get_name() for node in cell.viewers)
        assert names == ['calibration', 'finder', 'localizer']
        for shown in (True, False, True, False):
            cell.call('sim/show_board', shown)
            cell.fresh_frame()
            assert [shows_board(node.latest.get(5.0).rgb) for node in cell.viewers] == [
                shown] * 3
    finally:
        if cell is not None:
            cell.close()
        rclpy.try_shutdown()


def test_while_tracking_the_finder_is_a_process_of_its_own_and_ends_with_the_demo(tmp_path):
    rclpy.init(args=[])
    cell = None
    try:
        cell = demo.Demo(str(tmp_path / 'out'), seed=2, time_scale=0.05, world='ideal',
                         track=True)
        assert sorted(node.get_name() for node in cell.viewers) == ['calibration', 'localizer']
        (finder,) = cell.apart.children
        assert finder.name == 'finder' and finder.process.pid != os.getpid()
        cell.fresh_frame()
        answer, _ = cell.call('find_object')
        assert not answer.success and 'no object has been taught' in answer.message
    finally:
        if cell is not None:
            cell.close()
        rclpy.try_shutdown()
    assert finder.process.returncode is not None


def test_a_param_of_the_finder_apart_is_checked_by_name(tmp_path):
    rclpy.init(args=[])
    try:
        with pytest.raises(StartupError, match="finder has no parameter 'trak'"):
            demo.Demo(str(tmp_path / 'out'), seed=2, time_scale=0.05, world='ideal', track=True,
                      parameters=[demo.parse_parameter('finder:trak:=true')])
    finally:
        rclpy.try_shutdown()


def test_the_exit_status_asks_for_a_share_of_the_rounds_picked():
    def summary(picked: int, rounds: int = 10) -> dict:
        return {'picked_right': picked, 'rounds': rounds}

    assert demo.succeeded(summary(9), 0.9) and not demo.succeeded(summary(8), 0.9)
    assert demo.succeeded(summary(2, 2), 0.9) and not demo.succeeded(summary(1, 2), 0.9)
    assert demo.succeeded(summary(48, 50), 0.95) and not demo.succeeded(summary(47, 50), 0.95)
    assert not demo.succeeded(summary(9), 1.0) and demo.succeeded(summary(0), 0.0)


def test_the_pick_error_is_of_the_picks_of_the_taught_object_and_a_wrong_pick_counts_apart():
    rounds = [demo.Round(0, 'apple', True, True, True, position_error_mm=1.0, picked='apple'),
              demo.Round(1, 'pear', True, True, True, position_error_mm=3.0, picked='pear'),
              demo.Round(2, 'fig', True, True, False, position_error_mm=120.0, picked='lime'),
              demo.Round(3, 'kiwi', True, False)]
    summary = demo.summarize(rounds, 'calibrated')
    assert summary['position_error_mm'] == {'median': 2.0, 'p95': 2.9, 'max': 3.0}
    assert (summary['picked_right'], summary['picked_wrong'], summary['not_found']) == (2, 1, 1)


def test_a_min_success_outside_zero_to_one_is_refused(capsys):
    with pytest.raises(SystemExit) as exit_info:
        demo.main(['--min-success', '95'])
    assert exit_info.value.code == 2
    assert '--min-success is a share of the rounds, 0-1, not 95' in capsys.readouterr().err


def test_short_names_drop_the_code_points():
    assert demo.short_name('U+1F34E red apple') == 'red apple'
    assert demo.short_name('U+1F34E') == 'U+1F34E'


def test_sigterm_mid_round_stops_the_demo_at_once_without_a_traceback(tmp_path):
    env = dict(os.environ, ROS_HOME=str(tmp_path / 'ros_home'))
    with Running('demo', ['--rounds', '5', '--time-scale', '0.2', '--output',
                          str(tmp_path / 'out')], env) as demo_process:
        # The first round's teach has been logged: the cell is mid-round.
        demo_process.wait_for('taught at pixel')
        demo_process.process.send_signal(signal.SIGTERM)
        # Before, every call that followed waited for its own time-out (60 s each).
        assert demo_process.process.wait(timeout=15.0) == 130, demo_process.output
    output = demo_process.output
    assert 'demo: interrupted while' in output and 'Traceback' not in output


def test_a_param_names_a_node_a_parameter_and_a_yaml_value():
    node, parameter = demo.parse_parameter('localizer:max_attention_elsewhere:=0.45')
    assert (node, parameter.name) == ('localizer', 'max_attention_elsewhere')
    assert parameter.value == 0.45
    assert demo.parse_parameter('finder:object:=cup')[1].value == 'cup'
    assert demo.parse_parameter('finder:track:=true')[1].value is True
    for text, says in (('localizer=3', 'is not NODE:NAME:=VALUE'),
                       ('robot:speed:=1', "the cell has no node 'robot'"),
                       ('finder:object:=[1, "a"]', 'not a parameter value')):
        with pytest.raises(argparse.ArgumentTypeError, match=says):
            demo.parse_parameter(text)


def test_a_param_reaches_its_node_and_an_unknown_one_is_refused(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv('ROS_HOME', str(tmp_path / 'ros_home'))
    report_path = tmp_path / 'report.json'
    # No share of the attention may lie off the object: every teach is refused, by that test,
    # and the hand points again as often as --repoint lets it, in vain.
    assert demo.main(['--rounds', '1', '--time-scale', '0.05', '--output', str(tmp_path / 'out'),
                      '--param', 'localizer:max_attention_elsewhere:=0.0', '--repoint', '2',
                      '--json', str(report_path)]) == 1
    report = json.loads(report_path.read_text())
    taught = report['rounds'][0]
    assert not taught['taught'] and taught['pointings'] == 3
    # What the localizer saw at each refusal is kept.
    assert sorted(path.name for path in (tmp_path / 'out').glob('round01_teach*.png')) == [
        'round01_teach_refused%d.png' % pointing for pointing in (1, 2, 3)]
    assert taught['note'].startswith('the hand points between objects: ')
    assert report['summary']['pointed_again'] == 1
    assert report['summary']['picked_right_first_pointing'] == 0
    assert demo.main(['--rounds', '1', '--output', str(tmp_path / 'out'),
                      '--param', 'localizer:max_attention_elswhere:=0.4']) == 1
    assert "error: --param: localizer has no parameter 'max_attention_elswhere'" in \
        capsys.readouterr().err
