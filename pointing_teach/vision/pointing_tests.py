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

"""The localizer's tests of a teach on another object, as a weights file carries them.

A teach whose attention is split between two objects (``max_attention_elsewhere``, see
:meth:`~pointing_teach.vision.inference.TeachResult.split`) or whose object lies nearer the
hand, or farther, than a hand points (``hand_reach_px``,
:meth:`~pointing_teach.vision.inference.TeachResult.out_of_reach`) is refused with "point
again". How far a network spreads its attention and where it puts the hand are its own, so the
limits belong to the weights: the localizer takes the file's as its parameters' defaults, and a
file without them (the tests' tiny networks, weights of an older release, a fresh ``train``) has
both tests off. They are chosen on training-split teaches (docs/vision.md, "Teaches between two
objects"); ``python -m pointing_teach.vision.pointing_tests`` prints a file's, and with
``--write`` stores new ones in it (its sha256 changes: objects taught with it must be taught
again).
"""

import argparse
import math
import sys
from typing import Dict, List, Optional, Sequence, Tuple, TYPE_CHECKING

import numpy as np

from pointing_teach.vision.weights_io import load_weights, set_fields, SHIPPED, WeightsError

if TYPE_CHECKING:  # inference reads the limits from here
    from pointing_teach.vision.inference import TeachResult

NO_SPLIT_TEST = 1.0  # the share of the attention off the object that refuses no teach
NO_REACH_TEST = (0.0, 0.0)  # an empty reach, which refuses no teach
# Each test may refuse about this share of the teaches on the pointed-at object, at each end.
REFUSED_SHARE = 0.01
SPLIT_STEP, REACH_STEP_PX = 0.05, 10.0  # the limits are rounded outwards to these


def limits(info: Dict[str, object]) -> Tuple[float, Tuple[float, float]]:
    """Return (max_attention_elsewhere, hand_reach_px) of a weights file's info dict."""
    reach = tuple(float(value) for value in info.get('hand_reach_px', NO_REACH_TEST))
    return float(info.get('max_attention_elsewhere', NO_SPLIT_TEST)), reach


def split(attention_elsewhere: float, most_elsewhere: float) -> bool:
    """Whether more than ``most_elsewhere`` of a teach's attention lies off the object found."""
    return attention_elsewhere > most_elsewhere


def out_of_reach(hand_distance: float, reach_px: Sequence[float]) -> bool:
    """Whether the object lies nearer the hand than ``reach_px[0]`` or farther than ``[1]``.

    Never for an empty reach (``[1] <= [0]``).
    """
    near, far = (float(value) for value in reach_px)
    return far > near and not near <= hand_distance <= far


def check(most_elsewhere: float, reach_px: Sequence[float]) -> None:
    """Raise ValueError unless the limits are a share of the attention and a (near, far) pair."""
    if not 0.0 <= most_elsewhere <= 1.0:
        raise ValueError('max_attention_elsewhere is a share of the attention, from 0 to 1, '
                         'not %g' % most_elsewhere)
    if len(reach_px) != 2 or min(reach_px) < 0.0:
        raise ValueError('hand_reach_px is two distances, near and far, of 0 px or more, not %s'
                         % list(reach_px))


def refusal(result: 'TeachResult', most_elsewhere: float, reach_px: Sequence[float],
            pixel: Tuple[float, float]) -> str:
    """Return why the teach does not show what the hand points at, or '' where it does.

    ``pixel`` is where the object found lies, as the person sees it (camera pixels).
    """
    again = 'point again, straight at the object and close to it, and teach again'
    if result.split(most_elsewhere):
        return ('the hand points between objects: %.0f %% of the attention lies off the object '
                'at pixel (%.1f, %.1f) (at most %.0f %%): %s' % (
                    100 * result.attention_elsewhere, pixel[0], pixel[1], 100 * most_elsewhere,
                    again))
    if result.out_of_reach(reach_px):
        return ('the object found at pixel (%.1f, %.1f) lies %.0f px from the hand in the '
                "model's view, outside the %g-%g px a hand points across (it found the hand "
                'itself, or an object beyond the one meant): %s' % (
                    pixel[0], pixel[1], result.hand_distance, reach_px[0], reach_px[1], again))
    return ''


