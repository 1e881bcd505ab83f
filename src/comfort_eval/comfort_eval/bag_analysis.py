"""ISO 2631-1 and ride-safety analysis of a recorded bag (``ridecomfort bag analyze``).

Reads a bag with :mod:`ride_bag` (a rosbag2 directory or a bare, even unfinished, file), takes
the seat's sensor_msgs/Imu topic through the vectorised path and makes it ready exactly as
every recording is (:mod:`comfort_eval.recording`): header stamps (log times when there are
none), rides split where the stamps start over (each ride evaluated, the longest at the top
level and the others named), samples in stamp order, the rate of the stamps' grid over the
whole ride, gaps read across, jittered stamps taken at their grid slots, irregular ones
resampled. The seat axes come from the record's own gravity by default
(:func:`comfort_eval.orientation.find_vertical`: a y-up or tilted IMU gives the vertical a_w),
or from a sensor axis, the IMU's orientation or a mounting rotation. All three axes are
evaluated (W_d, W_d, W_k; k = 1.4, 1.4, 1 seated) with their vibration total value; the
top-level ``aw``, ``mtvv``, ``vdv`` are the chosen seat axis's (z, the vertical, by default).

When the vehicle's topics are in the bag, the relative dynamic load and suspension deflection
statistics come from ``/vehicle/axles`` (total tyre load and deflection per axle) and the
static loads on ``/vehicle/static_tire_load``, and so do the ride-safety events under
``safety`` (:func:`comfort_eval.events.axle_safety`: lift-off from the recorded tyre load; stop
contact from the recorded deflection through the vehicle's stop law when it is given,
``stop_force``; the bag does not record the stops' travels).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ride_bag import BagError, BagReader, TopicNotFoundError
from ride_common import names
from ride_common.argument_error import ArgumentError, ArgumentNote
from ride_common.constants import AXLES, GRAVITY
from ride_common.names import suspension_joint, tire_joint

from .evaluator import evaluate, evaluate_axes
from .events import axle_safety, event_statistics
from .metrics import AXIS_WEIGHTINGS, SEATED_FACTORS
from .orientation import Vertical, find_vertical, level_by_orientation
from .recording import RESTART_THRESHOLD_S, TIMINGS, Record, condition, matching_ride, ride_summaries
from .safety import ALLOWABLE_TRAVEL, deflection_statistics, rdl_from_load, rdl_statistics

IMU_TYPE = 'sensor_msgs/msg/Imu'
#: The suite's topics as a bag of the default graph (root namespace) holds them.
DEFAULT_IMU_TOPIC = names.qualified(names.SEAT_IMU)
AXLES_TOPIC = names.qualified(names.AXLES)
STATIC_LOAD_TOPIC = names.qualified(names.STATIC_TIRE_LOAD)


@dataclasses.dataclass(frozen=True)
class SeatOptions:
    """How a recorded seat IMU is read.

    Which axis is vertical (``vertical``, ``mounting_rpy`` rad,
    :data:`comfort_eval.orientation.VERTICAL_CHOICES`), the accelerations' ``units`` ('m/s2' or 'g'),
    the time base (``timing``: :data:`TIMINGS`), when stamps going back start a new ride and what the
    reader does with gaps (``gaps``: :data:`comfort_eval.recording.GAP_POLICIES`).
    """

    vertical: str = 'auto'
    mounting_rpy: tuple | None = None
    units: str = 'm/s2'
    timing: str = 'auto'
    restart_threshold_s: float = RESTART_THRESHOLD_S
    gaps: str = 'read across'

    def __post_init__(self):
        if self.timing not in TIMINGS:
            raise ValueError(f'timing must be one of {", ".join(TIMINGS)}, got {self.timing!r}')
        if self.units not in ('m/s2', 'g'):
            raise ValueError(f"units must be 'm/s2' or 'g', got {self.units!r}")


@dataclasses.dataclass
class BagRide:
    """The seat signal and axle series of one ride in a bag (SI units, time in s)."""

    imu_topic: str
    t: np.ndarray                       # the uniform samples' times (stamp time base), s
    accel: np.ndarray                   # the chosen seat axis (gravity included), m/s^2
    fs: float
    timing: str                         # 'header' or 'log_time'
    counts: dict                        # the ride's stamps block
    seat: np.ndarray | None = None      # (n, 3) seat axes x, y, z (gravity included), m/s^2
    vertical: Vertical | None = None
    record: Record | None = None        # every ride of the seat topic
    origin_ns: int = 0                  # the stamp the record's times count from
    warnings: list = dataclasses.field(default_factory=list)
    axles_t: np.ndarray | None = None
    axles_fs: float | None = None
    rdl: dict | None = None             # axle -> RDL series
    deflection: dict | None = None      # axle -> deflection series, m
    static_loads: dict | None = None    # axle -> N
    tire_load: dict | None = None       # axle -> total tyre load series, N


class _ImuTopicNotFoundError(TopicNotFoundError, ArgumentError):
    """No Imu topic given and none to take by default; names the ``imu_topic`` argument."""


def imu_topic_of(bag: BagReader, topic: str | None) -> str:
    """Return the Imu topic to evaluate: the given one, else the suite's, else the only Imu topic."""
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
    raise _ImuTopicNotFoundError(f'the bag has {len(found) or "no"} sensor_msgs/msg/Imu topics'
                                 + (f' ({", ".join(found)}): choose one with imu_topic' if found else ''),
                                 ('imu_topic',))


