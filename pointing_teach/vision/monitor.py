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

"""What a training run shows while it runs and leaves behind: progress, TensorBoard, curves.

The tools are those PyTorch users know, from the ``train`` extra (``pip install -e
'.[train]'``): a tqdm bar on a terminal (plain lines every N steps on a pipe or in CI),
TensorBoard event files in the run folder (``tensorboard --logdir runs/``), and the curves drawn
with matplotlib. They are imported only here and only when used, so the package and its nodes
import without them.
"""

import importlib
import time
from typing import Dict, List, Optional, Sequence, TextIO, Tuple

import numpy as np

# The modules of the ``train`` extra (setup.py), by the names they are imported by.
TRAIN_TOOLS = ('tqdm', 'matplotlib', 'tensorboard')
# The history's keys, as (TensorBoard tag, curve label), by panel of the curves.
LOSSES = {'loss': ('loss/total', 'total'), 'direction': ('loss/direction', 'direction'),
          'finder_ce': ('loss/finder_ce', 'finder cross-entropy'),
          'negative_ce': ('loss/negative_ce', 'batch negatives')}
ACCURACIES = {'teach_acc': ('accuracy/teach', 'teach'), 'find_acc': ('accuracy/find', 'find'),
              'presence_acc': ('accuracy/presence', 'presence')}
LEARNING_RATE = {'lr': ('learning_rate', 'learning rate')}


def missing_train_tools() -> List[str]:
    """Return the modules of the ``train`` extra that cannot be imported."""
    missing = []
    for module in TRAIN_TOOLS:
        try:
            importlib.import_module(module)
        except ImportError:
            missing.append(module)
    return missing


class Progress:
    """A tqdm bar when ``stream`` is a terminal; otherwise a plain line every ``every`` steps.

    The bar shows the steps, the rate, the ETA, the running loss and accuracies; the lines
    show those and the loss terms, for logs that a bar's carriage returns would garble.
    """

    def __init__(self, total: int, stream: Optional[TextIO], every: int,
                 initial: int = 0) -> None:
        """Report to ``stream`` (None = silent); a resumed run starts at step ``initial``."""
        self.total, self.stream, self.every, self.initial = total, stream, every, initial
        self.start = time.monotonic()
        self.bar = None
        if stream is not None and stream.isatty():
            from tqdm import tqdm
            # The width is the terminal's at the start (unbounded where it reports none).
            self.bar = tqdm(total=total, initial=initial, file=stream, unit='step')

    def update(self, step: int, values: Dict[str, float]) -> None:
        """Show the state after ``step`` (0-based)."""
        if self.bar is not None:
            # The loss and the accuracies only: the loss terms would squeeze out the bar.
            accuracies = ['%s %.1f%%' % (label, values[key])
                          for key, (_, label) in ACCURACIES.items() if key in values]
            self.bar.set_postfix_str(' '.join(['loss %.4g' % values['loss']] + accuracies),
                                     refresh=False)
            self.bar.update(1)
        elif self.stream is not None and ((step + 1) % self.every == 0
                                          or step + 1 == self.total):
            rate = (step + 1 - self.initial) / max(time.monotonic() - self.start, 1e-9)
            eta = (self.total - step - 1) / max(rate, 1e-9)
            self.stream.write('step %d/%d %s %.2f it/s ETA %d:%02d\n' % (
                step + 1, self.total, ' '.join('%s %.4g' % item for item in values.items()), rate,
                eta // 60, eta % 60))
            self.stream.flush()

    def close(self) -> None:
        """End the bar's line."""
        if self.bar is not None:
            self.bar.close()


class TensorBoardLog:
    """TensorBoard event files of a run: its history's scalars, sample predictions as images."""

    def __init__(self, log_dir: str, first_step: int = 0) -> None:
        """Write into ``log_dir``; a resumed run drops what an earlier one logged after it."""
        from torch.utils.tensorboard import SummaryWriter
        self.writer = SummaryWriter(log_dir, purge_step=first_step or None, flush_secs=30)

    def record(self, record: Dict[str, float]) -> None:
        """Log a history record: the running means up to its ``step``."""
        for key, (tag, _) in {**LOSSES, **ACCURACIES, **LEARNING_RATE}.items():
            if key in record:
                self.writer.add_scalar(tag, record[key], record['step'])

    def image(self, tag: str, image_rgb: np.ndarray, step: int) -> None:
        """Log an (H, W, 3) uint8 RGB image and write it out, so a live board shows it."""
        self.writer.add_image(tag, image_rgb, step, dataformats='HWC')
        self.writer.flush()

    def close(self) -> None:
        """Write out and close the event file."""
        self.writer.close()


def plot_curves(history: List[Dict[str, float]], path: str,
                boundaries: Sequence[Tuple[int, str]] = ()) -> None:
    """Write the losses, running accuracies and learning rate of a history as a PNG.

    ``boundaries`` are (step, name of the phase that starts there); each is marked by a dashed
    line across the panels and named in the first.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.ticker import FuncFormatter, LogFormatter

    figure = Figure(figsize=(13, 3.8), layout='constrained')
    FigureCanvasAgg(figure)
    axes = figure.subplots(1, 3)
    steps = [record['step'] for record in history]
    panels = ((LOSSES, 'loss (running mean)', True),
              (ACCURACIES, 'accuracy on the training batches (running mean, %)', False),
              (LEARNING_RATE, 'learning rate', True))
    for ax, (series, title, log) in zip(axes, panels):
        for key, (_, label) in series.items():
            if history and key in history[-1]:
                ax.plot([s for s, r in zip(steps, history) if key in r],
                        [r[key] for r in history if key in r], label=label, linewidth=1.2)
        ax.set_title(title, fontsize=10)
        ax.set_xlabel('step')
        ax.xaxis.set_major_formatter(FuncFormatter(lambda x, _: '{:,.0f}'.format(x)))
        if log:
            ax.set_yscale('log')
            # Plain numbers (0.6, 2, 0.001) rather than powers like 6 x 10^0; minor ticks are
            # labelled only where the axis spans too few decades to read without them.
            ax.yaxis.set_major_formatter(LogFormatter())
            ax.yaxis.set_minor_formatter(LogFormatter(labelOnlyBase=False))
        ax.grid(True, which='major', alpha=0.3)
        for step, _ in boundaries:
            ax.axvline(step, color='0.4', linestyle='--', linewidth=0.8)
        if len(series) > 1:
            ax.legend(fontsize=8, loc='best')
    axes[1].set_ylim(0, 100)
    for step, name in boundaries:
        axes[0].annotate(name, (step, 1.0), xycoords=('data', 'axes fraction'),
                         xytext=(2, -4), textcoords='offset points', rotation=90, va='top',
                         fontsize=7, color='0.25',
                         bbox={'boxstyle': 'square,pad=0.15', 'fc': 'white', 'ec': 'none',
                               'alpha': 0.8})
    figure.savefig(path, dpi=110)
