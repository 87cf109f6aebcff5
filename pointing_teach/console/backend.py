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


"""What the console's server asks of the cell, and what it answers with; no aiohttp, no ROS."""

from typing import Dict, List, NamedTuple, Protocol, Tuple

ACTIONS = ('teach', 'find', 'pick', 'home', 'clear_alarms', 'calibrate', 'stop')


class Answer(NamedTuple):
    """A one-line answer to an action."""

    success: bool
    message: str


class LibraryView(Protocol):
    """What the console needs of a library; the methods but listing raise ValueError saying why."""

    def listing(self) -> Tuple[List[Dict[str, str]], List[str]]:
        """Return ``{id, label, taught_at}`` of each readable object and why others are not.

        It answers at once (the server calls it for every state it pushes).
        """

    def exemplar_png(self, object_id: str) -> bytes:
        """Return the exemplar crop of ``object_id`` as PNG bytes."""

    def rename(self, object_id: str, new_id: str) -> str:
        """Give ``object_id`` the id ``new_id``; return a one-line answer."""

    def forget(self, object_id: str) -> str:
        """Delete ``object_id``; return a one-line answer."""


class ConsoleBackend(Protocol):
    """The cell as the server sees it; the console node implements it."""

    library: LibraryView

    def state(self) -> dict:
        """Return the cell's state to show (JSON-serialisable)."""

    def act(self, action: str, argument: str) -> Answer:
        """Run one of ``ACTIONS`` (blocking, bounded in time) and answer in one line."""
