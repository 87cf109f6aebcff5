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

"""The object library: round trip, atomic writes, refusals, sanitized ids, corrupt files."""

import json
import os
import pathlib
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from pointing_teach import library
from pointing_teach.library import (CorruptObject, ObjectExists, ObjectLibrary, ObjectNotFound,
                                    WeightsMismatch)

WEIGHTS_A = library.weights_fingerprint(b'weights A')
WEIGHTS_B = library.weights_fingerprint(b'weights B')
ROOT = pathlib.Path(__file__).resolve().parents[1]


def exemplar(seed: int) -> np.ndarray:
    return np.random.default_rng(seed).integers(0, 256, (40, 30, 3), dtype=np.uint8)


def feature(seed: int) -> np.ndarray:
    return np.random.default_rng(seed).normal(size=64).astype(np.float32)


def save(lib: ObjectLibrary, seed: int, object_id: str = '', weights: str = WEIGHTS_A):
    return lib.save(feature(seed), weights, exemplar(seed), (12.5, 30.0), object_id=object_id,
                    confidence=0.9)


def test_round_trip_is_exact(tmp_path):
    lib = ObjectLibrary(tmp_path)
    saved = lib.save(feature(1), WEIGHTS_A, exemplar(1), (12.5, 30.25), object_id='red_cup',
                     label='red cup', confidence=0.75, light=(120.5, 99.0, 80.25))
    loaded = lib.load('red_cup', WEIGHTS_A)
    assert loaded.id == 'red_cup' and loaded.label == 'red cup'
    assert loaded.feature.dtype == np.float32 and np.array_equal(loaded.feature, feature(1))
    assert np.array_equal(loaded.exemplar, exemplar(1))
    assert loaded.pixel == (12.5, 30.25) and loaded.confidence == 0.75
    assert loaded.light == saved.light == (120.5, 99.0, 80.25)
    assert loaded.weights_sha256 == WEIGHTS_A and loaded.taught_at == saved.taught_at
    # Human-readable metadata, no pickle, and a PNG that views in the right colours.
    record = json.loads((tmp_path / 'red_cup.json').read_text())
    assert record['version'] == 1 and record['feature_dim'] == 64
    assert (tmp_path / record['exemplar']).read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(['red_cup.json',
                                                                 record['exemplar']])


def test_auto_ids_count_up_past_the_highest_even_if_unreadable(tmp_path):
    lib = ObjectLibrary(tmp_path)
    assert save(lib, 1).id == 'object-1'
    assert save(lib, 2).id == 'object-2'
    (tmp_path / 'object-7.json').write_text('garbage')
    assert save(lib, 3).id == 'object-8'
    assert save(lib, 4, object_id='cup').id == 'cup'
    assert save(lib, 5).id == 'object-9'


def test_auto_id_taken_by_a_concurrent_writer_is_not_overwritten(tmp_path, monkeypatch):
    lib = ObjectLibrary(tmp_path)
    save(lib, 1)
    real = lib.next_auto_id
    answers = iter(['object-1'])  # a stale scan: another writer has just taken object-1
    monkeypatch.setattr(lib, 'next_auto_id', lambda: next(answers, None) or real())
    assert save(lib, 2).id == 'object-2'
    assert np.array_equal(lib.load('object-1').feature, feature(1))


def test_resaving_an_id_replaces_it_and_its_exemplar(tmp_path):
    lib = ObjectLibrary(tmp_path)
    save(lib, 1, 'cup')
    save(lib, 2, 'cup')
    assert np.array_equal(lib.load('cup').exemplar, exemplar(2))
    assert len(list(tmp_path.glob('cup.*.png'))) == 1
    assert lib.ids() == ['cup']


def test_records_without_a_light_still_load(tmp_path):
    lib = ObjectLibrary(tmp_path)
    save(lib, 1, 'cup')
    assert lib.load('cup').light is None
    record = json.loads((tmp_path / 'cup.json').read_text())
    del record['light']  # as records written before the light was kept
    (tmp_path / 'cup.json').write_text(json.dumps(record))
    assert lib.load('cup').light is None
    with pytest.raises(ValueError, match='light must be three finite channel levels'):
        lib.save(feature(1), WEIGHTS_A, exemplar(1), (1, 2), light=(1.0, float('nan'), 2.0))


