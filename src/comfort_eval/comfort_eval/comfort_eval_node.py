"""comfort_eval_node: rolling ISO 2631-1 evaluation of a seat IMU and ride-safety statistics.

Subscribes
  imu_topic (vehicle/seat/imu)         sensor_msgs/Imu: any seat IMU (the simulation, a real
                                       vehicle's driver, a bag being played); linear_acceleration is
                                       the specific force (gravity included), rotated into seat axes
                                       from its own gravity (``vertical: auto``, the default: a y-up
                                       or tilted IMU gives the vertical), by ``mounting_rpy`` or the
                                       IMU's own orientation (``use_orientation``); QoS:
                                       ``reliability`` (default auto: as
                                       the publishers offer, so a best-effort driver is heard) and the
                                       standard ``qos_overrides.<topic>.subscription.*`` parameters
  axles_topic (vehicle/axles)          sensor_msgs/JointState, optional: joints front/rear_suspension
                                       (position = deflection, m) and front/rear_tire (effort = tyre
                                       load, static + dynamic, N)
  static_load_topic (vehicle/static_tire_load) sensor_msgs/JointState, transient local: effort =
                                       static tyre loads (N), for RDL = load / static - 1
Publishes (every ``publish_period_s`` of data time; stamps in data time)
  comfort/seat                         ride_comfort_interfaces/ComfortMetrics: running RMS, a_w so far
                                       (total and per axis), MTVV, VDV, crest factor, comfort reaction,
                                       sample rate, counts and stamp checks (plot these)
  comfort/safety                       ride_comfort_interfaces/RideSafety: RDL, deflection and the
                                       lift-off events per axle
  comfort/metrics, /diagnostics        diagnostic_msgs/DiagnosticArray: the same as statuses "comfort_eval:
                                       seat" and "comfort_eval: ride safety", WARN/ERROR past the
                                       discomfort and lift-off thresholds (for the diagnostics aggregator)
  ~/progress                           std_msgs/Header, transient local: the data time evaluated so far
                                       (the road node paces on it; frame_id = this node's reporter
                                       identity, :mod:`ridecomfort_ros.progress`)
Services
  ~/reset    std_srvs/Trigger   start a new evaluation
  ~/summary  std_srvs/Trigger   the evaluation so far as JSON (the ``ridecomfort evaluate`` keys,
                                plus ``rdl``, ``deflection``, ``events``, ``stamps``, ``rate`` and
                                ``lost``: seat samples DDS reported lost to the subscription, also
                                in comfort/seat ``lost`` and the seat status's key ``lost``)

The evaluation is :class:`comfort_eval.monitor.SeatMonitor` (bad samples counted and skipped,
the rate from the grid of the stamps over a window, gaps as a bag's, restarts, axes and
the vertical), identical to the batch evaluation of the same samples; this node decodes the
messages (vectorised, from their CDR bytes: :mod:`ride_bag.cdr.imu`, :mod:`ride_bag.cdr.joint_state`)
and publishes.
"""

from __future__ import annotations

import math

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
import numpy as np
from rclpy.clock import Clock, ClockType
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.qos_overriding_options import QoSOverridingOptions
from sensor_msgs.msg import Imu, JointState
from std_srvs.srv import Trigger

from ride_bag.cdr import imu as imu_codec
from ride_bag.cdr import joint_state as js_codec
from ride_comfort_interfaces.msg import AxleSafety, ComfortMetrics, RideSafety
from ride_common import names
from ride_common.argument_error import spelled
from ride_common.constants import AXLES
from ride_common.deprecations import ALIASES
from ride_common.jsonable import dumps
from ride_common.names import suspension_joint, tire_joint
from ride_common.parameter_spec import ParameterSpec
from ride_common.timestamps import to_nanoseconds
from ridecomfort_ros import profiles
from ridecomfort_ros.parameters import check_changes, check_startup, declare_parameters
from ridecomfort_ros.progress import ProgressReporter
from ridecomfort_ros.queued import take_queued
from ridecomfort_ros.runtime import run
from ridecomfort_ros.stamps import set_stamp

