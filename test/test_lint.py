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

"""Lint as ROS packages have it: flake8 (99 columns, single quotes), pep257, licence headers."""

import pathlib
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parents[1]
SOURCE_DIRS = ['pointing_teach', 'test', 'launch', 'docs']
HEADER = (ROOT / 'pointing_teach' / '__init__.py').read_text().splitlines()[:13]


def _python_files():
    files = [ROOT / 'setup.py']
    for folder in SOURCE_DIRS:
        files.extend(sorted((ROOT / folder).rglob('*.py')))
    return files


def _run(*command: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, '-m', *command], cwd=ROOT, capture_output=True,
                          text=True, timeout=240)


def test_flake8():
    existing = [str(ROOT / d) for d in SOURCE_DIRS if (ROOT / d).exists()]
    result = _run('flake8', str(ROOT / 'setup.py'), *existing)
    assert result.returncode == 0, 'flake8 found problems:\n' + result.stdout + result.stderr


def test_pep257():
    result = _run('pydocstyle', *(str(ROOT / d) for d in ('pointing_teach',)))
    assert result.returncode == 0, 'pep257 found problems:\n' + result.stdout + result.stderr


def test_every_source_file_carries_the_licence_header():
    assert (ROOT / 'LICENSE').read_text().lstrip().startswith('Apache License')
    missing = [str(path.relative_to(ROOT)) for path in _python_files()
               if path.read_text().splitlines()[:13] != HEADER]
    assert not missing, 'files without the Apache-2.0 header: %s' % ', '.join(missing)
