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

"""The ``cell`` executable: every node of the graph in one process, on one executor.

With ``--processes`` each node gets a process of its own instead, as the launch file gives them
(:mod:`pointing_teach.process_group` starts and stops them together): on machines without
``ros2 launch``, that is how the finder tracks at the camera's rate, which in one process the
Python executor's hold on the GIL keeps it from.

By default the hardware is simulated: ``sim_cell`` publishes the camera and hosts the emulated
Magician, and the ``dobot`` node opens the emulator's port. With ``--hardware`` the ``camera``
node and the ``dobot`` node talk to the real devices. The operator's web console comes along
unless ``--no-console`` is given. The simulated world is the realistic one (a tilted wide-angle
webcam, objects at any yaw, drifting light), with the table view and the turns the localizer and
the finder need to see it as the network was trained to; ``--world ideal`` simulates the easy
world the model was trained for instead. Each
node starts from the package's parameter file (config/<node>.yaml, as the launch file does:
camera device 0, arm on /dev/ttyUSB0); ``--ros-args --params-file`` or ``-p node:name:=value``
given to ``cell`` come after them and win. Each node keeps its own name, so
``ros2 param set /finder object cup`` works as with separate processes.

The simulated cell keeps its calibration and objects apart from a real cell's, under
``$ROS_HOME/pointing_teach/sim``, so a simulation run never overwrites a real calibration.
"""

import argparse
import json
import os
import sys
from typing import Any, Dict, List, Optional, Sequence

from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.utilities import remove_ros_args

from pointing_teach import executables
from pointing_teach.library import ros_home
from pointing_teach.nodes.calibration_node import CalibrationNode
from pointing_teach.nodes.camera_node import CameraNode
from pointing_teach.nodes.console_node import ConsoleNode
from pointing_teach.nodes.dobot_node import DobotNode
from pointing_teach.nodes.finder_node import FinderNode
from pointing_teach.nodes.localizer_node import LocalizerNode
from pointing_teach.nodes.parameters import package_config_dir
from pointing_teach.nodes.runtime import configure_middleware, run_nodes
from pointing_teach.nodes.sim_cell_node import default_emulator_link, SimCellNode
from pointing_teach.process_group import GroupError, install_stop_handlers, ProcessGroup
from pointing_teach.sim.world import REALISTIC_MODEL_VIEW


SIM_NODES = ('sim_cell', 'dobot', 'localizer', 'finder', 'calibration', 'console')
HARDWARE_NODES = ('camera', 'dobot', 'localizer', 'finder', 'calibration', 'console')
# How long --processes waits for sim_cell to link the emulated arm's port (its imports and the
# world's sprites take a few seconds).
ARM_PORT_TIMEOUT_S = 60.0
# --respawn starts a failed node again only if it had run this long, s: one that fails as it
# starts (a bad parameter) would fail again at once.
RESPAWN_AFTER_S = 10.0
# ... and this long after it ended, s: by then the other nodes have dropped it from discovery
# (Fast DDS's lease, 20 s by default). Until they have, they still send to its shared-memory port
# and regenerate the port when a send fails; a node started again at once can open the port just
# then and fail ("Failed init_port fastrtps_port...: open_and_lock_file failed"), and then hears
# nothing: once in 20 restarts on a loaded machine, the finder started again answered no request.
RESPAWN_DELAY_S = 25.0


# What the model nodes need to see each simulated world as the network was trained to
# (sim.world.REALISTIC_MODEL_VIEW says why).
_REALISTIC_MODEL = {'object_size_mm': REALISTIC_MODEL_VIEW.object_size_mm,
                    'view_box_mm': list(REALISTIC_MODEL_VIEW.box_mm),
                    'turns': REALISTIC_MODEL_VIEW.turns}
WORLDS: Dict[str, Dict[str, Dict[str, Any]]] = {
    'ideal': {'sim_cell': {'world': 'ideal'}},
    'realistic': {'sim_cell': {'world': 'realistic'}, 'localizer': _REALISTIC_MODEL,
                  'finder': _REALISTIC_MODEL},
}
# The world cell, the launch file and demo simulate unless told otherwise, as a user's cell is.
# sim_cell's own parameter stays 'ideal': run alone, it cannot give the model nodes the table
# view that the realistic world needs.
DEFAULT_WORLD = 'realistic'


