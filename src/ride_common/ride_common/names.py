"""The graph's names: topics, joints, frames, and the rules that select topics by name.

One place for what the nodes, the bag analysis, the recorder and the graph runner must agree
on. Topic names are *relative* (``vehicle/seat/imu``), as ROS 2 nodes should declare them, so
``--ros-args -r __ns:=/car1`` moves a whole vehicle; in the root namespace they resolve to
``/vehicle/seat/imu`` and so on, which is what a bag of the default graph holds
(:func:`qualified`). ``/clock``, ``/tf``, ``/tf_static`` and ``/diagnostics`` are global by ROS
convention. Pure Python: the QoS of the streams are in ``ridecomfort_ros.profiles``.
"""

from __future__ import annotations

# -- topics ---------------------------------------------------------------------------------
ROAD_PROFILE = 'road/profile'
SEAT_IMU = 'vehicle/seat/imu'
BODY_FRONT_IMU = 'vehicle/body/front/imu'
BODY_REAR_IMU = 'vehicle/body/rear/imu'
#: Hub accelerometers on the unsprung masses (what road-free identification needs, with the
#: body IMUs, or the suspension travel on AXLES instead).
WHEEL_FRONT_IMU = 'vehicle/wheel/front/imu'
WHEEL_REAR_IMU = 'vehicle/wheel/rear/imu'
AXLES = 'vehicle/axles'
STATE = 'vehicle/state'
STATIC_TIRE_LOAD = 'vehicle/static_tire_load'
COMFORT_METRICS = 'comfort/metrics'
COMFORT_SEAT = 'comfort/seat'
COMFORT_SAFETY = 'comfort/safety'
CLOCK = '/clock'
DIAGNOSTICS = '/diagnostics'
TF = '/tf'
TF_STATIC = '/tf_static'
#: The road node's ``~/started`` (std_msgs/Header, latched): sent once per ride, just before its
#: first block; the stamp is the ride time of the first sample, the message's source timestamp
#: when it went out. Latched, so a subscriber that matches after the start still gets it (a
#: volatile /clock reader matched a moment late cannot: it is how the graph runner times a drive).
ROAD_STARTED = '~/started'
#: The same, as a node in the road's namespace names it (the road node is ``road_profile``).
ROAD_STARTED_TOPIC = 'road_profile/started'
#: Private topics and services of the optimiser node (``~/`` resolves under its name).
OPTIMIZER_PROGRESS = '~/progress'
OPTIMIZER_RESULT = '~/result'
#: Every consumer of the ride stream (vehicle, comfort monitor, recorder) reports on its private
#: ``~/progress`` (std_msgs/Header, PROGRESS_QOS) the ride time up to which it has taken and
#: processed everything: ``header.stamp`` = that time. The road node in fast mode stays at most
#: ``max_lead_s`` (and ``max_lead_samples``) of ride ahead of the slowest consumer that reports,
#: which bounds every queue on the way (see road_profile.road_profile_node).
#:
#: ``header.frame_id`` says who reports: an identity unique to the node instance (its fully
#: qualified name, ``#`` and a random tag: ``/bag_recorder#3fa2c91e``), so that two recorders a
#: user starts by hand, both ``/bag_recorder``, are paced on separately, followed by a state
#: for a message that is not a report: ``PROGRESS_WAITING`` (its input subscriptions have not
#: matched yet), ``PROGRESS_READY`` (they have; nothing processed in this ride yet) or
#: ``PROGRESS_LEFT`` (it leaves, with the stamp it last reported; the others carry 0). The
#: suite's reporters (:class:`ridecomfort_ros.progress.ProgressReporter`) repeat their latest
#: message at least every ``PROGRESS_HEARTBEAT_S`` (wall time) while they live. An empty
#: frame_id is a report of a tool without identity, which the road keys by its topic.
PROGRESS = '~/progress'
#: The consumers' progress topics as the road node names them (relative: in its namespace).
PACE_TOPICS = ('halfcar_model/progress', 'comfort_eval/progress', 'bag_recorder/progress')
#: Longest wall time (s) between two messages of a live reporter (report or heartbeat).
PROGRESS_HEARTBEAT_S = 0.25
#: The states of a progress message that is not a report (after the identity and a space).
PROGRESS_WAITING, PROGRESS_READY, PROGRESS_LEFT = 'waiting', 'ready', 'left'


