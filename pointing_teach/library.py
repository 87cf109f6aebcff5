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
localizer, writes the library). Files are created 0644 and the directory 0755 (less where the
umask says so), so a finder running as another user can read them.

Reading: an :class:`ObjectLibrary` keeps an index of the records it has parsed, keyed by each
file's size, modification time and inode, so listing and "most recent" re-read only the files
that changed since (a directory scan, not a parse of every record), whichever process wrote them.

Units: the pixel location is in pixels of the exemplar image; times are ISO 8601 UTC.
"""

import base64
import dataclasses
import datetime
import hashlib
import json
import math
import os
import pathlib
import re
import tempfile
import threading
from typing import Dict, List, Optional, Tuple

import cv2
import numpy as np

FORMAT = 'pointing_teach/object'
VERSION = 1
AUTO_PREFIX = 'object-'
MAX_ID_LENGTH = 128

_ID_PATTERN = re.compile(r'[A-Za-z0-9_-][A-Za-z0-9._-]*')
# Only the counter's own spelling counts: an explicit 'object-0007' is a label, not number 7.
_AUTO_PATTERN = re.compile(re.escape(AUTO_PREFIX) + r'([1-9][0-9]*)')
FILE_MODE = 0o644
DIRECTORY_MODE = 0o755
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


class ObjectExists(LibraryError):
    """A rename would replace another record."""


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
    raised when ``path`` exists already, so two writers can never claim the same name. The file
    gets ``FILE_MODE`` less the umask (mkstemp alone makes it 0600).
    """
    path = pathlib.Path(path)
    descriptor, temporary = tempfile.mkstemp(prefix='.' + path.name + '.', suffix='.tmp',
                                             dir=path.parent)
    try:
        os.fchmod(descriptor, FILE_MODE & ~_UMASK)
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


def _read_umask() -> int:
    # Reading the umask means setting it, which races with other threads: done once, at import.
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


_UMASK = _read_umask()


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
    exemplar image; ``taught_at`` ISO 8601 UTC; ``confidence`` the localizer's, when known;
    ``light`` the teach frame's median R, G, B (:func:`pointing_teach.relight.frame_light`),
    when known.
    """

    id: str
    label: str
    feature: np.ndarray
    weights_sha256: str
    exemplar: np.ndarray
    pixel: Tuple[float, float]
    taught_at: str
    confidence: Optional[float] = None
    light: Optional[Tuple[float, float, float]] = None


@dataclasses.dataclass(frozen=True)
class ObjectSummary:
    """A record's metadata as listed, without decoding its feature or exemplar.

    ``exemplar`` is the exemplar PNG's file name in the library directory.
    """

    id: str
    label: str
    weights_sha256: str
    pixel: Tuple[float, float]
    taught_at: str
    feature_dim: int
    exemplar: str
    confidence: Optional[float]


@dataclasses.dataclass(frozen=True)
class Listing:
    """The result of listing a library: readable records (oldest first) and the unreadable ones.

    ``problems`` holds (file name, reason) for every record file that could not be read.
    """

    objects: List[ObjectSummary]
    problems: List[Tuple[str, str]]


def _signature(stat: os.stat_result) -> Tuple[int, int, int]:
    return stat.st_size, stat.st_mtime_ns, stat.st_ino


@dataclasses.dataclass(frozen=True)
class _Entry:
    """What the index knows of one record file, valid while the file's signature holds."""

    signature: Tuple[int, int, int]  # size, mtime_ns, inode: every atomic write changes them
    summary: Optional[ObjectSummary]
    problem: Optional[str]
    written_at: str  # taught_at; for an unreadable record, when the file was written


