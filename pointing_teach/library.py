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

"""The persistent library of taught objects: one record per object in a directory.

A record is ``<id>.json`` (metadata and the feature vector as base64 of little-endian float32) and
an exemplar PNG named ``<id>.<hash>.png`` after the first 12 hex digits of its sha256; the JSON
names its PNG. The JSON is the commit point: it is written last, atomically, so a reader sees
either the old record with its old PNG or the new record with its new PNG, never a mix. Nothing is
unpickled. Files whose names start with a dot (temporary files) are never read as records.
Automatic ids are claimed with an exclusive link, so concurrent writers never share one; two
writers saving the same explicit id at the same instant are not supported (one node, the
localizer, writes the library).

Units: the pixel location is in pixels of the exemplar image; times are ISO 8601 UTC.
"""

import base64
import dataclasses
import datetime
import hashlib
import json
import os
import pathlib
import re
import tempfile
from typing import List, Optional, Tuple

import cv2
import numpy as np

FORMAT = 'pointing_teach/object'
VERSION = 1
AUTO_PREFIX = 'object-'
MAX_ID_LENGTH = 128

_ID_PATTERN = re.compile(r'[A-Za-z0-9_-][A-Za-z0-9._-]*')
_AUTO_PATTERN = re.compile(re.escape(AUTO_PREFIX) + r'([0-9]+)')
_SHA256_PATTERN = re.compile(r'[0-9a-f]{64}')


class LibraryError(RuntimeError):
    """A library operation failed; the message says what is wrong and what to do."""


class ObjectNotFound(LibraryError, KeyError):
    """No record exists under the requested id."""

    def __str__(self) -> str:
        # KeyError would quote the message; keep it readable.
        return str(self.args[0])


class CorruptObject(LibraryError):
    """A record exists but cannot be read back."""


class WeightsMismatch(LibraryError):
    """A record's feature vector was made by other network weights than the loaded ones."""


def ros_home() -> pathlib.Path:
    """Return ROS's per-user state directory: ``$ROS_HOME``, else ``~/.ros``."""
    return pathlib.Path(os.environ.get('ROS_HOME') or pathlib.Path.home() / '.ros')


def default_library_dir() -> pathlib.Path:
    """Return the default library directory, ``<ROS_HOME>/pointing_teach/objects``."""
    return ros_home() / 'pointing_teach' / 'objects'


def validate_id(object_id: str) -> str:
    """Return ``object_id`` when it is safe as a file name stem, else raise ValueError.

    Allowed: letters, digits, ``.``, ``_`` and ``-``, not starting with ``.``, at most 128
    characters. This rules out path separators, ``..`` and hidden files.
    """
    if (not isinstance(object_id, str) or len(object_id) > MAX_ID_LENGTH
            or not _ID_PATTERN.fullmatch(object_id)):
        raise ValueError(
            'object id %r is not allowed: use 1 to %d letters, digits, ".", "_" or "-", not '
            'starting with "." (for example "red_cup" or "object-3")' % (object_id, MAX_ID_LENGTH))
    return object_id


def atomic_write_bytes(path: os.PathLike, data: bytes, exclusive: bool = False) -> None:
    """Write ``data`` to ``path`` so that readers see the old content or the new, never a part.

    The bytes go to a hidden temporary file in the same directory, are fsync'ed, and the file is
    renamed over ``path`` (``os.replace``); the directory is fsync'ed so the rename survives a
    power cut. With ``exclusive`` the file is linked into place instead and FileExistsError is
    raised when ``path`` exists already, so two writers can never claim the same name.
    """
    path = pathlib.Path(path)
    descriptor, temporary = tempfile.mkstemp(prefix='.' + path.name + '.', suffix='.tmp',
                                             dir=path.parent)
    try:
        with os.fdopen(descriptor, 'wb') as stream:
            stream.write(data)
            stream.flush()
            os.fsync(stream.fileno())
        if exclusive:
            os.link(temporary, path)
        else:
            os.replace(temporary, path)
    finally:
        # After a link or a failure the temporary name is left over; after a replace it is gone.
        if os.path.lexists(temporary):
            os.unlink(temporary)
    directory = os.open(path.parent, os.O_RDONLY)
    try:
        os.fsync(directory)
    finally:
        os.close(directory)


