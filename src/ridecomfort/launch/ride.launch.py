"""The suite's graph on a real ROS 2 Jazzy install: ``ros2 launch ridecomfort ride.launch.py``.

The same graph as ``ridecomfort graph`` (one definition: :mod:`ridecomfort.graph.definition`):
halfcar_model_node, comfort_eval_node, suspension_optimizer_node and road_profile_node with
the parameter files installed with the workspace (share/ridecomfort/config), and
bag_recorder_node with ``record:=true``; all in ``namespace`` (relative topic names: a
namespace moves the whole vehicle), with the start-up handshake of the definition (the road
waits for the vehicle and the recorder, the vehicle for the comfort monitor and the recorder),
so every consumer hears the road's first sample in whatever order the processes come up.

Arguments (typed: ``speed_kmh:=40`` is a double, ``length_m:=500`` too):
``namespace`` (default none), ``vehicle`` (vehicle parameter file), ``source`` (iso | file),
``road_class`` (A-H), ``file`` (profile file of source file), ``speed_kmh``, ``length_m``
(0 = endless / the whole file), ``seed``, ``mode`` (fast | realtime), ``rate_factor``,
``record`` (true | false), ``output`` (bag directory), ``use_sim_time`` (the recorder and the
optimiser; the road and vehicle make ride time and never wait for /clock).
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction, Shutdown
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue

from ridecomfort.graph.definition import (
    NODES,
    RECORDER_PARAMETERS,
    ROLES,
    VEHICLE_FILE,
    frame_prefix,
    handshake,
    namespace_of,
    road_parameters,
)

ARGUMENTS = (
    ('namespace', '', 'namespace of the whole vehicle, e.g. car1'),
    ('vehicle', '', 'vehicle parameter file (default: the installed emorv.yaml)'),
    ('source', 'iso', 'road source: iso or file'),
    ('road_class', 'C', 'ISO 8608 class A-H (source iso)'),
    ('file', '', 'profile file (source file; empty = the shipped measured road)'),
    ('speed_kmh', '30.0', 'driving speed, km/h'),
    ('length_m', '0.0', 'road length, m (0 = endless / the whole file)'),
    ('seed', '0', 'seed of the synthetic road'),
    ('mode', 'realtime', 'fast (as fast as the graph consumes it) or realtime'),
    ('rate_factor', '1.0', 'realtime mode: ride seconds per wall second'),
    ('record', 'false', 'record a bag (true / false)'),
    ('output', '', 'bag directory of the recording (empty = bags/<UTC time>)'),
    ('use_sim_time', 'false', 'recorder and optimiser on /clock (ride time)'),
)

#: launch argument -> (road parameter, type): the typed values reach the node as their types
ROAD_ARGUMENTS = {'source': str, 'road_class': str, 'file': str, 'speed_kmh': float, 'length_m': float,
                  'seed': int, 'mode': str, 'rate_factor': float}


def _typed(context, name, kind):
    """The launch argument ``name`` as ``kind``, checked here, before any process starts: a
    value refused later, while launch_ros evaluates a Node's parameters, leaves the nodes started
    before it running after launch has given up (launch 3.4)."""
    text = LaunchConfiguration(name).perform(context)
    if kind is str:
        return ParameterValue(text, value_type=str)
    if kind is bool:
        if text.lower() not in ('true', 'false', '1', '0', 'yes', 'no'):
            raise ValueError(f'launch argument {name}:={text!r}: expected true or false')
        return text.lower() in ('true', '1', 'yes')
    try:
        return kind(text)
    except ValueError:
        raise ValueError(f'launch argument {name}:={text!r}: expected '
                         f'{"a number" if kind is float else "an integer"}') from None


def _nodes(context):
    config = os.path.join(get_package_share_directory('ridecomfort'), 'config')
    namespace = namespace_of(LaunchConfiguration('namespace').perform(context))
    vehicle = LaunchConfiguration('vehicle').perform(context) or os.path.join(config, VEHICLE_FILE)
    record = _typed(context, 'record', bool)
    sim_time = _typed(context, 'use_sim_time', bool)
    counts = handshake(record)
    extra = {
        'road': {name: _typed(context, name, kind) for name, kind in ROAD_ARGUMENTS.items()} | counts['road']
        | road_parameters(LaunchConfiguration('mode').perform(context)),
        'vehicle': {'frame_prefix': frame_prefix(namespace)} | counts['vehicle'],
        'optimizer': {'use_sim_time': sim_time},
        'recorder': {'output': LaunchConfiguration('output'), 'use_sim_time': sim_time} | RECORDER_PARAMETERS,
    }
    nodes = []
    for role in ROLES:
        if role == 'recorder' and not record:
            continue
        spec = NODES[role]
        files = [vehicle if f == VEHICLE_FILE else os.path.join(config, f) for f in spec.files]
        # a node that exits (a refused parameter, a crash) ends the whole graph, not just itself
        nodes.append(Node(package=spec.package, executable=spec.executable, name=spec.name,
                          namespace=namespace or None, output='screen',
                          parameters=files + ([extra[role]] if role in extra else []),
                          on_exit=Shutdown(reason=f'{spec.name} exited')))
    return nodes


def generate_launch_description():
    return LaunchDescription(
        [DeclareLaunchArgument(name, default_value=default, description=text) for name, default, text in ARGUMENTS]
        + [OpaqueFunction(function=_nodes)])
