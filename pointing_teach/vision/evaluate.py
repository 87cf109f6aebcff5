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

"""The ``evaluate`` executable: the paper's Tables I and II on the fixed held-out test sets.

The test sets hold 1000 scene pairs drawn (seed 903) from held-out objects AND held-out hands;
the same 1000 exemplars with search scenes lacking the target measure "the object is not here".
Accuracy: IoU >= 0.5 between the true box and a same-size box centred on the prediction.
``--robustness`` measures the same pairs under each condition of :mod:`.conditions` instead
(``--conditions`` some of them). ``--split train`` measures all of it on training-split pairs
that training and the threshold calibration never draw (seed ``CHECK_SEED``): a rule chosen
there leaves the test set unseen, which a rule chosen on the test set would not.
"""

import argparse
import os
import sys
from typing import Any, Dict, List, Optional, Sequence

import numpy as np
import torch

from pointing_teach import json_report
from pointing_teach.vision.assets import AssetError
from pointing_teach.vision.beams import circular_mean_deg
from pointing_teach.vision.conditions import Condition, conditions
from pointing_teach.vision.data import (add_own_image_arguments, CHECK_SEED, collate,
                                        font_generator, own_generator, own_images, TEST_SAMPLES,
                                        TEST_SEED, test_pairs)
from pointing_teach.vision.devices import DEFAULT_DEVICE, DEVICE_CHOICES, model_device
from pointing_teach.vision.figures import sample_figure, write_png
from pointing_teach.vision.metrics import hits
from pointing_teach.vision.model import PRECISIONS
from pointing_teach.vision.scenes import SceneConfig, SceneGenerator, ScenePair
from pointing_teach.vision.views import FinderRule, teach_then_find
from pointing_teach.vision.weights_io import (finder_rule, load_weights, scene_from_dict,
                                              WeightsError)

PAPER = {'localization': {'fc': 11.72, 'conv': 41.41, 'proposed': 96.88},
         'siamese': {'without_modulation': 12.5, 'with_modulation': 95.31}}
BASELINE_RUNS = {'fc': ('localization', 'fc'), 'conv': ('localization', 'conv'),
                 'siamese_without_modulation': ('siamese', 'without_modulation')}
FIGURE_SAMPLES = 3
# The robustness figure shows the first test pair of each of these conditions.
FIGURE_CONDITIONS = ('turned_90', 'scaled_0.6', 'everything')
# What each --split measures on: the font's (or the user's folders') split and the pairs' seed.
SPLITS = {'test': ('test', TEST_SEED), 'train': ('train', CHECK_SEED)}


def predict(net: torch.nn.Module, pairs: Sequence[ScenePair], views: int = 1,
            rule: FinderRule = FinderRule(), batch_size: int = 50) -> Dict[str, np.ndarray]:
    """Return teach_xy (N, 2) and, for the pointing head, find_xy (N, 2) and presence (N,).

    The points are located around the attention peak (what the nodes use); ``*_soft_xy`` are
    the paper's global soft-argmax, reported alongside. The pointing head teaches and finds
    on ``views`` mirrored views with the taught appearance weighed in by ``rule``, as the
    nodes do.
    """
    parts: Dict[str, List[np.ndarray]] = {}
    pointing = net.config.head == 'pointing'
    device = model_device(net)
    with torch.inference_mode():
        for first in range(0, len(pairs), batch_size):
            batch = collate(pairs[first:first + batch_size]).to(device)
            if pointing:
                taught, found = teach_then_find(net, batch.exemplar, batch.search, views, rule)
            else:
                taught, found = net.teach(batch.exemplar), None
            out = {'teach_xy': taught['peak_xy'], 'teach_soft_xy': taught['target_xy']}
            if 'hand_xy' in taught:
                out.update(hand_xy=taught['hand_xy'], p_o=taught['p_o'])
            if found is not None:
                out.update(find_xy=found['peak_xy'], find_soft_xy=found['target_xy'],
                           presence=found['presence'])
            for key, value in out.items():
                parts.setdefault(key, []).append(value.cpu().numpy())
    return {k: np.concatenate(v) for k, v in parts.items()}