def imu_topics(bag: BagReader) -> list[str]:
    """Return the names of the Imu topics of a bag, sorted."""
    return sorted(name for name, info in bag.topics.items() if info.type == IMU_TYPE)


def stamps_of(stamp_ns, log_time_ns, timing: str = 'auto', what: str = 'the topic') -> tuple:
    """(stamps in ns, int64, in message order; 'header' or 'log_time'; warnings).

    Header stamps unless there are none, or they do not advance (fewer than half distinct), or
    ``timing`` says otherwise.
    """
    stamp_ns, log_time_ns = np.asarray(stamp_ns).astype(np.int64), np.asarray(log_time_ns).astype(np.int64)
    notes: list[str] = []
    if timing == 'log':
        return log_time_ns, 'log_time', notes
    if not np.any(stamp_ns):
        if timing == 'header':
            raise ArgumentError(f'{what}: the messages have no header stamps (all zero): use timing log',
                                ('timing',))
        return log_time_ns, 'log_time', notes
    distinct = np.unique(stamp_ns).size
    if timing == 'auto' and distinct < 0.5 * stamp_ns.size:
        notes.append(ArgumentNote(f'{what}: only {distinct} distinct header stamps in {stamp_ns.size} messages: the '
                                  'log times are used (give ', 'timing', ' header to use the stamps)'))
        return log_time_ns, 'log_time', notes
    return stamp_ns, 'header', notes


def _origin(ns: np.ndarray) -> int:
    return int(ns.min()) if ns.size else 0


def seat_record(bag: BagReader, topic: str, options: SeatOptions = SeatOptions(), what: str | None = None) -> tuple:
    """Return an Imu topic's rides in seat axes.

    (Record of the (n, 3) seat-frame specific force (m/s^2, gravity included), Vertical, timing, stamp
    origin ns, the log times, warnings).
    """
    orientation = options.vertical == 'orientation'
    imu = bag.read_imu(topic, covariances=orientation)
    if len(imu) == 0:
        raise ValueError(f'{bag.path}: the Imu topic {topic} has no messages that could be read')
    what = what or topic
    ns, timing, notes = stamps_of(imu.stamp_ns, imu.log_time_ns, options.timing, what)
    acc = np.asarray(imu.linear_acceleration, dtype=float)
    good = np.all(np.isfinite(acc), axis=1)
    if not np.all(good):
        notes.append(f'{what}: {int(np.count_nonzero(~good))} messages with a non-finite acceleration: left out')
    if options.units == 'g':
        acc = acc * GRAVITY
    levelled = None
    if orientation:
        yaw = (options.mounting_rpy or (0.0, 0.0, 0.0))[2]
        levelled, invalid = level_by_orientation(acc, imu.orientation, imu.orientation_covariance[:, 0], yaw)
        if invalid == len(acc):
            raise ArgumentError(f'{what}: use_orientation, but no message carries an orientation (orientation_'
                                'covariance[0] = -1 or a quaternion not of unit length): use vertical auto',
                                ('use_orientation', 'vertical'))
        if invalid:
            notes.append(f'{what}: {invalid} of {len(acc)} messages carry no valid orientation: left unlevelled')
    vertical = find_vertical(acc[good], options.vertical, options.mounting_rpy,
                             None if levelled is None else levelled[good], options.units, what)
    if levelled is not None:                      # orientation: levelled sample by sample
        seat = levelled
    else:
        assert vertical.rotation is not None, 'every method but orientation gives a rotation'
        seat = acc @ vertical.rotation.T
    origin = _origin(ns[good])
    t = (ns[good] - origin) * 1e-9
    record = condition(t, seat[good], what=what, restart_threshold_s=options.restart_threshold_s,
                       gaps=options.gaps)
    return record, vertical, timing, origin, imu.log_time_ns[good], notes


