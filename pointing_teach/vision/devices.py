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

"""Which torch device the model runs on: ``auto``, ``cpu``, ``cuda`` or ``cuda:N``.

``train``, ``evaluate``, ``benchmark model`` (``--device``) and the localizer and finder
(``device`` parameter) name it the same way. Weights files hold CPU tensors and are read with
``map_location='cpu'`` before the network moves, so a file trained on a GPU loads anywhere.
"""

import re

import torch
from torch import nn

DEVICE_CHOICES = 'auto, cpu, cuda or cuda:N'
DEFAULT_DEVICE = 'auto'


class DeviceError(ValueError):
    """A device name that is malformed or names hardware this machine lacks; one line."""


def resolve_device(name: str) -> torch.device:
    """Return the torch device ``name`` means; 'auto' is the first CUDA GPU if any, else the CPU.

    Raises :class:`DeviceError` for a malformed name, or a GPU that torch cannot see (saying
    whether this torch build has CUDA at all).
    """
    text = str(name).strip().lower()
    if text == 'auto':
        return torch.device('cuda', 0) if torch.cuda.is_available() else torch.device('cpu')
    if text == 'cpu':
        return torch.device('cpu')
    match = re.fullmatch(r'cuda(?::(\d+))?', text)
    if match is None:
        raise DeviceError('device must be %s, not %r' % (DEVICE_CHOICES, name))
    if not torch.cuda.is_available():
        build = 'torch %s (CUDA %s)' % (torch.__version__, torch.version.cuda)
        why = ('this torch is a CPU-only build' if torch.version.cuda is None else
               build + ' finds no GPU or driver')
        raise DeviceError('device %s asked for, but %s: use device cpu (or auto)' % (text, why))
    index, count = int(match.group(1) or 0), torch.cuda.device_count()
    if index >= count:
        raise DeviceError('device %s asked for, but torch sees %d CUDA GPU%s (cuda:0 to cuda:%d)'
                          % (text, count, '' if count == 1 else 's', count - 1))
    return torch.device('cuda', index)


def describe(device: torch.device) -> str:
    """Return the device for a log line: 'cpu (2 threads)' or 'cuda:0 (NVIDIA H100 ...)'."""
    if device.type == 'cuda':
        return '%s (%s)' % (device, torch.cuda.get_device_name(device))
    threads = torch.get_num_threads()
    return '%s (%d thread%s)' % (device, threads, '' if threads == 1 else 's')


def model_device(net: nn.Module) -> torch.device:
    """Return the device that holds ``net``'s parameters."""
    return next(net.parameters()).device
