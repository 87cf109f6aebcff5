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

"""The finder's learned score of its candidates: fitting, scoring, the rule and its file."""

import math
import os

import numpy as np
import pytest
import torch

from pointing_teach.vision import train as train_cli
from pointing_teach.vision.assets import FONT_PATH
from pointing_teach.vision.colours import colour_histograms
from pointing_teach.vision.model import build_model, ModelConfig
from pointing_teach.vision.scenes import SceneConfig
from pointing_teach.vision.scoring import (CANDIDATE_EVIDENCE, fit_scorer, HIDDEN,
                                           score_candidates, scorer_size)
from pointing_teach.vision.views import candidate_peaks, find_views, FinderRule, symmetric_crop
from pointing_teach.vision.weights_io import (finder_rule, load_weights, rule_record,
                                              save_weights)

TINY = ModelConfig(width=0.0625, min_channels=4)
EVIDENCE = len(CANDIDATE_EVIDENCE)
COLOUR = CANDIDATE_EVIDENCE.index('colour')


def only_colour_scorer(gain: float = 3.0, bias: float = -1.0) -> tuple:
    """A scorer whose logit is gain * elu(colour) + bias: it weighs the colours alone."""
    mean, scale = [0.0] * EVIDENCE, [1.0] * EVIDENCE
    hidden = np.zeros((HIDDEN, EVIDENCE))
    hidden[0, COLOUR] = 1.0
    out = [gain] + [0.0] * (HIDDEN - 1)
    return tuple(mean + scale + hidden.flatten().tolist() + [0.0] * HIDDEN + out + [bias])


def separable_pairs(count: int, seed: int) -> tuple:
    """Evidence (N, 3, E) where the target is the candidate of the highest colour, if any.

    The similarity is noise; in a third of the pairs no candidate is the target and all their
    colours are low.
    """
    generator = torch.Generator().manual_seed(seed)
    evidence = torch.rand(count, 3, EVIDENCE, generator=generator)
    evidence[..., COLOUR] *= 0.4
    answers = torch.randint(0, 3, (count,), generator=generator)
    absent = torch.arange(count) % 3 == 0
    answers[absent] = 3
    rows = torch.arange(count)[~absent]
    evidence[rows, answers[~absent], COLOUR] += 0.6
    return evidence, answers


def test_a_scorer_has_the_size_its_layers_need_and_keeps_missing_candidates_out() -> None:
    assert scorer_size() == 2 * EVIDENCE + HIDDEN * EVIDENCE + 2 * HIDDEN + 1
    evidence = torch.rand(2, 3, EVIDENCE)
    evidence[1, 2, 0] = -math.inf  # the map had only two local maxima
    logits = score_candidates(evidence, only_colour_scorer())
    assert logits.shape == (2, 3) and logits[1, 2] == -math.inf
    expected = 3.0 * torch.nn.functional.elu(evidence[0, :, COLOUR]) - 1.0
    assert torch.allclose(logits[0], expected, atol=1e-6)


def test_a_fitted_scorer_picks_the_target_and_scores_absent_pairs_lower() -> None:
    evidence, answers = separable_pairs(600, seed=1)
    scorer = fit_scorer(evidence, answers, steps=400)
    assert len(scorer) == scorer_size() and scorer == fit_scorer(evidence, answers, steps=400)
    held_out, truth = separable_pairs(300, seed=2)
    best, chosen = score_candidates(held_out, scorer).max(1)
    present = truth < 3
    assert float((chosen[present] == truth[present]).float().mean()) > 0.95
    # A sigmoid of 0.5 on the best logit separates the absent pairs from the present ones.
    assert float((best[present] > 0).float().mean()) > 0.9
    assert float((best[~present] < 0).float().mean()) > 0.9


def test_answers_out_of_range_are_refused() -> None:
    with pytest.raises(ValueError, match='candidate indices 0..3'):
        fit_scorer(torch.rand(4, 3, EVIDENCE), torch.tensor([0, 1, 4, 2]))


@pytest.mark.parametrize('scorer', [(1.0, 2.0), (math.nan,) * scorer_size()])
def test_a_scorer_of_the_wrong_size_or_not_finite_is_refused(scorer) -> None:
    with pytest.raises(ValueError, match='scorer must hold %d finite numbers' % scorer_size()):
        FinderRule(scorer=scorer)


@pytest.mark.parametrize('scorer', [5, ['a'] * scorer_size()])
def test_a_scorer_that_is_not_numbers_is_refused_as_a_value_error(scorer) -> None:
    with pytest.raises(ValueError, match='scorer must be a sequence of numbers'):
        FinderRule(scorer=scorer)


