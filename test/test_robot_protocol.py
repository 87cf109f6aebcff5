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

"""Magician protocol: the reference's test vectors, the command table, the frame parser."""

import re

from hypothesis import given, settings, strategies as st
import pytest

from pointing_teach.robot import protocol
from pointing_teach.robot.protocol import COMMANDS, FrameParser

# (command, values, bytes) from the protocol reference.
VECTORS = [
    ('GetPose', (), 'AA AA 02 0A 00 F6'),
    ('GetAlarmsState', (), 'AA AA 02 14 00 EC'),
    ('ClearAllAlarmsState', (), 'AA AA 02 14 01 EB'),
    ('SetQueuedCmdStartExec', (), 'AA AA 02 F0 01 0F'),
    ('SetQueuedCmdStopExec', (), 'AA AA 02 F1 01 0E'),
    ('SetQueuedCmdForceStopExec', (), 'AA AA 02 F2 01 0D'),
    ('SetQueuedCmdClear', (), 'AA AA 02 F5 01 0A'),
    ('GetQueuedCmdCurrentIndex', (), 'AA AA 02 F6 00 0A'),
    ('GetQueuedCmdLeftSpace', (), 'AA AA 02 F7 00 09'),
    ('GetDeviceSN', (), 'AA AA 02 00 00 00'),
    ('SetPTPCommonParams', (100.0, 100.0), 'AA AA 0A 53 03 00 00 C8 42 00 00 C8 42 96'),
    ('SetPTPCmd', (protocol.PTP_MOVJ_XYZ, 200.0, 0.0, 100.0, 0.0),
     'AA AA 13 54 03 01 00 00 48 43 00 00 00 00 00 00 C8 42 00 00 00 00 13'),
    ('SetHOMECmd', (0,), 'AA AA 06 1F 03 00 00 00 00 DE'),
    ('SetEndEffectorSuctionCup', (1, 1), 'AA AA 04 3E 03 01 01 BD'),
    ('SetWAITCmd', (1000,), 'AA AA 06 6E 03 E8 03 00 00 A4'),
]


def sample_values(layout):
    """Distinct values fitting a request or reply layout, so a mixed-up field shows."""
    if layout == protocol.TEXT:
        return ('Magician',)
    values = []
    for count, code in re.findall(r'(\d*)([a-zA-Z?])', layout):
        count = int(count or 1)
        if code == 's':
            values.append(bytes(range(count)))
        else:
            base = 1.5 if code == 'f' else 1
            values.extend(base + len(values) + n for n in range(count))
    return tuple(values)


@pytest.mark.parametrize('name, values, wire', VECTORS, ids=[v[0] for v in VECTORS])
def test_reference_vectors_encode_and_parse(name, values, wire):
    data = bytes.fromhex(wire)
    command = COMMANDS[name]
    assert command.request_frame(*values).encode() == data
    frames = FrameParser().feed(data)
    assert len(frames) == 1
    assert frames[0].id == command.id and frames[0].ctrl == command.ctrl
    decoded = command.decode_request(frames[0])
    assert decoded == pytest.approx(values)


@pytest.mark.parametrize('command', protocol.COMMAND_LIST, ids=lambda c: c.name)
def test_every_command_round_trips_request_and_reply(command):
    request = sample_values(command.request)
    assert command.decode_request(command.request_frame(*request)) == pytest.approx(request)
    reply = sample_values(command.reply_layout)
    frame, = FrameParser().feed(command.reply_frame(*reply).encode())
    assert command.decode_reply(frame) == pytest.approx(reply)


def test_table_is_consistent_with_the_reference():
    # Queued writes answer a 64-bit index; immediate writes nothing.
    assert COMMANDS['SetPTPCmd'].reply_layout == 'Q'
    assert COMMANDS['SetQueuedCmdClear'].reply_layout == ''
    assert COMMANDS['GetQueuedCmdCurrentIndex'].reply == 'Q'
    # Clearing the alarms is id 20 with rw = 1 (id 21 in some libraries does nothing).
    clear = COMMANDS['ClearAllAlarmsState']
    assert (clear.id, clear.ctrl) == (20, 0x01)
    assert len({(c.id, c.write) for c in protocol.COMMAND_LIST}) == len(protocol.COMMAND_LIST)