def read_ride(bag: BagReader, imu_topic: str | None = None, axis: str = 'z',
              options: SeatOptions = SeatOptions()) -> BagRide:
    """Return the ride of an open bag its analysis evaluates (the longest).

    The seat signal and, if present, the axle series.
    """
    if axis not in ('x', 'y', 'z'):
        raise ValueError(f'axis must be x, y or z, got {axis!r}')
    topic = imu_topic_of(bag, imu_topic)
    record, vertical, timing, origin, log_ns, notes = seat_record(bag, topic, options)
    r = record.ride
    ride = BagRide(topic, origin * 1e-9 + r.times, r.values[:, 'xyz'.index(axis)], r.fs, timing,
                   _absolute(r.stamps, origin), seat=r.values, vertical=vertical, record=record, origin_ns=origin,
                   warnings=notes + list(record.warnings) + list(r.warnings) + list(vertical.warnings))
    if AXLES_TOPIC in bag.topics and bag.topics[AXLES_TOPIC].message_count:
        _add_axles(bag, ride, log_ns[r.source], options)
    return ride


def _absolute(stamps: dict, origin_ns: int) -> dict:
    out = dict(stamps)
    out['first_s'] = origin_ns * 1e-9 + stamps['first_s']
    out['last_s'] = origin_ns * 1e-9 + stamps['last_s']
    return out


def _add_axles(bag: BagReader, ride: BagRide, seat_log_ns: np.ndarray, options: SeatOptions):
    js = bag.read_joint_state(AXLES_TOPIC)
    ns, _, _ = stamps_of(js.stamp_ns, js.log_time_ns, options.timing, AXLES_TOPIC)
    suspension, tire = suspension_joint, tire_joint
    columns = [js.column('position', suspension(a)) if suspension(a) in js.names else np.full(len(ns), np.nan)
               for a in AXLES]
    columns += [js.column('effort', tire(a)) if tire(a) in js.names else np.full(len(ns), np.nan) for a in AXLES]
    origin = _origin(ns)
    record = condition((ns - origin) * 1e-9, np.column_stack(columns), what=AXLES_TOPIC,
                       restart_threshold_s=options.restart_threshold_s)
    # the axle ride recorded over the same log times as the seat's
    axle = matching_ride(record, js.log_time_ns, int(seat_log_ns.min()), int(seat_log_ns.max()))
    if axle is None:
        ride.warnings.append(f'{AXLES_TOPIC}: no axle samples over the seat ride\'s time: RDL and deflection '
                             'not evaluated')
        return
    if len(record.rides) > 1:
        ride.warnings.append(f'{AXLES_TOPIC}: {len(record.rides)} rides; ride {axle.number} ({axle.duration_s:.3f} s), '
                             'recorded with the seat ride evaluated, is used')
    ride.axles_t = origin * 1e-9 + axle.times
    ride.axles_fs = axle.fs
    v = axle.values
    ride.deflection = {a: v[:, i] for i, a in enumerate(AXLES) if suspension(a) in js.names}
    static = {}
    try:
        loads = bag.read_joint_state(STATIC_LOAD_TOPIC) if STATIC_LOAD_TOPIC in bag.topics else None
    except BagError:                          # not a JointState: no static loads
        loads = None
    if loads is not None:
        for a in AXLES:
            if tire(a) in loads.names:           # the latest usable load; else RDL not evaluated
                effort = loads.column('effort', tire(a))
                usable = effort[np.isfinite(effort) & (effort > 0)]
                if usable.size:
                    static[a] = float(usable[-1])
    ride.static_loads = static or None
    ride.tire_load = {a: v[:, 2 + i] for i, a in enumerate(AXLES) if tire(a) in js.names}
    ride.rdl = {a: rdl_from_load(v[:, 2 + i], static[a]) for i, a in enumerate(AXLES)
                if a in static and tire(a) in js.names}


