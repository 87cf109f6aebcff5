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

"""``benchmark tables``: rounds on new realistic tables, counted as the cell would pick."""

import json
import math
from pathlib import Path
import shutil

import pytest

from pointing_teach.benchmarks.cli import main
from pointing_teach.benchmarks.tables import summary, TableRound
from pointing_teach.vision.pointing_tests import limits
from pointing_teach.vision.weights_io import load_weights, SHIPPED


def a_round(**changes) -> TableRound:
    values = dict(seed=0, target='cup', size_mm=30.0, hand_score=100.0, no_hand_score=20.0,
                  hand_seen=True, attention_elsewhere=0.1, hand_distance=50.0, pointings=1,
                  taught=True,
                  teach_error_mm=2.0,
                  found=True, confidence=0.9,
                  position_error_mm=3.0, light_change=1.0)
    values.update(changes)
    return TableRound(**values)


def test_a_round_picks_when_taught_and_found_within_half_the_objects_size():
    assert a_round().picked and a_round(position_error_mm=15.0).picked
    assert not a_round(position_error_mm=15.5).picked
    assert not a_round(found=False).picked and not a_round(taught=False).picked


def test_the_summary_counts_each_share_over_its_own_rounds():
    rounds = [a_round(), a_round(hand_seen=False, taught=False, no_hand_score=80.0),
              a_round(teach_error_mm=40.0, found=False), a_round(found=False),
              a_round(attention_elsewhere=0.7, taught=False),
              a_round(hand_distance=140.0, taught=False, pointings=2)]
    figures = summary(rounds, hand_threshold=50.0)
    assert figures['rounds'] == 6 and figures['hand_accepted'] == pytest.approx(500 / 6)
    assert figures['pointing_refused'] == 40.0 and figures['pointed_again'] == pytest.approx(
        100 / 6)
    assert figures['no_hand_refused'] == pytest.approx(500 / 6)
    assert figures['taught_on_target'] == pytest.approx(200 / 6)
    assert figures['found_of_taught_on_target'] == 50.0
    assert figures['picked'] == pytest.approx(100 / 6)
    assert figures['picked_first_pointing'] == pytest.approx(100 / 6)
    assert figures['error_mm_max'] == 3.0
    assert math.isnan(summary(rounds, None)['no_hand_refused'])


def test_benchmark_tables_prints_the_shares_and_writes_the_rounds(tmp_path, capsys):
    path = tmp_path / 'tables.json'
    assert main(['tables', '--rounds', '2', '--precision', 'float32', '--json', str(path),
                 '--max-attention-elsewhere', '0.45', '--hand-reach', '30', '100']) == 0
    out = capsys.readouterr().out
    assert 'tables benchmark: 2 rounds on new realistic tables (train split, seeds 0-1), ' \
           "12 turns, 3 still frames, light matched, answer the object's middle" in out
    assert 'cpu ' in out and 'hand accepted' in out and 'picked the taught object' in out
    assert "or an object out of the hand's reach (30-100 px)" in out
    report = json.loads(path.read_text())
    assert report['summary']['rounds'] == 2 and len(report['rounds']) == 2
    assert {'picked', 'position_error_mm', 'light_change',
            'attention_elsewhere', 'hand_distance'} <= set(report['rounds'][0])
    for r in report['rounds']:
        assert r['taught'] == (r['hand_seen'] and r['attention_elsewhere'] <= 0.45
                               and 30 <= r['hand_distance'] <= 100)
    # One frame of the same scenes has more noise: the scores move.
    single = tmp_path / 'single.json'
    assert main(['tables', '--rounds', '2', '--precision', 'float32', '--json', str(single),
                 '--max-attention-elsewhere', '0.45', '--hand-reach', '30', '100',
                 '--still-frames', '1']) == 0
    assert '12 turns, 1 still frames' in capsys.readouterr().out
    one = json.loads(single.read_text())['rounds']
    assert [r['hand_score'] for r in one] != [r['hand_score'] for r in report['rounds']]


