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

"""A virtual Dobot Magician on a pseudo-terminal, speaking the serial protocol byte for byte.

Every command of :data:`protocol.COMMANDS` is answered. Queued commands run in order, one at a
time, taking the time their distance and the set speeds give (times ``time_scale``: 1.0 is real
time, 0.01 a hundred times faster). The reset alarm is set at power-up and, as on the arm, the
queue does not run while any alarm is active; a target the arm cannot reach raises the planning
alarm of the firmware and is dropped. The world around the arm (the simulated cell) reads
:attr:`MagicianEmulator.pose` and :attr:`MagicianEmulator.suction_on` and hears suction changes
through :attr:`MagicianEmulator.on_suction_change`.

Assumptions where the reference is silent: queue indices keep counting through a queue clear; a
queued command that does not fit the queue is acknowledged and dropped; the tool's y and z bias
are stored but only the radial x bias moves the tool tip.
"""

import argparse
from collections import deque
from dataclasses import dataclass, field, replace
import logging
import math
import os
import select
import signal
import sys
import threading
import time
import tty
from typing import Callable, Deque, List, Optional, Sequence, Tuple

from pointing_teach.robot import kinematics, protocol

_LOG = logging.getLogger(__name__)
SuctionListener = Callable[[bool, Tuple[float, float, float, float]], None]

HOMING_SECONDS = 20.0  # the real arm needs up to about 30 s to find its switches and settle
QUEUE_CAPACITY = 32
POWER_UP_JOINTS = (0.0, 20.0, 30.0, 0.0)
FIRMWARE_VERSION = (3, 7, 0)
MOTIONS = ('SetPTPCmd', 'SetHOMECmd', 'SetWAITCmd')
# Unbounded in space: the firmware knows its joints, not the table.
_ARM_ENVELOPE = dict(z_min=-math.inf, z_max=math.inf)


@dataclass
class _Motion:
    """What the arm is executing: legs with their durations, or just a wait."""

    index: int
    start_time: float
    segments: List[kinematics.Segment] = field(default_factory=list)
    durations: List[float] = field(default_factory=list)
    wait: float = 0.0
    homing: bool = False

    @property
    def end_time(self) -> float:
        return self.start_time + sum(self.durations) + self.wait


