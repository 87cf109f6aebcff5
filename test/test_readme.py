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

"""The README's two fresh-machine commands and what CI runs stay the same."""

import pathlib
import re

ROOT = pathlib.Path(__file__).resolve().parents[1]


def _readme_commands():
    blocks = re.findall(r'```bash\n(.*?)```', (ROOT / 'README.md').read_text(), re.S)
    return [block.strip().splitlines()[-1] for block in blocks[:2]]


def test_ci_runs_readme_command_two_exactly():
    ci_last_line = (ROOT / '.ci' / 'run').read_text().strip().splitlines()[-1]
    assert _readme_commands()[1] == ci_last_line


def test_readme_command_one_sets_up_the_same_way_and_runs_the_demo():
    setup_one, setup_two = (command.split(' && .venv/bin/pip install -q -c')[0]
                            for command in _readme_commands())
    assert setup_one == setup_two
    assert _readme_commands()[0].endswith(
        '.venv/bin/demo --rounds 10 --json demo_output/report.json')
