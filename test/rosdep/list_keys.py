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

"""Print the rosdep keys that resolve for ROS 2 Jazzy on Ubuntu noble, from a rosdistro clone.

    python3 test/rosdep/list_keys.py ROSDISTRO_GIT_DIR [REV] > test/rosdep/jazzy_noble_keys.txt

ROSDISTRO_GIT_DIR is a clone of ros/rosdistro (bare or not). A key resolves as rosdep 0.27
resolves it with the default sources (rosdep/sources.list.d/20-default.list and the jazzy entry
of the rosdistro index):
- a key of rosdep/base.yaml or rosdep/python.yaml (the first file that defines it wins;
  ruby.yaml, the third default rule file, holds only gems) whose rule applies to ubuntu
  noble: an 'ubuntu' (else '*') rule for every version, or its 'noble' (else '*') entry, that
  is not null ("not available"), under any of ubuntu's installers (apt, pip, gem, npm,
  source);
- a package of a repository with a release entry in jazzy/distribution.yaml (rosdep maps it to
  ros-jazzy-NAME), where jazzy releases for noble.
"""

import datetime
import subprocess
import sys
from typing import Dict, Iterable, List, Optional

import yaml

RULE_FILES = ('rosdep/base.yaml', 'rosdep/python.yaml')
DISTRIBUTION_FILE = 'jazzy/distribution.yaml'
OS_NAME, OS_VERSION = 'ubuntu', 'noble'
# rosdep2.platforms.debian.register_ubuntu: the installers a rule may name for ubuntu.
INSTALLERS = ('apt', 'pip', 'gem', 'npm', 'source')
Loader = getattr(yaml, 'CSafeLoader', yaml.SafeLoader)


def resolves(rule: object, os_name: str = OS_NAME, os_version: str = OS_VERSION) -> bool:
    """Return whether a rosdep rule (the value of a key) has a definition for the platform.

    The lookup order of rosdep2.lookup.RosdepDefinition.get_rule_for_platform (REP 111): the
    OS (a missing one falls back to '*'), then an installer or the OS version (a missing one
    falls back to '*'), then an installer; a null anywhere on that path means "not
    available".
    """
    if not isinstance(rule, dict):
        return False
    # A rule for any OS ('*') must name an installer.
    data = rule.get(os_name, rule.get('*') if isinstance(rule.get('*'), dict) else None)
    if isinstance(data, dict) and not any(installer in data for installer in INSTALLERS):
        version = os_version if os_version in data else '*'
        if version not in data:
            return False
        data = data[version]
        if isinstance(data, dict):
            data = next((data[i] for i in INSTALLERS if i in data), data)
    elif isinstance(data, dict):
        data = next(data[i] for i in INSTALLERS if i in data)
    return data is not None


def rule_keys(rule_files: Iterable[Dict[str, object]]) -> List[str]:
    """Return the keys of rule files (in rosdep's source order) that resolve for the platform."""
    first: Dict[str, object] = {}
    for rules in rule_files:
        for key, rule in rules.items():
            first.setdefault(key, rule)
    return [key for key, rule in first.items() if resolves(rule)]


def released_packages(distribution: Dict[str, object]) -> List[str]:
    """Return the packages of the released repositories of a distribution file, if for noble."""
    if OS_VERSION not in distribution.get('release_platforms', {}).get(OS_NAME, []):
        return []
    names = []
    for name, repository in distribution['repositories'].items():
        release = repository.get('release')
        if release:
            names.extend(release.get('packages') or [name])
    return names


def git(git_dir: str, *args: str) -> str:
    """Return the output of a git command in ``git_dir``."""
    return subprocess.run(['git', '-C', git_dir, *args], check=True, capture_output=True,
                          text=True).stdout


def main(argv: Optional[List[str]] = None) -> int:
    """Print the header and the sorted keys."""
    args = sys.argv[1:] if argv is None else argv
    if len(args) not in (1, 2):
        sys.stderr.write('usage: list_keys.py ROSDISTRO_GIT_DIR [REV]\n')
        return 2
    git_dir, revision = args[0], (args[1:] or ['HEAD'])[0]
    commit = git(git_dir, 'rev-parse', revision + '^{commit}').strip()
    committed = git(git_dir, 'show', '-s', '--format=%cs', commit).strip()

    def load(path: str) -> Dict[str, object]:
        return yaml.load(git(git_dir, 'show', '%s:%s' % (commit, path)), Loader=Loader)
    keys = set(rule_keys(load(path) for path in RULE_FILES))
    keys.update(released_packages(load(DISTRIBUTION_FILE)))
    print('# rosdep keys that resolve for ROS 2 Jazzy on Ubuntu noble (%d), one per line.'
          % len(keys))
    print('# Source: ros/rosdistro commit %s (%s), files %s and %s.'
          % (commit, committed, ', '.join(RULE_FILES), DISTRIBUTION_FILE))
    print('# Listed on %s by: python3 test/rosdep/list_keys.py ROSDISTRO_GIT_DIR %s'
          % (datetime.date.today().isoformat(), commit))
    for key in sorted(keys):
        print(key)
    return 0


if __name__ == '__main__':
    sys.exit(main())