from .comfort import COMFORT_BANDS
from .metrics import MAX_ABS_ACCELERATION, SEATED_FACTORS
from .monitor import MonitorSettings, SeatMonitor
from .orientation import UNITS, VERTICAL_CHOICES
from .safety import ALLOWABLE_TRAVEL
from .weighting import WEIGHTINGS

AXES = 'xyz'
RELIABILITIES = ('auto', 'reliable', 'best_effort')


def _finite_list(n):
    return lambda v: None if len(v) == n and all(math.isfinite(x) for x in v) else f'must be {n} finite numbers'


PARAMETERS = (
    ParameterSpec('imu_topic', names.SEAT_IMU, 'sensor_msgs/Imu topic of the seat', read_only=True),
    ParameterSpec('axes', 'z', 'seat axes evaluated: one of x, y, z, or several (e.g. xyz: the vibration total '
                  'value with axis_factors)', read_only=True,
                  check=lambda v: None if v and set(v) <= set(AXES) and len(set(v)) == len(v) else
                  'must be distinct letters of xyz'),
    ParameterSpec('axis', '', 'deprecated: the single axis evaluated (use axes)', choices=('', 'x', 'y', 'z'),
                  read_only=True),
    ParameterSpec('weighting', '', 'ISO 2631-1 weighting of a single axis: Wk (vertical), Wd, We, Wf; empty = '
                  'Wk for z, Wd for x and y', choices=('',) + tuple(WEIGHTINGS), read_only=True),
    ParameterSpec('axis_factors', [SEATED_FACTORS[a] for a in AXES], 'multiplying factors k_x, k_y, k_z of '
                  'several axes (default seated, ISO 2631-1 clause 7)', read_only=True,
                  check=lambda v: None if len(v) == 3 and all(math.isfinite(x) and 0 < x <= 100 for x in v)
                  else 'must be three factors 0 < k <= 100'),
    ParameterSpec('sample_rate_hz', 0.0, 'sample rate of the IMU; 0 = from the stamps (the grid they sit on over '
                  'rate_window steps, re-estimated on a lasting change)', 'Hz', minimum=0.0, maximum=100000.0,
                  read_only=True),
    ParameterSpec('rate_window', 200, 'stamp steps the rate estimate takes (and, with vertical auto, samples whose '
                  'mean gravity gives the vertical)', minimum=4, maximum=100000, read_only=True),
    ParameterSpec('vertical', 'auto', 'which way is up: auto (the record\'s gravity: a y-up or tilted IMU is '
                  'rotated so that it is the seat\'s z), a sensor axis (+x, +y, +z, -x, -y, -z; a bare y reads as '
                  'true in YAML), orientation (as use_orientation) or mounting (mounting_rpy); a non-zero '
                  'mounting_rpy or use_orientation choose theirs', choices=VERTICAL_CHOICES, read_only=True),
    ParameterSpec('units', 'm/s2', 'units of linear_acceleration: m/s2 (REP 145) or g (converted with 9.80665)',
                  choices=UNITS, read_only=True),
    ParameterSpec('mounting_rpy', [0.0, 0.0, 0.0], 'roll, pitch, yaw of the IMU frame in the seat frame '
                  '(f_seat = R f_imu)', 'rad', read_only=True,
                  check=lambda v: _finite_list(3)(v) or (None if all(abs(x) <= 2 * math.pi for x in v)
                                                         else 'each angle within +-2 pi')),
    ParameterSpec('use_orientation', False, 'level the specific force with the IMU\'s own orientation (its '
                  'roll and pitch; the yaw of mounting_rpy still applies)', read_only=True),
    ParameterSpec('reliability', 'auto', 'IMU subscription: auto (as the publishers offer), reliable or '
                  'best_effort', choices=RELIABILITIES, read_only=True),
    ParameterSpec('reliable', True, 'deprecated: false = reliability best_effort', read_only=True),
    ParameterSpec('max_abs_acceleration', MAX_ABS_ACCELERATION, 'samples beyond this are counted and skipped',
                  'm/s^2', minimum=1.0, maximum=MAX_ABS_ACCELERATION, read_only=True),
    ParameterSpec('axles_topic', names.AXLES, 'sensor_msgs/JointState with deflections and tyre loads; empty = '
                  'none', read_only=True),
    ParameterSpec('static_load_topic', names.STATIC_TIRE_LOAD, 'latched sensor_msgs/JointState with the static '
                  'tyre loads', read_only=True),
    ParameterSpec('front_static_load', 0.0, 'static front tyre load; 0 = from the topic', 'N', minimum=0.0,
                  maximum=1e7),
    ParameterSpec('rear_static_load', 0.0, 'static rear tyre load; 0 = from the topic', 'N', minimum=0.0,
                  maximum=1e7),
    ParameterSpec('publish_period_s', 1.0, 'data time between metrics messages', 's', minimum=0.0,
                  strict_minimum=True, maximum=3600.0),
    ParameterSpec('allowable_travel_m', ALLOWABLE_TRAVEL, 'allowable suspension travel for 3 sigma', 'm', minimum=0.0,
                  strict_minimum=True, maximum=1.0, read_only=True),
    ParameterSpec('warn_aw', 0.8, 'a_w from which the seat status is WARN (Annex C: uncomfortable)', 'm/s^2',
                  minimum=0.0, maximum=100.0),
    ParameterSpec('error_aw', 1.25, 'a_w from which it is ERROR (very uncomfortable)', 'm/s^2', minimum=0.0,
                  strict_minimum=True, maximum=100.0),
    ParameterSpec('lift_off_error_fraction', 0.01, 'fraction of samples with a wheel off the ground (RDL <= -1) '
                  'from which the ride-safety status is ERROR (any lift-off is WARN)', minimum=0.0, maximum=1.0),
    ParameterSpec('restart_threshold_s', 1.0, 'stamps going back further start a new evaluation', 's',
                  minimum=0.0, strict_minimum=True, maximum=1e6, read_only=True),
    ParameterSpec('gap_factor', 1.5, 'a run of missing grid slots spanning more than this many sample periods is a '
                  'gap (1.5: one missing sample)', minimum=1.0, strict_minimum=True, maximum=1000.0, read_only=True),
)

