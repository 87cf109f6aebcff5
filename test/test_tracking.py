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

"""The tracker follows a moving object through a tilted, distorted camera (the shipped model)."""

import dataclasses
import math
import time

import numpy as np
import pytest

from pointing_teach.benchmarks.track import CAMERAS, camera_calibration, MovingScene, TrackRun
from pointing_teach.relight import frame_light
from pointing_teach.table_view import RawView
from pointing_teach.tracking import Tracker
from pointing_teach.vision.inference import FindResult, PointingModel
from pointing_teach.vision.scenes import SceneConfig

FPS = 30.0


@pytest.fixture(scope='module')
def model():
    """Return the shipped model in float32."""
    return PointingModel.load(precision='float32')


@pytest.fixture(scope='module')
def scene(model):
    """Return the moving-object scene seen by the 30-degree wide-lens camera."""
    camera, lens = CAMERAS['tilted']
    return MovingScene(camera_calibration(camera, lens), 16.25, seed=1, fps=FPS,
                       speed_mm_s=120.0, scene=model.scene)


def test_the_tracker_follows_the_object_in_windows_and_reports_loss_and_recovery(
        model, scene):
    feature = model.teach(scene.view.warp(scene.frame(0, hand=True))).feature
    tracker = Tracker(model, window_px=158, full_search_s=10.0)
    steps = [tracker.step(scene.frame(index), feature, scene.view, model.threshold,
                          index / FPS) for index in range(1, 25)]
    assert [step.event for step in steps] == ['found'] + [''] * 23
    assert [step.whole_view for step in steps] == [True] + [False] * 23
    for index, step in enumerate(steps, 1):
        assert step.found
        assert np.hypot(*(np.array(step.pixel) - scene.truth(index))) < 4.0, index
        assert step.searched.shape[:2] == ((step.region[3] - step.region[1]),
                                           (step.region[2] - step.region[0]))
    gone = tracker.step(scene.frame(25, target=False), feature, scene.view, model.threshold,
                        25 / FPS)
    assert (gone.found, gone.event, gone.whole_view) == (False, 'lost', True)
    back = tracker.step(scene.frame(26), feature, scene.view, model.threshold, 26 / FPS)
    assert (back.found, back.event, back.whole_view) == (True, 'found', True)
    assert np.hypot(*(np.array(back.pixel) - scene.truth(26))) < 4.0


def test_a_track_started_from_a_find_searches_a_window_first(model, scene):
    feature = model.teach(scene.view.warp(scene.frame(0, hand=True))).feature
    tracker = Tracker(model, window_px=158, full_search_s=10.0, background=False)
    seen = scene.view.warp(scene.frame(1))
    tracker.start_from(model.find(seen, feature).pixel, 1 / FPS)
    steps = [tracker.step(scene.frame(index), feature, scene.view, model.threshold,
                          index / FPS) for index in range(2, 6)]
    assert [(step.found, step.whole_view) for step in steps] == [(True, False)] * 4
    assert steps[0].event == 'found' and steps[0].searched.shape[:2] == (158, 158)
    for index, step in enumerate(steps, 2):
        assert np.hypot(*(np.array(step.pixel) - scene.truth(index))) < 4.0, index
    # A start from where the object is not: both windows miss, and that frame searches the
    # whole view and finds it.
    size, there = np.array(scene.view.size), np.array(steps[-1].view_pixel)
    far = np.where(there < size / 2, size - 60, 60)
    assert np.abs(far - there).max() > 158 + 30, 'the wider window would reach the object'
    tracker.start_from(tuple(far), 6 / FPS)
    moved = tracker.step(scene.frame(7), feature, scene.view, model.threshold, 7 / FPS)
    assert (moved.found, moved.whole_view, moved.event) == (True, True, 'found')
    assert np.hypot(*(np.array(moved.pixel) - scene.truth(7))) < 4.0


def test_with_the_taught_light_the_searched_pixels_are_brought_to_it(model, scene):
    taught_frame = scene.frame(0, hand=True)
    feature = model.teach(scene.view.warp(taught_frame)).feature
    tracker = Tracker(model, window_px=158, full_search_s=10.0, background=False)
    for index in range(1, 4):
        frame = scene.frame(index)
        darker = (frame * 0.7).astype(np.uint8)  # the exposure fell by 30 %
        step = tracker.step(darker, feature, scene.view, model.threshold, index / FPS,
                            frame_light(taught_frame))
        assert step.found and step.whole_view == (index == 1)
        as_taught = scene.view.warp(frame, step.region).astype(int)
        assert np.abs(step.searched - as_taught).mean() < 1.5
        assert np.abs(scene.view.warp(darker, step.region) - as_taught).mean() > 20


