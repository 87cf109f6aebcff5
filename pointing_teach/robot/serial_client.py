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

"""The one owner of the Magician's serial port: one request, one matched reply, under a lock.

Every request waits for exactly one reply frame with its command id, within a timeout; a lost or
damaged reply is retried once, then reported as :class:`DobotNoReplyError`. A port that cannot
be opened or goes away mid-request becomes :class:`DobotConnectionError`, and the port is closed
so that the owner can reconnect.
"""

import termios
import threading
import time
from typing import Optional, Tuple

import serial

from pointing_teach.robot import protocol

BAUDRATE = 115200
REPLY_TIMEOUT = 1.0  # seconds; Dobot's own host allows 3 s, but the arm answers in milliseconds
# What a vanished port raises: pyserial wraps most, but a flush of a hung-up tty raises termios'.
PORT_ERRORS = (serial.SerialException, OSError, termios.error)


class DobotError(RuntimeError):
    """Any failure talking to the arm; the message says what happened and what to do."""


class DobotConnectionError(DobotError):
    """The port is missing, not accessible, or went away."""


class DobotTimeoutError(DobotError):
    """A wait ran past its deadline, or the arm did not answer."""


class DobotNoReplyError(DobotTimeoutError, DobotConnectionError):
    """The arm did not answer a request, retry included: unpowered, reset, or another owner."""


class SerialClient:
    """Request/reply transport over pyserial; thread-safe, one request at a time."""

    def __init__(self, port: str, baudrate: int = BAUDRATE, reply_timeout: float = REPLY_TIMEOUT,
                 retries: int = 1) -> None:
        self.port = port
        self.baudrate = baudrate
        self.reply_timeout = reply_timeout
        self.retries = retries
        self.retried = 0  # requests that needed a retry, for diagnostics
        self._serial: Optional[serial.Serial] = None
        self._parser = protocol.FrameParser()
        self._lock = threading.Lock()

    @property
    def is_open(self) -> bool:
        """Whether the port is open."""
        return self._serial is not None

    def open(self) -> None:
        """Open the port at 8N1 with DTR and RTS low; raise :class:`DobotConnectionError`."""
        with self._lock:
            if self._serial is not None:
                return
            port = serial.Serial()
            port.port = self.port
            port.baudrate = self.baudrate
            port.bytesize, port.parity, port.stopbits = serial.EIGHTBITS, 'N', serial.STOPBITS_ONE
            port.timeout = self.reply_timeout
            port.write_timeout = self.reply_timeout
            # Set before open so the lines never rise: asserting them may reset the controller.
            port.dtr = False
            port.rts = False
            try:
                port.open()
                port.reset_input_buffer()
            except PORT_ERRORS as error:
                raise DobotConnectionError(
                    'cannot open %s: %s; check the cable and the port parameter (often '
                    '/dev/ttyUSB0 or /dev/ttyACM0), that you are in the dialout group, and that '
                    'brltty does not hold the port' % (self.port, error)) from None
            self._parser.reset()
            self._serial = port

    def close(self) -> None:
        """Close the port (safe to call when closed)."""
        with self._lock:
            self._close_locked()

    def _close_locked(self) -> None:
        port, self._serial = self._serial, None
        if port is not None:
            try:
                port.close()
            except PORT_ERRORS:
                pass  # the device is already gone; nothing left to release

    def request(self, name: str, *values: object) -> Tuple:
        """Send command ``name`` with ``values`` and return the decoded reply parameters."""
        command = protocol.COMMANDS[name]
        data = command.request_frame(*values).encode()
        with self._lock:
            # A retried queued write whose first reply was lost runs twice on the arm. Every
            # queued command this driver sends is absolute (a PTP target, a cup state, home,
            # a wait), so the repeat changes nothing but time, and the index returned last
            # is the later copy's, so waiting for it waits for both.
            for attempt in range(1 + self.retries):
                frame = self._exchange(data, command)
                if frame is not None:
                    try:
                        return command.decode_reply(frame)
                    except protocol.ProtocolError as error:
                        problem = str(error)
                else:
                    problem = 'no valid reply within %.1f s' % self.reply_timeout
                if attempt == 0:
                    self.retried += 1
            raise DobotNoReplyError(
                '%s on %s: %s after %d tries; check that the arm is powered and that no other '
                'program uses the port' % (name, self.port, problem, 1 + self.retries))

    def _exchange(self, data: bytes, command: protocol.Command) -> Optional[protocol.Frame]:
        """Write one request and return its reply frame, or None after the reply timeout."""
        port = self._serial
        if port is None:
            raise DobotConnectionError('%s is not open; the driver reconnects when the arm is '
                                       'back' % self.port)
        try:
            # Bytes still waiting belong to an earlier, abandoned request: drop them.
            port.reset_input_buffer()
            self._parser.reset()
            port.write(data)
            deadline = time.monotonic() + self.reply_timeout
            while True:
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    return None
                port.timeout = remaining
                chunk = port.read(max(1, port.in_waiting))
                for frame in self._parser.feed(chunk):
                    if frame.id == command.id:
                        return frame
        except PORT_ERRORS as error:
            self._close_locked()
            raise DobotConnectionError('lost %s: %s; the driver reconnects when the arm is back'
                                       % (self.port, error)) from None
