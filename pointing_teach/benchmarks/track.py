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

"""``benchmark track``: follow a moving object at camera rate, as ``finder.track`` does.

A simulated camera (straight-ish down, or tilted 30 degrees with a wide-angle lens) films a
table where one object moves along an ellipse among still distractors. The frames are rendered
first; then they are offered at the camera's rate in real time and the tracker takes the newest
one each time it is free, as the node does: the rest are dropped. The track starts, as after a
``find_object``, from a whole-view find of the first frame made before the clock starts
(``--start find``), or with a whole-view search on the clock (``--start search``). Printed:
the sustained rate (frames tracked per second), the latency from a frame's arrival to its
answer (median, p95), the time per tracked frame, drops, and the frames where the object was
not found or found more than ``--max-error-px`` from the truth.
"""

import argparse
import dataclasses
import math
import sys
import time
from typing import List, Optional, Tuple

import cv2
import numpy as np
import torch

from pointing_teach.benchmarks.timing import cpu_model
from pointing_teach.object_centre import answer_pixel
from pointing_teach.relight import frame_light, Light, relit_view
from pointing_teach.robot.calibration import Calibration
from pointing_teach.sim.camera import VirtualCamera
from pointing_teach.sim.world import REALISTIC_MODEL_VIEW
from pointing_teach.table_view import TableView, view_scale
from pointing_teach.tracking import DEFAULT_FULL_SEARCH_S, DEFAULT_WINDOW_PX, \
    DEFAULT_WINDOW_VIEWS, Tracker
from pointing_teach.vision import assets, scenes
from pointing_teach.vision.assets import AssetError
from pointing_teach.vision.inference import PointingModel
from pointing_teach.vision.model import PRECISIONS
from pointing_teach.vision.scenes import SceneConfig
from pointing_teach.vision.weights_io import WeightsError

DESCRIPTION = ('time tracking a moving object at camera rate: sustained Hz, latency median and '
               'p95 (ms), frames lost')
# A webcam's wide-angle lens, as camera_calibration reports one (plumb_bob k1 k2 p1 p2 k3).
WIDE_LENS = (-0.28, 0.09, 0.0008, -0.0006, -0.012)
CAMERAS = {
    'ideal': (VirtualCamera(), None),
    'tilted': (VirtualCamera(px_per_mm=1.5, distance_mm=520.0, tilt_deg=30.0), WIDE_LENS),
}


def camera_calibration(camera: VirtualCamera,
                       distortion: Optional[Tuple[float, ...]]) -> Calibration:
    """Return the true calibration of a simulated camera, with ``distortion`` on its lens."""
    intrinsics = camera.calibration()
    if distortion is not None:
        intrinsics = dataclasses.replace(intrinsics, d=tuple(distortion))
    return Calibration(camera.pixel_to_robot_matrix(), 0.0, 0.0, np.zeros((0, 2)),
                       np.zeros((0, 2)), 'manual', '', image_size=camera.size,
                       camera=intrinsics)


