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

"""Training shows what PyTorch users expect: a tqdm bar, TensorBoard logs, matplotlib curves."""

import fcntl
import os
import pty
import struct
import subprocess
import sys
import termios
import threading

import numpy as np
from PIL import Image
import pytest
from test_vision_training import easy_generator, TINY

from pointing_teach.vision import train as train_cli
from pointing_teach.vision.monitor import plot_curves, Progress
from pointing_teach.vision.scenes import SceneConfig
from pointing_teach.vision.train import phase_boundaries, train, TrainConfig

VALUES = {'loss': 0.5, 'direction': 2.25, 'teach_acc': 75.0}


def _report(stream, steps: int = 30, every: int = 10) -> None:
    progress = Progress(steps, stream, every)
    for step in range(steps):
        progress.update(step, VALUES)
    progress.close()
    stream.close()


def _read_all(fd: int, into: list) -> None:
    while True:
        try:
            chunk = os.read(fd, 4096)
        except OSError:  # the pty's other end closed
            return
        if not chunk:
            return
        into.append(chunk)


def test_progress_on_a_terminal_is_a_tqdm_bar() -> None:
    master, slave = pty.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack('HHHH', 40, 120, 0, 0))  # rows, columns
    received = []
    reader = threading.Thread(target=_read_all, args=(master, received))
    reader.start()
    _report(os.fdopen(slave, 'w'))
    reader.join(timeout=10)
    os.close(master)
    screen = b''.join(received).decode()
    assert '\r' in screen and '30/30' in screen and 'step/s' in screen, screen
    assert 'loss 0.5 teach 75.0%' in screen
    assert 'step 10/30' not in screen  # no plain lines


def test_progress_on_a_pipe_is_a_line_every_n_steps() -> None:
    read_end, write_end = os.pipe()
    _report(os.fdopen(write_end, 'w'))
    with os.fdopen(read_end) as stream:
        lines = stream.read().splitlines()
    assert [line.split(' loss')[0] for line in lines] == ['step 10/30', 'step 20/30',
                                                          'step 30/30']
    assert all('loss 0.5 direction 2.25 teach_acc 75 ' in line and ' it/s ETA ' in line
               for line in lines)


def test_phase_boundaries_name_the_curriculum_and_the_finder_phase() -> None:
    assert phase_boundaries(TrainConfig(), SceneConfig()) == [
        (2500, 'exemplars: 1 distractor'), (4000, 'exemplars: 1-3 distractors'),
        (8000, 'finder phase')]
    assert phase_boundaries(TrainConfig(steps=100, curriculum=(), finder_steps=0),
                            SceneConfig()) == []


@pytest.fixture(scope='module')
def tiny_run(tmp_path_factory):
    """Train a tiny model for 30 steps into a run folder; return (folder, config, result)."""
    # No rosdep key installs tensorboard from apt: colcon test on a ROS install may lack it.
    pytest.importorskip('tensorboard')
    folder = tmp_path_factory.mktemp('run')
    config = TrainConfig(steps=30, batch_size=4, warmup_steps=2, log_every=10, sample_every=15,
                         curriculum=((10, (0, 0)),), finder_steps=10, finder_warmup_steps=2)
    return folder, config, train(TINY, config, easy_generator(), str(folder))


def test_a_run_writes_tensorboard_scalars_and_sample_images(tiny_run) -> None:
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    folder, _, result = tiny_run
    events = EventAccumulator(str(folder), size_guidance={'scalars': 0, 'images': 0})
    events.Reload()
    history = result['history']
    for tag, key in (('loss/total', 'loss'), ('loss/direction', 'direction'),
                     ('accuracy/teach', 'teach_acc'), ('accuracy/find', 'find_acc'),
                     ('accuracy/presence', 'presence_acc'), ('learning_rate', 'lr')):
        logged = events.Scalars(tag)
        assert [e.step for e in logged] == [10, 20, 30], tag
        assert [e.value for e in logged] == pytest.approx([r[key] for r in history],
                                                          rel=1e-6), tag
    assert [e.step for e in events.Scalars('loss/finder_ce')] == [30]  # the finder phase's
    images = events.Images('samples')
    assert [e.step for e in images] == [15, 30]
    assert (images[0].width, images[0].height) == (6 * 98, 18 + 4 * 98)


def test_the_curves_are_a_matplotlib_figure(tiny_run, tmp_path) -> None:
    _, config, result = tiny_run
    path = tmp_path / 'curves.png'
    plot_curves(result['history'], str(path), phase_boundaries(config, SceneConfig()))
    with Image.open(path) as image:
        assert image.info['Software'].startswith('Matplotlib')
        assert image.size == (1430, 418)
        pixels = np.asarray(image.convert('L'))
    assert (pixels < 128).mean() > 0.01  # axes, text and curves were drawn


def test_without_the_train_tools_the_package_imports_and_train_says_what_to_install(
        capsys) -> None:
    blocked = ('tqdm', 'matplotlib', 'tensorboard')
    script = ('import importlib, pkgutil, sys\n'
              'sys.modules.update(dict.fromkeys(%r))\n'
              'import pointing_teach\n'
              'for module in pkgutil.walk_packages(pointing_teach.__path__, "pointing_teach."):\n'
              '    importlib.import_module(module.name)\n'
              'from pointing_teach.vision import train\n'
              'sys.exit(train.main(["--out", sys.argv[1]]))\n' % (blocked,))
    result = subprocess.run([sys.executable, '-c', script, os.devnull], capture_output=True,
                            text=True, timeout=120)
    assert result.returncode == 1, result.stderr
    assert result.stderr == (
        'train: error: the training tools are not installed (tqdm, matplotlib, tensorboard): '
        "run pip install -e '.[train]' in the checkout, or pip install tqdm matplotlib "
        'tensorboard\n')
    # With the tools installed, train goes on to its other checks.
    assert train_cli.main(['--out', os.devnull, '--steps', '0']) == 1
    assert capsys.readouterr().err.startswith('train: error: --steps')
