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

"""The executables' shared entry point: a Ctrl-C while they import ends without a traceback."""

import os
import pathlib
import signal
import subprocess
import sys
import time

from running import Running

from pointing_teach import executables


def test_every_script_is_known_to_the_entry_point():
    scripts = {entry.name for entry in executables.importlib.metadata.entry_points(
        group='console_scripts') if entry.value == 'pointing_teach.executables:main'}
    targets = {entry.name for entry in executables.importlib.metadata.entry_points(
        group=executables.GROUP)}
    assert 'finder' in scripts and scripts == targets


def test_an_unknown_name_is_refused_with_what_to_do(capsys):
    assert executables.main('not-a-node') == 2
    assert 'not a pointing_teach executable; reinstall the package' in capsys.readouterr().err


def test_python_m_runs_an_executable_by_name_and_says_how_without_one():
    named = subprocess.run(executables.command('benchmark') + ['--help'], capture_output=True,
                           text=True, timeout=60)
    assert named.returncode == 0 and named.stdout.startswith('usage: benchmark')
    bare = subprocess.run(executables.command('benchmark')[:-1], capture_output=True, text=True,
                          timeout=60)
    assert bare.returncode == 2
    assert bare.stderr == 'usage: python -m pointing_teach.executables NAME [ARG ...]\n'


def test_ctrl_c_while_the_finder_imports_torch_exits_130_quietly(tmp_path):
    env = dict(os.environ, ROS_HOME=str(tmp_path))
    script = pathlib.Path(sys.executable).with_name('finder')
    # As from a terminal: a shell without job control starts its background jobs with SIGINT
    # ignored, and Python keeps it so until rclpy installs its handlers (after the imports).
    process = subprocess.Popen([str(script)], env=env, stdout=subprocess.PIPE,
                               stderr=subprocess.STDOUT, text=True,
                               preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        # torch alone takes seconds to import, so 0.5 s in, the finder is still importing.
        time.sleep(0.5)
        process.send_signal(signal.SIGINT)
        output, _ = process.communicate(timeout=30)
    finally:
        process.kill()  # a finder left running would answer the next tests' services
    assert process.returncode == executables.INTERRUPTED, output
    assert 'Traceback' not in output and 'KeyboardInterrupt' not in output


def test_sigusr1_prints_every_threads_stack_and_the_node_goes_on(tmp_path):
    env = dict(os.environ, ROS_HOME=str(tmp_path))
    with Running('camera', ['--ros-args', '-p', 'source:=synthetic'], env) as camera:
        camera.wait_for('publishing synthetic', timeout=60.0)
        camera.process.send_signal(signal.SIGUSR1)
        camera.wait_for('Current thread', timeout=30.0)
        camera.process.send_signal(signal.SIGINT)
        assert camera.process.wait(timeout=20) == 0, camera.output
    # Every thread's stack, the main one's from the entry point down.
    assert 'pointing_teach/executables.py' in camera.output
    assert 'Traceback' not in camera.output


def test_a_refused_parameter_override_is_one_line_and_exit_1(tmp_path):
    env = dict(os.environ, ROS_HOME=str(tmp_path))
    script = pathlib.Path(sys.executable).with_name('camera')
    result = subprocess.run([str(script), '--ros-args', '-p', 'source:=synthetic', '-p',
                             'width:=wide'], env=env, capture_output=True, text=True,
                            timeout=60)
    output = result.stdout + result.stderr
    assert result.returncode == 1, output
    assert "error: parameter width refused: Trying to set parameter 'width' to 'wide' of type " \
        "'STRING', expecting type 'INTEGER'; --help lists the parameters" in output
    assert 'Traceback' not in output


def test_the_threads_parameter_sets_the_models_torch_threads(tmp_path):
    env = dict(os.environ, ROS_HOME=str(tmp_path))
    with Running('finder', ['--ros-args', '-p', 'threads:=1', '-p', 'precision:=float32'],
                 env) as finder:
        finder.wait_for('float32 backbone on cpu (1 thread)', timeout=90.0)
        finder.process.send_signal(signal.SIGINT)
        assert finder.process.wait(timeout=20) == 0, finder.output