class MovingScene:
    """A table filmed by a calibrated camera, one object moving over it among distractors.

    The table is drawn top-down at the scale of the model's table view (``px_per_mm``), then
    seen through the camera (homography and lens distortion) by one remap per frame. The moving
    object follows an ellipse around the view's middle at ``speed_mm_s``.
    """

    def __init__(self, calibration: Calibration, object_size_mm: float, seed: int = 0,
                 distractors: int = 3, fps: float = 30.0, speed_mm_s: float = 80.0,
                 noise_sigma: float = 2.0, scene: SceneConfig = SceneConfig()) -> None:
        """Lay the table out (deterministic by ``seed``) with sprites of the held-out split."""
        self.calibration = calibration
        self.fps = fps
        self.noise_sigma = noise_sigma
        self.view = TableView.build(calibration, calibration.image_size,
                                    view_scale(scene.object_size_px, object_size_mm))
        width, height = calibration.image_size
        grid = np.stack(np.meshgrid(np.arange(width) + 0.5, np.arange(height) + 0.5), -1)
        on_table = self.view.image_to_view(grid.reshape(-1, 2)) - 0.5
        self._map = on_table.reshape(height, width, 2).astype(np.float32)
        rng = np.random.default_rng([seed, 7])
        self._rng = np.random.default_rng([seed, 8])
        sprites = assets.load_object_sprites('test')
        chosen = [sprites[i] for i in rng.permutation(len(sprites))[:distractors + 1]]

        def size() -> int:
            return int(rng.integers(scene.object_size_px[0], scene.object_size_px[1] + 1))

        self.target = scenes.resize_longer(chosen[0].rgba, size())
        self._table = scenes.backdrop(rng, self.view.size)
        view_w, view_h = self.view.size
        self._centre = np.array([view_w / 2, view_h / 2])
        self._radii = np.array([0.3 * view_w, 0.3 * view_h])
        self._period_s = 2 * math.pi * float(np.mean(self._radii)) / (
            speed_mm_s * self.view.px_per_mm)
        for sprite in chosen[1:]:
            # Outside the ellipse's band, so that no distractor hides the moving object.
            angle = rng.uniform(0, 2 * math.pi)
            reach = rng.choice([0.45, 1.45])
            spot = self._centre + reach * self._radii * np.array([math.cos(angle),
                                                                  math.sin(angle)])
            scenes.paste_sprite(self._table, scenes.resize_longer(sprite.rgba, size()),
                                tuple(np.clip(spot, 20, np.array(self.view.size) - 20)))
        config = dataclasses.replace(scene, image_size=self.view.size)
        self._hands = scenes.SceneGenerator(chosen, assets.load_hand_sprites('test'), config)

    def view_position(self, index: int) -> np.ndarray:
        """Return where the moving object's centre is in frame ``index``, in view pixels."""
        phase = 2 * math.pi * index / (self.fps * self._period_s)
        return self._centre + self._radii * np.array([math.cos(phase), math.sin(phase)])

    def truth(self, index: int) -> np.ndarray:
        """Return the moving object's centre in frame ``index``, in camera pixels."""
        return self.view.view_to_image([self.view_position(index)])[0]

    def frame(self, index: int, hand: bool = False, target: bool = True) -> np.ndarray:
        """Return camera frame ``index`` (H, W, 3) uint8.

        ``hand``: a hand points at the moving object; ``target``: false leaves it out.
        """
        table = self._table.copy()
        centre = tuple(self.view_position(index))
        box = scenes.paste_sprite(table, self.target, centre) if target else None
        if hand and box is not None:
            rng = np.random.default_rng(index)
            placed = None
            while placed is None:
                placed = self._hands.place_hand(rng, box)
            scenes.paste_sprite(table, placed[0], placed[1])
        image = cv2.remap(table, self._map[..., 0], self._map[..., 1], cv2.INTER_LINEAR,
                          borderMode=cv2.BORDER_REFLECT)
        noise = self._rng.normal(0.0, self.noise_sigma, image.shape)
        return np.clip(image + noise, 0, 255).astype(np.uint8)


@dataclasses.dataclass
class TrackRun:
    """What a paced run gave: per tracked frame its index, latency, work time, error, end time.

    ``done_s`` counts from the run's start.
    """

    indices: List[int]
    latency_ms: List[float]
    work_ms: List[float]
    errors_px: List[float]
    done_s: List[float]
    not_found: int
    whole_view: int
    duration_s: float
    offered: int

    def rate_after_acquisition(self) -> Tuple[float, int]:
        """Return (Hz, index of the first frame found): the rate once the track has begun.

        The first whole-view search, before anything is tracked, drops the frames that arrive
        during it; after it a tracker that keeps up tracks every frame. (nan, -1) if none found.
        """
        found = [i for i, error in enumerate(self.errors_px) if math.isfinite(error)]
        if not found or self.duration_s <= self.done_s[found[0]]:
            return math.nan, -1
        first = found[0]
        return ((len(self.indices) - 1 - first) / (self.duration_s - self.done_s[first]),
                self.indices[first])


