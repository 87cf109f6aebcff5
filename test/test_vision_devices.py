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

"""``--device`` of train, evaluate and benchmark model, and the nodes' ``device`` parameter.

CI has no GPU: there the CUDA names must be refused in one line. On a GPU machine the same
tests check that a GPU weights file loads on the CPU and back.
"""

import numpy as np
import pytest
from rclpy.parameter import Parameter
import torch

from pointing_teach.benchmarks import cli as benchmark_cli
from pointing_teach.nodes.localizer_node import LocalizerNode
from pointing_teach.nodes.model_node import MODEL_PARAMETERS
from pointing_teach.nodes.runtime import StartupError
from pointing_teach.vision import evaluate, train as train_cli
from pointing_teach.vision.devices import DeviceError, resolve_device
from pointing_teach.vision.inference import PointingModel
from pointing_teach.vision.model import build_model, ModelConfig
from pointing_teach.vision.scenes import SceneConfig
from pointing_teach.vision.weights_io import load_weights, save_weights

NO_GPU = not torch.cuda.is_available()
needs_no_gpu = pytest.mark.skipif(not NO_GPU, reason='this machine has a CUDA GPU')
needs_gpu = pytest.mark.skipif(NO_GPU, reason='no CUDA GPU here')
TINY = ModelConfig(width=0.125, min_channels=4)


@pytest.mark.parametrize('name, expected', [('cpu', 'cpu'), (' CPU ', 'cpu')])
def test_cpu_names(name, expected) -> None:
    assert resolve_device(name) == torch.device(expected)


def test_auto_is_the_first_gpu_or_the_cpu() -> None:
    assert resolve_device('auto') == (torch.device('cpu') if NO_GPU else torch.device('cuda', 0))


@pytest.mark.parametrize('name', ['gpu', 'cuda:', 'cuda:x', 'cuda0', ''])
def test_malformed_names_are_refused(name) -> None:
    with pytest.raises(DeviceError, match='device must be auto, cpu, cuda or cuda:N'):
        resolve_device(name)


@needs_no_gpu
@pytest.mark.parametrize('name', ['cuda', 'cuda:1'])
def test_cuda_without_a_gpu_is_refused_saying_why(name) -> None:
    with pytest.raises(DeviceError, match=r'device %s asked for, but .*: use device cpu' % name):
        resolve_device(name)


@needs_gpu
def test_a_gpu_beyond_the_count_is_refused() -> None:
    with pytest.raises(DeviceError, match='CUDA GPU'):
        resolve_device('cuda:%d' % torch.cuda.device_count())


@needs_no_gpu
@pytest.mark.parametrize('main, argv', [
    (train_cli.main, []),
    (evaluate.main, []),
    (benchmark_cli.main, ['model']),
])
def test_executables_refuse_cuda_in_one_line(main, argv, capsys, tmp_path) -> None:
    assert main(argv + ['--device', 'cuda']) == 1
    err = capsys.readouterr().err
    assert err.count('\n') == 1 and 'device cuda asked for' in err, err


def tiny_weights(path: str, device: torch.device) -> None:
    save_weights(path, build_model(TINY).to(device), SceneConfig(), 0.5, {})


def test_weights_load_onto_the_device_asked_for(tmp_path) -> None:
    path = str(tmp_path / 'tiny.pt')
    tiny_weights(path, resolve_device('auto'))
    saved = torch.load(path, weights_only=True)['state_dict']  # no map_location: as saved
    assert {tensor.device.type for tensor in saved.values()} == {'cpu'}
    net, info = load_weights(path, device='cpu')
    assert info['device'] == 'cpu' and next(net.parameters()).device.type == 'cpu'


@needs_gpu
def test_a_gpu_run_of_the_model_equals_the_cpu_run(tmp_path) -> None:
    path = str(tmp_path / 'tiny.pt')
    tiny_weights(path, torch.device('cpu'))
    image = np.random.default_rng(0).integers(0, 256, (158, 158, 3), dtype=np.uint8)
    on_cpu = PointingModel.load(path, precision='float32', device='cpu')
    on_gpu = PointingModel.load(path, precision='float32', device='cuda')
    taught = [model.teach(image) for model in (on_cpu, on_gpu)]
    np.testing.assert_allclose(taught[0].feature, taught[1].feature, atol=1e-4)
    found = [model.find(image, taught[0].feature) for model in (on_cpu, on_gpu)]
    assert abs(found[0].confidence - found[1].confidence) < 1e-4


def test_the_device_parameter_is_read_only_and_defaults_to_auto() -> None:
    default, description, extra = MODEL_PARAMETERS['device']
    assert default == 'auto' and extra == {'read_only': True} and 'cuda:N' in description


@needs_no_gpu
def test_a_node_asked_for_a_missing_gpu_refuses_to_start(ros_context, tmp_path) -> None:
    path = str(tmp_path / 'tiny.pt')
    tiny_weights(path, torch.device('cpu'))
    overrides = [Parameter('weights', value=path),
                 Parameter('library_dir', value=str(tmp_path / 'objects')),
                 Parameter('device', value='cuda')]
    with pytest.raises(StartupError, match='device cuda asked for, but'):
        LocalizerNode(context=ros_context, parameter_overrides=overrides)
