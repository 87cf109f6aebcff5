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

"""The Dobot Magician serial protocol: frames, an incremental parser and the command table.

A frame is ``AA AA | len | id | ctrl | params | checksum`` with ``len = 2 + len(params)``, ``ctrl``
bit 0 = write, bit 1 = queued, and a checksum that makes ``id + ctrl + params + checksum`` zero
modulo 256. Commands are data (:data:`COMMANDS`): their id, direction, queueing and the struct
layouts of request and reply, so encoding and decoding is one generic path for all of them.
"""

from dataclasses import dataclass
import struct
from typing import Dict, List, Sequence, Tuple

HEADER = b'\xaa\xaa'
# Dobot's own reader rejects a length byte of 0xAA or more; it also keeps a header byte from
# being read as a length when garbage ends in 0xAA.
MAX_LENGTH = 0xA9
CTRL_WRITE = 0x01
CTRL_QUEUED = 0x02

# A request or reply layout is a struct format (little-endian is implied) or TEXT, an ASCII
# string terminated by NUL.
TEXT = 'text'


class ProtocolError(ValueError):
    """Bytes or values that do not fit the Magician protocol."""


@dataclass(frozen=True)
class Frame:
    """One decoded frame: command id, control byte and raw parameter bytes."""

    id: int
    ctrl: int
    params: bytes = b''

    @property
    def write(self) -> bool:
        """Whether the frame sets something on the arm rather than reading it."""
        return bool(self.ctrl & CTRL_WRITE)

    @property
    def queued(self) -> bool:
        """Whether the frame asks for the command to go through the arm's queue."""
        return bool(self.ctrl & CTRL_QUEUED)

    def encode(self) -> bytes:
        """Return the frame as bytes on the wire."""
        return encode_frame(self.id, self.ctrl, self.params)


@dataclass(frozen=True)
class Command:
    """One entry of the command table."""

    name: str
    id: int
    write: bool
    queued: bool
    request: str = ''
    reply: str = ''

    @property
    def ctrl(self) -> int:
        """The control byte of a request for this command."""
        return (CTRL_WRITE if self.write else 0) | (CTRL_QUEUED if self.queued else 0)

    @property
    def reply_layout(self) -> str:
        """The reply layout: a queued write answers its queue index, an immediate write nothing."""
        if self.queued:
            return 'Q'
        return self.reply

    def request_frame(self, *values: object) -> Frame:
        """Build the request frame for ``values`` (checked against the request layout)."""
        return Frame(self.id, self.ctrl, pack(self.request, values, self.name))

    def reply_frame(self, *values: object) -> Frame:
        """Build the reply frame a Magician sends for this command (used by the emulator)."""
        return Frame(self.id, self.ctrl, pack(self.reply_layout, values, self.name))

    def decode_request(self, frame: Frame) -> Tuple:
        """Decode the parameters of a request frame."""
        return unpack(self.request, frame.params, self.name)

    def decode_reply(self, frame: Frame) -> Tuple:
        """Decode the parameters of a reply frame."""
        return unpack(self.reply_layout, frame.params, self.name)


