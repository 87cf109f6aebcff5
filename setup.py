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

from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'pointing_teach'

# Executables of the architecture table: (name, module:function).
EXECUTABLES = [
    ('camera', 'pointing_teach.nodes.camera_node:main'),
    ('localizer', 'pointing_teach.nodes.localizer_node:main'),
    ('finder', 'pointing_teach.nodes.finder_node:main'),
    ('calibration', 'pointing_teach.nodes.calibration_node:main'),
    ('dobot', 'pointing_teach.nodes.dobot_node:main'),
    ('dobot_emulator', 'pointing_teach.robot.emulator:main'),
    ('sim_cell', 'pointing_teach.nodes.sim_cell_node:main'),
    ('console', 'pointing_teach.nodes.console_node:main'),
    ('cell', 'pointing_teach.nodes.cell:main'),
    ('demo', 'pointing_teach.nodes.demo:main'),
    ('train', 'pointing_teach.vision.train:main'),
    ('evaluate', 'pointing_teach.vision.evaluate:main'),
    ('benchmark', 'pointing_teach.benchmarks.cli:main'),
    ('cutout', 'pointing_teach.vision.cutout:main'),
]

ROS_WHEELS = ['ros-jazzy-rclpy[fastrtps]>=7.1', 'ros-jazzy-common-interfaces>=5.3']

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'test.*']),
    package_data={PACKAGE: ['vision/weights/*', 'vision/assets/*', 'nodes/samples/*',
                            'console/static/*', 'nodes/*.xml']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
        ('share/' + PACKAGE, ['package.xml']),
        ('share/' + PACKAGE + '/config', glob('config/*.yaml')),
        ('share/' + PACKAGE + '/launch', glob('launch/*.launch.py')),
    ],
    python_requires='>=3.10',
    install_requires=[
        'setuptools',
        'numpy',
        'opencv-python-headless',
        'pyserial',
        'torch',
        'fonttools',
        'PyYAML',
    ],
    extras_require={
        # A machine without a ROS 2 install gets rclpy and the messages from PyPI wheels.
        'ros': ROS_WHEELS,
        # The training tools PyTorch users know (pointing_teach/vision/monitor.py); the nodes
        # do without them.
        'train': ['tqdm', 'matplotlib', 'tensorboard'],
        # The operator's web console (the console node, started by cell and the launch file).
        'console': ['aiohttp>=3.9'],
        'test': ['pytest', 'pytest-timeout', 'hypothesis', 'flake8', 'flake8-quotes',
                 'pydocstyle', 'colcon-common-extensions', 'ros-jazzy-ament-index-python',
                 'playwright'],
    },
    zip_safe=True,
    maintainer='pointing_teach maintainers',
    maintainer_email='maintainers@pointing-teach.invalid',
    description='Teach a robot cell a new object by pointing at it; find it; pick it.',
    license='Apache-2.0',
    entry_points={
        # Every script starts in pointing_teach.executables, which imports the target itself
        # so that a Ctrl-C during the imports ends quietly (see that module).
        'console_scripts': ['%s = pointing_teach.executables:main' % name
                            for name, _ in EXECUTABLES],
        'pointing_teach.executables': ['%s = %s' % (name, target) for name, target in EXECUTABLES],
    },
)
