"""comfort_eval_node: rolling ISO 2631-1 evaluation of a seat IMU and ride-safety statistics.

Subscribes
  imu_topic (/vehicle/seat/imu)        sensor_msgs/Imu: any seat IMU (the simulation, a real
                                       vehicle, a bag being played); ``axis`` of linear_acceleration
                                       (gravity included is fine: the weighting removes it)
  axles_topic (/vehicle/axles)         sensor_msgs/JointState, optional: joints front/rear_suspension
                                       (position = deflection, m) and front/rear_tire (effort = tyre
                                       load, static + dynamic, N)
  static_load_topic (/vehicle/static_tire_load) sensor_msgs/JointState, transient local: effort =
                                       static tyre loads (N), for RDL = load / static - 1
Publishes
  /comfort/metrics                     diagnostic_msgs/DiagnosticArray every ``publish_period_s`` of
                                       data time: status "comfort_eval: seat" (running RMS, a_w so far,
                                       MTVV, VDV, crest factor, comfort reaction, stamp checks) and,
                                       when the axle topic is there, "comfort_eval: ride safety" (RDL
                                       and deflection per axle). Level WARN/ERROR when the discomfort
                                       or wheel-lift-off thresholds are crossed.
Services
  ~/reset    std_srvs/Trigger   start a new evaluation
  ~/summary  std_srvs/Trigger   the evaluation so far as JSON (the ``ridecomfort evaluate`` keys,
                                plus ``rdl``, ``deflection`` and ``stamps``)

The numbers are the streaming evaluator's (:class:`comfort_eval.streaming.StreamingEvaluator`),
identical to the batch evaluation of the same samples. Stamps going back by more than
``restart_threshold_s`` start a new evaluation; duplicated and out-of-order samples are
dropped, gaps counted (:mod:`comfort_eval.stamps`).
"""

from __future__ import annotations

import json
import math

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from ridecomfort_ros.queued import take_queued
from ridecomfort_ros.runtime import run
from ridecomfort_ros.stamps import seconds, set_stamp
from sensor_msgs.msg import Imu, JointState
from std_srvs.srv import Trigger

from .safety import DeflectionStatistics, RdlStatistics
from .stamps import StampFilter, estimate_rate
from .streaming import StreamingEvaluator

AXES = ('x', 'y', 'z')
AXLES = ('front', 'rear')
#: Samples used to tell the sample rate when ``sample_rate_hz`` is 0.
RATE_SAMPLES = 20
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)


def _text(value) -> str:
    if isinstance(value, float):
        return repr(value) if math.isfinite(value) else 'nan'
    if isinstance(value, (list, tuple)):
        return '; '.join(map(str, value))
    return str(value)


class Evaluation:
    """One ride's evaluation state: the seat signal and the axle statistics."""

    def __init__(self, fs: float, weighting: str, gap_factor: float, restart_s: float, travel: float):
        self.seat = StreamingEvaluator(fs, weighting)
        self.stamps = StampFilter(fs, gap_factor, restart_s)
        self.axle_stamps = StampFilter(fs, gap_factor, restart_s)
        self.rdl = {axle: RdlStatistics() for axle in AXLES}
        self.deflection = {axle: DeflectionStatistics(travel) for axle in AXLES}
        self.values = None
        self.first_t = self.last_t = None

    def summary(self) -> dict:
        out = self.seat.values().as_dict() if self.seat.samples else {}
        out['stamps'] = {**self.stamps.counts.as_dict(), 'first_s': self.first_t, 'last_s': self.last_t}
        if self.rdl['front'].samples:
            out['rdl'] = {axle: s.result().as_dict() for axle, s in self.rdl.items()}
        if self.deflection['front'].samples:
            out['deflection'] = {axle: s.result().as_dict() for axle, s in self.deflection.items()}
        return out