def run_paced(tracker: Tracker, scene: MovingScene, frames: List[np.ndarray],
              feature: np.ndarray, threshold: float, light: Optional[Light] = None) -> TrackRun:
    """Offer ``frames`` at the scene's rate in real time; track the newest one when free.

    Each frame is first brought to the taught ``light``, as the finder's ``match_light`` does.
    """
    period = 1.0 / scene.fps
    run = TrackRun([], [], [], [], [], 0, 0, 0.0, len(frames))
    start = time.perf_counter()
    index = 0
    while index < len(frames):
        arrival = start + index * period
        now = time.perf_counter()
        if now < arrival:
            time.sleep(arrival - now)
        step = tracker.step(frames[index], feature, scene.view, threshold, index * period,
                            light)
        done = time.perf_counter()
        run.indices.append(index)
        run.latency_ms.append(1000.0 * (done - arrival))
        run.work_ms.append(1000.0 * (done - max(arrival, now)))
        run.done_s.append(done - start)
        run.whole_view += step.whole_view
        if step.found:
            run.errors_px.append(float(np.hypot(*(np.array(step.pixel) - scene.truth(index)))))
        else:
            run.not_found += 1
            run.errors_px.append(math.inf)
        # The newest frame the camera has sent by now; those before it are dropped.
        index = max(index + 1, int((done - start) / period))
    run.duration_s = time.perf_counter() - start
    return run


def add_sequence_arguments(parser: argparse.ArgumentParser, frames: int) -> None:
    """Add the options of the moving-object sequence, shared with ``benchmark track-ros``."""
    parser.add_argument('--frames', type=int, default=frames, help='frames of the sequence')
    parser.add_argument('--fps', type=float, default=30.0, help='camera rate, Hz')
    parser.add_argument('--speed-mm-s', type=float, default=80.0,
                        help='speed of the moving object, mm/s')
    parser.add_argument('--max-error-px', type=float, default=8.0,
                        help='a frame found farther than this from the truth counts as lost')
    parser.add_argument('--seed', type=int, default=0, help='seed of the table layout')
    parser.add_argument('--turns', type=int, default=REALISTIC_MODEL_VIEW.turns,
                        help="the finder's turns: the object taught and found at this many "
                             'turns (default: %(default)s, as the realistic cell sets; 0: the '
                             "weights file's first rule)")


