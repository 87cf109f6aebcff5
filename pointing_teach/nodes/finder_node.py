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

"""The ``finder`` node: ``find_object`` localizes a taught object in the latest image.

Each frame is first scaled to the light the object was taught in (``match_light``, on by
default; :mod:`pointing_teach.relight`): a camera's automatic exposure and white balance drift
between the two scenes.

With ``track`` on it finds the object in every new camera frame and publishes ``object_pixel``
for each frame it is found in: a window of ``track_window_px`` around where it was is searched
(then one twice as wide), the whole view when the windows lose it, and every
``track_full_search_s`` on a worker thread beside the windows (the track moves where that check
finds the object elsewhere). A track of the object the last ``find_object`` found starts from
that answer, with a window, not a whole-view search. Each change of the track is published on
``finder/track_state`` (std_msgs/String, latched) and logged, its first word one of ``found``,
``lost``, ``paused`` or ``off``. Frames that arrive while one is being processed are dropped,
all but the newest, and counted in the log's summary every 10 s.
"""

import time
from typing import List, Optional, Tuple

from geometry_msgs.msg import PointStamped
import numpy as np
from rcl_interfaces.msg import FloatingPointRange, IntegerRange
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.time import Time
from std_msgs.msg import String
from std_srvs.srv import Trigger

from pointing_teach.library import LibraryError, TaughtObject
from pointing_teach.nodes.latest_image import NoImage, StampedImage
from pointing_teach.nodes.model_node import MODEL_PARAMETERS, ModelNode
from pointing_teach.nodes.parameters import declare_parameters, NodeUsage, ParameterTable
from pointing_teach.nodes.runtime import run_node
from pointing_teach.object_centre import answer_pixel
from pointing_teach.overlays import draw_find_overlay
from pointing_teach.relight import Light, relit_view
from pointing_teach.table_view import View
from pointing_teach.tracking import DEFAULT_FULL_SEARCH_S, DEFAULT_WINDOW_PX, \
    DEFAULT_WINDOW_VIEWS, Tracker
from pointing_teach.vision.inference import FindResult
from pointing_teach.vision.model import RECEPTIVE_FIELD


PARAMETERS: ParameterTable = {
    'object': ('', 'Id of the object to find (empty = the most recently taught one)', {}),
    'confidence_threshold': (None, 'Below this confidence the object counts as not in the '
                             'image (default: the threshold shipped with the weights)',
                             {'floating_point_range': [
                                 FloatingPointRange(from_value=0.0, to_value=1.0)]}),
    'match_light': (True, "Scale each frame's colour channels to the light the object was "
                    'taught in (automatic exposure and white balance drift between scenes)',
                    {}),
    'centre_on_object': (True, "Answer the middle of the object's pixels about the model's "
                         'peak (told from the table around it), where the arm should go; '
                         'false: the peak, the part that matches the taught feature best', {}),
    'track': (False, 'Find the object in every new frame and publish object_pixel', {}),
    'track_window_px': (DEFAULT_WINDOW_PX, 'While tracking, the side of the window searched '
                        'around where the object was, in pixels of the view the model sees',
                        {'integer_range': [IntegerRange(from_value=RECEPTIVE_FIELD,
                                                        to_value=4096)]}),
    'track_window_views': (DEFAULT_WINDOW_VIEWS, 'While tracking, the mirrored views the '
                           "window search combines (at most the weights' own; fewer is faster)",
                           {'read_only': True, 'integer_range': [
                               IntegerRange(from_value=1, to_value=4)]}),
    'track_full_search_s': (DEFAULT_FULL_SEARCH_S, 'While tracking, search the whole view at '
                            'least this often, s (0: every frame)', {
                                'floating_point_range': [
                                    FloatingPointRange(from_value=0.0, to_value=3600.0)]}),
}
USAGE = NodeUsage('finder', __doc__, {**MODEL_PARAMETERS, **PARAMETERS})
STATS_PERIOD_S = 10.0


