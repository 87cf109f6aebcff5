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

"""Shipped-weights files: one ``torch.save`` dict of plain values, read with ``weights_only=True``.

Layout: ``format`` (int), ``model`` (a :class:`ModelConfig` as a dict), ``scene`` (the
:class:`SceneConfig` it was trained at), ``threshold`` (presence confidence for "found"),
``views`` (mirrored views teach and find combine, see :mod:`~pointing_teach.vision.views`),
``colour_weight``, ``patch_weight``, ``max_scale``, ``turns``, ``turn_prior``, ``sizes`` and
``size_prior`` (the :class:`~.views.FinderRule` by which the finder weighs the taught colours
and pixels in, and the turns and sizes it teaches at; the threshold is calibrated for it and
the views; older files lack the sizes and teach at one), ``scorer`` (the rule's learned score
of the candidates, :mod:`~.scoring`, floats; empty or absent: the weighted sum),
``hand_threshold`` (the hand-presence score below which teach sees no pointing hand,
:mod:`~pointing_teach.vision.hand`; absent from older files, which teach without the test),
``max_attention_elsewhere`` and ``hand_reach_px`` (the localizer's tests of a teach on another
object, :mod:`~pointing_teach.vision.pointing_tests`; absent: off),
``other_rules`` (the same network's rules for other numbers of turns or sizes, each a dict of
``views``, the rule's fields and its own ``threshold``; ``load_weights(..., turns=N)`` reads the
first with N turns in place of the first; absent from older files), ``metrics`` (training and
evaluation figures) and ``state_dict``.
"""

import dataclasses
import hashlib
import os
from typing import Any, Dict, List, Optional, Sequence, Tuple, Union

import torch
from torch import nn

from pointing_teach.vision.devices import resolve_device
from pointing_teach.vision.model import build_model, ModelConfig, use_precision
from pointing_teach.vision.scenes import SceneConfig
from pointing_teach.vision.views import FinderRule

FORMAT = 2  # 2: inputs centred in the backbone
SHIPPED = os.path.join(os.path.dirname(__file__), 'weights', 'pointing_model.pt')


class WeightsError(RuntimeError):
    """A weights file that cannot be used; the message says why."""


def file_sha256(path: str) -> str:
    """Return the hex SHA-256 of a file."""
    digest = hashlib.sha256()
    with open(path, 'rb') as stream:
        for block in iter(lambda: stream.read(1 << 20), b''):
            digest.update(block)
    return digest.hexdigest()


def set_fields(path: str, fields: Dict[str, Any], metrics: Dict[str, Any]) -> None:
    """Set top-level ``fields`` and ``metrics`` entries of a weights file, nothing else.

    The state dict is untouched; the file's sha256 changes, so objects taught with it must be
    taught again.
    """
    stored = _read(path)
    stored.update(fields)
    stored.setdefault('metrics', {}).update(metrics)
    torch.save(stored, path)


def _read(path: str) -> Dict[str, Any]:
    """Return the dict a weights file of this format holds; WeightsError saying why not."""
    if not os.path.isfile(path):
        raise WeightsError('weights file %s not found' % path)
    try:
        stored = torch.load(path, map_location='cpu', weights_only=True)
    except Exception as error:  # pickle, zip or torch errors all mean "not our file"
        raise WeightsError('%s is not a weights file of this package: torch cannot read it (%s)'
                           % (path, error))
    if not isinstance(stored, dict) or stored.get('format') != FORMAT:
        raise WeightsError('%s has format %r, this code reads format %d: train it again with '
                           'this version (train) or use the shipped weights'
                           % (path, stored.get('format') if isinstance(stored, dict) else None,
                              FORMAT))
    return stored


def scene_from_dict(values: Dict[str, Any]) -> SceneConfig:
    """Rebuild a :class:`SceneConfig` (tuples come back from lists)."""
    return SceneConfig(**{k: tuple(v) if isinstance(v, list) else v for k, v in values.items()})


def rule_record(views: int, rule: FinderRule, threshold: float) -> Dict[str, Any]:
    """Return the file's fields of one calibrated rule: views, the rule's fields, threshold."""
    return {'views': int(views), **dataclasses.asdict(rule), 'threshold': float(threshold)}