def hand_scores(out: Dict[str, np.ndarray], pairs: Sequence[ScenePair]) -> Dict[str, float]:
    """Return how often p_h lands on the hand and p_o points within half a beam of the truth.

    Beyond the paper, and never used in training: it tells whether the hand maps learned the
    hand, or whether the localizer picks an object without it.
    """
    boxes = np.array([p.hand_box for p in pairs])
    x, y = out['hand_xy'][:, 0], out['hand_xy'][:, 1]
    on_hand = (x >= boxes[:, 0]) & (x <= boxes[:, 2]) & (y >= boxes[:, 1]) & (y <= boxes[:, 3])
    error = (circular_mean_deg(out['p_o']) - np.array([p.pointing_deg for p in pairs])
             + 180.0) % 360.0 - 180.0
    return {'hand_located': percent(on_hand),
            'direction_within_15deg': percent(np.abs(error) <= 15.0)}


def percent(flags: np.ndarray) -> float:
    """Return the share of True in %."""
    return round(100.0 * float(np.mean(flags)), 2)


def score(net: torch.nn.Module, info: Dict[str, Any], present: Sequence[ScenePair],
          absent: Sequence[ScenePair]) -> Dict[str, float]:
    """Return the accuracies (%) of one network on the present (and absent) test pairs.

    ``info`` is its weights file's (:func:`load_weights`): the threshold, views and rule.
    Without ``absent`` pairs, ``absent`` is left out.
    """
    views, rule = info['views'], finder_rule(info)
    out = predict(net, present, views, rule)
    boxes = np.array([p.target_box for p in present])
    result = {'localization': percent(hits(out['teach_xy'], boxes)),
              'localization_soft': percent(hits(out['teach_soft_xy'], boxes))}
    if 'find_xy' in out:
        search_boxes = np.array([p.search_box for p in present])
        located = hits(out['find_xy'], search_boxes)
        result['siamese_soft'] = percent(hits(out['find_soft_xy'], search_boxes))
        found = out['presence'] >= info['threshold']
        result.update(siamese=percent(located), present=percent(found),
                      present_and_located=percent(found & located))
        if absent:
            rejected = predict(net, absent, views, rule)['presence'] < info['threshold']
            result['absent'] = percent(rejected)
    if 'hand_xy' in out:
        result['hand'] = hand_scores(out, present)
    return result


def chosen_conditions(names: Optional[Sequence[str]]) -> List[Condition]:
    """Return the conditions named (None: all), in the table's order; ValueError for others."""
    every = list(conditions())
    if names is None:
        return every
    unknown = sorted(set(names) - {c.name for c in every})
    if unknown:
        raise ValueError('no robustness condition %s; the conditions are %s'
                         % (', '.join(unknown), ', '.join(c.name for c in every)))
    return [c for c in every if c.name in names]


def robustness(net: torch.nn.Module, info: Dict[str, Any], generator: SceneGenerator,
               samples: int, seed: int = TEST_SEED,
               chosen: Optional[Sequence[Condition]] = None) -> Dict[str, Dict[str, Any]]:
    """Return one entry per robustness condition (``chosen``, None: all): label and figures (%).

    ``localized`` (teach on the exemplar), ``located`` (find), ``found`` (located and judged
    present) and, for the conditions that ask for it, ``absent_rejected`` on the absent
    scenes under the same change; pairs 0..samples-1 of ``seed``.
    """
    results = {}
    for condition in conditions() if chosen is None else chosen:
        scenes = condition.generator(generator)
        present = [scenes.pair(seed, i, True, condition.change) for i in range(samples)]
        absent = [scenes.pair(seed, i, False, condition.change) for i in range(samples)
                  ] if condition.absent else []
        figures = score(net, info, present, absent)
        results[condition.name] = {'label': condition.label,
                                   'localized': figures['localization'],
                                   'located': figures['siamese'],
                                   'found': figures['present_and_located']}
        if absent:
            results[condition.name]['absent_rejected'] = figures['absent']
    return results


def robustness_table(rows: Dict[str, Dict[str, Any]], pairs: str) -> str:
    """Return the robustness results on ``pairs`` (what they show, in words) as a text table."""
    lines = ['Robustness: the search target (or image) changed, %s' % pairs,
             '  %-62s %9s %8s %8s %8s' % ('condition', 'localized', 'located', 'found',
                                          'absent')]
    for row in rows.values():
        absent = row.get('absent_rejected')
        lines.append('  %-62s %8.2f%% %7.2f%% %7.2f%% %8s' % (
            row['label'], row['localized'], row['located'], row['found'],
            '' if absent is None else '%.2f%%' % absent))
    return '\n'.join(lines)