def test_most_recent(tmp_path):
    lib = ObjectLibrary(tmp_path)
    assert lib.most_recent_id() is None
    with pytest.raises(ObjectNotFound, match='no object has been taught yet'):
        lib.load_most_recent()
    save(lib, 1, 'a')
    save(lib, 2, 'b')
    assert lib.most_recent_id() == 'b'
    save(lib, 3, 'a')
    assert lib.most_recent_id() == 'a'
    assert np.array_equal(lib.load_most_recent(WEIGHTS_A).feature, feature(3))


def test_vector_of_other_weights_is_refused(tmp_path):
    lib = ObjectLibrary(tmp_path)
    save(lib, 1, 'cup', weights=WEIGHTS_B)
    with pytest.raises(WeightsMismatch, match="other|teach 'cup' again"):
        lib.load('cup', WEIGHTS_A)
    with pytest.raises(WeightsMismatch):
        lib.load_most_recent(WEIGHTS_A)
    assert lib.load('cup', WEIGHTS_B).weights_sha256 == WEIGHTS_B


@pytest.mark.parametrize('bad', ['../x', '..', '.', '.hidden', 'a/b', '/etc/passwd', '',
                                 'a b', 'cup\n', 'x' * 129, 'é', 'a\\b', 'a*'])
def test_bad_ids_are_refused(tmp_path, bad):
    lib = ObjectLibrary(tmp_path / 'lib')
    with pytest.raises(ValueError, match='not allowed'):
        library.validate_id(bad)
    if bad:  # an empty id means "automatic" when saving
        with pytest.raises(ValueError, match='not allowed'):
            save(lib, 1, bad)
    with pytest.raises(ValueError, match='not allowed'):
        lib.load(bad)
    assert list((tmp_path / 'lib').iterdir()) == []
    assert [p.name for p in tmp_path.iterdir()] == ['lib']


def test_good_ids_are_accepted():
    for good in ['cup', 'red_cup-2', 'v1.2', 'object-12', 'A' * 128, '_x']:
        assert library.validate_id(good) == good


def test_unknown_id_says_what_is_known(tmp_path):
    lib = ObjectLibrary(tmp_path)
    save(lib, 1, 'cup')
    with pytest.raises(ObjectNotFound, match="no taught object 'mug'.*known: cup"):
        lib.load('mug')


def test_corrupt_file_does_not_hide_the_others(tmp_path):
    lib = ObjectLibrary(tmp_path)
    save(lib, 1, 'a')
    save(lib, 2, 'b')
    save(lib, 3, 'c')
    (tmp_path / 'b.json').write_text('{"format": "pointing_teach/object", "versi')
    record = json.loads((tmp_path / 'c.json').read_text())
    record['feature'] = record['feature'][:-8]  # truncated vector
    (tmp_path / 'c.json').write_text(json.dumps(record))
    listing = lib.listing()
    assert [o.id for o in listing.objects] == ['a']
    assert [name for name, _ in listing.problems] == ['b.json', 'c.json']
    assert 'delete it and teach the object again' in listing.problems[0][1]
    with pytest.raises(CorruptObject, match='b.json cannot be read'):
        lib.load('b')
    with pytest.raises(CorruptObject, match='feature holds'):
        lib.load('c')
    assert np.array_equal(lib.load('a').feature, feature(1))


def test_missing_exemplar_is_reported(tmp_path):
    lib = ObjectLibrary(tmp_path)
    save(lib, 1, 'a')
    for png in tmp_path.glob('*.png'):
        png.unlink()
    with pytest.raises(CorruptObject, match='exemplar image .* missing'):
        lib.load('a')


def test_failed_rename_leaves_the_old_record_whole(tmp_path, monkeypatch):
    lib = ObjectLibrary(tmp_path)
    save(lib, 1, 'cup')
    real_replace = os.replace

    def failing_replace(source, target):
        if str(target).endswith('.json'):
            raise OSError('disk pulled')
        real_replace(source, target)

    monkeypatch.setattr(os, 'replace', failing_replace)
    with pytest.raises(OSError, match='disk pulled'):
        save(lib, 2, 'cup')
    monkeypatch.setattr(os, 'replace', real_replace)
    loaded = lib.load('cup')
    assert np.array_equal(loaded.feature, feature(1))
    assert np.array_equal(loaded.exemplar, exemplar(1))
    assert not [p for p in tmp_path.iterdir() if p.name.endswith('.tmp')]