def world_parameters(world: str) -> Dict[str, List[Parameter]]:
    """Return the per-node parameters of the simulated ``world`` (a key of ``WORLDS``)."""
    return {node: [Parameter(name, value=value) for name, value in values.items()]
            for node, values in WORLDS[world].items()}


def simulated_world(hardware: bool, world: Optional[str]) -> Optional[str]:
    """Return the world to simulate: ``world``, ``DEFAULT_WORLD`` if None; None for hardware."""
    return None if hardware else world or DEFAULT_WORLD


def world_arguments(world: str) -> List[str]:
    """Return the ``-p node:name:=value`` arguments that set the simulated ``world``."""
    return parameter_arguments(world_parameters(world))


def package_arguments(hardware: bool, world: Optional[str] = None) -> List[str]:
    """Return the ROS arguments that load the package's parameter files of the cell's nodes.

    Then the simulated ``world``'s parameters, if one is named.
    """
    folder = package_config_dir()
    files = [] if folder is None else [os.path.join(folder, name + '.yaml')
                                       for name in (HARDWARE_NODES if hardware else SIM_NODES)]
    ros_args = [arg for path in files if os.path.isfile(path) for arg in ('--params-file', path)]
    return ros_args + (world_arguments(world) if world else [])


def with_package_parameters(args: List[str], hardware: bool,
                            world: Optional[str] = None) -> List[str]:
    """Return ``args`` with :func:`package_arguments` put first.

    rclpy applies parameter files and ``-p`` in order, so the user's own come later and win.
    """
    ros_args = package_arguments(hardware, world)
    if not ros_args:
        return list(args)
    return list(args[:1]) + ['--ros-args'] + ros_args + ['--'] + list(args[1:])


def ros_arguments(args: List[str]) -> List[str]:
    """Return the arguments inside every ``--ros-args ... [--]`` of ``args``."""
    inside, found = False, []
    for arg in args:
        if arg == '--ros-args':
            inside = True
        elif arg == '--' and inside:
            inside = False
        elif inside:
            found.append(arg)
    return found


def parameter_arguments(parameters: Dict[str, List[Parameter]]) -> List[str]:
    """Return ``-p node:name:=value`` arguments for per-node ``Parameter`` lists."""
    return [arg for node, values in parameters.items() for parameter in values
            for arg in ('-p', '%s:%s:=%s' % (node, parameter.name, json.dumps(parameter.value)))]


def sim_state_overrides(directory: Optional[str] = None) -> dict:
    """Return per-node parameter overrides that keep a simulated cell's files in ``directory``."""
    base = directory or str(ros_home() / 'pointing_teach' / 'sim')
    library = Parameter('library_dir', value=base + '/objects')
    # The localizer and the finder make their table view from the calibration node's file; the
    # simulated camera's intrinsics stay apart from a real camera's in ROS_HOME/camera_info.
    calibration = Parameter('calibration_file', value=base + '/calibration.yaml')
    camera_info = Parameter('camera_info_file', value=base + '/camera_info/${NAME}.yaml')
    return {'localizer': [library, calibration], 'finder': [library, calibration],
            'calibration': [calibration, camera_info]}


def build_cell(hardware: bool = False, overrides: Optional[dict] = None, console: bool = False,
               without: Sequence[str] = (), **node_kwargs) -> List[Node]:
    """Create the nodes of the cell; on a failure, destroy those already made and re-raise.

    The localizer and the finder each load the model their ``weights``, ``precision`` and
    ``device`` parameters name, as in separate processes. ``overrides`` maps node names to extra
    ``Parameter`` lists; ``node_kwargs`` (a ``context``) go to every node. The nodes named in
    ``without`` (the localizer, the finder or the calibration node) are left out.
    """
    overrides = dict(overrides if overrides is not None else
                     {} if hardware else sim_state_overrides())
    nodes: List[Node] = []

    def add(factory, name: str, extra=(), **kwargs) -> Node:
        node = factory(parameter_overrides=list(overrides.get(name, [])) + list(extra),
                       **kwargs, **node_kwargs)
        nodes.append(node)
        return node

    try:
        if hardware:
            add(CameraNode, 'camera')
            add(DobotNode, 'dobot')
        else:
            sim = add(SimCellNode, 'sim_cell')
            add(DobotNode, 'dobot', [Parameter('port', value=sim.port)])
        for factory, name in ((LocalizerNode, 'localizer'), (FinderNode, 'finder'),
                              (CalibrationNode, 'calibration')):
            if name not in without:
                add(factory, name)
        if console:
            add(ConsoleNode, 'console')
    except BaseException:
        for node in reversed(nodes):
            node.destroy_node()
        raise
    return nodes


