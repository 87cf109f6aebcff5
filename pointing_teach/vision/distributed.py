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

"""Data-parallel training over the processes torchrun starts (torch.distributed).

Under ``torchrun`` (WORLD_SIZE, RANK and LOCAL_RANK set) :func:`start` joins the process
group: NCCL when the ranks train on GPUs, each on the GPU of its LOCAL_RANK, gloo on CPUs.
Without torchrun it is one process and nothing is initialised. The global batch of a step
is split in equal shards, one per rank, each drawn from the same sample indices an
undistributed run would use (``train.step_batch``), so neither the data nor a checkpoint
depends on the number of ranks.
"""

import datetime
import os
from dataclasses import dataclass
from typing import Dict, Tuple

import torch
import torch.distributed as dist

from pointing_teach.vision.devices import DeviceError, resolve_device

# Longest wait of a collective for the slowest rank: rank 0 alone writes checkpoints and
# TensorBoard images meanwhile, seconds at most; a rank gone for this long is not coming.
COLLECTIVE_TIMEOUT = datetime.timedelta(minutes=10)


class DistributedError(ValueError):
    """The process group cannot be joined, or lost a rank; the message says what happened."""


@dataclass(frozen=True)
class Ranks:
    """This process's place among the training processes (one process: rank 0 of 1)."""

    rank: int = 0
    world_size: int = 1

    @property
    def main(self) -> bool:
        """Whether this process writes the run's files (rank 0)."""
        return self.rank == 0

    def shard(self, batch_size: int) -> Tuple[int, int]:
        """Return (offset, size) of this rank's share of a global batch of ``batch_size``."""
        if batch_size % self.world_size:
            raise ValueError('--batch-size %d (the global batch) does not split evenly over %d '
                             'ranks: use a multiple of %d' % (batch_size, self.world_size,
                                                              self.world_size))
        size = batch_size // self.world_size
        return self.rank * size, size


def launched() -> bool:
    """Whether torchrun (or another launcher of its protocol) started this process."""
    return int(os.environ.get('WORLD_SIZE', '1')) > 1


def start(device_name: str) -> Tuple[Ranks, torch.device]:
    """Join the process group if torchrun started this process; return (ranks, device).

    ``device_name`` is a :func:`.devices.resolve_device` name. Under torchrun a GPU run puts
    each rank on the GPU of its LOCAL_RANK, so ``cuda:N`` is refused there.
    """
    device = resolve_device(device_name)
    if not launched():
        return Ranks(), device
    if device.type == 'cuda':
        if ':' in str(device_name):
            raise DeviceError('under torchrun every rank trains on the GPU of its LOCAL_RANK: '
                              'give --device cuda (or auto), not %s' % device_name)
        device = torch.device('cuda', int(os.environ.get('LOCAL_RANK', '0')))
        resolve_device(str(device))  # a LOCAL_RANK beyond this machine's GPUs: one line
        torch.cuda.set_device(device)
    try:
        dist.init_process_group('nccl' if device.type == 'cuda' else 'gloo',
                                timeout=COLLECTIVE_TIMEOUT)
    except (RuntimeError, ValueError) as error:  # a missing variable, an unreachable store
        raise DistributedError('cannot join the ranks torchrun started (%s): start train '
                               'with torchrun, or without WORLD_SIZE set'
                               % str(error).splitlines()[0]) from None
    return Ranks(dist.get_rank(), dist.get_world_size()), device


def stop() -> None:
    """Leave the process group, if this process joined one."""
    if dist.is_initialized():
        dist.destroy_process_group()


def backend() -> str:
    """Return the process group's backend, or 'none' for one process."""
    return str(dist.get_backend()) if dist.is_initialized() else 'none'


def mean_over_ranks(values: Dict[str, float], device: torch.device) -> Dict[str, float]:
    """Return each value averaged over the ranks (the same keys on every rank)."""
    if not dist.is_initialized():
        return values
    keys = sorted(values)
    stacked = torch.tensor([values[key] for key in keys], dtype=torch.float64, device=device)
    dist.all_reduce(stacked)
    return {key: float(value) / dist.get_world_size() for key, value in zip(keys, stacked)}
