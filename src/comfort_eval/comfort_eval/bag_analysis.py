"""ISO 2631-1 and ride-safety analysis of a recorded bag (``ridecomfort bag analyze``).

Reads a rosbag2 directory or a bare (even unfinished) ``.mcap`` with :mod:`ride_bag`, takes
the seat's sensor_msgs/Imu topic through the vectorised path, orders its samples by header
stamp (log time when the stamps are missing) with :class:`comfort_eval.stamps.StampFilter`,
and evaluates it exactly as the comfort node and ``ridecomfort evaluate`` do. When the
vehicle's topics are in the bag, the relative dynamic load and suspension deflection
statistics come from ``/vehicle/axles`` (total tyre load and deflection per axle) and the
static loads on ``/vehicle/static_tire_load``, and so do the ride-safety events under
``safety`` (:func:`comfort_eval.events.axle_safety`: lift-off from the recorded tyre load; stop
contact from the recorded deflection through the vehicle's stop law when it is given,
``stop_force``; the bag does not record the stops' travels).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from ride_bag import BagReader, TopicNotFoundError
from ridecomfort_ros import contract

from .events import axle_safety, event_statistics
from .metrics import evaluate
from .safety import ALLOWABLE_TRAVEL, deflection_statistics, rdl_from_load, rdl_statistics
from .stamps import StampFilter, estimate_rate

IMU_TYPE = 'sensor_msgs/msg/Imu'
#: The suite's topics as a bag of the default graph (root namespace) holds them.
DEFAULT_IMU_TOPIC = contract.qualified(contract.SEAT_IMU)
AXLES_TOPIC = contract.qualified(contract.AXLES)
STATIC_LOAD_TOPIC = contract.qualified(contract.STATIC_TIRE_LOAD)
AXLES = contract.AXLE_NAMES


@dataclasses.dataclass
class BagRide:
    """The seat signal and axle series of one ride in a bag (SI units, time in s)."""

    imu_topic: str
    t: np.ndarray                       # accepted seat samples, ordered, s
    accel: np.ndarray                   # linear acceleration on the chosen axis (gravity included), m/s^2
    fs: float
    timing: str                         # 'header' or 'log_time'
    counts: dict                        # duplicates, out_of_order, gaps, gap_time_s, rides
    axles_t: np.ndarray | None = None
    rdl: dict | None = None             # axle -> RDL series
    deflection: dict | None = None      # axle -> deflection series, m
    static_loads: dict | None = None    # axle -> N
    tire_load: dict | None = None       # axle -> total tyre load series, N


def imu_topic_of(bag: BagReader, topic: str | None) -> str:
    """The Imu topic to evaluate: the given one, else the suite's, else the only Imu topic."""
    if topic:
        if topic not in bag.topics:
            raise TopicNotFoundError(f'topic {topic} is not in the bag (Imu topics: '
                                     f'{", ".join(imu_topics(bag)) or "none"})')
        return topic
    if DEFAULT_IMU_TOPIC in bag.topics:
        return DEFAULT_IMU_TOPIC
    found = imu_topics(bag)
    if len(found) == 1:
        return found[0]
    raise TopicNotFoundError(f'the bag has {len(found) or "no"} sensor_msgs/msg/Imu topics'
                             + (f' ({", ".join(found)}): choose one with --imu-topic' if found else ''))


def imu_topics(bag: BagReader) -> list[str]:
    return sorted(name for name, info in bag.topics.items() if info.type == IMU_TYPE)


def _ordered(stamps_s, fs=None):
    """Accepted indices of the first ride in a stamp sequence, and the stamp counts."""
    fs = fs or estimate_rate(stamps_s[:min(stamps_s.size, 1000)])
    flt = StampFilter(fs)
    keep, restart = flt.push(stamps_s)
    counts = flt.counts.as_dict()
    counts['rides'] = 1 if restart is None else 2      # at least: the analysis covers the first
    if restart is not None:
        keep = keep[keep < restart]
    return keep, fs, counts


def read_ride(bag: BagReader, imu_topic: str | None = None, axis: str = 'z') -> BagRide:
    """The ride recorded in an open bag: the seat signal and, if present, the axle series."""
    if axis not in ('x', 'y', 'z'):
        raise ValueError(f'axis must be x, y or z, got {axis!r}')
    topic = imu_topic_of(bag, imu_topic)
    imu = bag.read_imu(topic)
    if len(imu) == 0:
        raise ValueError(f'{bag.path}: the Imu topic {topic} has no messages that could be read')
    timing = 'header' if np.any(imu.stamp_ns) else 'log_time'
    stamps = (imu.stamp_ns if timing == 'header' else imu.log_time_ns).astype(np.int64) * 1e-9
    keep, fs, counts = _ordered(stamps)
    accel = imu.linear_acceleration[keep, 'xyz'.index(axis)]
    ride = BagRide(topic, stamps[keep], accel, fs, timing, counts)
    if AXLES_TOPIC in bag.topics and bag.topics[AXLES_TOPIC].message_count:
        _add_axles(bag, ride)
    return ride


