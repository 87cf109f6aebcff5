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


"""The ``console`` node: the operator's web page, served from the graph (thin adapter).

The page and its server are ROS-free (``pointing_teach.console``); this node feeds them the
camera image and the overlays, the arm's and the calibration's state from /diagnostics and
``dobot/pose``, and answers their actions by calling the graph's own services, each bounded by
a timeout. The library is listed, renamed and forgotten through the localizer's library
services (the localizer is its one writer); the page is shown the last listing, refreshed after
every teach and change, when a page opens, and every ``library_period_s`` while one is open.
"""

import concurrent.futures
import functools
import math
import threading
import time
from typing import Callable, Dict, List, Optional

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PointStamped, PoseStamped
from rcl_interfaces.msg import IntegerRange
from rcl_interfaces.srv import SetParameters
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.parameter import Parameter
from rclpy.qos import qos_profile_sensor_data
from rclpy.subscription import Subscription
from sensor_msgs.msg import Image
from std_srvs.srv import Trigger

from pointing_teach.console.backend import Answer
from pointing_teach.console.frames import FrameHub
from pointing_teach.console.library_view import FORGET, LIST, RENAME, ServedLibrary
from pointing_teach.nodes.guard import GuardedNode
from pointing_teach.nodes.image_publisher import encode_jpeg
from pointing_teach.nodes.latest_image import to_rgb
from pointing_teach.nodes.parameters import declare_parameters, NodeUsage, ParameterTable
from pointing_teach.nodes.runtime import run_node, StartupError

# action -> (service, the node that serves it, which timeout parameter bounds the call)
SERVICES = {
    'teach': ('teach_object', 'localizer', 'service_timeout_s'),
    'find': ('find_object', 'finder', 'service_timeout_s'),
    'calibrate': ('calibrate', 'calibration', 'service_timeout_s'),
    'pick': ('pick', 'dobot', 'motion_timeout_s'),
    'home': ('home', 'dobot', 'motion_timeout_s'),
    'clear_alarms': ('dobot/clear_alarms', 'dobot', 'stop_timeout_s'),
    'stop': ('dobot/stop', 'dobot', 'stop_timeout_s'),
}
# Which node parameter an action's argument sets before the call.
ARGUMENT_PARAMETERS = {'teach': ('localizer', 'label'), 'find': ('finder', 'object')}
LIBRARY_OWNER = 'localizer'  # serves the library services; their parameters are its own
OVERLAYS = {'localizer/attention': 'teach', 'finder/attention': 'find'}
ARM_STATUS, CALIBRATION_STATUS = 'dobot: Magician', 'calibration'
DIAGNOSTICS_MAX_AGE_S = 3.0
MOVING_WITHIN_S = 0.5   # the tool moved within this long ago: the arm counts as moving
MOVED_MM = 0.5
READY_WAIT_S = 1.0      # how long a call waits for its service to appear


READ_ONLY = {'read_only': True}
PARAMETERS: ParameterTable = {
    'host': ('127.0.0.1', 'Address to serve on; any other than localhost needs the token',
             READ_ONLY),
    'port': (8080, 'TCP port of the page (0: any free port, logged at start)',
             {'integer_range': [IntegerRange(from_value=0, to_value=65535)], **READ_ONLY}),
    'token': ('', 'Secret every request must carry (?token=...); empty: none on localhost, a '
              'generated one printed at start on other addresses', READ_ONLY),
    'jpeg_quality': (80, 'JPEG quality of the frames sent to the page (1-100)',
                     {'integer_range': [IntegerRange(from_value=1, to_value=100)]}),
    'state_period_s': (0.5, 'How often open pages get the cell state, s', READ_ONLY),
    'library_period_s': (5.0, 'How often the library is listed anew while a page is open (it is '
                         'also listed after every teach, rename and forget), s', READ_ONLY),
    'service_timeout_s': (15.0, 'Longest wait for teach, find, calibrate and the library '
                          'services, s', {}),
    'motion_timeout_s': (60.0, 'Longest wait for pick and home, s', {}),
    'stop_timeout_s': (2.0, 'Longest wait for dobot/stop and clear_alarms, s', {}),
}
USAGE = NodeUsage('console', __doc__, PARAMETERS)


