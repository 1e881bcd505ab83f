"""The suite's graph, defined once: which nodes, their parameter files, and the start-up handshake.

Both ways of starting the graph read this module: ``ridecomfort graph`` (processes started by
the suite itself, :mod:`ridecomfort.graph.processes`) and ``ros2 launch ridecomfort
ride.launch.py`` on a real Jazzy install. It imports neither rclpy nor launch.

The handshake makes the start deterministic whatever order the processes come up in: the road
publishes nothing until ``road/profile`` has its subscribers (the vehicle, and the recorder when
recording) and it sees the progress topics of every consumer (vehicle, comfort monitor,
recorder), and the vehicle holds the ride until its outputs have their subscribers (the comfort
monitor, and the recorder); so every consumer hears the road's first sample and paces the ride
from its start, on sim time or not.
"""

from __future__ import annotations

import dataclasses

from ride_common import names


@dataclasses.dataclass(frozen=True)
class NodeSpec:
    """One node of the graph: its package, executable, node name, parameter files and Node class.

    The parameter files are those of ``config/`` it reads, in order (``emorv.yaml`` stands for
    the vehicle file); the Node class (``module:Class``) is for several nodes in one process.
    """

    package: str
    executable: str
    name: str
    files: tuple[str, ...]
    node_class: str


#: The vehicle file among NodeSpec.files: replaced by the user's ``--vehicle`` / ``vehicle:=``.
VEHICLE_FILE = 'emorv.yaml'

#: role -> node
NODES = {
    'road': NodeSpec('road_profile', 'road_profile_node', 'road_profile', ('road_profile.yaml',),
                     'road_profile.road_profile_node:RoadProfileNode'),
    'vehicle': NodeSpec('halfcar_model', 'halfcar_model_node', 'halfcar_model', (VEHICLE_FILE, 'halfcar_model.yaml'),
                        'halfcar_model.halfcar_model_node:HalfCarModelNode'),
    'comfort': NodeSpec('comfort_eval', 'comfort_eval_node', 'comfort_eval', ('comfort_eval.yaml',),
                        'comfort_eval.comfort_eval_node:ComfortEvalNode'),
    'optimizer': NodeSpec('suspension_optimizer', 'suspension_optimizer_node', 'suspension_optimizer',
                          (VEHICLE_FILE, 'suspension_optimizer.yaml'),
                          'suspension_optimizer.suspension_optimizer_node:SuspensionOptimizerNode'),
    'recorder': NodeSpec('ride_bag', 'bag_recorder_node', 'bag_recorder', ('bag_recorder.yaml',),
                         'ride_bag.bag_recorder_node:BagRecorderNode'),
}

#: The roles started for a graph, in the launch file's order (the recorder only when recording).
ROLES = ('vehicle', 'comfort', 'optimizer', 'road', 'recorder')


#: The road of a fast drive (``mode: fast``): blocks of 200 samples (1 s of ride at 200 Hz), not
#: the node's 50, which keep live consumers in real time within a quarter second. Every node of the
#: graph pays a few milliseconds of Python per block whatever its size, more than the messages of
#: the block cost; and 5 s of lead (the node's max_lead_samples, 1000, bounds it at 200 Hz), so
#: that five blocks are in flight while the slowest consumer catches up.
FAST_ROAD_PARAMETERS = {'block_size': 200, 'max_lead_s': 5.0}

#: The topics sent once per sample (and the road, once per block): a graph's recorder reports its
#: progress over these. The comfort node's outputs, once per second of ride and a block behind
#: the samples they come from, would hold the road back by that much more.
SAMPLE_TOPICS = (names.ROAD_PROFILE, names.SEAT_IMU, names.AXLES, names.BODY_FRONT_IMU, names.BODY_REAR_IMU,
                 names.WHEEL_FRONT_IMU, names.WHEEL_REAR_IMU, names.STATE, names.TF)

#: The recorder of a graph logs each message at its header stamp (ride time, as /clock): the bag
#: of a fast drive lasts as long as the ride, not as long as the wall time it took.
RECORDER_PARAMETERS = {'log_time': 'header', 'progress_topics': list(SAMPLE_TOPICS)}


def road_parameters(mode: str) -> dict:
    """Return the road's parameters that a graph gives a drive in ``mode`` (fast or realtime)."""
    return dict(FAST_ROAD_PARAMETERS) if mode == 'fast' else {}


def handshake(record: bool) -> dict[str, dict]:
    """Return the start-up counts per role (road, vehicle) of a graph with or without a recorder.

    The road waits for the vehicle (and the recorder) on ``road/profile`` and for the progress
    topics of the vehicle, the comfort monitor (and the recorder), which then pace the ride from
    its start; the vehicle holds the ride until the comfort monitor (and the recorder) subscribe
    to its seat IMU and axles, and the recorder to its body IMUs. Counts only, no waits: see
    road_profile.road_profile_node.
    """
    listeners = 1 + int(bool(record))
    return {'road': {'wait_for_subscribers': listeners, 'wait_for_reporters': 1 + listeners},
            'vehicle': {'wait_for_subscribers': listeners, 'wait_for_body_subscribers': int(bool(record))}}


def namespace_of(namespace: str) -> str:
    """Return a namespace as ROS spells it: '' or '/car1' (from 'car1', '/car1/' ...).

    Raises ValueError for a name ROS would refuse (tokens of letters, digits and underscores,
    not starting with a digit).
    """
    text = (namespace or '').strip().strip('/')
    if not text:
        return ''
    for token in text.split('/'):
        if not token or not (token[0].isalpha() or token[0] == '_') or \
                not all(c.isalnum() or c == '_' for c in token) or not token.isascii():
            raise ValueError(f'namespace {namespace!r}: each part must be letters, digits and underscores, '
                             f'not starting with a digit')
    return '/' + text


def frame_prefix(namespace: str) -> str:
    """Return the TF frame prefix of a namespaced vehicle ('car1/' for /car1, '' without one).

    Several vehicles share /tf, so their frames must differ.
    """
    ns = namespace_of(namespace)
    return ns.strip('/').replace('/', '_') + '/' if ns else ''