class ObjectLibrary:
    """A directory of taught objects; safe against crashes mid-write and against bad ids."""

    def __init__(self, directory: Optional[os.PathLike] = None):
        """Open (and create when missing) the library at ``directory``.

        The default is :func:`default_library_dir`.
        """
        self.directory = pathlib.Path(directory) if directory else default_library_dir()
        try:
            self.directory.mkdir(mode=DIRECTORY_MODE, parents=True, exist_ok=True)
        except OSError as error:
            raise LibraryError('cannot make the object library folder %s: %s; choose a folder '
                               'you may write (library_dir)' % (
                                   self.directory, error.strerror or error)) from None
        self._index: Dict[str, _Entry] = {}
        self._index_lock = threading.Lock()

    def _json_path(self, object_id: str) -> pathlib.Path:
        return self.directory / (validate_id(object_id) + '.json')

    def _existing(self, object_id: str) -> pathlib.Path:
        """Return the record path of ``object_id``; ObjectNotFound naming the known ids."""
        path = self._json_path(object_id)
        if not path.exists():
            raise ObjectNotFound('no taught object %r in %s (known: %s): teach it first or pick '
                                 'one of the known ids' % (object_id, self.directory,
                                                           ', '.join(self.ids()) or 'none'))
        return path

    def next_auto_id(self) -> str:
        """Return ``object-N`` with N one above the highest N in use (1 for an empty library).

        Unreadable ``object-N.json`` files count as used, so they are never overwritten; ids
        that only look alike (``object-007``) are labels and do not move the counter.
        """
        used = [int(match.group(1)) for match in
                (_AUTO_PATTERN.fullmatch(path.stem) for path in self.directory.glob('*.json'))
                if match]
        return AUTO_PREFIX + str(max(used, default=0) + 1)

    def save(self, feature: np.ndarray, weights_sha256: str, exemplar: np.ndarray,
             pixel: Tuple[float, float], object_id: str = '', label: str = '',
             confidence: Optional[float] = None,
             light: Optional[Tuple[float, float, float]] = None) -> TaughtObject:
        """Store a taught object and return it; an existing record of the same id is replaced.

        ``object_id`` empty means a new automatic id ``object-N``. ``label`` defaults to the id.
        ``exemplar`` is (H, W, 3) RGB or (H, W) grey uint8. Raises ValueError for a bad id or
        bad data.
        """
        if light is not None and not _is_light(light):
            raise ValueError('light must be three finite channel levels, got %r' % (light,))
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
        auto = not object_id
        object_id = self.next_auto_id() if auto else validate_id(object_id)
        vector = vector.astype('<f4')
        record = {
            'format': FORMAT, 'version': VERSION, 'id': object_id,
            'label': label or object_id, 'taught_at': _utc_now(),
            'weights_sha256': weights_sha256, 'pixel': [float(pixel[0]), float(pixel[1])],
            'confidence': None if confidence is None else float(confidence),
            'light': None if light is None else [float(value) for value in light],
            'feature_dim': int(vector.size), 'feature_dtype': '<f4',
            'feature': base64.b64encode(vector.tobytes()).decode('ascii'),
        }
        while True:
            try:
                self._write(record, png.tobytes(), exclusive=auto)
                break
            except FileExistsError:
                # Another writer took this automatic id between our scan and our link.
                new_id = self.next_auto_id()
                record.update(id=new_id, label=label or new_id)
        return TaughtObject(record['id'], record['label'], vector.astype(np.float32),
                            weights_sha256, image.copy(), (record['pixel'][0], record['pixel'][1]),
                            record['taught_at'], record['confidence'], _light(record))

    def _write(self, record: dict, png: bytes, exclusive: bool) -> None:
        """Write the exemplar, then the JSON that names it (the commit point), then tidy up.

        With ``exclusive`` FileExistsError is raised when a record of that id exists.
        """
        object_id = record['id']
        record['exemplar'] = '%s.%s.png' % (object_id, hashlib.sha256(png).hexdigest()[:12])
        atomic_write_bytes(self.directory / record['exemplar'], png)
        data = (json.dumps(record, indent=1) + '\n').encode('utf-8')
        atomic_write_bytes(self._json_path(object_id), data, exclusive=exclusive)
        self._remove_stale_exemplars(object_id, keep=record['exemplar'])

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

    def _entry(self, path: pathlib.Path, stat: os.stat_result) -> _Entry:
        signature = _signature(stat)
        try:
            record = self._read_record(path)
        except CorruptObject as error:
            written = datetime.datetime.fromtimestamp(stat.st_mtime_ns / 1e9,
                                                      datetime.timezone.utc)
            return _Entry(signature, None, str(error), written.isoformat(timespec='microseconds'))
        summary = ObjectSummary(record['id'], record['label'], record['weights_sha256'],
                                tuple(record['pixel']), record['taught_at'],
                                record['feature_dim'], record['exemplar'],
                                record.get('confidence'))
        return _Entry(signature, summary, None, record['taught_at'])

    def _scan(self) -> Dict[str, _Entry]:
        """Return the index by file name, re-reading only the records changed since last time."""
        with self._index_lock:
            index = {}
            with os.scandir(self.directory) as entries:
                for entry in entries:
                    if entry.name.startswith('.') or not entry.name.endswith('.json'):
                        continue
                    try:
                        stat = entry.stat()
                    except FileNotFoundError:  # removed since the scan listed it
                        continue
                    known = self._index.get(entry.name)
                    if known is None or known.signature != _signature(stat):
                        known = self._entry(pathlib.Path(entry.path), stat)
                    index[entry.name] = known
            self._index = index
            return dict(index)

    def listing(self) -> Listing:
        """List every record, oldest first; unreadable ones go to ``problems``, not silence."""
        index = self._scan()
        objects = sorted((entry.summary for entry in index.values() if entry.summary),
                         key=lambda summary: summary.taught_at)
        problems = sorted((name, entry.problem) for name, entry in index.items()
                          if entry.problem)
        return Listing(objects, problems)

    def ids(self) -> List[str]:
        """Return the ids of the readable records, oldest first."""
        return [summary.id for summary in self.listing().objects]

    def most_recent_id(self) -> Optional[str]:
        """Return the id of the most recently taught record, readable or not; None when none.

        An unreadable record counts by when its file was written, so a broken newest record is
        reported, never skipped in favour of an older object.
        """
        index = self._scan()
        if not index:
            return None
        return pathlib.Path(max(index, key=lambda name: index[name].written_at)).stem

    def load(self, object_id: str, expected_weights_sha256: Optional[str] = None,
             feature_dim: Optional[int] = None) -> TaughtObject:
        """Load a record.

        Raises ValueError for a bad id, ObjectNotFound when there is no such record, CorruptObject
        when it cannot be read, and WeightsMismatch when ``expected_weights_sha256`` is given and
        differs from the fingerprint stored with the vector, or ``feature_dim`` is given and
        differs from the vector's length (the loaded model could not compare it).
        """
        path = self._existing(object_id)
        record = self._read_record(path)
        if expected_weights_sha256 and record['weights_sha256'] != expected_weights_sha256:
            raise WeightsMismatch(
                'object %r was taught with network weights %s..., but the loaded weights are '
                '%s...: its feature vector means nothing to this model; teach %r again'
                % (object_id, record['weights_sha256'][:12], expected_weights_sha256[:12],
                   object_id))
        if feature_dim is not None and record['feature_dim'] != feature_dim:
            raise WeightsMismatch(
                'object %r holds a feature of %d values, but the loaded model compares %d: it '
                'was taught at another number of turns or views (give the localizer and the '
                'finder the same turns) or by another model; teach %r again'
                % (object_id, record['feature_dim'], feature_dim, object_id))
        exemplar = cv2.imread(str(self.directory / record['exemplar']), cv2.IMREAD_UNCHANGED)
        if exemplar is None:
            raise CorruptObject('the exemplar image %s of object %r is missing or unreadable: '
                                'teach the object again' % (record['exemplar'], object_id))
        exemplar = _swap_rgb_bgr(exemplar)
        feature = np.frombuffer(base64.b64decode(record['feature']), dtype='<f4')
        return TaughtObject(record['id'], record['label'], feature.astype(np.float32),
                            record['weights_sha256'], exemplar, tuple(record['pixel']),
                            record['taught_at'], record.get('confidence'), _light(record))

    def load_most_recent(self, expected_weights_sha256: Optional[str] = None,
                         feature_dim: Optional[int] = None) -> TaughtObject:
        """Load the most recently taught object; ObjectNotFound when the library is empty.

        A most recent record that cannot be read or was made by other weights raises
        CorruptObject or WeightsMismatch, naming it, rather than falling back to an older
        object, which would silently find the wrong thing.
        """
        object_id = self.most_recent_id()
        if object_id is None:
            raise ObjectNotFound('no object has been taught yet (library %s is empty): point at '
                                 'an object and call teach_object first' % self.directory)
        try:
            return self.load(object_id, expected_weights_sha256, feature_dim)
        except (CorruptObject, WeightsMismatch) as error:
            others = [known for known in self.ids() if known != object_id]
            raise type(error)(
                'the most recently taught object %r cannot be used, and an older one is not '
                'taken in its place: %s; or name one of %s to find' % (
                    object_id, error, ', '.join(others) or 'no other readable objects')
            ) from None

    def rename(self, object_id: str, new_id: str) -> None:
        """Give a record a new id (and its label, where the label was the id).

        Raises ValueError for a bad id, ObjectNotFound, CorruptObject, and ObjectExists when
        ``new_id`` is taken. The new record is committed before the old one goes, so a crash in
        between leaves both, never neither.
        """
        validate_id(new_id)
        path = self._existing(object_id)
        if new_id == object_id:
            return
        taken = ObjectExists('cannot rename %r to %r: an object %r exists already; forget or '
                             'rename it first' % (object_id, new_id, new_id))
        if self._json_path(new_id).exists():
            raise taken
        record = self._read_record(path)
        try:
            png = (self.directory / record['exemplar']).read_bytes()
        except OSError as error:
            raise CorruptObject('the exemplar image %s of object %r cannot be read (%s): teach '
                                'the object again' % (record['exemplar'], object_id,
                                                      error)) from None
        if record['label'] == object_id:
            record['label'] = new_id
        record['id'] = new_id
        try:
            self._write(record, png, exclusive=True)
        except FileExistsError:  # taken since the check above
            raise taken from None
        self.remove(object_id)

    def remove(self, object_id: str) -> None:
        """Delete a record and its exemplar; ObjectNotFound when there is none."""
        self._existing(object_id).unlink()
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
    if record.get('feature_dtype') != '<f4':
        return "feature_dtype is %r, expected '<f4' (little-endian float32)" % (
            record.get('feature_dtype'),)
    dim = record.get('feature_dim')
    if not isinstance(dim, int) or isinstance(dim, bool) or dim < 1 or len(raw) != 4 * dim:
        return 'feature holds %d bytes, expected feature_dim %r float32 values' % (len(raw), dim)
    if not np.all(np.isfinite(np.frombuffer(raw, dtype='<f4'))):
        return 'feature holds values that are not finite (NaN or infinity)'
    confidence = record.get('confidence')
    if confidence is not None and not isinstance(confidence, (int, float)):
        return 'confidence must be a number or null'
    light = record.get('light')
    if light is not None and not _is_light(light):
        return 'light must be [r, g, b] or null'
    return None


def _is_light(light) -> bool:
    """Whether ``light`` is three finite numbers (bool is not a number here)."""
    return (isinstance(light, (list, tuple)) and len(light) == 3
            and all(isinstance(value, (int, float)) and not isinstance(value, bool)
                    and math.isfinite(value) for value in light))


def _light(record: dict) -> Optional[Tuple[float, float, float]]:
    """Return a checked record's light; records written before it was kept have none."""
    light = record.get('light')
    return None if light is None else tuple(float(value) for value in light)