def weights_fingerprint(data: bytes) -> str:
    """Return the fingerprint of network weights: the sha256 hex digest of the weights file."""
    return hashlib.sha256(data).hexdigest()


def _swap_rgb_bgr(image: np.ndarray) -> np.ndarray:
    return image[:, :, ::-1].copy() if image.ndim == 3 else image


def _utc_now() -> str:
    return datetime.datetime.now(datetime.timezone.utc).isoformat(timespec='microseconds')


@dataclasses.dataclass(frozen=True)
class TaughtObject:
    """One taught object.

    ``feature`` is the 1-D float32 feature vector; ``weights_sha256`` the fingerprint of the
    weights that computed it; ``exemplar`` the exemplar crop, (H, W, 3) uint8 RGB (or (H, W)
    grey); ``pixel`` the object's (x, y) in pixels of the
    exemplar image; ``taught_at`` ISO 8601 UTC; ``confidence`` the localizer's, when known.
    """

    id: str
    label: str
    feature: np.ndarray
    weights_sha256: str
    exemplar: np.ndarray
    pixel: Tuple[float, float]
    taught_at: str
    confidence: Optional[float] = None


@dataclasses.dataclass(frozen=True)
class ObjectSummary:
    """A record's metadata as listed, without decoding its feature or exemplar."""

    id: str
    label: str
    weights_sha256: str
    pixel: Tuple[float, float]
    taught_at: str
    feature_dim: int


@dataclasses.dataclass(frozen=True)
class Listing:
    """The result of listing a library: readable records (oldest first) and the unreadable ones.

    ``problems`` holds (file name, reason) for every record file that could not be read.
    """

    objects: List[ObjectSummary]
    problems: List[Tuple[str, str]]