class FinderNode(ModelNode):
    """Serve ``find_object``; with ``track`` on, find the object in every new frame."""

    def __init__(self, model=None, **kwargs) -> None:
        super().__init__('finder', model=model, **kwargs)
        declare_parameters(self, PARAMETERS,
                           {'confidence_threshold': float(self.model.threshold)})
        self._pixel = self.create_publisher(PointStamped, 'object_pixel', 10)
        self._overlay = self.create_overlay_publisher('finder/attention')
        self._track_state = self.create_publisher(String, 'finder/track_state', QoSProfile(
            depth=1, reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.TRANSIENT_LOCAL))
        self.create_service(Trigger, 'find_object', self._find_service,
                            callback_group=self.inference_group)
        self._tracker = Tracker(
            self.model, window_views=int(self.get_parameter('track_window_views').value))
        self._tracking = False
        # The last find_object's answer, (object, view, view pixel, frame time) or None if it
        # found nothing: a track of that object starts there.
        self._found_at: Optional[Tuple[str, View, Tuple[float, float], float]] = None
        self._state = ('off', '')
        self._track_state.publish(String(data='off'))
        # Woken by each new frame while tracking, in the model's group: frames keep arriving
        # (and the newest replaces the others) while the model works.
        self._frame_ready = self.create_guard_condition(self._track,
                                                        callback_group=self.inference_group)
        self.latest.listeners.append(self._on_frame)
        self._follow_track(bool(self.get_parameter('track').value))
        self.add_post_set_parameters_callback(self._on_parameters_set)

    def destroy_node(self) -> None:
        """Stop the tracker's whole-view worker with the node."""
        self._tracker.close()
        super().destroy_node()

    def _follow_track(self, track: bool) -> None:
        self._tracking = track
        self._tracker.reset()
        self._track_target: Optional[str] = None
        self._track_view = None
        self._last_count: Optional[int] = None
        self._stats = TrackStats(time.monotonic())
        if track:
            self._frame_ready.trigger()
        else:
            self._set_state('off', '', 'off')

    def _on_parameters_set(self, parameters: List[Parameter]) -> None:
        for parameter in parameters:
            if parameter.name == 'track':
                self._follow_track(bool(parameter.value))

    def _on_frame(self) -> None:
        if self._tracking:
            self._frame_ready.trigger()

    def _set_state(self, kind: str, object_id: str, text: str) -> None:
        """Publish and log ``text`` when the track's kind or object changes, not per frame."""
        if (kind, object_id) != self._state:
            self._state = (kind, object_id)
            self._track_state.publish(String(data=text))
            self.get_logger().info('track: %s' % text)

    def _target(self) -> TaughtObject:
        object_id = str(self.get_parameter('object').value).strip()
        if object_id:
            return self.library.load(object_id, self.model.weights_sha256,
                                     self.model.feature_dim)
        return self.library.load_most_recent(self.model.weights_sha256, self.model.feature_dim)

    @property
    def threshold(self) -> float:
        """The current ``confidence_threshold``."""
        return float(self.get_parameter('confidence_threshold').value)

    def _taught_light(self, target: TaughtObject) -> Optional[Light]:
        """Return the light to bring frames to: ``target``'s, where ``match_light`` is on."""
        return target.light if self.get_parameter('match_light').value else None

    def _find(self, target: TaughtObject,
              image: StampedImage) -> Tuple[FindResult, np.ndarray, bool, float]:
        view = self.view_of(image.rgb)
        seen = relit_view(view, image.rgb, self._taught_light(target))
        result = self.model.find(seen, target.feature)
        answer = answer_pixel(seen, result.pixel, self.model.scene.object_size_px[1],
                              self.get_parameter('centre_on_object').value)
        pixel = view.view_to_image([answer])[0]
        threshold = self.threshold
        found = result.confidence >= threshold
        self._found_at = (target.id, view, answer, frame_time_s(image)) if found else None
        if found:
            self._pixel.publish(self.pixel_message(image.header, pixel))
        self.publish_overlay(self._overlay, lambda: draw_find_overlay(seen, result, found),
                             image.header)
        return result, pixel, found, threshold

    def _find_service(self, request: Trigger.Request,
                      response: Trigger.Response) -> Trigger.Response:
        try:
            target = self._target()
            image = self.latest_image()
        except (LibraryError, ValueError, NoImage) as error:
            response.success, response.message = False, str(error)
            return response
        result, pixel, found, threshold = self._find(target, image)
        response.success = found
        if found:
            response.message = '%s: found at pixel (%.1f, %.1f), confidence %.2f' % (
                target.id, pixel[0], pixel[1], result.confidence)
        else:
            digits = distinguishing_digits(result.confidence, threshold)
            response.message = ('%s: not in the latest image (confidence %.*f is below the '
                                'threshold %.*f)' % (target.id, digits, result.confidence,
                                                     digits, threshold))
        if not str(self.get_parameter('object').value).strip():
            response.message += '; the most recently taught object, as object is empty'
        self.get_logger().info(response.message)
        return response

    def _track(self) -> None:
        if not self._tracking:
            return
        self.latest.take_pending()
        count = self.latest.frames_received
        if count == 0 or count == self._last_count:
            return
        if self._last_count is not None:
            self._stats.dropped += count - self._last_count - 1
        self._last_count = count
        start = time.perf_counter()
        try:
            target = self._target()
            image = self.latest_image(frames=1)  # the object may move
        except (LibraryError, ValueError, NoImage) as error:
            self._set_state('paused', '', 'paused: %s' % error)
            return
        view = self.view_of(image.rgb)
        if target.id != self._track_target or view != self._track_view:
            self._tracker.reset()
            self._track_target, self._track_view = target.id, view
            if self._found_at is not None and self._found_at[:2] == (target.id, view):
                self._tracker.start_from(*self._found_at[2:])
        self._tracker.full_search_s = float(self.get_parameter('track_full_search_s').value)
        self._tracker.window_px = int(self.get_parameter('track_window_px').value)
        self._tracker.centre = bool(self.get_parameter('centre_on_object').value)
        threshold = self.threshold
        step = self._tracker.step(image.rgb, target.feature, view, threshold,
                                  frame_time_s(image), self._taught_light(target))
        if step.found:
            self._pixel.publish(self.pixel_message(image.header, step.pixel))
        self.publish_overlay(self._overlay, lambda: draw_find_overlay(
            step.searched, step.result, step.found), image.header)
        if step.found:
            self._set_state('found', target.id, 'found %s at pixel (%.1f, %.1f), confidence '
                            '%.2f' % (target.id, step.pixel[0], step.pixel[1], step.confidence))
        else:
            self._set_state('lost', target.id, 'lost %s: not in the view (confidence %.2f, '
                            'threshold %.2f); searching the whole view in every frame'
                            % (target.id, step.confidence, threshold))
        self._stats.add(1000.0 * (time.perf_counter() - start), step.found)
        summary = self._stats.summary(target.id, time.monotonic())
        if summary:
            self.get_logger().info(summary)
            self._stats = TrackStats(time.monotonic())


