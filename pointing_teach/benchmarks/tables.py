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

"""``benchmark tables``: teach and find on a new realistic table every round, without ROS.

``demo`` runs the whole cell over ROS on one simulated table (one world seed), so its rate
says as much about that table's backdrop as about the cell. This benchmark draws a new
realistic world for every round (table, layout, light; the camera and lens of ``sim_cell``'s
realistic defaults, with its true calibration) and does what the localizer and the finder do on
their table view, as ``cell --world realistic`` sets them up: a hand points at an object,
teach (with its hand test), the person shuffles the table (new light, new places and turns, new
distractors), find (with the finder's light matching unless ``--no-match-light``); both see the
mean of the still scene's frames, as the nodes' ``still_frames``. A round
picks the taught object when teach accepts the hand and find answers within half the object's
size of its centre, where the simulated suction cup takes it. It runs on the training split's
objects and hands by default: choose settings there, and look at ``--split test`` rarely.
"""

import argparse
import dataclasses
import math
import sys
from typing import Dict, List, Optional, Tuple

import numpy as np
import torch

from pointing_teach import json_report
from pointing_teach.benchmarks.timing import cpu_model
from pointing_teach.benchmarks.track import camera_calibration
from pointing_teach.object_centre import answer_pixel
from pointing_teach.relight import frame_light, relit_view
from pointing_teach.sim.camera import Mount, VirtualCamera
from pointing_teach.sim.world import Realism, REALISTIC_MODEL_VIEW, SimWorld
from pointing_teach.still_frames import DEFAULT_STILL_FRAMES, still_mean
from pointing_teach.table_view import TableView, view_scale
from pointing_teach.vision import assets
from pointing_teach.vision.assets import AssetError
from pointing_teach.vision.inference import PointingModel
from pointing_teach.vision.model import PRECISIONS
from pointing_teach.vision import pointing_tests
from pointing_teach.vision.pointing_tests import NO_REACH_TEST, NO_SPLIT_TEST
from pointing_teach.vision.weights_io import WeightsError

DESCRIPTION = ('teach and find on a new simulated realistic table every round, as the nodes '
               'do, without ROS: hand accepted, found, picked, position error')

POINTING_ATTEMPTS = 3


@dataclasses.dataclass
class TableRound:
    """One round's figures; distances in mm on the table, against the world's truth."""

    seed: int
    target: str
    size_mm: float
    hand_score: float
    no_hand_score: float
    hand_seen: bool
    attention_elsewhere: float
    hand_distance: float  # px in the view, from the hand as p_h places it
    pointings: int  # how often the hand pointed; the figures before are of the last time
    taught: bool  # the hand seen, the attention not split, the object within the hand's reach
    teach_error_mm: float
    found: bool
    confidence: float
    position_error_mm: float
    light_change: float  # the find scene's exposure over the teach scene's

    @property
    def picked(self) -> bool:
        """Whether the suction cup would take the taught object at the answer."""
        return self.taught and self.found and self.position_error_mm <= self.size_mm / 2


@dataclasses.dataclass(frozen=True)
class Settings:
    """The localizer's and the finder's parameters of that name, and the person's patience.

    ``repoint``: how often the hand points again after a refused teach, as the demo's person.
    """

    match_light: bool = True
    max_attention_elsewhere: float = NO_SPLIT_TEST
    hand_reach_px: Tuple[float, float] = NO_REACH_TEST
    centre_on_object: bool = True
    repoint: int = 0
    still_frames: int = DEFAULT_STILL_FRAMES


def run_round(model: PointingModel, view: TableView, world: SimWorld, seed: int,
              settings: Settings) -> TableRound:
    """Point, teach, shuffle, find in ``world``; return what the round measured."""
    target = _point(world)
    for pointing in range(settings.repoint + 1):
        if pointing:
            try:
                world.point_again()
            except RuntimeError:  # no other hand placement fits: the refusal stands
                break
        frame = _look(world, settings.still_frames)
        taught = model.teach(view.warp(frame))
        accepted = taught.hand_seen and not pointing_tests.refusal(
            taught, settings.max_attention_elsewhere, settings.hand_reach_px, taught.pixel)
        if accepted:
            break
    teach_light, teach_exposure = frame_light(frame), world.light.exposure
    teach_error = _error_mm(view, taught.pixel, world.position_mm(target))
    world.shuffle()
    frame = _look(world, settings.still_frames)
    no_hand = model.teach(view.warp(frame)).hand_score
    seen = relit_view(view, frame, teach_light if settings.match_light else None)
    result = model.find(seen, taught.feature)
    answer = answer_pixel(seen, result.pixel, model.scene.object_size_px[1],
                          settings.centre_on_object)
    size_mm = next(o.size_mm for o in world.objects() if o.name == target)
    return TableRound(seed, target, size_mm, taught.hand_score, no_hand, taught.hand_seen,
                      taught.attention_elsewhere, taught.hand_distance, pointing + 1, accepted,
                      teach_error, result.found, result.confidence,
                      _error_mm(view, answer, world.position_mm(target)),
                      world.light.exposure / teach_exposure)