def frame_jpeg(msg: Image, quality: int) -> bytes:
    """Return ``msg`` (any 8-bit colour or mono encoding) as JPEG bytes."""
    return encode_jpeg(to_rgb(msg), 'rgb8', quality)


def stamp_seconds(msg: Image) -> float:
    """Return the header stamp of ``msg`` in seconds."""
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


class ConsoleNode(GuardedNode):
    """Serve the operator's console page for the cell this node sees."""

    def __init__(self, **kwargs) -> None:
        super().__init__('console', **kwargs)
        declare_parameters(self, PARAMETERS)

        self.hub = FrameHub()
        self.library = ServedLibrary(self._call_library)
        # Listings a node callback asks for run here, never in the callback itself.
        self._lister = concurrent.futures.ThreadPoolExecutor(1, 'console-library')
        self._listing_queued: Optional[concurrent.futures.Future] = None
        self._lock = threading.Lock()
        self._status: Dict[str, tuple] = {}  # diagnostic name -> (status, received monotonic)
        self._pose_mm: Optional[tuple] = None
        self._moved_at = -math.inf
        self._teaching = 0  # teaches this console has in flight: others are announced

        group = ReentrantCallbackGroup()
        self._action_clients = {
            name: self.create_client(Trigger, service, callback_group=group)
            for name, (service, _, _) in SERVICES.items()}
        self._parameter_setters = {
            owner: self.create_client(SetParameters, owner + '/set_parameters',
                                      callback_group=group)
            for owner, _ in ARGUMENT_PARAMETERS.values()}
        self._library_clients = {
            service: self.create_client(Trigger, service, callback_group=group)
            for service in (LIST, RENAME, FORGET)}
        # The camera and the pose only while a page is open: a cell nobody watches costs
        # the console next to nothing. The server says when pages come and go.
        self._watching: List[Subscription] = []
        self._pages_changed = self.create_guard_condition(self._follow_pages)
        for topic, stream in OVERLAYS.items():
            self.create_subscription(Image, topic, functools.partial(self._on_frame, stream), 1)
        self.create_subscription(DiagnosticArray, '/diagnostics', self._on_diagnostics, 10)
        self.create_subscription(PointStamped, 'taught_object', self._on_taught, 10)
        self.server = self._start_server()
        self.create_timer(float(self._value('library_period_s')), self._list_while_watched)

    def _value(self, name: str):
        return self.get_parameter(name).value

    def _start_server(self):
        try:
            from pointing_teach.console.server import ConsoleServer, required_token
        except ImportError as error:
            raise StartupError(
                'console: %s: install it (pip install "pointing_teach[console]", or apt '
                'install python3-aiohttp), or start the cell with --no-console' % error) from None
        host = str(self._value('host'))
        try:
            server = ConsoleServer(self, self.hub, host, int(self._value('port')),
                                   required_token(host, str(self._value('token'))),
                                   float(self._value('state_period_s')),
                                   log=self.get_logger().error,
                                   on_pages_changed=self._pages_changed.trigger)
            server.start()
        except (OSError, ValueError) as error:
            self.destroy_node()
            raise StartupError('console: cannot serve on %s:%s: %s; choose another with '
                               '-p console:port:=... or turn the console off'
                               % (host, self._value('port'), error)) from None
        self.get_logger().info('the operator console is at %s' % server.url)
        return server

    # -- what the graph tells -------------------------------------------------------------

    def _follow_pages(self) -> None:
        watched = self.server.page_count > 0
        if watched and not self._watching:
            self._watching = [
                self.create_subscription(Image, 'image_raw', functools.partial(
                    self._on_frame, 'camera'), qos_profile_sensor_data),
                self.create_subscription(PoseStamped, 'dobot/pose', self._on_pose, 10)]
            self._list_library_soon()
        elif not watched and self._watching:
            for subscription in self._watching:
                self.destroy_subscription(subscription)
            self._watching = []

    def _on_frame(self, stream: str, msg: Image) -> None:
        quality = int(self._value('jpeg_quality'))
        self.hub.put(stream, stamp_seconds(msg), functools.partial(frame_jpeg, msg, quality))

    def _on_diagnostics(self, msg: DiagnosticArray) -> None:
        now = time.monotonic()
        with self._lock:
            for status in msg.status:
                if status.name in (ARM_STATUS, CALIBRATION_STATUS):
                    self._status[status.name] = (status, now)

    def _on_pose(self, msg: PoseStamped) -> None:
        position = msg.pose.position
        pose = (position.x * 1000.0, position.y * 1000.0, position.z * 1000.0)
        with self._lock:
            if self._pose_mm is None or math.dist(pose, self._pose_mm) > MOVED_MM:
                self._moved_at = time.monotonic()
            self._pose_mm = pose

    def _on_taught(self, msg: PointStamped) -> None:
        with self._lock:
            if self._teaching:
                return  # act() lists the library itself when its teach is answered
        self._lister.submit(self._announce_taught, msg.point.x, msg.point.y)

    def _announce_taught(self, x: float, y: float) -> None:
        self.library.refresh()
        entries, _ = self.library.listing()
        text = ('%s taught, not from this page (hands-free teaching or another client), at '
                'pixel (%.0f, %.0f)' % (entries[-1]['id'] if entries else 'an object', x, y))
        self.get_logger().info(text)
        self.server.announce(text)

    def _list_while_watched(self) -> None:
        if self.server.page_count > 0:
            self._list_library_soon()

    def _list_library_soon(self) -> None:
        """List the library in the background, unless a listing is already waiting to run."""
        queued = self._listing_queued
        if queued is None or queued.running() or queued.done():
            self._listing_queued = self._lister.submit(self.library.refresh)

    # -- what the page asks ----------------------------------------------------------------

    def _fresh_status(self, name: str):
        with self._lock:
            status, received = self._status.get(name, (None, 0.0))
        if status is None or time.monotonic() - received > DIAGNOSTICS_MAX_AGE_S:
            return None
        return status

    def state(self) -> dict:
        """Return what the page shows: the arm, the calibration, the last library listing."""
        entries, problems = self.library.listing()
        return {'arm': self._arm_state(), 'calibration': self._calibration_state(),
                'library': entries, 'library_problems': problems}

    def _arm_state(self) -> dict:
        status = self._fresh_status(ARM_STATUS)
        with self._lock:
            pose, moved_at = self._pose_mm, self._moved_at
        if status is None:
            return {'connected': False, 'motion': 'unknown', 'alarms': 'unknown', 'pose_mm': None,
                    'message': 'no /diagnostics from the dobot node: is it running?'}
        values = {item.key: item.value for item in status.values}
        connected = values.get('connected') == 'True'
        activity = values.get('activity', 'unknown')
        moving = time.monotonic() - moved_at < MOVING_WITHIN_S
        return {'connected': connected, 'pose_mm': list(pose) if connected and pose else None,
                'motion': ('moving' if moving else activity) if connected else 'not connected',
                'alarms': values.get('alarms', 'unknown'),
                'message': ('connected' if connected else status.message)}

    def _calibration_state(self) -> dict:
        status = self._fresh_status(CALIBRATION_STATUS)
        if status is None:
            return {'calibrated': False,
                    'message': 'no /diagnostics from the calibration node: is it running?'}
        return {'calibrated': status.level == status.OK, 'message': status.message}

    def act(self, action: str, argument: str) -> Answer:
        """Run ``action`` through the graph's services; answer in one line."""
        if action not in SERVICES:
            return Answer(False, 'no action %r' % action)
        self._count_teach(action, 1)
        try:
            if action in ARGUMENT_PARAMETERS:
                owner, name = ARGUMENT_PARAMETERS[action]
                answer = self._set_parameters(owner, {name: argument.strip()})
                if not answer.success:
                    return answer
            answer = self._call(action)
            if action == 'teach' and argument.strip():
                # An auto-named teach must never reuse this label (and replace the object).
                self._set_parameters(owner, {name: ''})
            if action == 'teach' and answer.success:
                self.library.refresh()  # the page shows the new crop with the answer
        finally:
            self._count_teach(action, -1)
        self.get_logger().info('%s: %s' % (action, answer.message))
        return answer

    def _count_teach(self, action: str, change: int) -> None:
        if action == 'teach':
            with self._lock:
                self._teaching += change

    def _call(self, action: str) -> Answer:
        _, owner, timeout_name = SERVICES[action]
        return self._trigger(self._action_clients[action], owner,
                             float(self._value(timeout_name)))

    def _call_library(self, service: str, parameters: Dict[str, str]) -> Answer:
        """Set the localizer's ``parameters``, then call its library ``service``."""
        if parameters:
            answer = self._set_parameters(LIBRARY_OWNER, parameters)
            if not answer.success:
                return answer
        return self._trigger(self._library_clients[service], LIBRARY_OWNER,
                             float(self._value('service_timeout_s')))

    def _trigger(self, client, owner: str, timeout_s: float) -> Answer:
        return self._request(client, Trigger.Request(), owner, timeout_s,
                             lambda result: (result.success, result.message))

    def _set_parameters(self, owner: str, values: Dict[str, str]) -> Answer:
        """Set string parameters of ``owner`` in one request; fail on the first refusal."""
        request = SetParameters.Request(parameters=[
            Parameter(name, value=value).to_parameter_msg() for name, value in values.items()])

        def outcome(result):
            if len(result.results) != len(values):
                return False, 'could not set the parameters of %s: no result' % owner
            for (name, value), each in zip(values.items(), result.results):
                if not each.successful:
                    return False, 'could not set %s.%s to %r: %s' % (owner, name, value,
                                                                     each.reason)
            return True, ', '.join('%s.%s = %r' % (owner, name, value)
                                   for name, value in values.items())
        return self._request(self._parameter_setters[owner], request, owner,
                             float(self._value('service_timeout_s')), outcome)

    def _request(self, client, request, owner: str, timeout_s: float,
                 outcome: Callable[[object], tuple]) -> Answer:
        """Call ``client`` and wait at most ``timeout_s``; ``outcome(result)`` is the answer."""
        name = self.resolve_service_name(client.srv_name)
        if not client.wait_for_service(timeout_sec=min(READY_WAIT_S, timeout_s)):
            return Answer(False, '%s is not available: is the %s node running?' % (name, owner))
        done = threading.Event()
        future = client.call_async(request)
        future.add_done_callback(lambda _: done.set())
        if not done.wait(timeout_s):
            client.remove_pending_request(future)
            return Answer(False, 'no answer from %s within %.1f s; it may still be working (press '
                          'STOP if the arm moves)' % (name, timeout_s))
        result = future.result()
        if result is None:
            return Answer(False, '%s failed: %s' % (name, future.exception()))
        return Answer(*outcome(result))

    def destroy_node(self) -> None:
        """Stop the web server and the background listing with the node."""
        server = getattr(self, 'server', None)
        if server is not None:
            server.stop()
        lister = getattr(self, '_lister', None)
        if lister is not None:
            lister.shutdown(wait=False, cancel_futures=True)
        super().destroy_node()


def main(args: Optional[List[str]] = None) -> int:
    """Run the console node."""
    return run_node(ConsoleNode, args, USAGE)
