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

"""The one entry point of every executable: it imports the executable's module when run.

Importing torch and rclpy takes seconds, and a Ctrl-C in them would end in a KeyboardInterrupt
traceback from the import itself, before any ``main`` could catch it. Every console script
therefore points here (setup.py); this module imports only the standard library, finds the
executable's own ``module:function`` by its name in the ``pointing_teach.executables``
entry-point group, and turns a Ctrl-C before the node's own signal handling into exit status
130, as a shell reports SIGINT. ``kill -USR1 <pid>`` makes any of them print every thread's
Python stack to stderr and go on: what a node that stopped answering is waiting for (py-spy
cannot read every Python build).
"""

import faulthandler
import importlib.metadata
import os
import signal
import sys
from typing import List, Optional

GROUP = 'pointing_teach.executables'
INTERRUPTED = 130


def main(name: Optional[str] = None) -> int:
    """Run the executable ``name`` (default: the name this process was started by)."""
    name = name or os.path.basename(sys.argv[0])
    try:
        # The process's own stderr, whatever sys.stderr has been replaced by.
        faulthandler.register(signal.SIGUSR1, file=sys.__stderr__, all_threads=True)
    except (AttributeError, OSError, ValueError):  # no stderr with a file descriptor
        pass
    try:
        (entry,) = importlib.metadata.entry_points(group=GROUP, name=name) or [None]
        if entry is None:
            print('error: %r is not a pointing_teach executable; reinstall the package '
                  '(pip install -e . or colcon build)' % name, file=sys.stderr)
            return 2
        quit_on_interrupt = signal.getsignal(signal.SIGINT) is signal.default_int_handler
        if quit_on_interrupt:
            signal.signal(signal.SIGINT, _exit_interrupted)
        try:
            run = entry.load()
        finally:
            if quit_on_interrupt:
                signal.signal(signal.SIGINT, signal.default_int_handler)
        return run()
    except KeyboardInterrupt:
        return INTERRUPTED


def command(name: str) -> List[str]:
    """Return the command line that runs the executable ``name`` in a process of its own.

    It runs this interpreter on this module, so it works wherever the package imports, whether
    or not the console scripts lie beside the interpreter (a venv's bin/, colcon's lib/).
    """
    return [sys.executable, '-m', 'pointing_teach.executables', name]


def _exit_interrupted(signum: int, frame: object) -> None:
    """End the process at once with status 130: a Ctrl-C while the imports run.

    A KeyboardInterrupt raised there can surface inside an extension module's C++ (pybind11
    checks for signals while it builds a module) that cannot pass it on: "terminate called
    after throwing an instance of 'pybind11::error_already_set'", and the process aborts
    (a Ctrl-C half a second after the finder started met it once in CI). Nothing has
    started yet that would need stopping.
    """
    os._exit(INTERRUPTED)


if __name__ == '__main__':
    # python -m pointing_teach.executables NAME [ARG ...]: the executable NAME, as the console
    # script NAME would run it (see command).
    if len(sys.argv) < 2:
        print('usage: python -m pointing_teach.executables NAME [ARG ...]', file=sys.stderr)
        sys.exit(2)
    sys.argv = sys.argv[1:]
    sys.exit(main())