def _look(world: SimWorld, frames: int) -> np.ndarray:
    """Return what the nodes see of the still world: the mean of its next ``frames`` frames."""
    return still_mean([world.render() for _ in range(frames)])


def _point(world: SimWorld) -> str:
    """Point at an object; where no hand fits the arrangement, the person rearranges the table."""
    for _ in range(POINTING_ATTEMPTS - 1):
        try:
            return world.point_at()
        except RuntimeError:
            world.shuffle()
    return world.point_at()


def _error_mm(view: TableView, view_pixel, truth_mm) -> float:
    answer = view.view_to_robot(np.asarray(view_pixel, np.float64)[None])[0]
    return float(np.hypot(*(answer - np.asarray(truth_mm))))


def summary(rounds: List[TableRound], hand_threshold: Optional[float]) -> Dict[str, float]:
    """Return the shares (%) and the position errors (mm) over ``rounds``.

    A round's teach figures are of its last pointing; ``pointed_again`` is the share of the rounds
    the hand pointed more than once in. ``no_hand_refused`` is the share of the search scenes (no
    hand in them) whose hand score is below ``hand_threshold`` (nan without one);
    ``pointing_refused`` the share of the teaches with the hand seen that were refused for
    attention split between objects or an object out of the hand's reach.
    """
    def share(flags) -> float:
        flags = list(flags)
        return 100.0 * sum(flags) / len(flags) if flags else math.nan

    def on_target(r: TableRound) -> bool:
        return r.taught and r.teach_error_mm <= r.size_mm / 2

    errors = [r.position_error_mm for r in rounds if r.taught and r.found]
    return {
        'rounds': len(rounds),
        'pointed_again': share(r.pointings > 1 for r in rounds),
        'hand_accepted': share(r.hand_seen for r in rounds),
        'pointing_refused': share(not r.taught for r in rounds if r.hand_seen),
        'no_hand_refused': (math.nan if hand_threshold is None else
                            share(r.no_hand_score < hand_threshold for r in rounds)),
        'taught_on_target': share(on_target(r) for r in rounds),
        'found_of_taught_on_target': share(r.found for r in rounds if on_target(r)),
        'picked': share(r.picked for r in rounds),
        'picked_first_pointing': share(r.picked and r.pointings == 1 for r in rounds),
        'error_mm_median': float(np.median(errors)) if errors else math.nan,
        'error_mm_p95': float(np.percentile(errors, 95)) if errors else math.nan,
        'error_mm_max': float(max(errors)) if errors else math.nan,
    }


def choose_pointing_tests(rounds: List[TableRound], args: argparse.Namespace) -> Dict:
    """Choose the pointing tests on rounds taught with them off; print them and what they do."""
    teaches = [r for r in rounds if r.hand_seen]
    right = [r for r in teaches if r.teach_error_mm <= r.size_mm / 2]
    most, reach = pointing_tests.choose([r.attention_elsewhere for r in right],
                                        [r.hand_distance for r in right])

    def refused(r: TableRound) -> bool:
        return (pointing_tests.split(r.attention_elsewhere, most)
                or pointing_tests.out_of_reach(r.hand_distance, reach))

    wrong = [r for r in teaches if r.teach_error_mm > r.size_mm / 2]
    chosen_on = 'benchmark tables --choose-pointing-tests, %s split, seeds %d-%d' % (
        args.split, rounds[0].seed, rounds[-1].seed)
    print('pointing tests chosen on the %d teaches with the hand seen (%d on the target, %d on '
          'another object): max_attention_elsewhere %g, hand_reach_px %g-%g; they refuse %d of '
          'the %d on the target (%.1f %%) and %d of the %d on another object'
          % (len(teaches), len(right), len(wrong), most, *reach, sum(map(refused, right)),
             len(right), 100.0 * sum(map(refused, right)) / len(right),
             sum(map(refused, wrong)), len(wrong)))
    if args.write:
        pointing_tests.write(args.weights, most, reach, chosen_on)
        print('stored them in %s (its sha256 changed: teach the objects taught with it again)'
              % args.weights)
    else:
        print('store them: python -m pointing_teach.vision.pointing_tests --weights %s --write '
              "--max-attention-elsewhere %g --hand-reach %g %g --chosen-on '%s' (or run this "
              'again with --write)' % (args.weights or 'WEIGHTS', most, *reach, chosen_on))
    return {'max_attention_elsewhere': most, 'hand_reach_px': list(reach),
            'chosen_on': chosen_on}


