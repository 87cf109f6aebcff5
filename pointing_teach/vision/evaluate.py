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
"""

import argparse
import json
import os
import sys
from typing import Dict, List, Optional, Sequence

import numpy as np
import torch

from pointing_teach.vision.assets import AssetError, load_hand_folder, load_object_folder
from pointing_teach.vision.data import collate, font_generator, TEST_SAMPLES, TEST_SEED, test_pairs
from pointing_teach.vision.figures import sample_figure, write_png
from pointing_teach.vision.metrics import hits
from pointing_teach.vision.scenes import SceneConfig, SceneGenerator, ScenePair
from pointing_teach.vision.weights_io import load_weights, scene_from_dict, WeightsError

PAPER = {'localization': {'fc': 11.72, 'conv': 41.41, 'proposed': 96.88},
         'siamese': {'without_modulation': 12.5, 'with_modulation': 95.31}}
BASELINE_RUNS = {'fc': ('localization', 'fc'), 'conv': ('localization', 'conv'),
                 'siamese_without_modulation': ('siamese', 'without_modulation')}
FIGURE_SAMPLES = 3


def predict(net: torch.nn.Module, pairs: Sequence[ScenePair],
            batch_size: int = 50) -> Dict[str, np.ndarray]:
    """Return teach_xy (N, 2) and, for the pointing head, find_xy (N, 2) and presence (N,)."""
    parts: Dict[str, List[np.ndarray]] = {}
    with torch.inference_mode():
        for first in range(0, len(pairs), batch_size):
            batch = collate(pairs[first:first + batch_size])
            taught = net.teach(batch.exemplar)
            out = {'teach_xy': taught['target_xy']}
            if 'feature' in taught:
                found = net.find(batch.search, taught['feature'])
                out.update(find_xy=found['target_xy'], presence=found['presence'])
            for key, value in out.items():
                parts.setdefault(key, []).append(value.numpy())
    return {k: np.concatenate(v) for k, v in parts.items()}


def percent(flags: np.ndarray) -> float:
    """Return the share of True in %."""
    return round(100.0 * float(np.mean(flags)), 2)


def score(net: torch.nn.Module, present: Sequence[ScenePair], absent: Sequence[ScenePair],
          threshold: float) -> Dict[str, float]:
    """Return the accuracies (%) of one network on the present (and absent) test pairs."""
    out = predict(net, present)
    result = {'localization': percent(hits(out['teach_xy'],
                                           np.array([p.target_box for p in present])))}
    if 'find_xy' in out:
        located = hits(out['find_xy'], np.array([p.search_box for p in present]))
        found = out['presence'] >= threshold
        rejected = predict(net, absent)['presence'] < threshold
        result.update(siamese=percent(located), present=percent(found),
                      present_and_located=percent(found & located), absent=percent(rejected))
    return result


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
    parser.add_argument('--figure', help='write the sample-prediction PNG to this path')
    parser.add_argument('--objects', help='folder of RGBA PNG objects to test on instead')
    parser.add_argument('--hands', help='folder of RGBA PNG pointing hands (with --objects)')
    parser.add_argument('--hand-direction', type=float,
                        help='fingertip direction of the unrotated hand images, degrees '
                             '(0 = right, 90 = down)')
    return parser.parse_args(argv)


def test_generator(args: argparse.Namespace, scene: SceneConfig) -> SceneGenerator:
    """Return the held-out font generator, or one over the user's folders."""
    if args.objects is None and args.hands is None:
        return font_generator('test', scene)
    if args.objects is None or args.hands is None or args.hand_direction is None:
        raise AssetError('--objects, --hands and --hand-direction go together')
    return SceneGenerator(load_object_folder(args.objects),
                          load_hand_folder(args.hands, args.hand_direction), scene)


def run(args: argparse.Namespace) -> Dict[str, object]:
    """Evaluate the weights and the baselines; return the JSON-able results."""
    net, info = load_weights(args.weights)
    generator = test_generator(args, scene_from_dict(info['scene']))
    present = test_pairs(generator, True, args.samples)
    absent = test_pairs(generator, False, args.samples)
    mine = score(net, present, absent, info['threshold'])
    results = {'localization': {'proposed': mine['localization'], 'fc': None, 'conv': None},
               'siamese': {'with_modulation': mine['siamese'], 'without_modulation': None},
               'presence': {'threshold': info['threshold'], 'present': mine['present'],
                            'absent': mine['absent'],
                            'present_and_located': mine['present_and_located']},
               'samples': len(present), 'seed': TEST_SEED, 'weights_sha256': info['sha256'],
               'paper': PAPER,
               'test_set': 'held-out objects and hands' if args.objects is None
               else 'user folders %s, %s' % (args.objects, args.hands)}
    for name, (section, key) in BASELINE_RUNS.items():
        path = os.path.join(args.baselines, name, 'weights.pt')
        if os.path.isfile(path):
            baseline, baseline_info = load_weights(path)
            results[section][key] = score(baseline, present, absent,
                                          baseline_info['threshold'])[section]
            results.setdefault('baseline_sha256', {})[name] = baseline_info['sha256']
    if args.figure:
        write_png(args.figure, sample_figure(net, present[:FIGURE_SAMPLES]))
    return results


def main(argv: Optional[List[str]] = None) -> int:
    """Run ``evaluate``; errors are one line on stderr and exit status 1."""
    args = parse_args(argv)
    torch.set_num_threads(min(2, torch.get_num_threads()))
    try:
        results = run(args)
    except (AssetError, WeightsError, ValueError, OSError) as error:
        sys.stderr.write('evaluate: error: %s\n' % error)
        return 1
    print(table(results))
    presence = results['presence']
    print('Object absent/present (threshold %.3f): present %.2f%% found '
          '(%.2f%% found and located), absent %.2f%% rejected'
          % (presence['threshold'], presence['present'], presence['present_and_located'],
             presence['absent']))
    print('%d test pairs (%s), weights sha256 %s'
          % (results['samples'], results['test_set'], results['weights_sha256']))
    if args.json:
        with open(args.json, 'w') as stream:
            json.dump(results, stream, indent=1)
    return 0


if __name__ == '__main__':
    sys.exit(main())