def _commands() -> Tuple[Command, ...]:
    # Queued writes answer a uint64 index (reply_layout), so their reply field stays empty.
    # Rows marked DLL are the read counterparts that Dobot's DobotDll sends for the same id.
    rows = [
        ('GetDeviceSN', 0, False, False, '', TEXT),
        ('GetDeviceName', 1, False, False, '', TEXT),
        ('SetDeviceName', 1, True, False, TEXT, ''),
        ('GetDeviceVersion', 2, False, False, '', 'BBB'),
        ('GetPose', 10, False, False, '', '8f'),
        ('ResetPose', 11, True, False, 'Bff', ''),
        ('GetAlarmsState', 20, False, False, '', '16s'),
        ('ClearAllAlarmsState', 20, True, False, '', ''),
        ('GetHOMEParams', 30, False, False, '', '4f'),  # DLL
        ('SetHOMEParams', 30, True, True, '4f', ''),
        ('SetHOMECmd', 31, True, True, 'I', ''),
        ('GetEndEffectorParams', 60, False, False, '', '3f'),  # DLL
        ('SetEndEffectorParams', 60, True, True, '3f', ''),
        ('GetEndEffectorSuctionCup', 62, False, False, '', 'BB'),  # DLL
        ('SetEndEffectorSuctionCup', 62, True, True, 'BB', ''),
        ('GetEndEffectorGripper', 63, False, False, '', 'BB'),  # DLL
        ('SetEndEffectorGripper', 63, True, True, 'BB', ''),
        ('GetPTPJointParams', 80, False, False, '', '8f'),  # DLL
        ('SetPTPJointParams', 80, True, True, '8f', ''),
        ('GetPTPCoordinateParams', 81, False, False, '', '4f'),  # DLL
        ('SetPTPCoordinateParams', 81, True, True, '4f', ''),
        ('GetPTPJumpParams', 82, False, False, '', '2f'),  # DLL
        ('SetPTPJumpParams', 82, True, True, '2f', ''),
        ('GetPTPCommonParams', 83, False, False, '', '2f'),  # DLL
        ('SetPTPCommonParams', 83, True, True, '2f', ''),
        ('SetPTPCmd', 84, True, True, 'B4f', ''),
        ('SetWAITCmd', 110, True, True, 'I', ''),
        ('SetQueuedCmdStartExec', 240, True, False, '', ''),
        ('SetQueuedCmdStopExec', 241, True, False, '', ''),
        ('SetQueuedCmdForceStopExec', 242, True, False, '', ''),
        ('SetQueuedCmdClear', 245, True, False, '', ''),
        ('GetQueuedCmdCurrentIndex', 246, False, False, '', 'Q'),
        ('GetQueuedCmdLeftSpace', 247, False, False, '', 'I'),
    ]
    return tuple(Command(*row) for row in rows)


COMMAND_LIST = _commands()
# By name, for the client; by (id, write), for the emulator that receives frames.
COMMANDS: Dict[str, Command] = {command.name: command for command in COMMAND_LIST}
COMMANDS_BY_KEY: Dict[Tuple[int, bool], Command] = {
    (command.id, command.write): command for command in COMMAND_LIST}

# ptpMode of SetPTPCmd.
PTP_JUMP_XYZ = 0
PTP_MOVJ_XYZ = 1
PTP_MOVL_XYZ = 2
PTP_JUMP_ANGLE = 3
PTP_MOVJ_ANGLE = 4
PTP_MOVL_ANGLE = 5
PTP_MOVJ_ANGLE_INC = 6
PTP_MOVL_XYZ_INC = 7
PTP_MOVJ_XYZ_INC = 8
PTP_JUMP_MOVL_XYZ = 9


def checksum(body: bytes) -> int:
    """Return the checksum byte of ``id + ctrl + params`` (two's complement of their sum)."""
    return -sum(body) & 0xFF


def encode_frame(command_id: int, ctrl: int, params: bytes = b'') -> bytes:
    """Encode one frame; raise :class:`ProtocolError` if it cannot be sent."""
    if not 0 <= command_id <= 0xFF or not 0 <= ctrl <= 0xFF:
        raise ProtocolError('command id and ctrl must be bytes, got %r, %r' % (command_id, ctrl))
    length = 2 + len(params)
    if length > MAX_LENGTH:
        raise ProtocolError('%d parameter bytes do not fit in a frame (at most %d)'
                            % (len(params), MAX_LENGTH - 2))
    body = bytes((command_id, ctrl)) + bytes(params)
    return HEADER + bytes((length,)) + body + bytes((checksum(body),))


def pack(layout: str, values: Sequence[object], name: str = 'command') -> bytes:
    """Pack ``values`` by ``layout`` (struct format or :data:`TEXT`)."""
    if layout == TEXT:
        if len(values) != 1 or not isinstance(values[0], str):
            raise ProtocolError('%s takes one string, got %r' % (name, tuple(values)))
        return values[0].encode('ascii', 'replace') + b'\x00'
    try:
        return struct.pack('<' + layout, *values)
    except struct.error as error:
        raise ProtocolError('%s takes %r, got %r: %s' % (name, layout, tuple(values), error))


def unpack(layout: str, params: bytes, name: str = 'command') -> Tuple:
    """Unpack ``params`` by ``layout``; raise :class:`ProtocolError` on a size mismatch."""
    if layout == TEXT:
        return (bytes(params).split(b'\x00', 1)[0].decode('ascii', 'replace'),)
    try:
        return struct.unpack('<' + layout, params)
    except struct.error:
        raise ProtocolError('%s: expected %d parameter bytes, got %d'
                            % (name, struct.calcsize('<' + layout), len(params)))


