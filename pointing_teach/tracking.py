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

"""Follow a taught object from frame to frame at camera rate (ROS-free).

A search of the whole 640x480 view costs the model about ten times what a 158 px window does,
so while the object is tracked only a window around where it is expected (its last place moved
on by its last velocity) is warped and searched, and one twice as wide when that misses. The
whole view is searched when both lose it and when nothing is tracked yet, on the frame itself
(unless the track starts where a find just saw the object: :meth:`Tracker.start_from`); and
every ``full_search_s`` in case the window holds on to a look-alike, on a worker thread beside
the windows (its ~100 ms would cost a 30 fps camera three frames), the track moving to its
answer when that differs.
"""

from concurrent.futures import Future, ThreadPoolExecutor
import dataclasses
from typing import Optional, Tuple

import numpy as np

from pointing_teach.object_centre import answer_pixel
from pointing_teach.relight import frame_light, Light, relit_view
from pointing_teach.table_view import Region, View
from pointing_teach.vision.inference import FindResult, PointingModel
from pointing_teach.vision.model import RECEPTIVE_FIELD

DEFAULT_WINDOW_PX = 158  # 2 mod 4: the model's mirrored views need no crop
# Windows combine fewer mirrored views than the weights' (2): where the object just was, one
# view finds it as surely and costs 35-45 % less; whole-view searches keep all of them.
DEFAULT_WINDOW_VIEWS = 1
DEFAULT_FULL_SEARCH_S = 2.0


@dataclasses.dataclass(frozen=True)
class TrackStep:
    """What one frame gave.

    ``pixel`` is the answer in camera pixels (where the object is if ``found``: its middle, or the
    model's peak, as the tracker's ``centre`` says), ``view_pixel`` the same in view pixels;
    ``searched`` the image the model looked at (the window or the whole view) and ``region`` where
    it lies in the view; ``result`` (the peak) is in ``searched``'s pixels. ``event`` is 'found'
    when the object is found after not being tracked, 'lost' when a tracked object is found nowhere
    in the view, else ''.
    """

    found: bool
    pixel: Tuple[float, float]
    view_pixel: Tuple[float, float]
    confidence: float
    whole_view: bool
    event: str
    searched: np.ndarray
    region: Region
    result: FindResult


