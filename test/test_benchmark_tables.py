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

from pointing_teach.benchmarks.cli import main
from pointing_teach.benchmarks.tables import summary, TableRound


def a_round(**changes) -> TableRound:
    values = dict(seed=0, target='cup', size_mm=30.0, hand_score=100.0, no_hand_score=20.0,
                  hand_seen=True, attention_elsewhere=0.1, taught=True, teach_error_mm=2.0,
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
              a_round(attention_elsewhere=0.7, taught=False)]
    figures = summary(rounds, hand_threshold=50.0)
    assert figures['rounds'] == 5 and figures['hand_accepted'] == 80.0
    assert figures['split_refused'] == 25.0
    assert figures['no_hand_refused'] == 80.0 and figures['taught_on_target'] == 40.0
    assert figures['found_of_taught_on_target'] == 50.0 and figures['picked'] == 20.0
    assert figures['error_mm_max'] == 3.0
    assert math.isnan(summary(rounds, None)['no_hand_refused'])


def test_benchmark_tables_prints_the_shares_and_writes_the_rounds(tmp_path, capsys):
    path = tmp_path / 'tables.json'
    assert main(['tables', '--rounds', '2', '--precision', 'float32', '--json',
                 str(path)]) == 0
    out = capsys.readouterr().out
    assert 'tables benchmark: 2 rounds on new realistic tables (train split, seeds 0-1), ' \
           '12 turns, light matched' in out
    assert 'cpu ' in out and 'hand accepted' in out and 'picked the taught object' in out
    assert 'refused for attention split between objects' in out
    report = json.loads(path.read_text())
    assert report['summary']['rounds'] == 2 and len(report['rounds']) == 2
    assert {'picked', 'position_error_mm', 'light_change',
            'attention_elsewhere'} <= set(report['rounds'][0])
    for r in report['rounds']:
        assert r['taught'] == (r['hand_seen'] and r['attention_elsewhere'] <= 0.45)


def test_benchmark_tables_refuses_every_teach_at_no_attention_elsewhere(capsys):
    assert main(['tables', '--rounds', '1', '--max-attention-elsewhere', '0']) == 0
    assert 'taught on the target 0.0 % of rounds' in capsys.readouterr().out


def test_benchmark_tables_refuses_no_rounds(capsys):
    assert main(['tables', '--rounds', '0']) == 2
    assert '--rounds must be at least 1' in capsys.readouterr().err
    assert main(['tables', '--max-attention-elsewhere', '1.5']) == 2
    assert 'a share of the attention, from 0 to 1, not 1.5' in capsys.readouterr().err