def table(results: Dict[str, Dict[str, Optional[float]]]) -> str:
    """Return Tables I and II side by side with the paper's numbers, as text."""
    names = {'fc': 'FC layers', 'conv': 'Conv layers', 'proposed': 'Proposed approach',
             'without_modulation': 'Without attention modulation',
             'with_modulation': 'Proposed approach (with modulation)'}
    lines = []
    for section, title in (('localization', 'Table I: localization (exemplar)'),
                           ('siamese', 'Table II: Siamese, novel objects (search)')):
        lines += [title, '  %-38s %10s %10s' % ('architecture', 'paper', 'measured')]
        for key, paper in PAPER[section].items():
            value = results[section].get(key)
            lines.append('  %-38s %9.2f%% %10s' % (names[key], paper, 'not run' if value is None
                                                   else '%.2f%%' % value))
    return '\n'.join(lines)


def parse_args(argv: Optional[List[str]]) -> argparse.Namespace:
    """Parse the command line."""
    parser = argparse.ArgumentParser(prog='evaluate', description=__doc__.splitlines()[0])
    parser.add_argument('--weights', help='weights file (default: the shipped weights)')
    parser.add_argument('--baselines', default='runs/baselines',
                        help='folder with <baseline>/weights.pt from "train --baselines" '
                             '(default %(default)s; missing ones are reported as not run)')
    parser.add_argument('--samples', type=int, default=TEST_SAMPLES)
    parser.add_argument('--json', help='write the results as JSON to this path')
    parser.add_argument('--figure', help='write the sample-prediction PNG to this path (with '
                                         '--robustness: a turned, a rescaled and an '
                                         '"all at once" pair)')
    add_own_image_arguments(parser, 'test on', 'held-out')
    parser.add_argument('--precision', choices=PRECISIONS, default='auto',
                        help="the backbones' arithmetic (default: %(default)s, bfloat16 where "
                             'the CPU or GPU computes it natively, as the nodes do)')
    parser.add_argument('--device', default=DEFAULT_DEVICE,
                        help='where the model runs: %s (default %%(default)s: the first GPU if '
                             'torch sees one)' % DEVICE_CHOICES)
    parser.add_argument('--turns', type=int,
                        help="use the weights file's rule for this many turns (default: its "
                             'first; the shipped file has 1 and 12)')
    parser.add_argument('--robustness', action='store_true',
                        help='measure the pairs under turns, sizes, light, blur and camera '
                             'changes (--samples per condition) instead of Tables I and II')
    parser.add_argument('--conditions', nargs='+', metavar='NAME',
                        help='with --robustness, only these conditions (their JSON names: '
                             'turned_90, scaled_0.6, blur_1.5, everything, ...; default all)')
    parser.add_argument('--split', choices=sorted(SPLITS), default='test',
                        help="the pairs: 'test', the held-out objects and hands (seed %d), or "
                             "'train', training-split pairs that training and the threshold "
                             'calibration never draw (seed %d), to choose rules on without '
                             'looking at the test set (default %%(default)s)'
                             % (TEST_SEED, CHECK_SEED))
    return parser.parse_args(argv)


def pairs_generator(args: argparse.Namespace, scene: SceneConfig) -> SceneGenerator:
    """Return the font's generator of ``--split``, or one over the user's folders."""
    own, split = own_images(args), SPLITS[args.split][0]
    return own_generator(own, split, scene) if own.given else font_generator(split, scene)


def pairs_shown(args: argparse.Namespace) -> str:
    """Return what the pairs of ``--split`` show, in words."""
    own = own_images(args)
    if own.given:
        return 'user folders: %s, seed %d' % (own.describe(), SPLITS[args.split][1])
    return 'held-out objects and hands' if args.split == 'test' else \
        'training-split objects and hands, seed %d' % CHECK_SEED


def about(args: argparse.Namespace, info: Dict[str, Any], samples: int) -> Dict[str, Any]:
    """Return what the results were measured with, for the JSON."""
    return {'samples': samples, 'seed': SPLITS[args.split][1], 'split': args.split,
            'weights_sha256': info['sha256'],
            'views': info['views'], 'colour_weight': info['colour_weight'],
            'patch_weight': info['patch_weight'], 'turns': info['turns'],
            'turn_prior': info['turn_prior'], 'sizes': info['sizes'],
            'size_prior': info['size_prior'], 'precision': info['precision'],
            'device': info['device'], 'test_set': pairs_shown(args)}