class Tracker:
    """Track one object over frames: call :meth:`step` with each frame, in order.

    With ``background`` the periodic whole-view check runs on a worker thread; :meth:`close`
    stops it.
    """

    def __init__(self, model: PointingModel, window_px: int = DEFAULT_WINDOW_PX,
                 full_search_s: float = DEFAULT_FULL_SEARCH_S, background: bool = True,
                 window_views: int = DEFAULT_WINDOW_VIEWS, centre: bool = True) -> None:
        """Track with ``model``; ``window_px`` is the window's side in view pixels.

        Windows are searched with ``window_views`` of the model's mirrored views (at most its
        own). With ``centre`` the answer is the middle of the object's pixels about the model's
        peak (:mod:`pointing_teach.object_centre`), else the peak.
        """
        self.model = model
        self.window_views = min(int(window_views), model.views)
        self._window_model = (model.with_views(self.window_views)
                              if self.window_views < model.views else model)
        self.window_px = max(RECEPTIVE_FIELD, int(window_px))
        self.full_search_s = float(full_search_s)
        self.centre = centre
        self._worker = ThreadPoolExecutor(1, 'whole-view') if background else None
        self._check: Optional[Tuple[Future, float]] = None
        self.checks = 0  # periodic whole-view checks made, and how many moved the track
        self.moves = 0
        self.reset()

    def reset(self) -> None:
        """Forget the track: the next step searches the whole view."""
        self._position: Optional[np.ndarray] = None
        self._velocity = np.zeros(2)
        self._seen_s = 0.0
        self._full_s = float('-inf')
        self._check = None  # a check still running is ignored
        self.tracking = False

    def start_from(self, view_pixel: Tuple[float, float], seen_s: float) -> None:
        """Begin where a whole-view find saw the object at time ``seen_s``, in view pixels.

        The next step then searches a window there, not the whole view: ~10 times cheaper, so
        a 30 fps camera loses no frames to the track's start. Where the object has moved
        away the window and the wider one miss and that frame searches the whole view, as
        without it; the periodic whole-view check is due ``full_search_s`` after the find.
        """
        self.reset()
        self._position = np.array(view_pixel, dtype=float)
        self._seen_s = self._full_s = float(seen_s)

    @property
    def checking(self) -> bool:
        """Whether a periodic whole-view check is running on the worker thread."""
        return self._check is not None and not self._check[0].done()

    def close(self) -> None:
        """Stop the worker thread (after the check it runs, if any)."""
        if self._worker is not None:
            self._worker.shutdown(wait=True)

    def step(self, frame: np.ndarray, feature: np.ndarray, view: View, threshold: float,
             now_s: float, taught_light: Optional[Light] = None) -> TrackStep:
        """Find the object in ``frame`` through ``view``; ``now_s`` is the frame's time.

        With ``taught_light`` the pixels searched are first brought to it from the frame's
        light (:func:`pointing_teach.relight.relit_view`, as the finder's ``match_light`` does):
        a window's lookup costs a tenth of the whole frame's.
        """
        self._take_check()
        lights = (taught_light, None if taught_light is None else frame_light(frame))
        if self._position is not None:
            if now_s - self._full_s >= self.full_search_s and self._worker is not None \
                    and self._check is None:
                whole = (0, 0, view.size[0], view.size[1])
                self._check = (self._worker.submit(self._search, frame, feature, view, whole,
                                                   threshold, lights), now_s)
                self._full_s = now_s
                self.checks += 1
            if now_s - self._full_s < self.full_search_s or self._worker is not None:
                # A window, then one twice as wide (a fast object, a slow frame before): a
                # quarter and a sixth of a whole 640x480 view's pixels.
                for side in (self.window_px, 2 * self.window_px):
                    step = self._search(frame, feature, view,
                                        self._window(view.size, now_s, side), threshold,
                                        lights, windowed=True)
                    if step.found:
                        return self._update(step, now_s, whole=False)
        region = (0, 0, view.size[0], view.size[1])
        return self._update(self._search(frame, feature, view, region, threshold, lights),
                            now_s, whole=True)

    def _take_check(self) -> None:
        """Fold in a finished whole-view check: move the track if it found the object elsewhere.

        The check saw a frame a few frames back; where its answer is farther than a quarter
        window from where the track was then, the window had followed something else.
        """
        if self._check is None or not self._check[0].done():
            return
        future, at_s = self._check
        self._check = None
        step = future.result()
        if not step.found or self._position is None:
            return
        then = self._position - self._velocity * (self._seen_s - at_s)
        if np.hypot(*(np.array(step.view_pixel) - then)) > self.window_px / 4:
            self._position, self._velocity = np.array(step.view_pixel), np.zeros(2)
            self._seen_s = at_s
            self.moves += 1

    def _window(self, size: Tuple[int, int], now_s: float, window_px: int) -> Region:
        """Return the window around where the object should be now, inside the view."""
        expected = self._position + self._velocity * (now_s - self._seen_s)
        corner = []
        for centre, side in zip(expected, size):
            extent = min(window_px, side)
            corner.append(int(np.clip(round(centre - extent / 2), 0, side - extent)))
        return (corner[0], corner[1], corner[0] + min(window_px, size[0]),
                corner[1] + min(window_px, size[1]))

    def _search(self, frame: np.ndarray, feature: np.ndarray, view: View, region: Region,
                threshold: float, lights: Tuple[Optional[Light], Optional[Light]],
                windowed: bool = False) -> TrackStep:
        searched = relit_view(view, frame, lights[0], region, lights[1])
        if windowed and self._window_model is not self.model:
            result = self._window_model.find(
                searched, self.model.feature_for_views(feature, self.window_views))
        else:
            result = self.model.find(searched, feature)
        answer = answer_pixel(searched, result.pixel, self.model.scene.object_size_px[1],
                              self.centre)
        in_view = (answer[0] + region[0], answer[1] + region[1])
        pixel = view.view_to_image([in_view])[0]
        return TrackStep(result.confidence >= threshold, (float(pixel[0]), float(pixel[1])),
                         in_view, result.confidence, False, '', searched, region, result)

    def _update(self, step: TrackStep, now_s: float, whole: bool) -> TrackStep:
        if whole:
            self._full_s = now_s
        event = ''
        if step.found:
            position = np.array(step.view_pixel)
            self._velocity = np.zeros(2)
            # Also after a whole-view search that found it again not far off: a slow search
            # (a large view, a busy CPU) lets the object move out of a window that does not
            # move with it, and then every search would be of the whole view.
            if self._position is not None and now_s > self._seen_s and \
                    np.hypot(*(position - self._position)) < 2 * self.window_px:
                self._velocity = (position - self._position) / (now_s - self._seen_s)
            self._position, self._seen_s = position, now_s
            event = '' if self.tracking else 'found'
            self.tracking = True
        else:
            event = 'lost' if self.tracking else ''
            self.tracking = False
            self._position = None
        return dataclasses.replace(step, whole_view=whole, event=event)