def save_weights(path: str, model: nn.Module, scene: SceneConfig, threshold: float,
                 metrics: Dict[str, Any], views: int = 1, rule: FinderRule = FinderRule(),
                 hand_threshold: Optional[float] = None,
                 other_rules: Sequence[Dict[str, Any]] = ()) -> None:
    """Write ``model`` with its configs, thresholds, matching rules and metrics.

    The threshold holds for the rule: ``views`` and ``rule`` (:mod:`.views`);
    ``other_rules`` are :func:`rule_record` s for other numbers of turns;
    ``hand_threshold`` None leaves teach's hand test off.
    """
    banks = [(rule.turns, rule.sizes)] + [(int(other['turns']), int(other.get('sizes', 1)))
                                          for other in other_rules]
    if len(set(banks)) != len(banks):
        raise ValueError('one rule per number of turns and sizes, not %s' % banks)
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    hand = {} if hand_threshold is None else {'hand_threshold': float(hand_threshold)}
    torch.save({'format': FORMAT, 'model': model.config.to_dict(),
                'scene': dataclasses.asdict(scene), **rule_record(views, rule, threshold),
                **hand, 'other_rules': [dict(other) for other in other_rules],
                'metrics': metrics,
                'state_dict': {k: v.detach().cpu() for k, v in model.state_dict().items()}},
               path)


def calibrated_turns(info: Dict[str, Any]) -> List[int]:
    """Return the numbers of turns a :func:`load_weights` file has a calibrated rule for."""
    return sorted([int(info['turns'])] + [int(other['turns'])
                                          for other in info.get('other_rules', [])])


def load_weights(path: Optional[str] = None, expected: Optional[ModelConfig] = None,
                 precision: str = 'auto', device: Union[str, torch.device] = 'cpu',
                 turns: Optional[int] = None) -> Tuple[nn.Module, Dict[str, Any]]:
    """Return (model in eval mode, file dict without the state) from ``path`` (None = shipped).

    The dict's threshold, views and rule are the file's first rule's, or with ``turns`` those
    of its rule for that many turns (WeightsError where it has none).

    The tensors are read onto the CPU whatever device saved them, then the model moves to
    ``device`` (a :func:`.devices.resolve_device` name or a torch device). It infers in
    ``precision`` (:func:`model.use_precision`); the dict's ``device`` and ``precision`` say
    which. Raises :class:`WeightsError` for a missing file, an unknown format, a config that
    differs from ``expected`` (when given) or tensors that do not fit the config, and
    ValueError (:class:`.devices.DeviceError`) for an unknown precision or device.
    """
    target = device if isinstance(device, torch.device) else resolve_device(device)
    path = SHIPPED if path is None else path
    stored = _read(path)
    fields = {f.name for f in dataclasses.fields(ModelConfig)}
    if set(stored['model']) != fields:
        raise WeightsError('%s was saved with model config keys %s; this code expects %s'
                           % (path, sorted(stored['model']), sorted(fields)))
    config = ModelConfig(**stored['model'])
    if expected is not None and config != expected:
        differences = ['%s=%r (expected %r)' % (k, v, getattr(expected, k))
                       for k, v in config.to_dict().items() if getattr(expected, k) != v]
        raise WeightsError('%s does not match the expected model config: %s'
                           % (path, ', '.join(differences)))
    model = build_model(config)
    try:
        model.load_state_dict(stored['state_dict'])
    except RuntimeError as error:
        raise WeightsError('%s does not fit its own config %s: %s'
                           % (path, config, str(error).splitlines()[0]))
    model.to(target).eval()
    info = {k: v for k, v in stored.items() if k != 'state_dict'}
    info['device'] = str(target)
    info['precision'] = use_precision(model, precision)
    # Older files' thresholds were calibrated for one view, then without colours, then
    # without pixels, then without turns.
    info.setdefault('views', 1)
    for name, value in dataclasses.asdict(FinderRule()).items():
        info.setdefault(name, value)
    info['sha256'] = file_sha256(path)
    if turns is not None and turns < 1:
        raise WeightsError('turns must be at least 1 (1: the object as taught only), not %d'
                           % turns)
    if turns is not None and turns != info['turns']:
        chosen = [other for other in info.get('other_rules', []) if other['turns'] == turns]
        if not chosen:
            raise WeightsError(
                '%s has no finder rule for %d turns (it has %s): calibrate one with train '
                '--calibrate %s --turns %d, or use one it has'
                % (path, turns, ', '.join(map(str, calibrated_turns(info))), path, turns))
        first = rule_record(info['views'], finder_rule(info), info['threshold'])
        # A rule record from before a field existed has that field's default, not the first's.
        info.update(dataclasses.asdict(FinderRule()), **chosen[0], other_rules=[first] + [
            other for other in info['other_rules'] if other is not chosen[0]])
    return model, info


def finder_rule(info: Dict[str, Any]) -> FinderRule:
    """Return the :class:`FinderRule` of a :func:`load_weights` info dict."""
    return FinderRule(**{field.name: info[field.name]
                         for field in dataclasses.fields(FinderRule)})