def test_benchmark_tables_chooses_the_pointing_tests_with_them_off(tmp_path, capsys):
    path = tmp_path / 'tables.json'
    assert main(['tables', '--rounds', '2', '--choose-pointing-tests', '--hand-reach', '500',
                 '501', '--json', str(path)]) == 0
    out = capsys.readouterr().out
    # Taught with the tests off, whatever the options: the unreachable reach refuses nothing.
    assert "(at most 1.00 off the object) or an object out of the hand's reach (0-0 px) 0.0 %" \
        in out and '(--repoint 0)' in out
    chosen = json.loads(path.read_text())['summary']['pointing_tests']
    assert 'pointing tests chosen on the 2 teaches with the hand seen' in out
    assert ('--write --max-attention-elsewhere %g --hand-reach %g %g'
            % (chosen['max_attention_elsewhere'], *chosen['hand_reach_px'])) in out
    assert chosen['chosen_on'] == ('benchmark tables --choose-pointing-tests, train split, '
                                   'seeds 0-1')


def test_benchmark_tables_writes_the_pointing_tests_it_chooses_into_the_weights_named(
        tmp_path, capsys):
    weights = tmp_path / 'mine.pt'
    shutil.copyfile(SHIPPED, weights)
    shipped_before = Path(SHIPPED).read_bytes()
    assert main(['tables', '--rounds', '2', '--weights', str(weights), '--json',
                 str(tmp_path / 'tables.json'), '--choose-pointing-tests', '--write']) == 0
    out = capsys.readouterr().out
    assert 'stored them in %s' % weights in out and 'store them: python' not in out
    chosen = json.loads((tmp_path / 'tables.json').read_text())['summary']['pointing_tests']
    _, info = load_weights(str(weights), precision='float32')
    assert limits(info) == (chosen['max_attention_elsewhere'], tuple(chosen['hand_reach_px']))
    assert weights.read_bytes() != shipped_before  # written, not only printed
    assert Path(SHIPPED).read_bytes() == shipped_before


@pytest.mark.parametrize('argv', [['--write'], ['--write', '--choose-pointing-tests']])
def test_benchmark_tables_write_needs_the_choice_and_a_weights_file(argv, capsys):
    assert main(['tables', '--rounds', '1'] + argv) == 2
    assert 'error: --write stores the pointing tests' in capsys.readouterr().err


def test_benchmark_tables_hand_threshold_overrides_the_weights_files(capsys):
    assert main(['tables', '--rounds', '1', '--hand-threshold', '1e9', '--repoint', '0']) == 0
    out = capsys.readouterr().out
    assert 'hand accepted 0.0 % (threshold 1000000000.0)' in out
    assert 'search scenes without a hand refused 100.0 %' in out
    assert 'taught on the target 0.0 % of rounds' in out


def test_benchmark_tables_turns_0_is_the_weights_files_first_rule(capsys):
    # As the nodes' turns parameter and benchmark track read it; the shipped file's first is 1.
    assert main(['tables', '--rounds', '1', '--turns', '0']) == 0
    assert ', 1 turn, ' in capsys.readouterr().out


def test_benchmark_tables_refuses_every_teach_at_no_attention_elsewhere(capsys):
    assert main(['tables', '--rounds', '1', '--max-attention-elsewhere', '0']) == 0
    assert 'taught on the target 0.0 % of rounds' in capsys.readouterr().out


def test_benchmark_tables_points_again_after_each_teach_out_of_an_unreachable_reach(
        tmp_path, capsys):
    path = tmp_path / 'tables.json'
    assert main(['tables', '--rounds', '1', '--hand-reach', '500', '501', '--repoint', '2',
                 '--json', str(path)]) == 0
    out = capsys.readouterr().out
    assert 'taught on the target 0.0 % of rounds' in out
    assert 'pointed again after a refused teach in 100.0 % of rounds (--repoint 2)' in out
    assert json.loads(path.read_text())['rounds'][0]['pointings'] == 3


def test_benchmark_tables_refuses_no_rounds(capsys):
    assert main(['tables', '--rounds', '0']) == 2
    assert '--rounds and --still-frames must be at least 1' in capsys.readouterr().err
    assert main(['tables', '--still-frames', '0']) == 2
    assert '--rounds and --still-frames must be at least 1' in capsys.readouterr().err
    assert main(['tables', '--turns', '-1']) == 2
    assert '--repoint and --turns at least 0' in capsys.readouterr().err
    assert main(['tables', '--hand-threshold', 'nan']) == 2
    assert '--hand-threshold must be a number, not nan' in capsys.readouterr().err
    assert main(['tables', '--max-attention-elsewhere', '1.5']) == 2
    assert 'a share of the attention, from 0 to 1, not 1.5' in capsys.readouterr().err
