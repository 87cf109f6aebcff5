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

"""colcon builds the package, and its executables resolve and run as `ros2 run` finds them."""

import importlib.metadata
import os
import pathlib
import signal
import subprocess
import sys
import sysconfig

import pytest
from sensor_msgs.msg import Image

ROOT = pathlib.Path(__file__).resolve().parents[1]
# The executables of the architecture's contract table.
ARCHITECTURE_EXECUTABLES = {
    'camera', 'localizer', 'finder', 'calibration', 'dobot', 'dobot_emulator', 'sim_cell',
    'console', 'cell', 'demo', 'train', 'evaluate', 'benchmark'}
# Beyond the architecture's table: the photo cut-out helper of docs/own_data.md (issue 19).
EXTRA_EXECUTABLES = {'cutout'}


@pytest.fixture(scope='module')
def colcon_install(tmp_path_factory) -> pathlib.Path:
    """Build the package with colcon into a temporary prefix; return the install base."""
    base = tmp_path_factory.mktemp('colcon')
    colcon = pathlib.Path(sys.executable).with_name('colcon')
    result = subprocess.run(
        [str(colcon), '--log-base', str(base / 'log'), 'build', '--base-paths', str(ROOT),
         '--packages-select', 'pointing_teach', '--build-base', str(base / 'build'),
         '--install-base', str(base / 'install')],
        cwd=base, capture_output=True, text=True, timeout=240)
    assert result.returncode == 0, result.stdout + result.stderr
    return base / 'install'


@pytest.fixture
def sourced(colcon_install, monkeypatch) -> pathlib.Path:
    """Set the environment `source install/setup.bash` would; return the package prefix."""
    prefix = colcon_install / 'pointing_teach'
    site = sysconfig.get_path('purelib', vars={'base': str(prefix)})
    monkeypatch.setenv('AMENT_PREFIX_PATH', os.pathsep.join(
        [str(prefix)] + [p for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep)
                         if p]))
    monkeypatch.setenv('PYTHONPATH', os.pathsep.join([site, os.environ.get('PYTHONPATH', '')]))
    return prefix


def _console_scripts(prefix: pathlib.Path):
    site = sysconfig.get_path('purelib', vars={'base': str(prefix)})
    (dist,) = importlib.metadata.distributions(path=[site], name='pointing_teach')
    return {ep.name for ep in dist.entry_points if ep.group == 'console_scripts'}


def test_install_layout_is_what_ros_expects(sourced):
    from ament_index_python.packages import get_package_prefix, get_package_share_directory

    assert pathlib.Path(get_package_prefix('pointing_teach')) == sourced
    share = pathlib.Path(get_package_share_directory('pointing_teach'))
    assert (share / 'package.xml').is_file()
    assert (sourced / 'share/ament_index/resource_index/packages/pointing_teach').is_file()
    for config in (ROOT / 'config').glob('*.yaml'):
        assert (share / 'config' / config.name).is_file()
    site = pathlib.Path(sysconfig.get_path('purelib', vars={'base': str(sourced)}))
    for page in ('index.html', 'console.js', 'console.css'):  # what the console serves
        assert (site / 'pointing_teach' / 'console' / 'static' / page).is_file(), page
    scripts = _console_scripts(sourced)
    assert scripts == ARCHITECTURE_EXECUTABLES | EXTRA_EXECUTABLES
    for name in scripts:
        assert os.access(sourced / 'lib' / 'pointing_teach' / name, os.X_OK), name


def test_ros2_run_camera_publishes(sourced, ros_context, executor, spin_until):
    import rclpy
    from ament_index_python.packages import get_package_prefix
    from rclpy.qos import qos_profile_sensor_data

    executable = pathlib.Path(get_package_prefix('pointing_teach')) / 'lib/pointing_teach/camera'
    node = rclpy.create_node('listener', context=ros_context)
    received = []
    node.create_subscription(Image, 'image_raw', received.append, qos_profile_sensor_data)
    executor.add_node(node)
    process = subprocess.Popen(
        [str(executable), '--ros-args', '-p', 'source:=synthetic', '-p', 'width:=64',
         '-p', 'height:=48'], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        assert spin_until(lambda: received or process.poll() is not None, timeout=30.0)
        assert received, 'camera exited early:\n' + process.communicate()[0]
        assert (received[0].width, received[0].height) == (64, 48)
    finally:
        process.send_signal(signal.SIGINT)
        output = process.communicate(timeout=20)[0]
    assert process.returncode == 0, output


def test_ros2_run_camera_with_a_missing_source_fails_clearly(sourced):
    from ament_index_python.packages import get_package_prefix

    executable = pathlib.Path(get_package_prefix('pointing_teach')) / 'lib/pointing_teach/camera'
    result = subprocess.run(
        [str(executable), '--ros-args', '-p', 'source:=/dev/video-missing', '-p',
         'open_retry_s:=0.0'], capture_output=True, text=True, timeout=60)
    assert result.returncode == 1
    assert 'cannot open camera /dev/video-missing' in result.stdout + result.stderr
    assert 'Traceback' not in result.stdout + result.stderr
