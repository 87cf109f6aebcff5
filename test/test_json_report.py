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

"""A --json report path is checked before the run and written after it."""

import json
import os

import pytest

from pointing_teach import json_report


def test_a_report_is_written_where_its_folder_is_made(tmp_path):
    path = tmp_path / 'new' / 'folder' / 'report.json'
    json_report.prepare(str(path))
    assert path.parent.is_dir() and not path.exists()  # prepared: nothing written yet
    json_report.write(str(path), {'summary': {'rounds': 2}})
    assert json.loads(path.read_text()) == {'summary': {'rounds': 2}}


@pytest.mark.parametrize('where, why', [
    ('blocker/report.json', 'blocker is a file, not a folder'),
    ('a_folder', 'it is a folder'),
])
def test_a_report_path_that_cannot_be_written_is_refused_before_the_run(tmp_path, where, why):
    (tmp_path / 'blocker').write_text('a file, not a folder')
    (tmp_path / 'a_folder').mkdir()
    with pytest.raises(json_report.ReportPathError,
                       match='cannot write the report .*%s: .*%s; choose a folder you may write'
                       % (where.split('/')[-1], why)):
        json_report.prepare(str(tmp_path / where))


def test_a_report_that_cannot_be_written_at_the_end_is_kept_elsewhere_and_said(tmp_path, capsys):
    path = tmp_path / 'runs' / 'report.json'
    json_report.prepare(str(path))
    path.parent.rmdir()
    path.parent.write_text('made a file while the run ran')
    assert json_report.save(str(path), {'summary': {'rounds': 50}}, 'demo') is False
    error = capsys.readouterr().err
    assert error.startswith('demo: error: cannot write the report %s: ' % path)
    kept = error.split('the report was written to ')[1].split(' instead')[0]
    try:
        assert json.loads(open(kept).read()) == {'summary': {'rounds': 50}}
    finally:
        os.remove(kept)
    assert json_report.save(str(tmp_path / 'report.json'), {'rounds': []}, 'demo') is True