def realistic_setup(model: PointingModel) -> Tuple[VirtualCamera, TableView, Realism]:
    """Return sim_cell's realistic camera, its table view as the nodes build it, its Realism."""
    camera = VirtualCamera.mounted(Mount())
    scale = view_scale(model.scene.object_size_px, REALISTIC_MODEL_VIEW.object_size_mm)
    view = TableView.build(camera_calibration(camera, None), camera.size, scale,
                           box_mm=REALISTIC_MODEL_VIEW.box_mm)
    return camera, view, Realism()


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the options of the tables benchmark."""
    parser.add_argument('--rounds', type=int, default=200, help='rounds, each on a new table')
    parser.add_argument('--split', choices=('train', 'test'), default='train',
                        help="the emoji objects and hands (default: %(default)s; 'test' holds "
                             'the held-out ones the demo uses)')
    parser.add_argument('--seed', type=int, default=0,
                        help='round i draws the world of seed 1000 seed + i')
    parser.add_argument('--no-match-light', dest='match_light', action='store_false',
                        help="turn the finder's match_light off")
    parser.add_argument('--no-centre-on-object', dest='centre_on_object', action='store_false',
                        help="turn the finder's centre_on_object off: answer the model's peak")
    parser.add_argument('--hand-threshold', type=float,
                        help="the localizer's parameter of that name: the hand score a teach "
                             "needs (default: the weights file's, as the localizer)")
    parser.add_argument('--max-attention-elsewhere', type=float,
                        help="the localizer's parameter of that name: teach refuses more of its "
                             "attention off the object found (default: the weights file's, as "
                             'the localizer; 1: never)')
    parser.add_argument('--hand-reach', type=float, nargs=2, metavar=('NEAR', 'FAR'),
                        help="the localizer's hand_reach_px: teach refuses an object nearer the "
                             "hand or farther, view px (default: the weights file's, as the "
                             'localizer; 0 0: never)')
    parser.add_argument('--weights', help='weights file (default: the shipped weights)')
    parser.add_argument('--turns', type=int, default=REALISTIC_MODEL_VIEW.turns,
                        help='the finder rule of this many turns (default: %(default)s, as the '
                             "realistic cell sets; 0: the weights file's first rule, as the "
                             "nodes' turns)")
    parser.add_argument('--still-frames', type=int, default=DEFAULT_STILL_FRAMES,
                        help='teach and find see the mean of this many frames of the still '
                             "scene, as the nodes' still_frames (default: %(default)s)")
    parser.add_argument('--repoint', type=int, default=1,
                        help='when a teach is refused, the hand points again (at the same '
                             'object, placed anew) up to this often a round, as in the demo '
                             '(default: %(default)s; 0: never)')
    parser.add_argument('--precision', choices=PRECISIONS, default='auto',
                        help="the backbone's arithmetic (default: %(default)s)")
    parser.add_argument('--threads', type=int, default=None,
                        help="torch threads (default: torch's own choice)")
    parser.add_argument('--json', help='write the rounds and the summary to this file')
    parser.add_argument('--choose-pointing-tests', action='store_true',
                        help="teach with the localizer's pointing tests off and the hand "
                             'pointing once, then print the limits chosen on the teaches on '
                             'the target (pointing_tests.choose) and the command that stores '
                             'them in the weights file: for weights of your own')
    parser.add_argument('--write', action='store_true',
                        help='with --choose-pointing-tests: store the limits chosen in the '
                             '--weights file (its sha256 changes: objects taught with it must '
                             'be taught again)')


def run(args: argparse.Namespace) -> int:
    """Print what the rounds measured."""
    if args.rounds < 1 or args.repoint < 0 or args.still_frames < 1 or args.turns < 0:
        sys.stderr.write('benchmark tables: error: --rounds and --still-frames must be at '
                         'least 1, --repoint and --turns at least 0\n')
        return 2
    if args.hand_threshold is not None and not math.isfinite(args.hand_threshold):
        sys.stderr.write('benchmark tables: error: --hand-threshold must be a number, not %s\n'
                         % args.hand_threshold)
        return 2
    if args.write and not (args.choose_pointing_tests and args.weights):
        sys.stderr.write('benchmark tables: error: --write stores the pointing tests that '
                         '--choose-pointing-tests chooses in the file --weights names: give '
                         'both (to change the shipped weights, copy them and name the copy)\n')
        return 2
    if args.threads:
        torch.set_num_threads(args.threads)
    try:
        if args.json:
            json_report.prepare(args.json)
        model = PointingModel.load(args.weights, precision=args.precision,
                                   turns=args.turns or None)
        objects, hands = assets.load_object_sprites(args.split), assets.load_hand_sprites(
            args.split)
    except (AssetError, WeightsError, ValueError) as error:
        sys.stderr.write('benchmark tables: error: %s\n' % error)
        return 1
    if args.hand_threshold is not None:
        model.hand_threshold = args.hand_threshold
    most = (model.max_attention_elsewhere if args.max_attention_elsewhere is None
            else args.max_attention_elsewhere)
    reach = model.hand_reach_px if args.hand_reach is None else tuple(args.hand_reach)
    if args.choose_pointing_tests:
        most, reach, args.repoint = NO_SPLIT_TEST, NO_REACH_TEST, 0
    try:
        pointing_tests.check(most, reach)
    except ValueError as error:
        sys.stderr.write('benchmark tables: error: %s\n' % error)
        return 2
    camera, view, realism = realistic_setup(model)
    settings = Settings(args.match_light, most, reach, args.centre_on_object, args.repoint,
                        args.still_frames)
    rounds = []
    for index in range(args.rounds):
        seed = 1000 * args.seed + index
        world = SimWorld(objects, hands, seed=seed, camera=camera, realism=realism)
        rounds.append(run_round(model, view, world, seed, settings))
    figures = summary(rounds, model.hand_threshold)
    first = 1000 * args.seed
    print('tables benchmark: %d rounds on new realistic tables (%s split, seeds %d-%d), %s, '
          '%d still frames, light %s, answer %s' % (
              len(rounds), args.split, first, first + len(rounds) - 1, model.rule.describe_bank(),
              args.still_frames,
              'matched' if args.match_light else 'not matched',
              "the object's middle" if args.centre_on_object else "the model's peak"))
    print('cpu %s, model %s %s' % (cpu_model(), model.weights_sha256[:12], model.precision))
    print('the hand pointed again after a refused teach in %.1f %% of rounds (--repoint %d); '
          'at its last pointing hand accepted %.1f %% (threshold %s); search scenes '
          'without a hand refused %.1f %%'
          % (figures['pointed_again'], args.repoint, figures['hand_accepted'],
             'none' if model.hand_threshold is None else '%.1f' % model.hand_threshold,
             figures['no_hand_refused']))
    print('of those, refused for attention split between objects (at most %.2f off the object) '
          "or an object out of the hand's reach (%g-%g px) %.1f %%; taught on the target %.1f "
          '%% of rounds; of those, found %.1f %%'
          % (most, *reach, figures['pointing_refused'],
             figures['taught_on_target'], figures['found_of_taught_on_target']))
    print('picked the taught object %.1f %% of rounds (%.1f %% on the first pointing); position '
          'error when found: median %.2f, p95 %.2f, max %.2f mm' % (
              figures['picked'], figures['picked_first_pointing'], figures['error_mm_median'],
              figures['error_mm_p95'], figures['error_mm_max']))
    if args.choose_pointing_tests:
        try:
            figures['pointing_tests'] = choose_pointing_tests(rounds, args)
        except (ValueError, WeightsError, OSError) as error:  # --write: a file it cannot write
            sys.stderr.write('benchmark tables: error: %s\n' % error)
            return 1
    report = {'summary': figures,
              'rounds': [dict(dataclasses.asdict(r), picked=r.picked) for r in rounds]}
    if args.json and not json_report.save(args.json, report, 'benchmark tables'):
        return 1
    return 0