class MagicianEmulator:
    """An emulated Magician serving the protocol on a pty; see the module docstring."""

    def __init__(self, time_scale: float = 1.0, name: str = 'Dobot Magician (emulated)',
                 serial_number: str = 'EMU-0001', link: Optional[str] = None,
                 queue_capacity: int = QUEUE_CAPACITY, homing_seconds: float = HOMING_SECONDS,
                 joints: Sequence[float] = POWER_UP_JOINTS) -> None:
        if time_scale <= 0.0:
            raise ValueError('time_scale must be > 0 (1.0 is real time), got %r' % (time_scale,))
        self.time_scale = time_scale
        self.link = link
        self.queue_capacity = queue_capacity
        self.homing_seconds = homing_seconds
        self.on_suction_change: Optional[SuctionListener] = None
        self.suction_listeners: List[SuctionListener] = []
        self.received: Deque[str] = deque(maxlen=100000)  # names of requests, for tests
        self._lock = threading.RLock()
        self._name = name
        self._serial_number = serial_number
        self._joints = tuple(float(angle) for angle in joints)
        self._tool = (kinematics.SUCTION_CUP_OFFSET, 0.0, 0.0)
        self._home = (200.0, 0.0, 50.0, 0.0)
        self._suction = self._gripper = (0, 0)
        self._events: List[Tuple[bool, kinematics.Pose]] = []  # suction changes to announce
        self._joint_params = (200.0,) * 4 + (200.0,) * 4
        self._coordinate_params = (200.0, 200.0, 200.0, 200.0)
        self._jump_params = (20.0, 150.0)
        self._common_params = (100.0, 100.0)
        self._power_up()
        self._faults: Deque[Tuple[str, bytes]] = deque()
        self._parser = protocol.FrameParser()
        self._master: Optional[int] = None
        self._slave: Optional[int] = None
        self._port = ''
        self._thread: Optional[threading.Thread] = None
        self._stopping = threading.Event()
        self._hangup = threading.Event()
        self._hung_up = threading.Event()

    def _power_up(self) -> None:
        if self._suction[0] and self._suction[1]:
            # The pump stops with the power: whatever the cup held falls.
            self._events.append((False, kinematics.forward(self._joints, self._tool[0])))
        self._suction = self._gripper = (0, 0)
        self._alarms = {protocol.ALARM_RESET}
        self._queue: Deque[Tuple[int, str, Tuple]] = deque()
        self._next_index = 0
        self._current_index = 0
        self._running = True
        self._motion: Optional[_Motion] = None
        self.homed = False

    # -- lifecycle -------------------------------------------------------------------------

    def start(self) -> str:
        """Open the pty, start serving and return the port path (the link if one was given)."""
        self._open_pty()
        self._stopping.clear()
        self._thread = threading.Thread(target=self._serve, name='magician-emulator',
                                        daemon=True)
        self._thread.start()
        return self.port

    def stop(self) -> None:
        """Stop serving and close the pty."""
        self._stopping.set()
        if self._thread is not None:
            self._thread.join(timeout=5.0)
            self._thread = None
        self._close_pty()

    def __enter__(self) -> 'MagicianEmulator':
        self.start()
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.stop()

    @property
    def port(self) -> str:
        """The path a client opens: the link if one was given, else the pty slave."""
        return self.link or self._port

    def _open_pty(self) -> None:
        master, slave = os.openpty()
        # Raw: no echo, no line editing, no CR/LF translation, so bytes pass unchanged.
        tty.setraw(slave)
        with self._lock:
            self._master, self._slave = master, slave
            self._port = os.ttyname(slave)
            self._parser.reset()
        if self.link:
            temporary = self.link + '.new'
            if os.path.lexists(temporary):
                os.unlink(temporary)
            os.symlink(self._port, temporary)
            os.replace(temporary, self.link)

    def _close_pty(self) -> None:
        with self._lock:
            master, slave = self._master, self._slave
            self._master = self._slave = None
        if self.link and os.path.lexists(self.link):
            os.unlink(self.link)
        for fd in (master, slave):
            if fd is not None:
                os.close(fd)

    # -- fault injection -------------------------------------------------------------------

    def drop_replies(self, count: int = 1) -> None:
        """Swallow the next ``count`` replies (the request is still executed)."""
        self._add_faults('drop', count)

    def corrupt_replies(self, count: int = 1) -> None:
        """Send the next ``count`` replies with a wrong checksum."""
        self._add_faults('corrupt', count)

    def insert_garbage(self, data: bytes = b'\x00\xaa\x13\xaa\xaa\x07\xff\x55') -> None:
        """Send ``data`` just before the next reply."""
        with self._lock:
            self._faults.append(('garbage', bytes(data)))

    def _add_faults(self, kind: str, count: int) -> None:
        with self._lock:
            self._faults.extend([(kind, b'')] * count)

    def hang_up(self, timeout: float = 2.0) -> None:
        """Pull the cable: close the pty (and remove the link); clients see the port vanish."""
        self._hung_up.clear()
        self._hangup.set()
        if not self._hung_up.wait(timeout):
            raise RuntimeError('emulator thread did not hang up within %.1f s' % timeout)

    def plug_in(self, power_cycle: bool = False) -> str:
        """Plug the cable back in (a new pty; the link points to it); return the port path.

        With ``power_cycle`` the arm also restarts: reset alarm set, queue empty, not homed,
        suction off (announced to the listeners like any other change).
        """
        with self._lock:
            if power_cycle:
                self._power_up()
        self._open_pty()
        return self.port

    def raise_alarm(self, code: int) -> None:
        """Set alarm ``code`` as the firmware would (the queue stalls until it is cleared)."""
        with self._lock:
            self._alarms.add(code)

    # -- state for the world and for tests -------------------------------------------------

    @property
    def joints(self) -> Tuple[float, float, float, float]:
        """Joint angles j1..j4 in degrees, now."""
        with self._lock:
            return self._joints_now(self._clock())

    @property
    def pose(self) -> Tuple[float, float, float, float]:
        """Tool tip (x, y, z, r) in mm and degrees, now, including the tool offset."""
        return kinematics.forward(self.joints, self._tool[0])

    @property
    def suction_on(self) -> bool:
        """Whether the suction cup is sucking."""
        with self._lock:
            return bool(self._suction[0] and self._suction[1])

    @property
    def gripper_closed(self) -> bool:
        """Whether the gripper is closed."""
        with self._lock:
            return bool(self._gripper[0] and self._gripper[1])

    @property
    def alarms(self) -> List[int]:
        """Active alarm codes."""
        with self._lock:
            return sorted(self._alarms)

    @property
    def tool_offset(self) -> Tuple[float, float, float]:
        """End-effector bias (x, y, z) in mm as last set."""
        with self._lock:
            return self._tool

    @property
    def queue_length(self) -> int:
        """Queued commands not yet started."""
        with self._lock:
            return len(self._queue)

    @property
    def busy(self) -> bool:
        """Whether a queued command is executing or waiting to."""
        with self._lock:
            return self._motion is not None or bool(self._queue)

    # -- serving ---------------------------------------------------------------------------

    def _clock(self) -> float:
        return time.monotonic()

    def _serve(self) -> None:
        while not self._stopping.is_set():
            if self._hangup.is_set():
                self._close_pty()
                self._hangup.clear()
                self._hung_up.set()
            master = self._master
            busy = self._motion is not None or bool(self._queue)
            wait = 0.002 if busy else 0.02
            data = b''
            if master is None:
                time.sleep(wait)
            else:
                try:
                    ready, _, _ = select.select([master], [], [], wait)
                    if ready:
                        data = os.read(master, 4096)
                except OSError:
                    # EIO while no client holds the slave open; the data is simply not there.
                    time.sleep(wait)
            for frame in self._parser.feed(data):
                self._reply(master, self._handle(frame))
            self._advance()

    def _reply(self, master: Optional[int], reply: Optional[protocol.Frame]) -> None:
        if reply is None or master is None:
            return
        data = reply.encode()
        with self._lock:
            kind, extra = self._faults.popleft() if self._faults else ('', b'')
        if kind == 'drop':
            return
        if kind == 'corrupt':
            data = data[:-1] + bytes(((data[-1] + 1) & 0xFF,))
        try:
            os.write(master, extra + data)
        except OSError:
            pass  # the client went away mid-reply, as a real cable can

    def _handle(self, frame: protocol.Frame) -> protocol.Frame:
        command = protocol.COMMANDS_BY_KEY.get((frame.id, frame.write))
        try:
            if command is None:
                raise protocol.ProtocolError('unknown command')
            values = command.decode_request(frame)
        except protocol.ProtocolError:
            self.received.append('unknown %d' % frame.id)
            with self._lock:
                self._alarms.add(protocol.ALARM_UNDEFINED_INSTRUCTION)
            return protocol.Frame(frame.id, frame.ctrl)
        self.received.append(command.name)
        with self._lock:
            if command.queued and (frame.queued or command.name in MOTIONS):
                # The firmware runs motions only from the queue, whatever the queue bit says.
                return command.reply_frame(self._enqueue(command.name, values))
            if command.queued:
                # A setting sent without the queue bit applies at once and, as an immediate
                # write, is answered without parameters.
                self._execute(0, command.name, values, self._clock())
                return protocol.Frame(frame.id, frame.ctrl)
            return command.reply_frame(*self._immediate(command.name, values))

    def _enqueue(self, name: str, values: Tuple) -> int:
        self._next_index += 1
        if len(self._queue) < self.queue_capacity:
            self._queue.append((self._next_index, name, values))
        return self._next_index

    def _immediate(self, name: str, values: Tuple) -> Tuple:
        now = self._clock()
        if name == 'GetPose':
            joints = self._joints_now(now)
            return kinematics.forward(joints, self._tool[0]) + joints
        if name == 'ClearAllAlarmsState':
            self._alarms.clear()
        elif name == 'SetQueuedCmdStartExec':
            self._running = True
        elif name == 'SetQueuedCmdStopExec':
            self._running = False
        elif name == 'SetQueuedCmdForceStopExec':
            self._running = False
            if self._motion is not None:
                self._joints = self._joints_now(now)
                self._motion = None
        elif name == 'SetQueuedCmdClear':
            self._queue.clear()
        elif name == 'SetDeviceName':
            self._name = values[0]
        elif name == 'ResetPose' and values[0]:
            self._joints = (self._joints[0], values[1], values[2], self._joints[3])
        getters = {
            'GetDeviceSN': lambda: (self._serial_number,),
            'GetDeviceName': lambda: (self._name,),
            'GetDeviceVersion': lambda: FIRMWARE_VERSION,
            'GetAlarmsState': lambda: (protocol.encode_alarms(sorted(self._alarms)),),
            'GetHOMEParams': lambda: self._home,
            'GetEndEffectorParams': lambda: self._tool,
            'GetEndEffectorSuctionCup': lambda: self._suction,
            'GetEndEffectorGripper': lambda: self._gripper,
            'GetPTPJointParams': lambda: self._joint_params,
            'GetPTPCoordinateParams': lambda: self._coordinate_params,
            'GetPTPJumpParams': lambda: self._jump_params,
            'GetPTPCommonParams': lambda: self._common_params,
            'GetQueuedCmdCurrentIndex': lambda: (self._current_index,),
            'GetQueuedCmdLeftSpace': lambda: (max(0, self.queue_capacity - len(self._queue)),),
        }
        return getters[name]() if name in getters else ()

    def _advance(self) -> None:
        """Finish the running command when its time is up and start the next ones."""
        with self._lock:
            events, self._events = self._events, []
            now = self._clock()
            motion = self._motion
            if motion is not None and now >= motion.end_time:
                if motion.segments:
                    self._joints = motion.segments[-1].end
                self.homed = self.homed or motion.homing
                self._current_index = max(self._current_index, motion.index)
                self._motion = None
            while self._motion is None and self._running and not self._alarms and self._queue:
                index, name, values = self._queue.popleft()
                events.extend(self._execute(index, name, values, now))
        for on, pose in events:
            for listener in [self.on_suction_change] + list(self.suction_listeners):
                if listener is None:
                    continue
                try:
                    listener(on, pose)
                except Exception:  # a broken listener of the world must not stop the arm
                    _LOG.exception('suction listener %r failed', listener)

    def _execute(self, index: int, name: str, values: Tuple, now: float) -> List:
        """Run one queued command; return suction events for the listeners."""
        events = []
        if name == 'SetPTPCmd':
            self._start_ptp(index, values, now)
            return events
        if name == 'SetHOMECmd':
            self._start_homing(index, now)
            return events
        if name == 'SetWAITCmd':
            self._motion = _Motion(index, now, wait=values[0] / 1000.0 * self.time_scale)
            return events
        if name == 'SetHOMEParams':
            self._home = values
        elif name == 'SetEndEffectorParams':
            self._tool = values
        elif name == 'SetEndEffectorSuctionCup':
            was = self.suction_on
            self._suction = values
            if self.suction_on != was:
                events.append((self.suction_on, kinematics.forward(self._joints, self._tool[0])))
        elif name == 'SetEndEffectorGripper':
            self._gripper = values
        elif name == 'SetPTPJointParams':
            self._joint_params = values
        elif name == 'SetPTPCoordinateParams':
            self._coordinate_params = values
        elif name == 'SetPTPJumpParams':
            self._jump_params = values
        elif name == 'SetPTPCommonParams':
            self._common_params = values
        self._current_index = max(self._current_index, index)
        return events

    def _start_ptp(self, index: int, values: Tuple, now: float) -> None:
        mode, target = values[0], values[1:]
        tool = self._tool[0]
        envelope = kinematics.Workspace(tool_offset=tool, **_ARM_ENVELOPE)
        try:
            segments = kinematics.plan_ptp(mode, self._joints, target, tool, *self._jump_params)
            envelope.check_path(segments)
        except kinematics.WorkspaceError as error:
            # As the firmware: a planning alarm, the command dropped, the queue stalled.
            self._alarms.add(error.alarm)
            return
        self._motion = _Motion(index, now, segments, [self._duration(s) for s in segments])

    def _start_homing(self, index: int, now: float) -> None:
        try:
            home = kinematics.inverse(self._home, self._tool[0])
        except kinematics.WorkspaceError as error:
            self._alarms.add(error.alarm)
            return
        segment = kinematics.Segment(False, self._joints, home,
                                     kinematics.forward(self._joints, self._tool[0]),
                                     kinematics.forward(home, self._tool[0]))
        self._motion = _Motion(index, now, [segment], [self.homing_seconds * self.time_scale],
                               homing=True)

    def _duration(self, segment: kinematics.Segment) -> float:
        """Real seconds a leg takes at the set speeds."""
        return self.time_scale * kinematics.segment_time(
            segment, self._joint_params, self._coordinate_params, self._common_params)

    def _joints_now(self, now: float) -> Tuple[float, float, float, float]:
        motion = self._motion
        if motion is None or not motion.segments:
            return self._joints
        elapsed = now - motion.start_time
        for segment, duration in zip(motion.segments, motion.durations):
            if elapsed < duration:
                try:
                    return segment.at(elapsed / duration, self._tool[0])
                except kinematics.WorkspaceError:
                    # Between two checked samples of a line that grazes a limit: the arm
                    # is there in joint space, close enough for a pose read.
                    return replace(segment, linear=False).at(elapsed / duration,
                                                             self._tool[0])
            elapsed -= duration
        return motion.segments[-1].end