def progress_frame(identity: str, state: str = '') -> str:
    """Return the ``header.frame_id`` of a progress message of ``identity`` ('' = a report)."""
    return f'{identity} {state}' if state else identity


def parse_progress_frame(frame_id: str) -> tuple[str, str]:
    """Split a progress message's ``header.frame_id`` into (identity, state).

    State is '' for a report, else PROGRESS_WAITING, PROGRESS_READY or PROGRESS_LEFT; identity is
    '' for a tool without one.
    """
    identity, _, state = frame_id.partition(' ')
    return identity, state


#: What a recorder of the suite records by default: every topic under these; the relative ones
#: in the recorder's namespace (``/car1/vehicle/...`` for a recorder in ``/car1``).
RECORDED_PREFIXES = ('road/', 'vehicle/', 'comfort/', 'suspension_optimizer/', CLOCK, TF, TF_STATIC,
                     DIAGNOSTICS)

# -- joints and frames ----------------------------------------------------------------------
FRONT_SUSPENSION, REAR_SUSPENSION = 'front_suspension', 'rear_suspension'
FRONT_TIRE, REAR_TIRE = 'front_tire', 'rear_tire'
#: ``vehicle/axles`` joints: suspension position = dynamic deflection (m), velocity (m/s),
#: effort = suspension force (N); tyre position = dynamic compression (m), velocity (m/s),
#: effort = total vertical tyre load, static + dynamic (N).
AXLE_JOINTS = (FRONT_SUSPENSION, REAR_SUSPENSION, FRONT_TIRE, REAR_TIRE)
#: ``vehicle/static_tire_load`` joints (effort = static load, N).
TIRE_JOINTS = (FRONT_TIRE, REAR_TIRE)
#: ``vehicle/state``: the model's five coordinates (position m or rad, velocity), then the
#: travel along the road (position = distance s in m, velocity = driving speed v in m/s).
STATE_JOINTS = ('seat', 'body_bounce', 'body_pitch', 'front_unsprung', 'rear_unsprung')
TRAVEL_JOINT = 'road_travel'

#: Frames (REP 103/105): the road is the fixed frame of a simulation; base_link the body.
ROAD_FRAME = 'road'
BASE_FRAME = 'base_link'
SEAT_FRAME = 'seat'
FRONT_AXLE_FRAME = 'front_axle'
REAR_AXLE_FRAME = 'rear_axle'
FRONT_WHEEL_FRAME = 'front_wheel'
REAR_WHEEL_FRAME = 'rear_wheel'


def suspension_joint(axle: str) -> str:
    """Return the suspension joint of ``axle`` in vehicle/axles (``front_suspension``)."""
    return f'{axle}_suspension'


def tire_joint(axle: str) -> str:
    """Return the tyre joint of ``axle`` in vehicle/axles (``front_tire``)."""
    return f'{axle}_tire'


def qualified(topic: str, namespace: str = '/') -> str:
    """Return the fully qualified name of a relative ``topic`` in ``namespace``.

    Global names stay as they are, e.g. ``qualified(SEAT_IMU) == '/vehicle/seat/imu'``.
    """
    if topic.startswith('/'):
        return topic
    ns = '/' + namespace.strip('/') if namespace.strip('/') else ''
    return f'{ns}/{topic}'


# -- selecting topics by name (``ros2 bag record`` semantics) ------------------------------
def matches(topic: str, prefixes) -> bool:
    """Tell whether ``topic`` is one of ``prefixes`` or below one (``/a/``, ``/a`` match ``/a/b``)."""
    for p in prefixes:
        if not p:
            continue
        base = p.rstrip('/')
        if topic == base or topic.startswith(base + '/'):
            return True
    return False


def is_hidden(topic: str) -> bool:
    """Tell whether ``topic`` is hidden (rcl's rule: a name part starts with ``_``).

    ``ros2 bag record`` leaves hidden topics out unless asked.
    """
    return any(part.startswith('_') for part in topic.split('/'))