#: The name of each parameter for the library argument it sets (the same word): the seat's notes
#: name those arguments, and the node shows them in its log and summary as its parameters.
PARAMETER_NAMES = {p.name: p.name for p in PARAMETERS}


def _text(value) -> str:
    if isinstance(value, float):
        return repr(value) if math.isfinite(value) else 'nan'
    if isinstance(value, (list, tuple)):
        return '; '.join(map(str, value))
    return str(value)


def comfort_code(aw: float) -> tuple[int, str]:
    """Return the code and text of the ISO 2631-1 Annex C reaction to ``aw``.

    The most severe ISO 2631-1 Annex C reaction whose band holds ``aw`` (index 0-5; 255 if a_w
    is not known yet) and the reactions as text.
    """
    if not math.isfinite(aw):
        return ComfortMetrics.COMFORT_UNKNOWN, ''
    held = [i for i, band in enumerate(COMFORT_BANDS) if band.holds(aw)]
    return (held[-1] if held else ComfortMetrics.COMFORT_UNKNOWN), ' / '.join(COMFORT_BANDS[i].reaction for i in held)


class ComfortEvalNode(Node):
    """The comfort_eval node: evaluates the seat IMU and the axles live (ISO 2631-1, ride safety)."""

    def __init__(self, **kwargs):
        super().__init__('comfort_eval', **kwargs)
        declare_parameters(self, PARAMETERS)
        check_startup(self, PARAMETERS)
        if self.get_parameter('warn_aw').value > self.get_parameter('error_aw').value:
            raise ValueError('warn_aw must not be above error_aw')
        self.add_on_set_parameters_callback(self._check_parameters)
        p = self.get_parameter
        axes = p('axis').value or p('axes').value
        defaults = {spec.name: spec.default for spec in PARAMETERS}
        for row in ALIASES:            # a deprecated parameter given: say what replaces it, and when it goes
            if row.where == 'comfort_eval_node' and p(row.name).value != defaults[row.name]:
                self.get_logger().warning(row.warning())
        self.settings = MonitorSettings(
            axes=axes, weighting=p('weighting').value, factors=tuple(p('axis_factors').value),
            sample_rate_hz=p('sample_rate_hz').value, rate_window=p('rate_window').value,
            mounting_rpy=tuple(p('mounting_rpy').value), use_orientation=p('use_orientation').value,
            gap_factor=p('gap_factor').value, restart_threshold_s=p('restart_threshold_s').value,
            allowable_travel_m=p('allowable_travel_m').value, max_abs_acceleration=p('max_abs_acceleration').value,
            vertical=p('vertical').value, units=p('units').value)
        self.monitor = SeatMonitor(self.settings, on_restart=self._on_evaluation_end)

        self.metrics_pub = self.create_publisher(DiagnosticArray, names.COMFORT_METRICS, profiles.STATUS_QOS)
        self.diagnostics_pub = self.create_publisher(DiagnosticArray, names.DIAGNOSTICS, profiles.STATUS_QOS)
        self.seat_pub = self.create_publisher(ComfortMetrics, names.COMFORT_SEAT, profiles.STATUS_QOS)
        self.safety_pub = self.create_publisher(RideSafety, names.COMFORT_SAFETY, profiles.STATUS_QOS)
        # ready (for the road's start) once the seat IMU subscription has matched a publisher
        self.progress = ProgressReporter(
            self, ready=lambda: self.imu_sub is not None and self.imu_sub.get_publisher_count() > 0)
        self.imu_sub = self.axles_sub = None
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(0.05, self._subscribe, clock=self._steady)
        if p('axles_topic').value:
            self.create_subscription(JointState, p('static_load_topic').value, self._on_static_loads,
                                     profiles.LATCHED_QOS)
        self.create_service(Trigger, '~/reset', self._on_reset)
        self.create_service(Trigger, '~/summary', self._on_summary)
        self.published = 0
        self.imu_messages = 0                # seat messages taken (good or bad)
        self.lost = 0                        # seat messages DDS reported lost (message-lost event)
        self._next_publish = None
        self._subscribe()
        # ready the weighting filter now if the rate is known (its design comes from the
        # set-up's cache, numpy only; a rate designed for the first time needs scipy)
        if self.settings.sample_rate_hz > 0:
            from .monitor import Evaluation
            Evaluation(self.settings, self.settings.sample_rate_hz)

    # -- QoS and subscriptions ---------------------------------------------------------------
    def _reliability(self, topic: str):
        """Return the reliability to subscribe ``topic`` with, or None while 'auto' has no publisher yet."""
        choice = self.get_parameter('reliability').value
        if not self.get_parameter('reliable').value:
            choice = 'best_effort'
        if choice == 'reliable':
            return ReliabilityPolicy.RELIABLE
        if choice == 'best_effort':
            return ReliabilityPolicy.BEST_EFFORT
        offers = self.get_publishers_info_by_topic(self.resolve_topic_name(topic))
        if not offers:
            return None
        # as ros2 bag record: reliable only if every publisher offers reliable
        reliable = all(o.qos_profile.reliability == ReliabilityPolicy.RELIABLE for o in offers)
        return ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT

    def _subscribe(self):
        for attr, topic, callback in (('imu_sub', self.get_parameter('imu_topic').value, self._on_imu),
                                      ('axles_sub', self.get_parameter('axles_topic').value, self._on_axles)):
            if getattr(self, attr) is not None or not topic:
                continue
            reliability = self._reliability(topic)
            if reliability is None:
                continue
            qos = QoSProfile(depth=profiles.SENSOR_QOS.depth, reliability=reliability)
            msg_type = Imu if attr == 'imu_sub' else JointState
            events = SubscriptionEventCallbacks(message_lost=self._on_imu_lost) \
                if attr == 'imu_sub' else None
            setattr(self, attr, self.create_subscription(
                msg_type, topic, callback, qos, raw=True, event_callbacks=events,
                qos_overriding_options=QoSOverridingOptions.with_default_policies()))
            self.get_logger().info(f'evaluating {self.resolve_topic_name(topic)} ({reliability.name.lower()})')

    def _check_parameters(self, params):
        result = check_changes(PARAMETERS, params)
        if result.successful:
            warn = next((p.value for p in params if p.name == 'warn_aw'), self.get_parameter('warn_aw').value)
            error = next((p.value for p in params if p.name == 'error_aw'), self.get_parameter('error_aw').value)
            if warn > error:
                result.successful, result.reason = False, 'warn_aw must not be above error_aw'
        return result

    # -- state -------------------------------------------------------------------------------
    def _on_reset(self, request, response):
        self.monitor.reset()
        self.progress.reset()
        self._next_publish = None
        response.success, response.message = True, 'evaluation reset'
        return response

    def _on_summary(self, request, response):
        ev = self.monitor.evaluation
        if ev is None or not ev.samples:
            response.success, response.message = False, 'no samples evaluated yet'
            return response
        response.success = True
        response.message = dumps(spelled({**self.monitor.summary(), 'lost': self.lost}, PARAMETER_NAMES))
        return response

    def _on_imu_lost(self, info):
        """Keep DDS's total of seat samples lost to the subscription (its message-lost event)."""
        self.lost = info.total_count

    def _on_static_loads(self, msg: JointState):
        for axle in AXLES:
            name = names.tire_joint(axle)
            if name in msg.name and len(msg.effort) == len(msg.name):
                self.monitor.static_loads[axle] = float(msg.effort[msg.name.index(name)])
        self._apply_given_static_loads()

    def _apply_given_static_loads(self):
        for axle in AXLES:
            given = self.get_parameter(f'{axle}_static_load').value
            if given > 0:
                self.monitor.static_loads[axle] = given

    def _on_evaluation_end(self, evaluation):
        self.get_logger().info('the stamps went back or the rate changed: new evaluation')
        self._publish()
        self._next_publish = None

    # -- data --------------------------------------------------------------------------------
    def _on_imu(self, data: bytes):
        msgs = [data] + [m for m, _ in take_queued(self.imu_sub)]
        self.imu_messages += len(msgs)
        d = imu_codec.decode_messages(msgs, covariances=self.settings.use_orientation)
        cov0 = d['orientation_covariance'][:, 0] if self.settings.use_orientation else None
        self.monitor.feed(d['stamp_ns'] * 1e-9, d['linear_acceleration'], d['orientation'], cov0)
        self.monitor.rejected += d['failed']
        for note in self.monitor.take_notes():
            self.get_logger().warning(spelled(note, PARAMETER_NAMES))
        self._after_data()

    def _on_axles(self, data: bytes):
        msgs = [data] + [m for m, _ in take_queued(self.axles_sub)]
        self._apply_given_static_loads()
        groups = js_codec.decode_messages(msgs)
        self.monitor.rejected += groups.failed       # not a JointState: left out, counted
        for group in groups:
            rows, stamp, names, values = group[:4]
            n = len(rows)
            defl = np.full((n, 2), np.nan)
            load = np.full((n, 2), np.nan)
            for i, axle in enumerate(AXLES):
                if suspension_joint(axle) in names and 'position' in values:
                    defl[:, i] = values['position'][:, names.index(suspension_joint(axle))]
                if tire_joint(axle) in names and 'effort' in values:
                    load[:, i] = values['effort'][:, names.index(tire_joint(axle))]
            order = np.argsort(rows, kind='stable')
            self.monitor.feed_axles(stamp[order] * 1e-9, defl[order], load[order])
        self._after_data()

    def _after_data(self):
        progress = self.monitor.progress
        if progress is not None:
            self.progress.report(to_nanoseconds(max(progress, 0.0)))
        ev = self.monitor.evaluation
        if ev is None or ev.last_t is None:
            return
        period = self.get_parameter('publish_period_s').value
        if self._next_publish is None:
            self._next_publish = ev.first_t + period
        if ev.last_t + 1e-9 < self._next_publish:
            return
        self._publish()
        while self._next_publish <= ev.last_t + 1e-9:
            self._next_publish += period

    def _publish(self):
        ev = self.monitor.evaluation
        if ev is None or ev.values is None or ev.last_t is None:
            return
        summary = self.monitor.summary()
        array = DiagnosticArray()
        set_stamp(array.header.stamp, ev.last_t)
        array.status.append(self._seat_status(summary))
        if 'rdl' in summary or 'deflection' in summary:
            array.status.append(self._safety_status(summary))
        self.metrics_pub.publish(array)
        self.diagnostics_pub.publish(array)
        self.seat_pub.publish(self._seat_message(summary, array.header.stamp))
        if 'deflection' in summary:
            self.safety_pub.publish(self._safety_message(summary, array.header.stamp))
        self.published += 1

    def _seat_message(self, s: dict, stamp) -> ComfortMetrics:
        m = ComfortMetrics()
        m.header.stamp = stamp
        m.imu_topic = self.resolve_topic_name(self.get_parameter('imu_topic').value)
        m.sample_rate_hz = float(s['fs_hz'])
        m.samples, m.duration_s = int(s['samples']), float(s['duration_s'])
        m.aw, m.mtvv, m.vdv, m.crest_factor = (float(s[k]) for k in ('aw', 'mtvv', 'vdv', 'crest_factor'))
        if 'axes' in s:
            per_axis = {a: r['aw'] for a, r in s['axes'].items()}
            m.running_rms = float(s.get('running_total_value', math.nan))
            m.running_rms_exponential = math.nan
            m.mtvv_ratio = m.vdv_ratio = math.nan
        else:
            per_axis = {self.settings.axes: s['aw']}
            m.running_rms, m.running_rms_exponential = float(s['running_rms']), float(s['running_rms_exponential'])
            m.mtvv_ratio, m.vdv_ratio = float(s['mtvv_ratio']), float(s['vdv_ratio'])
        m.aw_x, m.aw_y, m.aw_z = (float(per_axis.get(a, math.nan)) for a in AXES)
        m.comfort_code, m.comfort_label = comfort_code(m.aw)
        st = s['stamps']
        m.duplicates, m.out_of_order, m.gaps = st['duplicates'], st['out_of_order'], st['gaps']
        m.rejected, m.gap_time_s = st['rejected'], float(st['gap_time_s'])
        m.rate_changes = s['rate']['changes']
        m.lost = self.lost
        return m

    def _safety_message(self, s: dict, stamp) -> RideSafety:
        m = RideSafety()
        m.header.stamp = stamp
        m.allowable_travel_m = float(self.get_parameter('allowable_travel_m').value)
        m.model = 'nonlinear' if any(e['lift_off_events'] or e['min_tire_load_N'] <= 0
                                     for e in s['events'].values()) else 'linear'
        for axle in AXLES:
            a = AxleSafety()
            d, e = s['deflection'][axle], s['events'][axle]
            a.static_load_n = float(self.monitor.static_loads.get(axle, 0.0))
            if 'rdl' in s:
                r = s['rdl'][axle]
                a.rdl_rms, a.rdl_max_abs, a.rdl_min = float(r['rms']), float(r['max_abs']), float(r['min'])
                a.lift_off_fraction = float(r['lift_off_fraction'])
            else:
                a.rdl_rms = a.rdl_max_abs = a.rdl_min = a.lift_off_fraction = math.nan
            a.lift_off_events = int(e['lift_off_events'])
            a.min_tire_load_n = float(e['min_tire_load_N'])
            a.deflection_rms, a.deflection_3sigma = float(d['rms']), float(d['three_sigma'])
            a.deflection_max_abs, a.deflection_utilization = float(d['max_abs']), float(d['utilisation'])
            a.within_travel = bool(d['within_travel'])
            a.bump_stop_fraction, a.max_stop_force_n = float(e['bump_stop_fraction']), float(e['max_stop_force_N'])
            a.samples = int(d['samples'])
            setattr(m, axle, a)
        return m

    def _seat_status(self, v: dict) -> DiagnosticStatus:
        aw = v['aw']
        level = DiagnosticStatus.OK
        if aw >= self.get_parameter('error_aw').value:
            level = DiagnosticStatus.ERROR
        elif aw >= self.get_parameter('warn_aw').value:
            level = DiagnosticStatus.WARN
        comfort = ' / '.join(v['comfort'])
        keys = ['running_rms', 'running_total_value', 'aw', 'mtvv', 'vdv', 'crest_factor', 'running_rms_exponential',
                'duration_s', 'samples', 'fs_hz', 'weighting', 'comfort', 'mtvv_ratio', 'vdv_ratio']
        values = [KeyValue(key=k, value=_text(v[k])) for k in keys if k in v]
        values += [KeyValue(key=k, value=_text(x)) for k, x in v['stamps'].items() if k not in ('first_s', 'last_s')]
        values.append(KeyValue(key='rate_changes', value=str(v['rate']['changes'])))
        values.append(KeyValue(key='lost', value=str(self.lost)))
        running = v.get('running_rms', v.get('running_total_value', math.nan))
        return DiagnosticStatus(
            level=level, name='comfort_eval: seat',
            hardware_id=self.resolve_topic_name(self.get_parameter('imu_topic').value),
            message=f'a_w {aw:.3f} m/s^2 ({comfort}), running RMS {running:.3f}, MTVV {v["mtvv"]:.3f}, '
                    f'VDV {v["vdv"]:.3f} m/s^1.75' + (f', {self.lost} samples lost' if self.lost else ''),
            values=values)

    def _safety_status(self, s: dict) -> DiagnosticStatus:
        level, values, parts = DiagnosticStatus.OK, [], []
        for axle in AXLES:
            if axle in s.get('rdl', {}):
                r = s['rdl'][axle]
                values += [KeyValue(key=f'{axle}_rdl_{k}', value=_text(x)) for k, x in r.items()]
                parts.append(f'{axle} RDL rms {r["rms"]:.3f}')
                if r['lift_off_fraction'] >= self.get_parameter('lift_off_error_fraction').value and r['lift_off']:
                    level = max(level, DiagnosticStatus.ERROR)
                    parts.append(f'{axle} wheel off the ground {100 * r["lift_off_fraction"]:.2f}% of the time')
                elif r['lift_off']:
                    level = max(level, DiagnosticStatus.WARN)
                    parts.append(f'{axle} wheel lift-off')
            if axle in s.get('events', {}):
                e = s['events'][axle]
                values += [KeyValue(key=f'{axle}_{k}', value=_text(e[k])) for k in
                           ('lift_off_events', 'min_tire_load_N', 'bump_stop_fraction', 'max_stop_force_N')]
            if axle in s.get('deflection', {}):
                d = s['deflection'][axle]
                values += [KeyValue(key=f'{axle}_deflection_{k}', value=_text(x)) for k, x in d.items()]
                if not d['within_travel']:
                    level = max(level, DiagnosticStatus.WARN)
                    parts.append(f'{axle} 3 sigma deflection {d["three_sigma"]:.4f} m over the travel')
        if 'rdl' not in s:
            parts.append('no static tyre load known: RDL not evaluated')
        return DiagnosticStatus(level=level, name='comfort_eval: ride safety',
                                hardware_id=self.resolve_topic_name(self.get_parameter('axles_topic').value or 'none'),
                                message=', '.join(parts), values=values)

    def destroy_node(self):
        """Leave the pacing (a last progress report), then destroy the node."""
        self.progress.leave()
        return super().destroy_node()


def main(args=None):
    """Run the comfort_eval node (the ``comfort_eval_node`` executable)."""
    run(ComfortEvalNode, 'comfort_eval_node', args, blas_threads=1)


if __name__ == '__main__':
    main()
