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

"""The JSON reports of ``demo``, ``evaluate`` and ``benchmark tables``: checked, then written.

A run takes minutes to hours; a ``--json`` path that cannot be written is refused before it
starts, not with a traceback after it, when its figures would be lost. Where the path fails
only at the end (its folder removed meanwhile, the disk full), the report goes to a file in the
temporary folder instead, and the error names that file.
"""

import json
import os
import sys
import tempfile
from typing import Any


class ReportPathError(ValueError):
    """The report cannot be written there; the message says where and what to do."""


def prepare(path: str) -> None:
    """Make the report's folder; raise ReportPathError where it cannot hold the report."""
    folder = os.path.dirname(os.path.abspath(path))
    existing = folder
    while not os.path.exists(existing):
        existing = os.path.dirname(existing)
    problem = ('%s is a file, not a folder' % existing if not os.path.isdir(existing)
               else 'it is a folder' if os.path.isdir(path) else '')
    if not problem:
        try:
            os.makedirs(folder, exist_ok=True)
        except OSError as error:
            problem = error.strerror or str(error)
    if not problem and not os.access(folder, os.W_OK):
        problem = 'its folder is not writable'
    if problem:
        raise ReportPathError('cannot write the report %s: %s; choose a folder you may write'
                              % (path, problem))


def write(path: str, report: Any) -> None:
    """Write ``report`` to ``path`` as indented JSON, its folder made where missing.

    Raises ReportPathError where that fails, after writing the report to a file in the
    temporary folder instead; the message names both.
    """
    try:
        prepare(path)
        _dump(path, report)
        return
    except (ReportPathError, OSError) as error:
        problem = str(error)
    descriptor, kept = tempfile.mkstemp(prefix='pointing_teach-report-', suffix='.json')
    os.close(descriptor)
    _dump(kept, report)
    raise ReportPathError('%s; the report was written to %s instead' % (problem, kept))


def save(path: str, report: Any, program: str) -> bool:
    """:func:`write` the report; where that fails, say so as ``program`` and return False."""
    try:
        write(path, report)
    except ReportPathError as error:
        sys.stderr.write('%s: error: %s\n' % (program, error))
        return False
    return True


def _dump(path: str, report: Any) -> None:
    with open(path, 'w', encoding='utf-8') as stream:
        json.dump(report, stream, indent=1)