class FrameParser:
    """Turn a byte stream into frames, dropping garbage and resynchronising on ``AA AA``.

    Bytes may arrive in any split; incomplete frames wait for more. A bad length or checksum
    drops one byte and the search for the next header starts over, so a frame hidden behind
    a false header is still found.
    """

    def __init__(self) -> None:
        self._buffer = bytearray()
        self.dropped = 0  # bytes thrown away as garbage, for diagnostics and tests

    def reset(self) -> None:
        """Forget any partial frame (after the port was flushed or reopened)."""
        self._buffer.clear()

    def feed(self, data: bytes) -> List[Frame]:
        """Add ``data`` and return the complete, valid frames it finishes, in order."""
        buffer = self._buffer
        buffer += data
        frames = []
        while True:
            start = buffer.find(HEADER)
            if start < 0:
                # A lone trailing 0xAA may be the first half of the next header.
                keep = 1 if buffer.endswith(HEADER[:1]) else 0
                self._drop(len(buffer) - keep)
                return frames
            self._drop(start)
            if len(buffer) < 3:
                return frames
            length = buffer[2]
            if not 2 <= length <= MAX_LENGTH:
                self._drop(1)
                continue
            end = 3 + length + 1
            if len(buffer) < end:
                return frames
            body = bytes(buffer[3:3 + length])
            if checksum(body) != buffer[end - 1]:
                self._drop(1)
                continue
            frames.append(Frame(body[0], body[1], body[2:]))
            del buffer[:end]

    def _drop(self, count: int) -> None:
        if count:
            del self._buffer[:count]
            self.dropped += count


# Alarm codes of the official firmware header: code -> meaning.
ALARMS: Dict[int, str] = {
    0x00: 'reset (power-up or reset button; benign)',
    0x01: 'undefined instruction',
    0x02: 'file system error',
    0x03: 'MCU-FPGA communication failure',
    0x04: 'angle sensor error',
    0x10: 'planning: inverse-kinematics singularity',
    0x11: 'planning: inverse-kinematics calculation (target out of reach)',
    0x12: 'planning: inverse-kinematics limit (target beyond a joint limit)',
    0x13: 'planning: repeated data',
    0x14: 'planning: arc parameters',
    0x15: 'planning: jump parameters',
    0x20: 'motion: singularity',
    0x21: 'motion: inverse-kinematics calculation',
    0x22: 'motion: inverse-kinematics limit',
}
for _axis in range(4):
    ALARMS[0x30 + _axis] = 'overspeed, axis %d' % (_axis + 1)
    ALARMS[0x40 + 2 * _axis] = 'joint limit, axis %d positive' % (_axis + 1)
    ALARMS[0x41 + 2 * _axis] = 'joint limit, axis %d negative' % (_axis + 1)
    ALARMS[0x50 + _axis] = 'lost step, axis %d (re-home the arm)' % (_axis + 1)
for _axis in range(4):
    for _offset, _kind in enumerate(('driver alarm', 'overflow', 'following error')):
        ALARMS[0x60 + 3 * _axis + _offset] = '%s, axis %d' % (_kind, _axis + 1)
ALARMS[0x48] = 'parallelogram (axes 2/3) positive'
ALARMS[0x49] = 'parallelogram (axes 2/3) negative'

ALARM_RESET = 0x00
ALARM_UNDEFINED_INSTRUCTION = 0x01
ALARM_IK_CALCULATION = 0x11
ALARM_IK_LIMIT = 0x12
ALARM_BYTES = 16


def decode_alarms(bitmask: bytes) -> List[int]:
    """Return the active alarm codes of a GetAlarmsState bitmask (code = byte * 8 + bit)."""
    return [index * 8 + bit for index, byte in enumerate(bitmask)
            for bit in range(8) if byte >> bit & 1]


def encode_alarms(codes: Sequence[int]) -> bytes:
    """Return the 16-byte bitmask holding ``codes``."""
    mask = bytearray(ALARM_BYTES)
    for code in codes:
        if not 0 <= code < 8 * ALARM_BYTES:
            raise ProtocolError('alarm code %r out of range' % (code,))
        mask[code // 8] |= 1 << code % 8
    return bytes(mask)


def describe_alarm(code: int) -> str:
    """Return ``'0x11 planning: ...'`` for an alarm code, known or not."""
    return '0x%02X %s' % (code, ALARMS.get(code, 'undocumented alarm'))