class TrackStats:
    """Frames tracked since ``start_s``: times per frame, drops, frames the object was lost."""

    def __init__(self, start_s: float) -> None:
        self.start_s = start_s
        self.times_ms: List[float] = []
        self.dropped = 0
        self.lost = 0

    def add(self, ms: float, found: bool) -> None:
        """Count one processed frame."""
        self.times_ms.append(ms)
        self.lost += not found

    def summary(self, object_id: str, now_s: float) -> str:
        """Return the summary line once ``STATS_PERIOD_S`` has passed, else ''."""
        elapsed = now_s - self.start_s
        if elapsed < STATS_PERIOD_S or not self.times_ms:
            return ''
        return ('tracking %s: %d frames in %.1f s (%.1f Hz), %.1f ms median, %.1f ms p95 per '
                'frame, %d dropped, not found in %d' % (
                    object_id, len(self.times_ms), elapsed, len(self.times_ms) / elapsed,
                    float(np.median(self.times_ms)), float(np.percentile(self.times_ms, 95)),
                    self.dropped, self.lost))


def frame_time_s(image: StampedImage) -> float:
    """Return the frame's stamp in seconds, or now (monotonic) for an unstamped frame."""
    stamp = Time.from_msg(image.header.stamp).nanoseconds * 1e-9
    return stamp if stamp > 0 else time.monotonic()


def distinguishing_digits(value: float, other: float, fewest: int = 2, most: int = 6) -> int:
    """Return the fewest decimals (from ``fewest``) at which two different values print apart."""
    for digits in range(fewest, most):
        if '%.*f' % (digits, value) != '%.*f' % (digits, other):
            return digits
    return most


def main(args: Optional[List[str]] = None) -> int:
    """Run the finder node."""
    return run_node(FinderNode, args, USAGE, one_at_a_time=True)
