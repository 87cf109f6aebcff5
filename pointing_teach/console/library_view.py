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


"""The console's view of the object library: list, exemplar PNG, rename, forget.

One small adapter (a :class:`~pointing_teach.console.backend.LibraryView`), so the console can
move to the localizer's library services without touching the server: :class:`LocalLibrary`
works on the library directory directly through :class:`~pointing_teach.library.ObjectLibrary`.
"""

from typing import Dict, List, Tuple

import cv2

from pointing_teach.library import LibraryError, ObjectLibrary, validate_id


class LocalLibrary:
    """A :class:`LibraryView` over a library directory on this computer."""

    def __init__(self, library: ObjectLibrary) -> None:
        self.library = library

    def listing(self) -> Tuple[List[Dict[str, str]], List[str]]:
        """Return ``{id, label, taught_at}`` of the readable objects and the others' problems."""
        listing = self.library.listing()
        return ([{'id': item.id, 'label': item.label, 'taught_at': item.taught_at}
                 for item in listing.objects], [reason for _, reason in listing.problems])

    def exemplar_png(self, object_id: str) -> bytes:
        """Return the exemplar crop of ``object_id`` as PNG bytes (re-encoded from the file)."""
        taught = self._load(object_id)
        image = taught.exemplar
        ok, png = cv2.imencode('.png', image[:, :, ::-1] if image.ndim == 3 else image)
        if not ok:
            raise ValueError('the exemplar of %s cannot be encoded' % object_id)
        return png.tobytes()

    def rename(self, object_id: str, new_id: str) -> str:
        """Store ``object_id`` again as ``new_id`` and delete the old record.

        The record is saved anew, so its ``taught_at`` becomes now: the renamed object is the
        most recently taught one (what the finder finds when no object is chosen).
        """
        new_id = validate_id(new_id.strip())
        if new_id in self.library.ids():
            raise ValueError('there is already an object %r: forget it first or choose another '
                             'id' % new_id)
        taught = self._load(object_id)
        try:
            self.library.save(taught.feature, taught.weights_sha256, taught.exemplar,
                              taught.pixel, object_id=new_id, confidence=taught.confidence)
            self.library.remove(object_id)
        except (LibraryError, OSError) as error:
            raise ValueError('could not rename %s: %s' % (object_id, error)) from None
        return '%s: renamed to %s' % (object_id, new_id)

    def forget(self, object_id: str) -> str:
        """Delete ``object_id`` and its exemplar."""
        try:
            self.library.remove(validate_id(object_id))
        except (LibraryError, OSError) as error:
            raise ValueError(str(error)) from None
        return '%s: forgotten' % object_id

    def _load(self, object_id: str):
        try:
            return self.library.load(validate_id(object_id))
        except (LibraryError, OSError) as error:
            raise ValueError(str(error)) from None