def test_find_answers_with_the_scorers_best_candidate_and_its_sigmoid() -> None:
    torch.manual_seed(2)
    net = build_model(TINY).eval()
    image = torch.full((1, 3, 98, 158), 0.5)
    image[0, :, 18:42, 18:42] = torch.tensor([0.9, 0.1, 0.1])[:, None, None]
    image[0, :, 18:42, 108:132] = torch.tensor([0.1, 0.2, 0.9])[:, None, None]
    rule = FinderRule(patch_weight=1.0, scorer=list(only_colour_scorer()))
    assert isinstance(rule.scorer, tuple) and hash(rule)
    with torch.inference_mode():
        # The network's feature of the red square, the colours and pixels of the blue one.
        feature = net.backbone(symmetric_crop(image))[:, :, 2, 2]
        blue = colour_histograms(image, torch.tensor([[[120.0, 30.0]]]))[:, 0]
        taught = {'feature': feature, 'colour': blue,
                  'patch': image[:, :, 16:45, 106:135].clone()}
        plain = find_views(net, image, taught, 1)
        scored = find_views(net, image, taught, 1, rule)
        _, cells = candidate_peaks(plain['response'])
    assert plain['peak_xy'][0].tolist() == pytest.approx([30.0, 30.0], abs=8.0)
    assert scored['peak_xy'][0].tolist() == pytest.approx([120.0, 30.0], abs=8.0)
    # The blue square's colours match fully: logit 3 elu(1) - 1 = 2.
    assert float(scored['presence'][0]) == pytest.approx(1.0 / (1.0 + math.exp(-2.0)), abs=1e-3)


def test_a_rule_keeps_its_scorer_through_the_weights_file_and_older_rules_have_none(
        tmp_path) -> None:
    path = str(tmp_path / 'scored.pt')
    scored = FinderRule(0.6, 1.0, turns=4, turn_prior=0.08, scorer=only_colour_scorer())
    older = rule_record(1, FinderRule(0.6, 1.0, turns=12, turn_prior=0.08), 0.53)
    del older['scorer']  # a file written before the scorer existed
    save_weights(path, build_model(TINY).eval(), SceneConfig(), 0.7, {}, views=1,
                 rule=scored, other_rules=[older])
    assert finder_rule(load_weights(path)[1]) == scored
    _, info = load_weights(path, turns=12)
    assert finder_rule(info).scorer == () and info['threshold'] == 0.53
    assert info['other_rules'][0]['scorer'] == scored.scorer


def test_the_scored_threshold_balances_the_mean_found_against_the_worst_absent_row() -> None:
    # Row 0: present pairs at 2..11, all located; absent at 0..4. Row 1: absent at 0..9.
    best = np.concatenate([np.arange(2.0, 12.0), np.arange(0.0, 5.0), np.arange(0.0, 10.0)])
    present = np.array([True] * 10 + [False] * 15)
    rows = np.array([0] * 15 + [1] * 10)
    threshold, found, rejected = train_cli.place_scored_threshold(best, present.copy(), rows,
                                                                  present)
    # At 5.5: 60 % found, row 1 rejects 60 % (row 0 all); 4.5 and 6.5 give 50 % for one.
    assert threshold == pytest.approx(5.5) and (found, rejected) == (0.6, 0.6)


def test_scorer_pairs_must_not_be_negative(capsys) -> None:
    assert train_cli.main(['--scorer-pairs', '-1']) == 1
    assert capsys.readouterr().err == 'train: error: --scorer-pairs must be 0 or more, not -1\n'


@pytest.mark.skipif(not os.path.isfile(FONT_PATH),
                    reason='fonts-noto-color-emoji is not installed')
def test_calibrate_fits_a_scorer_for_the_banked_rule_and_keeps_the_pointing_tests(
        tmp_path) -> None:
    source = str(tmp_path / 'source.pt')
    torch.manual_seed(0)
    save_weights(source, build_model(TINY).eval(), SceneConfig(), 0.5, {}, views=1)
    stored = torch.load(source, weights_only=True)
    stored.update(max_attention_elsewhere=0.45, hand_reach_px=[30.0, 100.0])
    torch.save(stored, source)
    out = tmp_path / 'scored'
    threads = torch.get_num_threads()
    try:
        assert train_cli.main(['--calibrate', source, '--out', str(out), '--other-turns', '4',
                               '--views', '1', '--scorer-pairs', '1', '--calibration-pairs',
                               '4', '--threads', '1']) == 0
    finally:
        torch.set_num_threads(threads)
    _, plain = load_weights(str(out / 'weights.pt'))
    _, banked = load_weights(str(out / 'weights.pt'), turns=4)
    assert finder_rule(plain).scorer == () and len(finder_rule(banked).scorer) == scorer_size()
    assert 0.0 < banked['threshold'] < 1.0
    assert (banked['max_attention_elsewhere'], banked['hand_reach_px']) == (0.45, [30.0, 100.0])
    assert 'learned score for 4 turns' in banked['metrics']['scorer_fits'][0]
