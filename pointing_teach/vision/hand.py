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

"""Is a pointing hand in the image? A score from the hand head, its threshold, and its command.

p_h is a softmax over the cells, so it names a hand cell in any image, a noise frame included.
Before that softmax the hand-position logit of the likeliest cell says how hand-like it is: the
hand-presence score is that highest logit, averaged over teach's mirrored views
(``hand_peak`` of :func:`~pointing_teach.vision.views.teach_views`). Teach refuses an image
whose score is below the weights file's ``hand_threshold``; a file without one (older weights)
has the test off.

The threshold is calibrated on training-split scenes only: the exemplars of the validation
pairs (seed ``VALIDATION_SEED``) show a hand, their search scenes show objects and no hand;
the threshold maximises the worse of the margins by which "hand accepted" and "no hand
refused" beat their targets (``ACCEPT_TARGET``, ``REFUSE_TARGET``).
``python -m pointing_teach.vision.hand --write`` recalibrates a weights file in place (the
state dict untouched) and prints the figures on training and held-out test pairs.
"""

import argparse
import sys
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np
import torch

from pointing_teach.vision.data import font_generator, pair_batches, TEST_SEED, VALIDATION_SEED
from pointing_teach.vision.devices import model_device
from pointing_teach.vision.scenes import SceneGenerator
from pointing_teach.vision.views import teach_views
from pointing_teach.vision.weights_io import (load_weights, scene_from_dict, set_fields,
                                              SHIPPED, WeightsError)

CALIBRATION_PAIRS = 400
# Scenes with a hand to accept and scenes without one to refuse (issue 17's targets).
ACCEPT_TARGET = 0.98
REFUSE_TARGET = 0.95


def hand_scores(net: torch.nn.Module, generator: SceneGenerator, seed: int, samples: int,
                views: int, batch_size: int = 50) -> Tuple[np.ndarray, np.ndarray]:
    """Return the hand-presence scores (samples,) of the exemplars and of the search scenes.

    Pairs 0..samples-1 of ``seed``: each exemplar shows a pointing hand, each search scene the
    same kind of table without one.
    """
    with_hand, without = [], []
    with torch.inference_mode():
        for batch in pair_batches(generator, seed, samples, True, model_device(net),
                                  batch_size=batch_size):
            with_hand.append(teach_views(net, batch.exemplar, views)['hand_peak'].cpu().numpy())
            without.append(teach_views(net, batch.search, views)['hand_peak'].cpu().numpy())
    return np.concatenate(with_hand), np.concatenate(without)


def separating_threshold(accepted: np.ndarray, refused: np.ndarray,
                         accept_target: float = ACCEPT_TARGET,
                         refuse_target: float = REFUSE_TARGET) -> float:
    """Return the threshold t whose shares accepted >= t and refused < t beat their targets most.

    That is, it maximises the worse of the two margins over the targets.
    """
    candidates = np.unique(np.concatenate([accepted, refused]))
    best, best_score = float(candidates[0]), -np.inf
    for low, high in zip(candidates[:-1], candidates[1:]):
        threshold = (low + high) / 2
        score = min((accepted >= threshold).mean() - accept_target,
                    (refused < threshold).mean() - refuse_target)
        if score > best_score:
            best, best_score = float(threshold), score
    return best


def rates(threshold: float, with_hand: np.ndarray, without: np.ndarray) -> Dict[str, float]:
    """Return the % of scenes with a hand accepted and of scenes without one refused."""
    return {'hand_accepted': round(100.0 * float(np.mean(with_hand >= threshold)), 2),
            'no_hand_refused': round(100.0 * float(np.mean(without < threshold)), 2),
            'pairs': int(len(with_hand))}


def calibrate(net: torch.nn.Module, generator: SceneGenerator, views: int,
              samples: int = CALIBRATION_PAIRS) -> Tuple[float, Dict[str, object]]:
    """Return (hand_threshold, its record for the metrics) from training-split ``generator``."""
    with_hand, without = hand_scores(net, generator, VALIDATION_SEED, samples, views)
    threshold = separating_threshold(with_hand, without)
    return threshold, dict(rates(threshold, with_hand, without),
                           calibration='train split, seed %d, %d scenes with a hand and %d '
                                       'without' % (VALIDATION_SEED, samples, samples))


def write_threshold(path: str, threshold: float, record: Dict[str, object]) -> None:
    """Set ``hand_threshold`` and ``metrics.hand_presence`` of a weights file, nothing else."""
    set_fields(path, {'hand_threshold': float(threshold)}, {'hand_presence': record})


def parse_args(argv: Optional[List[str]]) -> argparse.Namespace:
    """Parse the command line."""
    parser = argparse.ArgumentParser(prog='python -m pointing_teach.vision.hand',
                                     description=__doc__.splitlines()[0])
    parser.add_argument('--weights', default=SHIPPED, help='weights file (default: the shipped)')
    parser.add_argument('--samples', type=int, default=CALIBRATION_PAIRS,
                        help='training pairs to calibrate on (default %(default)s)')
    parser.add_argument('--test-samples', type=int, default=0,
                        help='also report the figures on this many held-out test pairs')
    parser.add_argument('--write', action='store_true',
                        help='store the threshold in the weights file (its sha256 changes)')
    return parser.parse_args(argv)


def report(name: str, figures: Dict[str, float]) -> str:
    """Return one line of figures."""
    return ('%s: %d scenes with a hand, %.2f %% accepted; %d without, %.2f %% refused'
            % (name, figures['pairs'], figures['hand_accepted'], figures['pairs'],
               figures['no_hand_refused']))


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Calibrate (and with ``--write`` store) the hand threshold of a weights file."""
    args = parse_args(argv)
    torch.set_num_threads(min(2, torch.get_num_threads()))
    try:
        net, info = load_weights(args.weights, precision='float32')
        scene = scene_from_dict(info['scene'])
        threshold, record = calibrate(net, font_generator('train', scene), info['views'],
                                      args.samples)
        print('hand_threshold %.3f' % threshold)
        print(report('training pairs (calibration)', record))
        if args.test_samples:
            record['test'] = rates(threshold, *hand_scores(
                net, font_generator('test', scene), TEST_SEED, args.test_samples, info['views']))
            print(report('held-out test pairs', record['test']))
        if args.write:
            write_threshold(args.weights, threshold, record)
            print('written to %s' % args.weights)
    except (WeightsError, ValueError, OSError) as error:
        sys.stderr.write('hand: error: %s\n' % error)
        return 1
    return 0


if __name__ == '__main__':
    sys.exit(main())
