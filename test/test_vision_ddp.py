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

"""Data-parallel training: two CPU ranks (gloo, started by torchrun) against one process.

Run as a script, this file is the torchrun worker: it trains the tiny model of
test_vision_training on its rank's shard and saves its weights after every step. The
configuration keeps every loss term a mean over the pairs (all targets present, no batch
negatives), so two shards' averaged gradients are the whole batch's.
"""

import dataclasses
import os
import pathlib
import shutil
import socket
import subprocess
import sys
from typing import Dict, List

import pytest
from test_vision_training import easy_generator, TINY
import torch

from pointing_teach.vision import distributed
from pointing_teach.vision.distributed import Ranks
from pointing_teach.vision.train import step_batch, train, TrainConfig

CONFIG = TrainConfig(steps=4, batch_size=8, lr=3e-3, warmup_steps=2, absent_every=0,
                     log_every=2, checkpoint_every=2, curriculum=(), finder_steps=0, threads=1)
RANKS = 2
# A spatial softmax ignores a constant added to its logits, so these biases get a gradient of
# zero but for rounding: Adam scales that noise up to steps of lr, differently in every
# summation order. Every other parameter must agree.
SHIFT_INVARIANT = ('objectness.bias', 'hand_position.bias')


def flat(model: torch.nn.Module) -> Dict[str, torch.Tensor]:
    """Return a copy of the model's parameters."""
    return {name: value.detach().clone() for name, value in model.state_dict().items()}


def worker(out_dir: pathlib.Path) -> None:
    """Train as the rank torchrun made this process; save the weights after every step."""
    ranks, device = distributed.start('cpu')
    snapshots: List[Dict[str, torch.Tensor]] = []

    def keep(step: int, model: torch.nn.Module) -> None:
        snapshots.append(flat(model))
        if ranks.main and step == CONFIG.checkpoint_every + 1:
            # checkpoint.pt still holds step 2; keep it for the resume test
            shutil.copy(out_dir / 'checkpoint.pt', out_dir / 'checkpoint_step2.pt')
    try:
        train(TINY, CONFIG, easy_generator(), str(out_dir), device=device, ranks=ranks,
              on_step=keep)
    finally:
        distributed.stop()
    torch.save(snapshots, out_dir / ('rank%d.pt' % ranks.rank))


def free_port() -> int:
    """Return a TCP port free on 127.0.0.1 now."""
    with socket.socket() as probe:
        probe.bind(('127.0.0.1', 0))
        return probe.getsockname()[1]


def assert_same(first: Dict[str, torch.Tensor], second: Dict[str, torch.Tensor],
                tolerance: float) -> None:
    """Assert two parameter sets agree within ``tolerance`` (absolute and relative).

    Above 0 the tolerance is for another summation order: the shift-invariant biases are
    left out then.
    """
    assert first.keys() == second.keys()
    far = {name: float((first[name] - second[name]).abs().max()) for name in first
           if not torch.allclose(first[name], second[name], rtol=tolerance, atol=tolerance)
           and (tolerance == 0 or name not in SHIFT_INVARIANT)}
    assert not far, far


def test_shards_draw_the_global_batch_between_them() -> None:
    phases = [(CONFIG.steps + 1, easy_generator())]
    whole = step_batch(phases, CONFIG, 3)
    shards = [step_batch(phases, CONFIG, 3, Ranks(rank, RANKS)) for rank in range(RANKS)]
    assert torch.equal(torch.cat([s.exemplar for s in shards]), whole.exemplar)
    assert torch.equal(torch.cat([s.target_xy for s in shards]), whole.target_xy)
    with pytest.raises(ValueError, match='does not split evenly over 3 ranks'):
        Ranks(0, 3).shard(CONFIG.batch_size)


def test_two_gloo_ranks_train_as_one_process_on_the_same_global_batch(tmp_path) -> None:
    run = tmp_path / 'ranks'
    run.mkdir()
    env = dict(os.environ, GLOO_SOCKET_IFNAME='lo', OMP_NUM_THREADS='1')
    command = [sys.executable, '-m', 'torch.distributed.run', '--nproc-per-node', str(RANKS),
               '--master-addr', '127.0.0.1', '--master-port', str(free_port()),
               __file__, str(run)]
    result = subprocess.run(command, env=env, capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stdout + result.stderr
    per_rank = [torch.load(run / ('rank%d.pt' % rank)) for rank in range(RANKS)]
    assert [len(snapshots) for snapshots in per_rank] == [CONFIG.steps] * RANKS
    for first, second in zip(*per_rank):
        assert_same(first, second, 0.0)  # the same all-reduced gradients on every rank

    alone: List[Dict[str, torch.Tensor]] = []
    train(TINY, CONFIG, easy_generator(), on_step=lambda step, model: alone.append(flat(model)))
    for distributed_step, one_process in zip(per_rank[0], alone):
        assert_same(distributed_step, one_process, 1e-5)

    # Rank 0 alone wrote the run's files; its step-2 checkpoint resumes in one process.
    assert sorted(p.name for p in run.iterdir() if p.suffix == '.pt') == [
        'checkpoint.pt', 'checkpoint_step2.pt', 'rank0.pt', 'rank1.pt']
    resumed_dir = tmp_path / 'resumed'
    resumed_dir.mkdir()
    shutil.copy(run / 'checkpoint_step2.pt', resumed_dir / 'checkpoint.pt')
    resumed: List[Dict[str, torch.Tensor]] = []
    train(TINY, CONFIG, easy_generator(), str(resumed_dir), resume=True,
          on_step=lambda step, model: resumed.append(flat(model)))
    assert len(resumed) == CONFIG.steps - CONFIG.checkpoint_every
    assert_same(resumed[-1], alone[-1], 1e-5)


def test_worker_processes_draw_what_the_training_process_draws() -> None:
    config = dataclasses.replace(CONFIG, steps=3)
    results = [train(TINY, dataclasses.replace(config, workers=workers), easy_generator())
               for workers in (0, 2)]
    assert_same(*(flat(result['model']) for result in results), 0.0)


def test_a_process_group_that_cannot_be_joined_is_one_line(monkeypatch) -> None:
    monkeypatch.setenv('WORLD_SIZE', '2')
    monkeypatch.setenv('RANK', '1')
    monkeypatch.delenv('MASTER_ADDR', raising=False)
    with pytest.raises(distributed.DistributedError,
                       match='cannot join the ranks torchrun started .*MASTER_ADDR'):
        distributed.start('cpu')


if __name__ == '__main__':
    worker(pathlib.Path(sys.argv[1]))