class ObjectLibrary:
    """A directory of taught objects; safe against crashes mid-write and against bad ids."""

    def __init__(self, directory: Optional[os.PathLike] = None):
        """Open (and create when missing) the library at ``directory``.

        The default is :func:`default_library_dir`.
        """
        self.directory = pathlib.Path(directory) if directory else default_library_dir()
        self.directory.mkdir(parents=True, exist_ok=True)

    def _json_path(self, object_id: str) -> pathlib.Path:
        return self.directory / (validate_id(object_id) + '.json')

    def next_auto_id(self) -> str:
        """Return ``object-N`` with N one above the highest N in use (1 for an empty library).

        Unreadable ``object-N.json`` files count as used, so they are never overwritten.
        """
        used = [int(match.group(1)) for match in
                (_AUTO_PATTERN.fullmatch(path.stem) for path in self.directory.glob('*.json'))
                if match]
        return AUTO_PREFIX + str(max(used, default=0) + 1)

    def save(self, feature: np.ndarray, weights_sha256: str, exemplar: np.ndarray,
             pixel: Tuple[float, float], object_id: str = '', label: str = '',
             confidence: Optional[float] = None) -> TaughtObject:
        """Store a taught object and return it; an existing record of the same id is replaced.

        ``object_id`` empty means a new automatic id ``object-N``. ``label`` defaults to the id.
        ``exemplar`` is (H, W, 3) RGB or (H, W) grey uint8. Raises ValueError for a bad id or
        bad data.
        """
        vector = np.asarray(feature)
        if vector.ndim != 1 or vector.size == 0 or not np.all(np.isfinite(vector)):
            raise ValueError('the feature vector must be a non-empty 1-D array of finite numbers, '
                             'got shape %s' % (vector.shape,))
        if not _SHA256_PATTERN.fullmatch(str(weights_sha256)):
            raise ValueError('weights_sha256 must be a sha256 hex digest (64 lowercase hex '
                             'digits), got %r' % (weights_sha256,))
        image = np.asarray(exemplar)
        if image.dtype != np.uint8 or image.ndim not in (2, 3) or image.size == 0:
            raise ValueError('the exemplar must be an (H, W, 3) or (H, W) uint8 image, got %s %s'
                             % (image.dtype, image.shape))
        # OpenCV writes BGR: convert so that the PNG looks right in any viewer.
        ok, png = cv2.imencode('.png', _swap_rgb_bgr(image))
        if not ok:
            raise ValueError('the exemplar could not be encoded as PNG')
        png = png.tobytes()
        auto = not object_id
        object_id = self.next_auto_id() if auto else validate_id(object_id)
        vector = vector.astype('<f4')
        taught_at = _utc_now()
        while True:
            png_name = '%s.%s.png' % (object_id, hashlib.sha256(png).hexdigest()[:12])
            record = {
                'format': FORMAT, 'version': VERSION, 'id': object_id,
                'label': label or object_id, 'taught_at': taught_at,
                'weights_sha256': weights_sha256, 'pixel': [float(pixel[0]), float(pixel[1])],
                'confidence': None if confidence is None else float(confidence),
                'feature_dim': int(vector.size), 'feature_dtype': '<f4',
                'feature': base64.b64encode(vector.tobytes()).decode('ascii'),
                'exemplar': png_name,
            }
            data = (json.dumps(record, indent=1) + '\n').encode('utf-8')
            # The PNG first: the JSON that names it is the commit point.
            atomic_write_bytes(self.directory / png_name, png)
            try:
                atomic_write_bytes(self._json_path(object_id), data, exclusive=auto)
                break
            except FileExistsError:
                # Another writer took this automatic id between our scan and our link.
                object_id = self.next_auto_id()
        self._remove_stale_exemplars(object_id, keep=png_name)
        return TaughtObject(object_id, record['label'], vector.astype(np.float32), weights_sha256,
                            image.copy(), (record['pixel'][0], record['pixel'][1]), taught_at,
                            record['confidence'])

    def _remove_stale_exemplars(self, object_id: str, keep: Optional[str]) -> None:
        pattern = re.compile(re.escape(object_id) + r'\.[0-9a-f]{12}\.png')
        for path in self.directory.glob(object_id + '.*.png'):
            if path.name != keep and pattern.fullmatch(path.name):
                path.unlink(missing_ok=True)

    def _read_record(self, path: pathlib.Path) -> dict:
        """Parse and check one JSON record; raise CorruptObject saying what is wrong."""
        try:
            record = json.loads(path.read_text(encoding='utf-8'))
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as error:
            raise CorruptObject('%s cannot be read (%s): delete it and teach the object again'
                                % (path.name, error)) from None
        problem = _record_problem(record, path.stem)
        if problem:
            raise CorruptObject('%s is not a valid object record (%s): delete it and teach the '
                                'object again' % (path.name, problem))
        return record

    def listing(self) -> Listing:
        """List every record, oldest first; unreadable ones go to ``problems``, not silence."""
        objects, problems = [], []
        for path in sorted(self.directory.glob('*.json')):
            if path.name.startswith('.'):
                continue
            try:
                record = self._read_record(path)
            except CorruptObject as error:
                problems.append((path.name, str(error)))
                continue
            objects.append(ObjectSummary(record['id'], record['label'], record['weights_sha256'],
                                         tuple(record['pixel']), record['taught_at'],
                                         record['feature_dim']))
        objects.sort(key=lambda summary: summary.taught_at)
        return Listing(objects, problems)

    def ids(self) -> List[str]:
        """Return the ids of the readable records, oldest first."""
        return [summary.id for summary in self.listing().objects]

    def most_recent_id(self) -> Optional[str]:
        """Return the id of the most recently taught readable record; None when there is none."""
        objects = self.listing().objects
        return objects[-1].id if objects else None

    def load(self, object_id: str, expected_weights_sha256: Optional[str] = None) -> TaughtObject:
        """Load a record.

        Raises ValueError for a bad id, ObjectNotFound when there is no such record, CorruptObject
        when it cannot be read, and WeightsMismatch when ``expected_weights_sha256`` is given and
        differs from the fingerprint stored with the vector.
        """
        path = self._json_path(object_id)
        if not path.exists():
            known = ', '.join(self.ids()) or 'none'
            raise ObjectNotFound('no taught object %r in %s (known: %s): teach it first or pick '
                                 'one of the known ids' % (object_id, self.directory, known))
        record = self._read_record(path)
        if expected_weights_sha256 and record['weights_sha256'] != expected_weights_sha256:
            raise WeightsMismatch(
                'object %r was taught with network weights %s..., but the loaded weights are '
                '%s...: its feature vector means nothing to this model; teach %r again'
                % (object_id, record['weights_sha256'][:12], expected_weights_sha256[:12],
                   object_id))
        exemplar = cv2.imread(str(self.directory / record['exemplar']), cv2.IMREAD_UNCHANGED)
        if exemplar is None:
            raise CorruptObject('the exemplar image %s of object %r is missing or unreadable: '
                                'teach the object again' % (record['exemplar'], object_id))
        exemplar = _swap_rgb_bgr(exemplar)
        feature = np.frombuffer(base64.b64decode(record['feature']), dtype='<f4')
        return TaughtObject(record['id'], record['label'], feature.astype(np.float32),
                            record['weights_sha256'], exemplar, tuple(record['pixel']),
                            record['taught_at'], record['confidence'])

    def load_most_recent(self, expected_weights_sha256: Optional[str] = None) -> TaughtObject:
        """Load the most recently taught object; ObjectNotFound when the library is empty.

        A most recent record made by other weights raises WeightsMismatch rather than falling back
        to an older object, which would silently find the wrong thing.
        """
        object_id = self.most_recent_id()
        if object_id is None:
            raise ObjectNotFound('no object has been taught yet (library %s is empty): point at '
                                 'an object and call teach_object first' % self.directory)
        return self.load(object_id, expected_weights_sha256)

    def remove(self, object_id: str) -> None:
        """Delete a record and its exemplar; ObjectNotFound when there is none."""
        path = self._json_path(object_id)
        if not path.exists():
            raise ObjectNotFound('no taught object %r in %s' % (object_id, self.directory))
        path.unlink()
        self._remove_stale_exemplars(object_id, keep=None)