def test_checksum_is_twos_complement_not_modulo_255():
    body = bytes([0x54, 0x03]) + bytes([0xFF] * 2)  # sum 0x255: % 255 and & 0xFF disagree
    assert (sum(body) + protocol.checksum(body)) & 0xFF == 0
    assert protocol.checksum(body) != (-sum(body)) % 255


def test_bad_values_raise_protocol_errors():
    with pytest.raises(protocol.ProtocolError, match='SetPTPCmd'):
        COMMANDS['SetPTPCmd'].request_frame(1, 2.0)
    with pytest.raises(protocol.ProtocolError, match='do not fit'):
        protocol.encode_frame(1, 1, bytes(200))
    with pytest.raises(protocol.ProtocolError, match='expected 32'):
        COMMANDS['GetPose'].decode_reply(protocol.Frame(10, 0, bytes(8)))


def test_parser_resyncs_after_garbage_bad_checksum_and_bad_length():
    good = COMMANDS['GetPose'].request_frame().encode()
    bad_checksum = good[:-1] + b'\x00'
    bad_length = b'\xaa\xaa\xaa\x02'  # length 0xAA is rejected, so the header moves on
    truncated = COMMANDS['SetPTPCmd'].request_frame(1, 1.0, 2.0, 3.0, 4.0).encode()[:9]
    stream = b'\x01\x02' + bad_checksum + good + bad_length + good[3:] + truncated + good
    parser = FrameParser()
    frames = parser.feed(stream)
    assert [f.id for f in frames] == [10, 10]
    assert parser.dropped > 0
    # The cut-off frame still waits for its length; the next bytes prove it false and the
    # frame behind it comes out.
    assert parser.feed(good) == []
    assert [f.id for f in parser.feed(good * 2)] == [10, 10, 10, 10]


def test_parser_waits_for_split_frames_and_keeps_a_trailing_header_byte():
    data = COMMANDS['SetWAITCmd'].request_frame(1000).encode()
    parser = FrameParser()
    assert parser.feed(b'\x13\xaa') == []
    frames = []
    for byte in data[1:]:
        frames += parser.feed(bytes([byte]))
    assert [COMMANDS['SetWAITCmd'].decode_request(f) for f in frames] == [(1000,)]


def test_alarm_bitmask_codes_are_byte_times_eight_plus_bit():
    mask = bytearray(16)
    mask[0] = 0b1
    mask[2] = 0b10  # byte 2, bit 1 -> 0x11
    mask[8] = 0b1000_0000  # byte 8, bit 7 -> 0x47
    assert protocol.decode_alarms(bytes(mask)) == [0x00, 0x11, 0x47]
    assert protocol.encode_alarms([0x00, 0x11, 0x47]) == bytes(mask)
    assert 'out of reach' in protocol.describe_alarm(0x11)
    assert protocol.describe_alarm(0x7F).startswith('0x7F undocumented')


@settings(max_examples=300, deadline=None)
@given(st.binary(max_size=600), st.lists(st.integers(1, 40), max_size=40))
def test_fuzz_random_bytes_in_any_split_never_crash_and_agree(data, cuts):
    whole = FrameParser().feed(data)
    parser, pieces, position = FrameParser(), [], 0
    for cut in cuts:
        pieces.append(data[position:position + cut])
        position += cut
    pieces.append(data[position:])
    split = [frame for piece in pieces for frame in parser.feed(piece)]
    assert split == whole
    for frame in whole:
        assert frame.encode() in data


# Garbage without two 0xAA in a row cannot hold a false header.
_garbage = st.binary(max_size=30).map(lambda b: b.replace(b'\xaa\xaa', b'\xaa\x00'))
_frames = st.builds(protocol.Frame, st.integers(0, 255), st.integers(0, 3),
                    st.binary(max_size=protocol.MAX_LENGTH - 2))


@settings(max_examples=300, deadline=None)
@given(st.lists(st.tuples(_garbage, _frames), max_size=8), _garbage,
       st.integers(1, 64))
def test_fuzz_valid_frames_embedded_in_garbage_are_all_recovered(pairs, tail, chunk):
    stream = b''.join(garbage + frame.encode() for garbage, frame in pairs) + tail
    parser = FrameParser()
    found = []
    for start in range(0, len(stream), chunk):
        found += parser.feed(stream[start:start + chunk])
    assert found == [frame for _, frame in pairs]
