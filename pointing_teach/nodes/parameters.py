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

"""A node's parameters as a table, declared from it and printed from it by ``--help``.

A table maps each name to ``(default, description, extra descriptor fields)``. The node
declares exactly the table, and ``--help`` prints it without creating a node, so a help
request never initialises rclpy, writes a log, loads a model or opens a port.
"""

import os
import sys
import textwrap
from typing import Any, Dict, List, NamedTuple, Optional, Sequence, Tuple

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node

ParameterTable = Dict[str, Tuple[Any, str, Dict[str, Any]]]

PACKAGE = 'pointing_teach'
HELP_FLAGS = ('-h', '--help')
# Units named by a parameter's suffix (REP-103 style names); the longest suffix wins.
UNITS = {'_mm': 'mm', '_mm_s': 'mm/s', '_mm_s2': 'mm/s^2', '_deg': 'deg', '_deg_s': 'deg/s',
         '_deg_s2': 'deg/s^2', '_s': 's', '_ms': 'ms', '_hz': 'Hz', '_px': 'px',
         '_percent': '%'}


class NodeUsage(NamedTuple):
    """What ``--help`` says about one node: its name, its module docstring, its parameters."""

    name: str
    doc: str
    parameters: ParameterTable


def declare_parameters(node: Node, table: ParameterTable,
                       defaults: Optional[Dict[str, Any]] = None) -> None:
    """Declare every parameter of ``table`` on ``node``; ``defaults`` replaces table defaults.

    A table default of None is one only known at start (``defaults`` must give it).
    """
    for name, (default, description, extra) in table.items():
        value = (defaults or {}).get(name, default)
        node.declare_parameter(name, value, ParameterDescriptor(description=description,
                                                                **extra))


def unit_of(name: str) -> str:
    """Return the unit a parameter's name ends in ('' when it names none)."""
    suffixes = [suffix for suffix in UNITS if name.endswith(suffix)]
    return UNITS[max(suffixes, key=len)] if suffixes else ''


def package_config_dir() -> Optional[str]:
    """Return the package's config/ folder: installed (colcon) or the source tree (pip -e)."""
    try:
        from ament_index_python.packages import get_package_share_directory
        installed = os.path.join(get_package_share_directory(PACKAGE), 'config')
    except (ImportError, LookupError, OSError, ValueError):  # not in an ament index
        installed = None
    source = os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(
        os.path.abspath(__file__)))), 'config')
    for folder in (installed, source):
        if folder and os.path.isfile(os.path.join(folder, 'localizer.yaml')):
            return folder
    return None


def _config_values(name: str) -> Tuple[Optional[str], Dict[str, Any]]:
    """Return the path of config/<name>.yaml and the parameters it sets (empty if none)."""
    import yaml

    folder = package_config_dir()
    path = os.path.join(folder, name + '.yaml') if folder else None
    if path is None or not os.path.isfile(path):
        return None, {}
    try:
        with open(path, encoding='utf-8') as stream:
            content = yaml.safe_load(stream) or {}
        return path, dict(content.get(name, {}).get('ros__parameters', {}))
    except (OSError, yaml.YAMLError, AttributeError):
        return path, {}


def _type_name(value: Any) -> str:
    if isinstance(value, bool):
        return 'bool'
    if isinstance(value, (list, tuple)):
        return (_type_name(value[0]) if value else 'string') + ' array'
    return {int: 'integer', float: 'double', str: 'string'}[type(value)]


def format_usage(usage: NodeUsage) -> str:
    """Return the ``--help`` text of a node: what it does, then each parameter."""
    config_path, config = _config_values(usage.name)
    summary = usage.doc.strip().splitlines()[0] if usage.doc.strip() else usage.name
    lines = ['usage: %s [-h] [--ros-args -p NAME:=VALUE ... --params-file FILE]' % usage.name,
             '', summary, '',
             'parameters (on a running node: ros2 param describe /%s NAME):' % usage.name]
    for name, (default, description, extra) in usage.parameters.items():
        facts = [] if default is None else [_type_name(default)]
        unit = unit_of(name)
        if unit:
            facts.append('unit ' + unit)
        if extra.get('read_only'):
            facts.append('read-only: set at start')
        for key in ('floating_point_range', 'integer_range'):
            for bounds in extra.get(key, []):
                facts.append('range %g to %g' % (bounds.from_value, bounds.to_value))
        if extra.get('additional_constraints'):
            facts.append(extra['additional_constraints'])
        shown = 'set at start' if default is None else repr(default)
        if name in config and config[name] != default:
            shown += ', %s sets %r' % (os.path.basename(config_path), config[name])
        lines.append('  %s (%s), default %s' % (name, ', '.join(facts), shown))
        lines.append(textwrap.fill(description, 99, initial_indent=' ' * 6,
                                   subsequent_indent=' ' * 6))
    if config_path:
        lines += ['', 'the package parameter file, as the launch file and cell use it:',
                  '  %s' % config_path]
    return '\n'.join(lines)


def wants_help(args: Optional[Sequence[str]] = None) -> bool:
    """Return whether the arguments outside ``--ros-args ... --`` ask for help."""
    from rclpy.utilities import remove_ros_args  # parses only: no init, no log

    arguments: List[str] = remove_ros_args(list(sys.argv if args is None else args))[1:]
    return any(flag in arguments for flag in HELP_FLAGS)