class ComfortEvalNode(Node):

    def __init__(self, **kwargs):
        super().__init__('comfort_eval', **kwargs)
        d = self.declare_parameter
        d('imu_topic', '/vehicle/seat/imu', ParameterDescriptor(description='sensor_msgs/Imu topic of the seat',
                                                                read_only=True))
        d('axis', 'z', ParameterDescriptor(description='linear_acceleration axis evaluated (x, y or z)'))
        d('weighting', 'Wk', ParameterDescriptor(description='ISO 2631-1 weighting: Wk (vertical), Wd, We, Wf'))
        d('sample_rate_hz', 0.0, ParameterDescriptor(description='sample rate of the IMU [Hz]; 0 = from the stamps'))
        d('reliable', True, ParameterDescriptor(description='subscribe reliably (false for best-effort sensors)',
                                                read_only=True))
        d('axles_topic', '/vehicle/axles', ParameterDescriptor(description='sensor_msgs/JointState with deflections '
                                                                           'and tyre loads; empty = none', read_only=True))
        d('static_load_topic', '/vehicle/static_tire_load', ParameterDescriptor(
            description='latched sensor_msgs/JointState with the static tyre loads', read_only=True))
        d('front_static_load', 0.0, ParameterDescriptor(description='static front tyre load [N]; 0 = from the topic'))
        d('rear_static_load', 0.0, ParameterDescriptor(description='static rear tyre load [N]; 0 = from the topic'))
        d('publish_period_s', 1.0, ParameterDescriptor(description='data time between /comfort/metrics messages [s]'))
        d('allowable_travel_m', 0.03, ParameterDescriptor(description='allowable suspension travel for 3 sigma [m]'))
        d('warn_aw', 0.8, ParameterDescriptor(description='a_w [m/s^2] from which the seat status is WARN '
                                                          '(Annex C: uncomfortable)'))
        d('error_aw', 1.25, ParameterDescriptor(description='a_w [m/s^2] from which it is ERROR (very uncomfortable)'))
        d('lift_off_error_fraction', 0.01, ParameterDescriptor(
            description='fraction of samples with a wheel off the ground (RDL <= -1) from which the ride-safety '
                        'status is ERROR (any lift-off is WARN)'))
        d('restart_threshold_s', 1.0, ParameterDescriptor(description='stamps going back further start a new '
                                                                      'evaluation [s]'))
        d('gap_factor', 1.5, ParameterDescriptor(description='a step longer than this many sample periods is a gap'))
        self.add_on_set_parameters_callback(self._check_parameters)

        self.metrics_pub = self.create_publisher(DiagnosticArray, '/comfort/metrics', 100)
        reliability = ReliabilityPolicy.RELIABLE if self.get_parameter('reliable').value else ReliabilityPolicy.BEST_EFFORT
        data_qos = QoSProfile(depth=5000, reliability=reliability)
        self.imu_sub = self.create_subscription(Imu, self.get_parameter('imu_topic').value, self._on_imu, data_qos)
        self.axles_sub = None
        if self.get_parameter('axles_topic').value:
            self.axles_sub = self.create_subscription(JointState, self.get_parameter('axles_topic').value,
                                                      self._on_axles, data_qos)
            self.create_subscription(JointState, self.get_parameter('static_load_topic').value,
                                     self._on_static_loads, LATCHED)
        self.create_service(Trigger, '~/reset', self._on_reset)
        self.create_service(Trigger, '~/summary', self._on_summary)
        self.static_loads = {}
        self.published = 0
        self._reset()
        # design the weighting filter now if the rate is known: its first use would otherwise
        # stall the first data by the better part of a second (scipy's import and the design)
        if self.get_parameter('sample_rate_hz').value > 0:
            StreamingEvaluator(self.get_parameter('sample_rate_hz').value, self.get_parameter('weighting').value)
        else:
            import scipy.signal  # noqa: F401

    # -- parameters --------------------------------------------------------------------------
    #: what each changeable parameter must satisfy
    VALID = {
        'axis': lambda v: v in AXES,
        'weighting': lambda v: v in ('Wk', 'Wd', 'We', 'Wf'),
        'publish_period_s': lambda v: v > 0,
        'allowable_travel_m': lambda v: v > 0,
        'sample_rate_hz': lambda v: v >= 0,
        'restart_threshold_s': lambda v: v > 0,
        'gap_factor': lambda v: v > 1,
        'lift_off_error_fraction': lambda v: 0 <= v <= 1,
    }

    def _check_parameters(self, params):
        for p in params:
            valid = self.VALID.get(p.name)
            if valid is not None and not valid(p.value):
                return SetParametersResult(successful=False, reason=f'{p.name}: invalid value {p.value!r}')
        return SetParametersResult(successful=True)

    # -- state -------------------------------------------------------------------------------
    def _reset(self):
        self.evaluation: Evaluation | None = None
        self._pending_t, self._pending_a = [], []          # until the sample rate is known
        self._pending_axles = []
        self._next_publish = None

    def _on_reset(self, request, response):
        self._reset()
        response.success, response.message = True, 'evaluation reset'
        return response

    def _on_summary(self, request, response):
        if self.evaluation is None or not self.evaluation.seat.samples:
            response.success, response.message = False, 'no samples evaluated yet'
            return response
        response.success = True
        response.message = json.dumps(_jsonable(self.evaluation.summary()))
        return response

    def _on_static_loads(self, msg: JointState):
        for axle in AXLES:
            if f'{axle}_tire' in msg.name and len(msg.effort) == len(msg.name):
                self.static_loads[axle] = float(msg.effort[msg.name.index(f'{axle}_tire')])

    def _static_load(self, axle: str) -> float | None:
        given = self.get_parameter(f'{axle}_static_load').value
        return given if given > 0 else self.static_loads.get(axle)

    # -- data --------------------------------------------------------------------------------
    def _on_imu(self, msg: Imu):
        msgs = [msg] + [m for m, _ in take_queued(self.imu_sub)]
        axis = self.get_parameter('axis').value
        t = np.fromiter((seconds(m.header.stamp) for m in msgs), float, len(msgs))
        a = np.fromiter((getattr(m.linear_acceleration, axis) for m in msgs), float, len(msgs))
        self._feed(t, a)

    def _on_axles(self, msg: JointState):
        self._pending_axles.append(msg)
        self._pending_axles.extend(m for m, _ in take_queued(self.axles_sub))
        if self.evaluation is not None:
            self._feed_axles()

    def _feed(self, t, a):
        if self.evaluation is None:
            self._pending_t.extend(t.tolist())
            self._pending_a.extend(a.tolist())
            fs = self.get_parameter('sample_rate_hz').value
            if not fs and len(self._pending_t) < RATE_SAMPLES:
                return
            t, a = np.array(self._pending_t), np.array(self._pending_a)
            self._pending_t, self._pending_a = [], []
            try:
                fs = fs or estimate_rate(t)
            except ValueError as exc:
                self.get_logger().warn(f'{exc}; waiting for more samples')
                return
            self._start(fs, t[0])
        keep, restart = self.evaluation.stamps.push(t)
        if keep.size:
            self.evaluation.values = self.evaluation.seat.update(a[keep])
            if self.evaluation.first_t is None:
                self.evaluation.first_t = float(t[keep[0]])
            self.evaluation.last_t = float(t[keep[-1]])
        self._feed_axles()
        self._maybe_publish()
        if restart is not None:
            self.get_logger().info(f'stamps went back to {t[restart]:.3f} s: new evaluation')
            self._publish()
            self._reset()
            self._feed(t[restart:], a[restart:])

    def _start(self, fs: float, t0: float):
        self.evaluation = Evaluation(fs, self.get_parameter('weighting').value, self.get_parameter('gap_factor').value,
                                     self.get_parameter('restart_threshold_s').value,
                                     self.get_parameter('allowable_travel_m').value)
        self._next_publish = t0 + self.get_parameter('publish_period_s').value
        self.get_logger().info(f'evaluating {self.get_parameter("imu_topic").value} '
                               f'({self.get_parameter("axis").value}, {self.evaluation.seat.weighting}) at {fs:g} Hz')

    def _feed_axles(self):
        """Axle samples up to the last seat sample (the two topics arrive interleaved)."""
        ev = self.evaluation
        if not self._pending_axles or ev is None:
            return
        G = {axle: self._static_load(axle) for axle in AXLES}
        msgs, self._pending_axles = self._pending_axles, []
        t = np.fromiter((seconds(m.header.stamp) for m in msgs), float, len(msgs))
        keep, restart = ev.axle_stamps.push(t)
        if restart is not None:
            keep = keep[keep < restart]
        for axle in AXLES:
            names = msgs[0].name
            if f'{axle}_suspension' in names:
                i = names.index(f'{axle}_suspension')
                ev.deflection[axle].update([msgs[k].position[i] for k in keep])
            if f'{axle}_tire' in names and G[axle]:
                i = names.index(f'{axle}_tire')
                ev.rdl[axle].update(np.array([msgs[k].effort[i] for k in keep]) / G[axle] - 1.0)

    def _maybe_publish(self):
        ev = self.evaluation
        if ev is None or ev.last_t is None or ev.last_t + 1e-9 < self._next_publish:
            return
        self._publish()
        period = self.get_parameter('publish_period_s').value
        while self._next_publish <= ev.last_t + 1e-9:
            self._next_publish += period

    def _publish(self):
        ev = self.evaluation
        if ev is None or ev.values is None:
            return
        msg = DiagnosticArray()
        set_stamp(msg.header.stamp, ev.last_t)
        msg.status.append(self._seat_status(ev))
        if ev.rdl['front'].samples or ev.deflection['front'].samples:
            msg.status.append(self._safety_status(ev))
        self.metrics_pub.publish(msg)
        self.published += 1

    def _seat_status(self, ev) -> DiagnosticStatus:
        v = ev.values.as_dict()
        aw = v['aw']
        level = DiagnosticStatus.OK
        if aw >= self.get_parameter('error_aw').value:
            level = DiagnosticStatus.ERROR
        elif aw >= self.get_parameter('warn_aw').value:
            level = DiagnosticStatus.WARN
        comfort = ' / '.join(v['comfort'])
        keys = ['running_rms', 'aw', 'mtvv', 'vdv', 'crest_factor', 'running_rms_exponential', 'duration_s',
                'samples', 'fs_hz', 'weighting', 'comfort', 'mtvv_ratio', 'vdv_ratio']
        values = [KeyValue(key=k, value=_text(v[k])) for k in keys if k in v]
        values += [KeyValue(key=k, value=_text(x)) for k, x in ev.stamps.counts.as_dict().items()]
        return DiagnosticStatus(
            level=level, name='comfort_eval: seat', hardware_id=self.get_parameter('imu_topic').value,
            message=f'a_w {aw:.3f} m/s^2 ({comfort}), running RMS {v["running_rms"]:.3f}, MTVV {v["mtvv"]:.3f}, '
                    f'VDV {v["vdv"]:.3f} m/s^1.75', values=values)

    def _safety_status(self, ev) -> DiagnosticStatus:
        level, values, parts = DiagnosticStatus.OK, [], []
        for axle in AXLES:
            if ev.rdl[axle].samples:
                r = ev.rdl[axle].result().as_dict()
                values += [KeyValue(key=f'{axle}_rdl_{k}', value=_text(x)) for k, x in r.items()]
                parts.append(f'{axle} RDL rms {r["rms"]:.3f}')
                if r['lift_off_fraction'] >= self.get_parameter('lift_off_error_fraction').value and r['lift_off']:
                    level = max(level, DiagnosticStatus.ERROR)
                    parts.append(f'{axle} wheel off the ground {100 * r["lift_off_fraction"]:.2f}% of the time')
                elif r['lift_off']:
                    level = max(level, DiagnosticStatus.WARN)
                    parts.append(f'{axle} wheel lift-off')
            if ev.deflection[axle].samples:
                s = ev.deflection[axle].result().as_dict()
                values += [KeyValue(key=f'{axle}_deflection_{k}', value=_text(x)) for k, x in s.items()]
                if not s['within_travel']:
                    level = max(level, DiagnosticStatus.WARN)
                    parts.append(f'{axle} 3 sigma deflection {s["three_sigma"]:.4f} m over the travel')
        if not any(ev.rdl[axle].samples for axle in AXLES):
            parts.append('no static tyre load known: RDL not evaluated')
        return DiagnosticStatus(level=level, name='comfort_eval: ride safety',
                                hardware_id=self.get_parameter('axles_topic').value,
                                message=', '.join(parts), values=values)


def _jsonable(value):
    if isinstance(value, dict):
        return {k: _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, np.generic):
        return value.item()
    return value


def main(args=None):
    run(ComfortEvalNode, 'comfort_eval_node', args)


if __name__ == '__main__':
    main()
