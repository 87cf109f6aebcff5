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

"""The ``benchmark`` executable: one subcommand per part of the cell, each printing a table.

Each subcommand lives in a module of this package exposing ``DESCRIPTION``,
``add_arguments(parser)`` and ``run(args) -> int``; the model benchmark is the default.
"""

import argparse
import importlib
import sys
from typing import List, Optional

SUBCOMMANDS = {
    'model': 'pointing_teach.benchmarks.model',
    'codec': 'pointing_teach.benchmarks.codec',
    'dobot': 'pointing_teach.benchmarks.dobot',
    'library': 'pointing_teach.benchmarks.library',
    'console': 'pointing_teach.benchmarks.console',
    'services': 'pointing_teach.benchmarks.services',
    'transport': 'pointing_teach.benchmarks.transport',
    'intrinsics': 'pointing_teach.benchmarks.intrinsics',
    'track': 'pointing_teach.benchmarks.track',
    'track-ros': 'pointing_teach.benchmarks.track_ros',
    'track-cell': 'pointing_teach.benchmarks.track_cell',
    'tables': 'pointing_teach.benchmarks.tables',
}
DEFAULT = 'model'


def main(argv: Optional[List[str]] = None) -> int:
    """Parse ``argv`` and run the chosen benchmark; return its exit status."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] not in SUBCOMMANDS and argv[0] not in ('-h', '--help'):
        argv.insert(0, DEFAULT)
    parser = argparse.ArgumentParser(prog='benchmark', description=__doc__.splitlines()[0])
    subparsers = parser.add_subparsers(dest='target', required=True)
    for name, module_name in SUBCOMMANDS.items():
        module = importlib.import_module(module_name)
        # help is %-formatted by argparse, description is not: one text serves both.
        sub = subparsers.add_parser(name, help=module.DESCRIPTION.replace('%', '%%'),
                                    description=module.DESCRIPTION)
        module.add_arguments(sub)
        sub.set_defaults(run=module.run)
    args = parser.parse_args(argv)
    return args.run(args)


if __name__ == '__main__':
    sys.exit(main())