def test_crash_between_write_and_rename_leaves_no_partial_record(tmp_path):
    # A real crash: the process dies (no clean-up runs) after the new JSON is written and synced
    # to its temporary file, before the rename.
    script = textwrap.dedent('''
        import os, sys
        import numpy as np
        from pointing_teach import library
        lib = library.ObjectLibrary(sys.argv[1])
        fp = library.weights_fingerprint(b'w')
        image = np.zeros((8, 8, 3), np.uint8)
        lib.save(np.ones(16, np.float32), fp, image, (1, 2), object_id='cup')
        real = os.replace
        def crash(source, target):
            if str(target).endswith('.json'):
                os._exit(3)
            real(source, target)
        os.replace = crash
        lib.save(np.full(16, 2, np.float32), fp, image + 9, (3, 4), object_id='cup')
    ''')
    result = subprocess.run([sys.executable, '-c', script, str(tmp_path)], cwd=ROOT,
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 3, result.stderr
    leftovers = [p.name for p in tmp_path.iterdir() if p.name.endswith('.tmp')]
    assert leftovers and all(name.startswith('.') for name in leftovers)
    lib = ObjectLibrary(tmp_path)
    assert lib.listing().problems == [] and lib.ids() == ['cup']
    loaded = lib.load('cup')
    assert np.array_equal(loaded.feature, np.ones(16)) and loaded.pixel == (1, 2)
    assert loaded.exemplar.max() == 0


def test_bad_data_is_refused_before_writing(tmp_path):
    lib = ObjectLibrary(tmp_path)
    with pytest.raises(ValueError, match='1-D'):
        lib.save(np.zeros((2, 2)), WEIGHTS_A, exemplar(1), (0, 0))
    with pytest.raises(ValueError, match='finite'):
        lib.save(np.array([1.0, np.nan]), WEIGHTS_A, exemplar(1), (0, 0))
    with pytest.raises(ValueError, match='sha256'):
        lib.save(feature(1), 'abc', exemplar(1), (0, 0))
    with pytest.raises(ValueError, match='uint8'):
        lib.save(feature(1), WEIGHTS_A, exemplar(1).astype(np.float32), (0, 0))
    assert list(tmp_path.iterdir()) == []


def test_remove(tmp_path):
    lib = ObjectLibrary(tmp_path)
    save(lib, 1, 'cup')
    lib.remove('cup')
    assert list(tmp_path.iterdir()) == []
    with pytest.raises(ObjectNotFound):
        lib.remove('cup')


def test_default_directory_is_under_ros_home(monkeypatch, tmp_path):
    monkeypatch.setenv('ROS_HOME', str(tmp_path))
    assert library.default_library_dir() == tmp_path / 'pointing_teach' / 'objects'
    assert ObjectLibrary().directory.is_dir()
    monkeypatch.delenv('ROS_HOME')
    monkeypatch.setenv('HOME', str(tmp_path / 'home'))
    assert library.default_library_dir() == tmp_path / 'home' / '.ros' / 'pointing_teach' / \
        'objects'


def edit_record(path: pathlib.Path, **changes) -> None:
    record = json.loads(path.read_text())
    record.update(changes)
    path.write_text(json.dumps(record))


def test_a_corrupt_newest_record_is_named_not_skipped(tmp_path):
    lib = ObjectLibrary(tmp_path)
    save(lib, 1, 'alpha')
    save(lib, 2, 'beta')
    (tmp_path / 'beta.json').write_text('{"format": "pointing_teach/object", "versi')
    assert lib.most_recent_id() == 'beta'
    with pytest.raises(CorruptObject, match="most recently taught object 'beta'.*beta.json "
                                            'cannot be read.*alpha'):
        lib.load_most_recent(WEIGHTS_A)


def test_a_newest_record_of_other_weights_is_named_not_skipped(tmp_path):
    lib = ObjectLibrary(tmp_path)
    save(lib, 1, 'alpha')
    save(lib, 2, 'beta', weights=WEIGHTS_B)
    with pytest.raises(WeightsMismatch, match="'beta'.*teach 'beta' again.*alpha"):
        lib.load_most_recent(WEIGHTS_A)


def test_a_feature_of_another_length_is_refused_by_name(tmp_path):
    lib = ObjectLibrary(tmp_path)
    lib.save(np.ones(10, np.float32), WEIGHTS_A, exemplar(1), (1, 2), object_id='short')
    with pytest.raises(WeightsMismatch, match="'short' holds a feature of 10 values, but the "
                                              'loaded model compares 64'):
        lib.load('short', WEIGHTS_A, feature_dim=64)
    with pytest.raises(WeightsMismatch, match="'short'"):
        lib.load_most_recent(WEIGHTS_A, feature_dim=64)
    assert lib.load('short', WEIGHTS_A, feature_dim=10).feature.shape == (10,)


@pytest.mark.parametrize('changes, problem', [
    ({'feature_dtype': '<f8'}, "feature_dtype is '<f8'"),
    ({'feature': 'AADAfw=='}, 'not finite'),  # one float32 NaN
    ({'feature_dim': True}, 'expected feature_dim True'),
    ({'confidence': 'high'}, 'confidence must be a number'),
    ({'light': [1.0, 2.0]}, r'light must be \[r, g, b\] or null'),
    ({'light': [1.0, 2.0, True]}, r'light must be \[r, g, b\] or null'),
])
def test_record_fields_are_checked_by_name(tmp_path, changes, problem):
    lib = ObjectLibrary(tmp_path)
    lib.save(np.ones(1, np.float32), WEIGHTS_A, exemplar(1), (1, 2), object_id='cup')
    edit_record(tmp_path / 'cup.json', **changes)
    with pytest.raises(CorruptObject, match=problem):
        lib.load('cup')


def test_an_explicit_label_that_looks_automatic_does_not_move_the_counter(tmp_path):
    lib = ObjectLibrary(tmp_path)
    assert save(lib, 1).id == 'object-1'
    save(lib, 2, 'object-0007')
    assert save(lib, 3).id == 'object-2'
    save(lib, 4, 'object-9')  # spelled as the counter spells it: never overwritten
    assert save(lib, 5).id == 'object-10'


def test_files_are_readable_by_other_users(tmp_path):
    lib = ObjectLibrary(tmp_path / 'objects')
    save(lib, 1, 'cup')
    previous = os.umask(0o022)
    os.umask(previous)
    assert previous == 0o022, 'this test expects the usual umask'
    assert (tmp_path / 'objects').stat().st_mode & 0o777 == 0o755
    modes = {path.name.split('.')[-1]: path.stat().st_mode & 0o777
             for path in (tmp_path / 'objects').iterdir()}
    assert modes == {'json': 0o644, 'png': 0o644}


def test_listing_parses_only_the_records_that_changed(tmp_path, monkeypatch):
    lib = ObjectLibrary(tmp_path)
    for seed in range(5):
        save(lib, seed, 'o%d' % seed)
    parsed = []
    real = ObjectLibrary._read_record
    monkeypatch.setattr(ObjectLibrary, '_read_record',
                        lambda self, path: parsed.append(path.name) or real(self, path))
    assert lib.most_recent_id() == 'o4' and len(parsed) == 5
    parsed.clear()
    assert lib.most_recent_id() == 'o4' and parsed == []
    save(ObjectLibrary(tmp_path), 9, 'o1')  # another writer replaces one record
    assert lib.most_recent_id() == 'o1' and parsed == ['o1.json']
    (tmp_path / 'o2.json').unlink()
    assert 'o2' not in lib.ids()


def test_rename_keeps_the_record_and_refuses_a_taken_id(tmp_path):
    lib = ObjectLibrary(tmp_path)
    before = save(lib, 1, 'cup')
    save(lib, 2, 'mug')
    lib.rename('cup', 'red_cup')
    renamed = lib.load('red_cup', WEIGHTS_A)
    assert renamed.label == 'red_cup' and renamed.taught_at == before.taught_at
    assert np.array_equal(renamed.feature, feature(1))
    assert np.array_equal(renamed.exemplar, exemplar(1))
    assert sorted(p.name.split('.')[0] for p in tmp_path.iterdir()) == [
        'mug', 'mug', 'red_cup', 'red_cup']
    with pytest.raises(ObjectExists, match="'mug' exists already"):
        lib.rename('red_cup', 'mug')
    assert len(list(tmp_path.iterdir())) == 4  # nothing written for the refused rename
    with pytest.raises(ObjectNotFound, match="'cup'.*known: red_cup, mug|known: mug, red_cup"):
        lib.rename('cup', 'x')
    with pytest.raises(ValueError, match='not allowed'):
        lib.rename('mug', '../mug')
    assert np.array_equal(lib.load('mug').feature, feature(2))


def test_a_library_folder_that_cannot_be_made_is_one_clear_error(tmp_path):
    blocker = tmp_path / 'a_file'
    blocker.write_text('not a folder')
    with pytest.raises(library.LibraryError, match='cannot make the object library folder .*'
                       'a_file/objects: Not a directory; choose a folder you may write'):
        ObjectLibrary(blocker / 'objects')