def _add_axles(bag: BagReader, ride: BagRide):
    js = bag.read_joint_state(AXLES_TOPIC)
    t = js.stamp_ns.astype(np.int64) * 1e-9 if np.any(js.stamp_ns) else js.log_time_ns * 1e-9
    keep, _, _ = _ordered(t, ride.fs)
    ride.axles_t = t[keep]
    suspension, tire = contract.suspension_joint, contract.tire_joint
    ride.deflection = {axle: js.column('position', suspension(axle))[keep] for axle in AXLES
                       if suspension(axle) in js.names}
    static = {}
    if STATIC_LOAD_TOPIC in bag.topics:
        for message in bag.messages(STATIC_LOAD_TOPIC):
            if message.msg is None:
                continue
            names, efforts = list(message.msg.name), list(message.msg.effort)
            for axle in AXLES:
                k = names.index(tire(axle)) if tire(axle) in names else len(efforts)
                if k < len(efforts) and math.isfinite(efforts[k]) and efforts[k] > 0:
                    static[axle] = float(efforts[k])      # else no usable load: RDL not evaluated
    ride.static_loads = static or None
    ride.tire_load = {axle: js.column('effort', tire(axle))[keep] for axle in AXLES
                      if tire(axle) in js.names}
    ride.rdl = {axle: rdl_from_load(js.column('effort', tire(axle))[keep], static[axle])
                for axle in AXLES if axle in static and tire(axle) in js.names}


def ride_safety(ride: BagRide, stop_force=None) -> dict | None:
    """The ``safety`` block of a bag's ride: per axle with a recorded tyre load, the event
    statistics; ``stop_force(axle, deflection)`` -> N is the vehicle's stop law (None: stop
    contact unknown, its keys None). None without axle series."""
    if not ride.tire_load:
        return None
    axles = tuple(ride.tire_load)
    signals = {f'{axle}_tire_force': load for axle, load in ride.tire_load.items()}
    signals.update({f'{axle}_rdl': r for axle, r in (ride.rdl or {}).items() if axle in axles})
    stops = stop_force is not None and all(axle in (ride.deflection or {}) for axle in axles)
    if stops:
        signals.update({f'{axle}_stop_force': stop_force(axle, ride.deflection[axle])
                        for axle in axles})
    stats = event_statistics(signals, ride.fs, axles=axles)
    how = 'the vehicle file\'s stops on the recorded deflection' if stops else None
    return {'stops_from': how, **{axle: axle_safety(r, stops) for axle, r in stats.items()}}


def analyze_bag(path, imu_topic: str | None = None, axis: str = 'z', weighting: str | None = None,
                allowable_travel: float = ALLOWABLE_TRAVEL, stop_force=None) -> dict:
    """The ``ridecomfort bag analyze`` result: the bag's topics, the ISO 2631-1 evaluation of
    the seat Imu (the ``ridecomfort evaluate`` keys) and, if the vehicle topics are there, the
    RDL and deflection statistics and the ride-safety events per axle (see :func:`ride_safety`
    for ``stop_force``)."""
    with BagReader(path) as bag:
        ride = read_ride(bag, imu_topic, axis)
        info = bag.info()
    result = {
        'bag': {key: info[key] for key in ('path', 'kind', 'complete', 'files', 'ros_distro', 'message_count',
                                           'duration_s')},
        'topics': [{'name': t['name'], 'type': t['type'], 'count': t['message_count'],
                    'span_s': t['duration_s'], 'first_ns': t['first_ns'], 'last_ns': t['last_ns']}
                   for t in info['topics']],
        'imu_topic': ride.imu_topic, 'axis': axis, 'timing': ride.timing,
    }
    result.update(evaluate(ride.accel, ride.fs, weighting or ('Wk' if axis == 'z' else 'Wd')).as_dict())
    result['stamps'] = {**ride.counts, 'first_s': float(ride.t[0]), 'last_s': float(ride.t[-1])}
    if ride.deflection:
        result['deflection'] = {axle: s.as_dict() for axle, s in
                                deflection_statistics(ride.deflection, allowable_travel).items()}
    if ride.rdl:
        result['rdl'] = {axle: s.as_dict() for axle, s in rdl_statistics(ride.rdl).items()}
        result['static_tire_load_n'] = ride.static_loads
    elif ride.axles_t is not None:
        result['warnings'] = result['warnings'] + [f'no static tyre loads in the bag ({STATIC_LOAD_TOPIC}): '
                                                   'RDL not evaluated']
    safety = ride_safety(ride, stop_force)
    if safety is not None:
        result['safety'] = safety
    result['unknown_types'] = info['unknown_types']
    result['problems'] = info['problems'] + [f'{t}: {e}' for t, e in info['decode_errors'].items()]
    return result