def ride_safety(ride: BagRide, stop_force=None) -> dict | None:
    """Return the ``safety`` block of a bag's ride.

    Per axle with a recorded tyre load, the event statistics; ``stop_force(axle, deflection)`` -> N is
    the vehicle's stop law (None: stop contact unknown, its keys None). None without axle series.
    """
    if not ride.tire_load:
        return None
    axles = tuple(ride.tire_load)
    signals = {f'{axle}_tire_force': load for axle, load in ride.tire_load.items()}
    signals.update({f'{axle}_rdl': r for axle, r in (ride.rdl or {}).items() if axle in axles})
    deflections = ride.deflection or {}
    stops = stop_force is not None and all(axle in deflections for axle in axles)
    if stops:
        signals.update({f'{axle}_stop_force': stop_force(axle, deflections[axle])
                        for axle in axles})
    stats = event_statistics(signals, ride.axles_fs or ride.fs, axles=axles)
    how = 'the vehicle file\'s stops on the recorded deflection' if stops else None
    return {'stops_from': how, **{axle: axle_safety(r, stops) for axle, r in stats.items()}}


def seat_results(seat: np.ndarray, fs: float, axis: str = 'z', weighting: str | None = None,
                 factors: dict | None = None) -> dict:
    """Return the ISO 2631-1 keys of seat-frame samples (n, 3).

    The top level for ``axis`` (its ISO weighting unless ``weighting``), ``axes`` {x, y, z: the
    evaluation and its ``k``} and the vibration total value (``total_value``, ``total``), as
    ``ridecomfort evaluate`` gives.
    """
    k = dict(SEATED_FACTORS if factors is None else factors)
    both = evaluate_axes({a: seat[:, i] for i, a in enumerate('xyz')}, fs, k)
    per_axis = {a: {**r.as_dict(), 'k': k[a]} for a, r in both.axes.items()}
    name = weighting or AXIS_WEIGHTINGS[axis]
    from .weighting import weighting_parameters
    if weighting_parameters(name).name == AXIS_WEIGHTINGS[axis]:
        top = dict(per_axis[axis])
        top.pop('k')
    else:
        top = evaluate(seat[:, 'xyz'.index(axis)], fs, name).as_dict()
    top['axes'] = per_axis
    top['total_value'] = both.aw
    top['total'] = {'aw': both.aw, 'mtvv': both.mtvv, 'vdv': both.vdv, 'crest_factor': both.crest_factor,
                    'comfort': list(both.comfort), 'axis_factors': dict(both.axis_factors)}
    return top


@dataclasses.dataclass(frozen=True, kw_only=True)
class BagAnalysis:
    """The result of :func:`analyze_bag`.

    The result of :func:`analyze_bag`; :meth:`as_dict` is the ``ridecomfort bag analyze
    --json`` document (the seat's evaluation flattened into its top level, as ``ridecomfort
    evaluate`` gives it; optional blocks left out when None).

    Attributes
    ----------
    bag : dict
        The bag: ``path``, ``kind``, ``complete``, ``files``, ``ros_distro``, ``message_count``,
        ``duration_s`` (s).
    topics : list of dict
        Per topic: ``name``, ``type``, ``count``, ``span_s`` (s), ``first_ns``, ``last_ns``.
    imu_topic : str
        The seat Imu topic evaluated.
    axis : str
        The seat axis of the top-level evaluation (``x``, ``y``, ``z``).
    timing : str
        Which time the samples were taken at (header stamps or log times).
    units : str
        The unit the IMU's accelerations were read in.
    seat : dict
        The ISO 2631-1 evaluation of the seat (:func:`seat_results`: ``aw``, ``mtvv``, ``vdv``
        m/s^2 and m/s^1.75, ..., ``axes``, ``total_value``, ``total``); its ``warnings`` are in
        :attr:`warnings`.
    vertical : dict
        How the seat's vertical was found (:class:`comfort_eval.orientation.Vertical`).
    stamps : dict
        The time base: duplicates, out-of-order and gap counts, rides, evaluated time (s).
    rides : list of dict
        Every ride of the recording (a restart of the stamps starts a new one).
    deflection : dict or None
        Axle -> suspension deflection statistics (m), when the bag has the travel.
    rdl : dict or None
        Axle -> relative dynamic load statistics, when the bag has the tyre loads.
    static_tire_load_n : dict or None
        Axle -> static tyre load (N) the RDL is relative to (with ``rdl``).
    warnings : list of str
        The reading's and the seat evaluation's warnings.
    safety : dict or None
        The ride-safety events per axle (:func:`ride_safety`).
    unknown_types : list of str
        Message types in the bag the reader has no definition of.
    problems : list of str
        What is damaged or could not be decoded.
    """

    bag: dict
    topics: list[dict]
    imu_topic: str
    axis: str
    timing: str
    units: str
    seat: dict
    vertical: dict
    stamps: dict
    rides: list[dict]
    deflection: dict | None = None
    rdl: dict | None = None
    static_tire_load_n: dict | None = None
    warnings: list[str]
    safety: dict | None = None
    unknown_types: list[str]
    problems: list[str]

    def as_dict(self) -> dict:
        """Return the ``ridecomfort bag analyze --json`` document."""
        out = {'bag': self.bag, 'topics': self.topics, 'imu_topic': self.imu_topic, 'axis': self.axis,
               'timing': self.timing, 'units': self.units, **self.seat, 'warnings': self.warnings,
               'vertical': self.vertical, 'stamps': self.stamps, 'rides': self.rides}
        if self.deflection is not None:
            out['deflection'] = self.deflection
        if self.rdl is not None:
            out['rdl'] = self.rdl
            out['static_tire_load_n'] = self.static_tire_load_n
        if self.safety is not None:
            out['safety'] = self.safety
        out['unknown_types'] = self.unknown_types
        out['problems'] = self.problems
        return out