def test_the_whole_view_is_searched_again_after_full_search_s(model, scene):
    feature = model.teach(scene.view.warp(scene.frame(0, hand=True))).feature
    tracker = Tracker(model, window_px=158, full_search_s=0.09, background=False)
    whole = [tracker.step(scene.frame(index), feature, scene.view, model.threshold,
                          index / FPS).whole_view for index in range(1, 9)]
    assert whole == [True, False, False, True, False, False, True, False]


def test_in_the_background_the_whole_view_check_leaves_every_frame_to_a_window(model, scene):
    feature = model.teach(scene.view.warp(scene.frame(0, hand=True))).feature
    tracker = Tracker(model, window_px=158, full_search_s=0.0)
    try:
        steps = [tracker.step(scene.frame(index), feature, scene.view, model.threshold,
                              index / FPS) for index in range(1, 13)]
    finally:
        tracker.close()
    assert [step.whole_view for step in steps] == [True] + [False] * 11
    assert tracker.checks >= 1 and tracker.moves == 0  # the checks agreed with the windows
    for index, step in enumerate(steps, 1):
        assert np.hypot(*(np.array(step.pixel) - scene.truth(index))) < 4.0, index


class BrightestPixel:
    """A stand-in model: the object is the brightest pixel, its confidence its brightness."""

    views = 1
    scene = SceneConfig()

    def find(self, image, feature):
        grey = image[:, :, 0]
        row, column = np.unravel_index(int(np.argmax(grey)), grey.shape)
        return FindResult((column + 0.5, row + 0.5), grey[row, column] / 255.0, True,
                          np.zeros((1, 1)))


def test_a_whole_view_check_that_finds_the_object_elsewhere_moves_the_track():
    def frame(*spots):
        image = np.zeros((300, 400, 3), np.uint8)
        for (x, y), value in spots:
            image[y, x] = value
        return image

    tracker = Tracker(BrightestPixel(), window_px=60, full_search_s=0.5, centre=False)
    view = RawView((400, 300))
    try:
        first = tracker.step(frame(((50, 50), 200)), None, view, 0.5, 0.0)
        assert first.whole_view and first.pixel == (50.5, 50.5)
        # A brighter spot outside the window: the window keeps to the first until a check.
        both = frame(((50, 50), 200), ((300, 200), 250))
        assert tracker.step(both, None, view, 0.5, 0.1).pixel == (50.5, 50.5)
        tracker.step(both, None, view, 0.5, 0.6)  # the check starts on this frame
        deadline = time.monotonic() + 5.0
        while tracker.checking and time.monotonic() < deadline:
            time.sleep(0.01)
        moved = tracker.step(both, None, view, 0.5, 0.7)
    finally:
        tracker.close()
    assert (tracker.checks, tracker.moves) == (1, 1)
    assert moved.pixel == (300.5, 200.5) and not moved.whole_view


def test_benchmark_track_prints_rate_latency_and_losses(capsys):
    from pointing_teach.benchmarks.cli import main

    assert main(['track', '--camera', 'ideal', '--frames', '12', '--precision', 'float32']) == 0
    out = capsys.readouterr().out
    assert 'ideal camera 640x480 at 30 fps' in out and 'float32' in out and 'cpu ' in out
    assert 'started from a find of the first frame' in out
    assert ', 12 turns, window ' in out  # the realistic cell's finder rule unless told
    assert 'sustained' in out and 'after the first find (frame ' in out
    assert 'latency ms: median' in out and 'lost ' in out


def test_the_rate_after_acquisition_counts_from_the_first_frame_found():
    inf = float('inf')
    # Frames 0 and 4 (the first whole-view search dropped 1-3), then every frame to 9.
    run = TrackRun(indices=[0, 4, 5, 6, 7, 8, 9], latency_ms=[0.0] * 7, work_ms=[0.0] * 7,
                   errors_px=[inf, 1.0, 1.0, inf, 1.0, 1.0, 1.0],
                   done_s=[0.1, 0.15, 0.2, 0.25, 0.3, 0.35, 0.4], not_found=2, whole_view=2,
                   duration_s=0.4, offered=10)
    assert run.rate_after_acquisition() == (pytest.approx(5 / 0.25), 4)
    never = dataclasses.replace(run, errors_px=[inf] * 7)
    rate, first = never.rate_after_acquisition()
    assert math.isnan(rate) and first == -1


def test_a_model_with_fewer_views_shares_the_network_and_finds_with_a_cut_feature(model,
                                                                                  scene):
    taught = model.teach(scene.view.warp(scene.frame(0, hand=True)))
    one = model.with_views(1)
    assert one.net is model.net and (one.views, model.views) == (1, 2)
    feature = model.feature_for_views(taught.feature, 1)
    assert feature.shape == (one.feature_dim,) and one.feature_dim < model.feature_dim
    assert np.array_equal(feature[one.network_dim:], taught.feature[model.network_dim:])
    found = one.find(scene.view.warp(scene.frame(0)), feature)
    assert found.found
    assert np.hypot(*(np.array(found.pixel) - scene.view_position(0))) < 4.0