def choose(elsewhere: Sequence[float], hand_distances: Sequence[float],
           refused_share: float = REFUSED_SHARE) -> Tuple[float, Tuple[float, float]]:
    """Return (max_attention_elsewhere, hand_reach_px) from teaches on the pointed-at object.

    ``elsewhere`` and ``hand_distances`` are those teaches' ``attention_elsewhere`` and
    ``hand_distance`` (view px), on training-split tables with both tests off. The split limit
    is their ``1 - refused_share`` quantile rounded up to 0.05; the reach runs from their
    ``refused_share`` quantile to their ``1 - refused_share`` one, rounded out to 10 px. On the
    shipped network's teaches of world seeds 7000-7599 this gives 0.5 and its 30-100 px (its
    0.45 is the lowest step refusing under 1 % in both worlds, on more teaches: docs/vision.md).
    """
    if not len(elsewhere) or len(elsewhere) != len(hand_distances):
        raise ValueError('the pointing tests are chosen on teaches on the pointed-at object: '
                         'got %d attention shares and %d hand distances'
                         % (len(elsewhere), len(hand_distances)))
    split = np.quantile(np.asarray(elsewhere, np.float64), 1.0 - refused_share)
    near, far = np.quantile(np.asarray(hand_distances, np.float64),
                            [refused_share, 1.0 - refused_share])
    most = min(NO_SPLIT_TEST, round(math.ceil(split / SPLIT_STEP - 1e-9) * SPLIT_STEP, 2))
    return most, (math.floor(near / REACH_STEP_PX) * REACH_STEP_PX,
                  math.ceil(far / REACH_STEP_PX) * REACH_STEP_PX)


def write(path: str, most_elsewhere: float, reach_px: Sequence[float], chosen_on: str) -> None:
    """Store the limits in the weights file at ``path``, with where they were chosen."""
    check(most_elsewhere, reach_px)
    reach = [float(value) for value in reach_px]
    set_fields(path, {'max_attention_elsewhere': float(most_elsewhere), 'hand_reach_px': reach},
               {'pointing_tests': {'max_attention_elsewhere': float(most_elsewhere),
                                   'hand_reach_px': reach, 'chosen_on': chosen_on}})


def main(argv: Optional[List[str]] = None) -> int:
    """Print a weights file's pointing tests; with ``--write``, store the ones given."""
    parser = argparse.ArgumentParser(prog='python -m pointing_teach.vision.pointing_tests',
                                     description=__doc__.splitlines()[0])
    parser.add_argument('--weights', default=SHIPPED, help='weights file (default: the shipped)')
    parser.add_argument('--max-attention-elsewhere', type=float, default=NO_SPLIT_TEST)
    parser.add_argument('--hand-reach', type=float, nargs=2, metavar=('NEAR', 'FAR'),
                        default=list(NO_REACH_TEST))
    parser.add_argument('--chosen-on', default='',
                        help='where the limits were chosen, stored beside them in the metrics')
    parser.add_argument('--write', action='store_true',
                        help='store the limits given in the weights file (its sha256 changes)')
    args = parser.parse_args(argv)
    try:
        if args.write:
            write(args.weights, args.max_attention_elsewhere, args.hand_reach, args.chosen_on)
        _, info = load_weights(args.weights, precision='float32')
    except (WeightsError, ValueError, OSError) as error:
        sys.stderr.write('pointing_tests: error: %s\n' % error)
        return 1
    most, reach = limits(info)
    print('%s: max_attention_elsewhere %g%s, hand_reach_px %g-%g%s' % (
        args.weights, most, ' (off)' if most >= NO_SPLIT_TEST else '', reach[0], reach[1],
        ' (off)' if reach[1] <= reach[0] else ''))
    return 0


if __name__ == '__main__':
    sys.exit(main())
