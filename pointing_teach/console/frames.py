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


"""The newest frame of each picture the console shows, encoded only when a page asks for it.

A node hands every new frame to :meth:`FrameHub.put` and returns at once: the frame is kept as a
callable that encodes it, so a camera publishing while no page is open costs no JPEG encoding,
and a slow page never holds a frame the node needs. Each page is sent a frame only after it has
shown the previous one (see ``server.py``), so frames a page cannot keep up with are dropped,
not queued.
"""

import threading
from typing import Callable, Dict, List, NamedTuple, Optional

STREAMS = ('camera', 'teach', 'find')


class Frame(NamedTuple):
    """One encoded frame: its sequence number, when it was published, the JPEG bytes."""

    seq: int
    stamp_s: float
    jpeg: bytes


class _Pending(NamedTuple):
    seq: int
    stamp_s: float
    encode: Callable[[], bytes]


class FrameHub:
    """Thread-safe newest frame per stream, with a listener told of every new one."""

    def __init__(self, streams=STREAMS) -> None:
        self.streams: List[str] = list(streams)
        self._lock = threading.Lock()
        self._pending: Dict[str, _Pending] = {}
        self._encoded: Dict[str, Frame] = {}
        self._encode_locks = {stream: threading.Lock() for stream in self.streams}
        self._seq = 0
        self.listener: Optional[Callable[[str], None]] = None

    def put(self, stream: str, stamp_s: float, encode: Callable[[], bytes]) -> None:
        """Make ``encode()`` the newest frame of ``stream``; never blocks on a page."""
        if stream not in self._encode_locks:
            raise ValueError('unknown stream %r: one of %s' % (stream, ', '.join(self.streams)))
        with self._lock:
            self._seq += 1
            self._pending[stream] = _Pending(self._seq, stamp_s, encode)
        listener = self.listener
        if listener is not None:
            listener(stream)

    def newest_seq(self, stream: str) -> int:
        """Return the sequence number of the newest frame of ``stream`` (0 before the first)."""
        with self._lock:
            pending = self._pending.get(stream)
        return 0 if pending is None else pending.seq

    def newest(self, stream: str) -> Optional[Frame]:
        """Return the newest frame of ``stream``, encoding it once for every page that asks."""
        with self._encode_locks[stream]:
            with self._lock:
                pending = self._pending.get(stream)
                cached = self._encoded.get(stream)
            if pending is None:
                return None
            if cached is None or cached.seq != pending.seq:
                cached = Frame(pending.seq, pending.stamp_s, pending.encode())
                with self._lock:
                    self._encoded[stream] = cached
            return cached