def main(args: Optional[List[str]] = None) -> int:
    """Run the whole cell until Ctrl-C."""
    args = sys.argv if args is None else args
    parser = argparse.ArgumentParser(
        prog='cell', description=__doc__.splitlines()[0],
        epilog="Each node's parameters, with their defaults and units: %s --help. The cell "
               'starts them from %s/<node>.yaml.' % (
                   ' --help, '.join(sorted(set(SIM_NODES + HARDWARE_NODES))),
                   package_config_dir() or 'config'))
    parser.add_argument('--hardware', action='store_true',
                        help='use the camera and the Magician instead of the simulated cell')
    parser.add_argument('--no-console', action='store_true',
                        help="do not start the operator's web console")
    parser.add_argument('--world', choices=sorted(WORLDS),
                        help="the simulated world, with the localizer's and the finder's "
                             'table view and turns to match (default %s)' % DEFAULT_WORLD)
    parser.add_argument('--processes', action='store_true',
                        help='give every node a process of its own, as the launch file does: '
                             "the finder then tracks at the camera's rate (in one process, "
                             "the Python executor's GIL holds it to 11-22 Hz)")
    parser.add_argument('--respawn', action='store_true',
                        help="with --processes: start a node that fails again, as launch's "
                             'respawn does, if it had run %g s; %g s after it ended'
                             % (RESPAWN_AFTER_S, RESPAWN_DELAY_S))
    options = parser.parse_args(remove_ros_args(args)[1:])
    if options.hardware and options.world:
        parser.error('--world sets up the simulated cell, not --hardware')
    if options.respawn and not options.processes:
        parser.error('--respawn restarts the processes of --processes: give both')
    world = simulated_world(options.hardware, options.world)
    if options.processes:
        return run_processes(options.hardware, not options.no_console, world,
                             ros_arguments(args[1:]), options.respawn)
    print('cell: every node in this process; finder.track follows at only 11-22 Hz here, '
          '--processes gives each node its own', flush=True)
    return run_nodes(lambda: build_cell(options.hardware, console=not options.no_console),
                     with_package_parameters(args, options.hardware, world),
                     threads=8)


def run_processes(hardware: bool, console: bool, world: Optional[str], ros_args: List[str],
                  respawn: bool = False) -> int:
    """Run each node of the cell as its own process until Ctrl-C or until one of them ends.

    Every node gets the same ROS arguments, and each takes its own from them: the package's
    parameter files and the ``world``'s (:func:`package_arguments`), then the simulated cell's
    own (where it keeps its files, the emulated arm's port), then the user's ``ros_args``, which
    so win. In simulation the ``dobot`` node starts once ``sim_cell`` has linked that port.
    With ``respawn`` a node that fails after running ``RESPAWN_AFTER_S`` is started again,
    ``RESPAWN_DELAY_S`` after it ended.
    """
    names = [name for name in (HARDWARE_NODES if hardware else SIM_NODES)
             if console or name != 'console']
    link = default_emulator_link()
    cell_defaults = {} if hardware else dict(
        sim_state_overrides(), sim_cell=[Parameter('emulator_link', value=link)],
        dobot=[Parameter('port', value=link)])
    arguments = (['--ros-args'] + package_arguments(hardware, world)
                 + parameter_arguments(cell_defaults) + list(ros_args))
    configure_middleware()  # the children inherit the environment it sets

    def command(name: str) -> List[str]:
        return executables.command(name) + arguments

    group = ProcessGroup(report=lambda line: print('cell: ' + line, flush=True),
                         respawn_after_s=RESPAWN_AFTER_S, respawn_delay_s=RESPAWN_DELAY_S)
    install_stop_handlers(group)
    with group:
        try:
            for name in names:
                if name == 'dobot' and not hardware:
                    continue
                group.start(name, command(name), respawn=respawn)
            if not hardware:
                if not group.wait_for(lambda: os.path.exists(link), ARM_PORT_TIMEOUT_S,
                                      "the emulated arm's port at %s" % link):
                    return 0
                group.start('dobot', command('dobot'), respawn=respawn)
        except GroupError as error:
            print('error: %s' % error, flush=True)
            return group.stop() or 1
        return group.supervise()