def analyze_bag(path, imu_topic: str | None = None, axis: str = 'z', weighting: str | None = None,
                allowable_travel: float = ALLOWABLE_TRAVEL, stop_force=None,
                options: SeatOptions = SeatOptions()) -> BagAnalysis:
    """Analyse a recorded drive.

    The bag's topics, the ISO 2631-1 evaluation of the seat Imu (the ``ridecomfort evaluate`` keys for
    the seat axis ``axis``, all three axes and the total value, ``vertical``, ``timing``, ``stamps``,
    every ride under ``rides``) and, if the vehicle topics are there, the RDL and deflection statistics
    and the ride-safety events per axle (see :func:`ride_safety` for ``stop_force``).
    """
    with BagReader(path) as bag:
        ride = read_ride(bag, imu_topic, axis, options)
        info = bag.info()
    record, vertical, seat_axes = ride.record, ride.vertical, ride.seat
    assert record is not None and vertical is not None and seat_axes is not None, 'read_ride sets them'
    seat = seat_results(seat_axes, ride.fs, axis, weighting)
    notes = list(ride.warnings)
    if axis != 'z' and vertical.method == 'auto' and vertical.axis[-1] == axis:
        notes.append(ArgumentNote('', 'axis', f' {axis} is the seat\'s {axis} (horizontal); the sensor\'s '
                                  f'{vertical.axis} carries gravity and is the seat\'s z here: the vertical is ',
                                  'axis', ' z (the default)'))
    deflection = rdl = static = None
    if ride.deflection:
        deflection = {axle: s.as_dict() for axle, s in
                      deflection_statistics(ride.deflection, allowable_travel).items()}
    if ride.rdl:
        rdl = {axle: s.as_dict() for axle, s in rdl_statistics(ride.rdl).items()}
        static = ride.static_loads
    elif ride.axles_t is not None:
        notes.append(f'no static tyre loads in the bag ({STATIC_LOAD_TOPIC}): RDL not evaluated')
    return BagAnalysis(
        bag={key: info[key] for key in ('path', 'kind', 'complete', 'files', 'ros_distro', 'message_count',
                                        'duration_s')},
        topics=[{'name': t['name'], 'type': t['type'], 'count': t['message_count'],
                 'span_s': t['duration_s'], 'first_ns': t['first_ns'], 'last_ns': t['last_ns']}
                for t in info['topics']],
        imu_topic=ride.imu_topic, axis=axis, timing=ride.timing, units=options.units, seat=seat,
        vertical=vertical.as_dict(), stamps=ride.counts,
        rides=ride_summaries(record, lambda r: seat_results(r.values, r.fs, axis, weighting), seat,
                             ride.origin_ns * 1e-9),
        deflection=deflection, rdl=rdl, static_tire_load_n=static,
        warnings=notes + list(seat['warnings']), safety=ride_safety(ride, stop_force),
        unknown_types=info['unknown_types'],
        problems=info['problems'] + [f'{t}: {e}' for t, e in info['decode_errors'].items()])