def run(args: argparse.Namespace) -> Dict[str, object]:
    """Evaluate the weights and the baselines; return the JSON-able results."""
    chosen = chosen_conditions(args.conditions)
    net, info = load_weights(args.weights, precision=args.precision, device=args.device,
                             turns=args.turns)
    generator = pairs_generator(args, scene_from_dict(info['scene']))
    seed = SPLITS[args.split][1]
    if args.robustness:
        if args.figure:
            shown = [c for c in conditions() if c.name in FIGURE_CONDITIONS]
            write_png(args.figure, sample_figure(
                net, [c.generator(generator).pair(seed, 0, True, c.change) for c in shown],
                info['views'], finder_rule(info)))
        return {'robustness': robustness(net, info, generator, args.samples, seed, chosen),
                'threshold': info['threshold'], **about(args, info, args.samples)}
    present = test_pairs(generator, True, args.samples, seed)
    absent = test_pairs(generator, False, args.samples, seed)
    mine = score(net, info, present, absent)
    results = {'localization': {'proposed': mine['localization'], 'fc': None, 'conv': None},
               'siamese': {'with_modulation': mine['siamese'], 'without_modulation': None},
               'presence': {'threshold': info['threshold'], 'present': mine['present'],
                            'absent': mine['absent'],
                            'present_and_located': mine['present_and_located']},
               'hand': mine.get('hand'),
               'soft_argmax': {'localization': mine['localization_soft'],
                               'siamese': mine['siamese_soft']},
               'paper': PAPER, **about(args, info, len(present))}
    for name, (section, key) in BASELINE_RUNS.items():
        path = os.path.join(args.baselines, name, 'weights.pt')
        if os.path.isfile(path):
            baseline, baseline_info = load_weights(path, precision=args.precision,
                                                   device=args.device)
            results[section][key] = score(baseline, baseline_info, present, absent)[section]
            results.setdefault('baseline_sha256', {})[name] = baseline_info['sha256']
    if args.figure:
        write_png(args.figure, sample_figure(net, present[:FIGURE_SAMPLES], info['views'],
                                             finder_rule(info)))
    return results


def main(argv: Optional[List[str]] = None) -> int:
    """Run ``evaluate``; errors are one line on stderr and exit status 1."""
    args = parse_args(argv)
    if args.samples < 1:
        sys.stderr.write('evaluate: error: --samples must be at least 1, not %d\n' % args.samples)
        return 2
    if args.conditions and not args.robustness:
        sys.stderr.write('evaluate: error: --conditions picks rows of the robustness table; '
                         'add --robustness\n')
        return 2
    torch.set_num_threads(min(2, torch.get_num_threads()))
    try:
        if args.json:
            json_report.prepare(args.json)
        results = run(args)
    except (AssetError, WeightsError, ValueError, OSError) as error:
        sys.stderr.write('evaluate: error: %s\n' % error)
        return 1
    saved = not args.json or json_report.save(args.json, results, 'evaluate')
    if args.robustness:
        print(robustness_table(results['robustness'], results['test_set']))
        print('%d pairs per condition (%s), threshold %.3f, %s backbone on %s, weights sha256 %s'
              % (results['samples'], results['test_set'], results['threshold'],
                 results['precision'], results['device'], results['weights_sha256']))
        return 0 if saved else 1
    print(table(results))
    presence = results['presence']
    print('Object absent/present (threshold %.3f): present %.2f%% found '
          '(%.2f%% found and located), absent %.2f%% rejected'
          % (presence['threshold'], presence['present'], presence['present_and_located'],
             presence['absent']))
    print("With the paper's global soft-argmax instead of the peak: localization %.2f%%, "
          'Siamese %.2f%%' % (results['soft_argmax']['localization'],
                              results['soft_argmax']['siamese']))
    if results['hand']:
        print('Hand (diagnostic, not trained on): p_h on the hand %.2f%%, pointing direction '
              'within 15 deg %.2f%%' % (results['hand']['hand_located'],
                                        results['hand']['direction_within_15deg']))
    print('%d %s pairs (%s), %d views, colour weight %g, pixel weight %g, %s backbone on %s, '
          'weights sha256 %s' % (results['samples'], results['split'], results['test_set'],
                                 results['views'], results['colour_weight'],
                                 results['patch_weight'], results['precision'],
                                 results['device'], results['weights_sha256']))
    return 0 if saved else 1


if __name__ == '__main__':
    sys.exit(main())