def _record_problem(record: object, stem: str) -> Optional[str]:
    """Return why a parsed JSON record is invalid, or None when it is valid."""
    if not isinstance(record, dict):
        return 'not a JSON object'
    if record.get('format') != FORMAT:
        return 'format is %r, expected %r' % (record.get('format'), FORMAT)
    if record.get('version') != VERSION:
        return 'version %r, this code reads version %d' % (record.get('version'), VERSION)
    if record.get('id') != stem:
        return 'id %r does not match the file name' % (record.get('id'),)
    if not isinstance(record.get('label'), str) or not isinstance(record.get('taught_at'), str):
        return 'label or taught_at missing'
    if not _SHA256_PATTERN.fullmatch(str(record.get('weights_sha256'))):
        return 'weights_sha256 missing or malformed'
    pixel = record.get('pixel')
    if (not isinstance(pixel, list) or len(pixel) != 2
            or not all(isinstance(value, (int, float)) for value in pixel)):
        return 'pixel must be [x, y]'
    exemplar = record.get('exemplar')
    if not isinstance(exemplar, str) or not re.fullmatch(re.escape(stem) + r'\.[0-9a-f]{12}\.png',
                                                         exemplar):
        return 'exemplar file name missing or malformed'
    try:
        raw = base64.b64decode(str(record.get('feature')), validate=True)
    except ValueError:
        return 'feature is not valid base64'
    dim = record.get('feature_dim')
    if record.get('feature_dtype') != '<f4' or not isinstance(dim, int) or len(raw) != 4 * dim:
        return 'feature holds %d bytes, expected feature_dim %r float32 values' % (len(raw), dim)
    if dim == 0 or not np.all(np.isfinite(np.frombuffer(raw, dtype='<f4'))):
        return 'feature is empty or not finite'
    return None