def main(argv: Optional[List[str]] = None) -> int:
    """Run an emulator until Ctrl-C or SIGTERM, printing its port path on one line."""
    parser = argparse.ArgumentParser(prog='dobot_emulator', description=__doc__.splitlines()[0])
    parser.add_argument('--time-scale', type=float, default=1.0,
                        help='multiply motion times by this (1.0 real time, 0.1 ten times faster)')
    parser.add_argument('--link', default=None,
                        help='also make this path a symlink to the pty (a stable port name)')
    parser.add_argument('--homing-seconds', type=float, default=HOMING_SECONDS,
                        help='simulated homing duration before time scaling')
    args = parser.parse_args(argv)
    if args.time_scale <= 0.0:
        parser.error('--time-scale must be > 0 (1.0 is real time)')
    emulator = MagicianEmulator(time_scale=args.time_scale, link=args.link,
                                homing_seconds=args.homing_seconds)
    done = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: done.set())
    try:
        port = emulator.start()
    except OSError as error:
        print('error: cannot create the emulated port: %s' % error, file=sys.stderr)
        return 1
    print(port, flush=True)
    try:
        while not done.wait(0.5):
            pass
    except KeyboardInterrupt:
        pass
    finally:
        emulator.stop()
    return 0


if __name__ == '__main__':
    sys.exit(main())