def sequence_problem(args: argparse.Namespace) -> str:
    """Return what is wrong with the sequence's options, or '' where nothing is."""
    if args.frames < 1 or args.fps <= 0 or args.speed_mm_s < 0 or args.turns < 0:
        return ('--frames must be at least 1, --fps above 0, --speed-mm-s and --turns at '
                'least 0')
    return ''


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the options of the tracking benchmark."""
    parser.add_argument('--weights', help='weights file (default: the shipped weights)')
    parser.add_argument('--precision', choices=PRECISIONS, default='auto',
                        help="the backbone's arithmetic (default: %(default)s)")
    parser.add_argument('--camera', choices=sorted(CAMERAS), default='tilted',
                        help='ideal: 6 degrees, no lens distortion; tilted: 30 degrees, a '
                             'wide-angle lens (default: %(default)s)')
    add_sequence_arguments(parser, frames=240)
    parser.add_argument('--object-size-mm', type=float, default=16.25,
                        help="the objects' size and the table view's object_size_mm")
    parser.add_argument('--window-px', type=int, default=DEFAULT_WINDOW_PX,
                        help="the finder's track_window_px")
    parser.add_argument('--window-views', type=int, default=DEFAULT_WINDOW_VIEWS,
                        help="the finder's track_window_views")
    parser.add_argument('--full-search-s', type=float, default=DEFAULT_FULL_SEARCH_S,
                        help="the finder's track_full_search_s")
    parser.add_argument('--threads', type=int, default=None,
                        help="torch threads (default: torch's own choice)")
    parser.add_argument('--start', choices=('find', 'search'), default='find',
                        help='find: the track starts where a find of the first frame saw the '
                             'object, as find_object then track:=true does; search: with a '
                             'whole-view search of the first frame, on the clock, as track:=true '
                             'alone does (default: %(default)s)')


def run(args: argparse.Namespace) -> int:
    """Print the sustained rate, latency, drops and losses of a paced tracking run."""
    problem = sequence_problem(args)
    if problem:
        sys.stderr.write('benchmark track: error: %s\n' % problem)
        return 2
    if args.threads:
        torch.set_num_threads(args.threads)
    try:
        model = PointingModel.load(args.weights, precision=args.precision,
                                   turns=args.turns or None)
        camera, lens = CAMERAS[args.camera]
        scene = MovingScene(camera_calibration(camera, lens), args.object_size_mm,
                            seed=args.seed, fps=args.fps, speed_mm_s=args.speed_mm_s,
                            scene=model.scene)
        teach_frame = scene.frame(0, hand=True)
        taught = model.teach(scene.view.warp(teach_frame))
        frames = [scene.frame(index) for index in range(args.frames)]
    except (AssetError, WeightsError, ValueError) as error:
        sys.stderr.write('benchmark track: error: %s\n' % error)
        return 1
    tracker = Tracker(model, args.window_px, args.full_search_s,
                      window_views=args.window_views)
    for frame in frames[:5]:  # warm-up: the first calls of each size allocate
        tracker.step(frame, taught.feature, scene.view, model.threshold, 0.0)
    tracker.reset()
    light = frame_light(teach_frame)
    started = 'by a whole-view search'
    if args.start == 'find':
        seen = relit_view(scene.view, frames[0], light)
        found = model.find(seen, taught.feature)
        if found.confidence >= model.threshold:
            tracker.start_from(answer_pixel(seen, found.pixel, model.scene.object_size_px[1]),
                               0.0)
            started = 'from a find of the first frame'
        else:
            started += ' (the find of the first frame found nothing)'
    result = run_paced(tracker, scene, frames, taught.feature, model.threshold, light)
    tracked = len(result.indices)
    lost = sum(error > args.max_error_px for error in result.errors_px)
    found_errors = [error for error in result.errors_px if math.isfinite(error)]
    width, height = camera.size
    print('track benchmark: %s camera %dx%d at %g fps, view %dx%d at %.2f px/mm, object at '
          '%g mm/s, %d frames, started %s' % (
              args.camera, width, height, args.fps, *scene.view.size, scene.view.px_per_mm,
              args.speed_mm_s, args.frames, started))
    print('cpu %s, %d torch threads, model %s %s, %s, window %d px in %d of %d views, whole '
          'view every %g s' % (cpu_model(), torch.get_num_threads(), model.weights_sha256[:12],
                               model.precision, model.rule.describe_bank(), tracker.window_px,
                               tracker.window_views, model.views, tracker.full_search_s))
    after_hz, first = result.rate_after_acquisition()
    print('sustained %.1f Hz (%d of %d frames tracked, %d dropped), %d whole-view searches; '
          '%.1f Hz after the first find (frame %d)'
          % (tracked / result.duration_s, tracked, result.offered, result.offered - tracked,
             result.whole_view, after_hz, first))
    print('latency ms: median %.1f, p95 %.1f; work per frame ms: median %.1f, p95 %.1f'
          % (np.median(result.latency_ms), np.percentile(result.latency_ms, 95),
             np.median(result.work_ms), np.percentile(result.work_ms, 95)))
    print('lost %d of %d tracked frames (%.1f %%: %d not found, %d found > %g px off); error '
          'px median %.2f, max %.2f' % (
              lost, tracked, 100.0 * lost / tracked, result.not_found,
              lost - result.not_found, args.max_error_px,
              np.median(found_errors) if found_errors else math.nan,
              max(found_errors) if found_errors else math.nan))
    return 0
