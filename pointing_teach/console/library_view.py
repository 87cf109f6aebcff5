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


"""The console's view of the object library, through the localizer's library services.

The localizer is the library's one writer: the console lists it with ``library/list`` and
changes it with ``library/rename`` and ``library/forget`` (see
``pointing_teach.nodes.localizer_node``), never by touching the files. :class:`ServedLibrary`
keeps the last listing, so the page's state never waits on the localizer; whoever owns it
refreshes it after every change and now and then. An exemplar crop is read only from a path
the last listing gave and only when, symlinks resolved, it lies inside the library directory
that listing reported: nothing a node of the graph answers makes the console serve another file.
"""

import json
import os
import pathlib
import stat
import threading
from typing import Callable, Dict, List, NamedTuple, Tuple

from pointing_teach.console.backend import Answer

LIST, RENAME, FORGET = 'library/list', 'library/rename', 'library/forget'
PNG_SIGNATURE = b'\x89PNG\r\n\x1a\n'
MAX_EXEMPLAR_BYTES = 1 << 20  # a stored crop is a few kB

# call(service, parameters): set the localizer's parameters (name -> value), then call its
# Trigger service; bounded in time, a failure answered in one line.
LibraryCall = Callable[[str, Dict[str, str]], Answer]


class Listing(NamedTuple):
    """A library listing as the console keeps it."""

    entries: List[Dict[str, str]]   # {id, label, taught_at}, oldest first
    problems: List[str]             # why a record, or the whole listing, cannot be shown
    directory: str                  # the library directory the localizer reported
    exemplars: Dict[str, str]       # id -> the exemplar path the localizer reported


def parse_listing(message: str) -> Listing:
    """Return the listing in a ``library/list`` answer; ValueError when it is not one."""
    try:
        document = json.loads(message)
        objects = document['objects']
        return Listing(
            [{'id': str(item['id']), 'label': str(item['label']),
              'taught_at': str(item['taught_at'])} for item in objects],
            [str(problem['reason']) for problem in document['problems']],
            str(document['library']),
            {str(item['id']): str(item['exemplar']) for item in objects})
    except (ValueError, KeyError, TypeError) as error:
        raise ValueError('library/list did not answer with a library listing (%s: %s): are the '
                         'localizer and the console of the same version?'
                         % (type(error).__name__, error)) from None


def read_exemplar(directory: str, path: str) -> bytes:
    """Return the PNG at ``path`` if, symlinks resolved, it is a file inside ``directory``.

    Raises ValueError otherwise (also for a relative path, a missing file or one that is not a
    PNG).
    """
    root, candidate = pathlib.Path(directory), pathlib.Path(path)
    if not (root.is_absolute() and candidate.is_absolute()):
        raise ValueError('the library listing gave a relative path: %s in %s' % (path, directory))
    try:
        root, candidate = root.resolve(strict=True), candidate.resolve(strict=True)
        if not candidate.is_relative_to(root):
            raise ValueError('%s is outside the library directory %s' % (path, directory))
        # NOFOLLOW: a symlink put in place of the checked file since is not followed;
        # NONBLOCK: a FIFO does not hold the open until someone writes to it.
        descriptor = os.open(candidate, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK)
        with os.fdopen(descriptor, 'rb') as file:
            if not stat.S_ISREG(os.fstat(descriptor).st_mode):
                raise ValueError('the exemplar %s is not a file' % path)
            png = file.read(MAX_EXEMPLAR_BYTES + 1)
    except (OSError, RuntimeError) as error:  # RuntimeError: a symlink loop
        raise ValueError('the exemplar %s cannot be read: %s' % (
            path, getattr(error, 'strerror', None) or error)) from None
    if not png.startswith(PNG_SIGNATURE) or len(png) > MAX_EXEMPLAR_BYTES:
        raise ValueError('the exemplar %s is not a PNG crop' % path)
    return png


class ServedLibrary:
    """A :class:`~pointing_teach.console.backend.LibraryView` over the localizer's services.

    :meth:`listing` answers from the last listing at once; :meth:`refresh`, :meth:`rename` and
    :meth:`forget` call the localizer and block, each call bounded by ``call``. The console's
    calls take turns, so that a listing is never older than a change made before it was asked
    for, and two changes never mix their parameters.
    """

    def __init__(self, call: LibraryCall) -> None:
        self._call = call
        self._turn = threading.Lock()
        self._listing = Listing([], [], '', {})

    def listing(self) -> Tuple[List[Dict[str, str]], List[str]]:
        """Return the last listing's ``{id, label, taught_at}`` entries and its problems."""
        listing = self._listing
        return listing.entries, listing.problems

    def refresh(self) -> None:
        """Ask the localizer for the listing and keep it (or the one line saying why not)."""
        with self._turn:
            self._refresh()

    def _refresh(self) -> None:
        answer = self._call(LIST, {})
        try:
            if not answer.success:
                raise ValueError(answer.message)
            self._listing = parse_listing(answer.message)
        except ValueError as error:
            self._listing = Listing([], [str(error)], '', {})

    def exemplar_png(self, object_id: str) -> bytes:
        """Return the exemplar crop of ``object_id`` (of the last listing) as PNG bytes."""
        listing = self._listing
        if object_id not in listing.exemplars:
            raise ValueError('no object %r in the library listing' % object_id)
        return read_exemplar(listing.directory, listing.exemplars[object_id])

    def rename(self, object_id: str, new_id: str) -> str:
        """Give ``object_id`` the id ``new_id`` (its date stays); return the localizer's line."""
        if not new_id.strip():
            raise ValueError('type the new id of %s first' % object_id)
        return self._change(RENAME, {'library_object': object_id,
                                     'library_new_id': new_id.strip()})

    def forget(self, object_id: str) -> str:
        """Delete ``object_id``; return the localizer's line."""
        return self._change(FORGET, {'library_object': object_id})

    def _change(self, service: str, parameters: Dict[str, str]) -> str:
        with self._turn:
            answer = self._call(service, parameters)
            self._refresh()  # also after a refusal: the listing the page acted on may be old
        if not answer.success:
            raise ValueError(answer.message)
        return answer.message
