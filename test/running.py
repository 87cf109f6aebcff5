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

"""An executable run as a user runs it, its output read as it comes (the signal tests)."""

import os
import pathlib
import subprocess
import sys
import threading
import time
from typing import Dict, List, Optional


class Running:
    """The package's executable ``name`` with ``args``, stdout and stderr read into one text.

    A context manager: leaving it kills the process if it still runs.
    """

    def __init__(self, name: str, args: List[str], env: Optional[Dict[str, str]] = None):
        script = pathlib.Path(sys.executable).with_name(name)
        self.process = subprocess.Popen([str(script), *args], env=env or dict(os.environ),
                                        stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                        text=True)
        self._lines: List[str] = []
        self._reader = threading.Thread(target=lambda: self._lines.extend(self.process.stdout),
                                        daemon=True)
        self._reader.start()

    @property
    def output(self) -> str:
        """What the process has written so far."""
        return ''.join(self._lines)

    def wait_for(self, text: str, timeout: float = 120.0) -> None:
        """Wait for a line with ``text``; fail, showing the output, if the process ends first."""
        deadline = time.monotonic() + timeout
        while not any(text in line for line in self._lines):
            assert self.process.poll() is None and time.monotonic() < deadline, self.output
            time.sleep(0.05)

    def __enter__(self) -> 'Running':
        return self

    def __exit__(self, *exc_info) -> None:
        if self.process.poll() is None:
            self.process.kill()
            self.process.wait(timeout=10)
        self._reader.join(timeout=5.0)
