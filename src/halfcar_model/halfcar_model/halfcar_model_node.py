"""halfcar_model_node: steps the 5-DOF half-car on each road block and publishes its ride.

Subscribes
  road/profile             nav_msgs/Path   road under the front wheel: pose.position.x = distance
                                           along the road (m), .z = elevation (m), stamp t = s/v
Publishes (one message per road sample that has both wheels on the road; stamps in ride time)
  vehicle/seat/imu         sensor_msgs/Imu frame ``seat``: linear_acceleration.z = g + seat
                                           acceleration (specific force, as an accelerometer reads it,
                                           REP 145), angular_velocity.y = pitch rate (REP 103: nose up
                                           is negative about y); no orientation (covariance[0] = -1)
  vehicle/body/front/imu   sensor_msgs/Imu frames ``front_axle``, ``rear_axle``: the body's vertical
  vehicle/body/rear/imu                    specific force above each axle (x = +a, -b), as the seat's
  vehicle/wheel/front/imu  sensor_msgs/Imu frames ``front_wheel``, ``rear_wheel``: the unsprung masses'
  vehicle/wheel/rear/imu                   vertical specific force, as a hub accelerometer reads it (no
                                           rotation: angular_velocity 0); with the body IMUs, what
                                           road-free identification needs
  vehicle/axles            sensor_msgs/JointState  joints front_suspension, rear_suspension:
                                           position = dynamic deflection (m, body point - unsprung),
                                           velocity = its rate (m/s), effort = dynamic suspension force (N);
                                           joints front_tire, rear_tire: position = dynamic tyre
                                           compression (m), velocity = its rate (m/s), effort = total
                                           vertical tyre load, static + dynamic (N)
  vehicle/state            sensor_msgs/JointState  the five coordinates, position (m, rad) and
                                           velocity (m/s, rad/s), and ``road_travel`` (position = the
                                           front wheel's distance along the road, m; velocity = the
                                           driving speed, m/s), at ``state_rate_hz`` and at the end of
                                           every block
  vehicle/static_tire_load sensor_msgs/JointState transient local: effort = static tyre load (N)
                                           of front_tire and rear_tire (for RDL = load / static - 1)
  ~/progress               std_msgs/Header transient local: the ride time of the last road sample
                                           processed (the road node paces on it; frame_id = this
                                           node's reporter identity, :mod:`ridecomfort_ros.progress`)
  /tf, /tf_static          tf2_msgs/TFMessage  road -> base_link (the body: travel, bounce, pitch),
                                           base_link -> seat, front_wheel, rear_wheel (at
                                           ``state_rate_hz``); base_link -> front_axle, rear_axle
                                           (static: the body points of the body IMUs)
Services
  ~/reset                  std_srvs/Trigger  start a new ride (the next road sample is t = 0 of it)

The physics is :class:`halfcar_model.streaming.StreamingRide` (the linear model, or the nonlinear
one with ``vehicle.model: nonlinear``); this node only turns its blocks into messages, whose CDR
bytes it writes for a whole block at once (:mod:`ride_bag.cdr.encode`). The sample rate and speed
come from the road messages (stamps and distances). Changing any ``vehicle.*`` parameter takes
effect on the next block, continuing from the current state.

Rides: the vehicle starts a new ride only when the road starts one, and says so in its log: a
block that goes back to (or before) the first stamp of the current ride (the road restarted at
t = 0, a looping bag player went back to its first stamp), a change of the sample rate, a
change of the wheelbase, or ``~/reset``. A block that goes back in time within the ride, or
repeats it, is not the ride's next one (most likely a second publisher on ``road/profile``: a
bag player, another tool's road; the suite's road node waits while another road publishes): it
is dropped, counted (``dropped_blocks``) and warned about (throttled) with its stamps and the
number of road publishers. While another publisher is there, a block back at the start or one
that jumps ahead is dropped too (it is more likely the other road's than a restart). So the
stamps of every stream this node publishes increase strictly within a ride.

Start-up: with ``wait_for_subscribers`` N > 0 the node holds the ride (road blocks queue up,
nothing is published) until its seat IMU and axle publishers each have N matched subscribers.
No fixed wait follows: a subscriber whose side of the match comes a moment later gets the first
samples re-sent by the reliable protocol (the streams keep 2000 samples; the road publishes at
most its lead, 1000 samples, before every consumer there at the start has reported), so every
consumer hears the first sample.
"""

from __future__ import annotations

import collections
import dataclasses
import math

from geometry_msgs.msg import TransformStamped
from nav_msgs.msg import Path
import numpy as np
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.publisher import Publisher
from sensor_msgs.msg import Imu, JointState
from std_srvs.srv import Trigger
from tf2_msgs.msg import TFMessage

from ride_bag.cdr.encode import imu_messages, joint_state_messages, tf_messages
from ride_bag.cdr.path import decode_path
from ride_common import names
from ride_common.constants import GRAVITY
from ride_common.parameter_spec import ParameterSpec
from ride_common.timestamps import to_nanoseconds
from ride_common.units import to_kmh
from ridecomfort_ros import profiles
from ridecomfort_ros.parameters import check_changes, check_startup, declare_parameters, value
from ridecomfort_ros.progress import ProgressReporter
from ridecomfort_ros.runtime import run
from ridecomfort_ros.stamps import set_stamp

from . import vehicle as vehicle_table
from .elements import KEY_SPECS, MODEL_KEY, MODELS, NONLINEAR_KEYS
from .streaming import StreamingRide
from .vehicle import PREFIX, SPECS, SUSPENSION_NAMES, Vehicle, VehicleFileError, VehicleModel, read_vehicle_block

#: Wall time (s) between two warnings about dropped road blocks.
DROP_WARNING_PERIOD_S = 5.0

PARAMETERS = (
    ParameterSpec('road_topic', names.ROAD_PROFILE, 'nav_msgs/Path topic with the road under the front '
                  'wheel', read_only=True),
    ParameterSpec('frame_id', names.SEAT_FRAME, 'frame of the seat IMU'),
    ParameterSpec('frame_prefix', '', 'prefix of every TF frame and IMU frame (e.g. car1/ for several '
                  'vehicles in one TF tree)', read_only=True),
    ParameterSpec('state_rate_hz', 50.0, 'rate of vehicle/state and /tf in ride time (also sent at the end of '
                  'every block)', 'Hz', minimum=0.0, strict_minimum=True, maximum=1e6),
    ParameterSpec('publish_tf', True, 'publish the vehicle on /tf and /tf_static', read_only=True),
    ParameterSpec('publish_body_imus', True, 'publish the body IMUs above the axles', read_only=True),
    ParameterSpec('publish_wheel_imus', True, 'publish the hub accelerometers on the unsprung masses',
                  read_only=True),
    ParameterSpec('wait_for_subscribers', 0, 'hold the ride until the seat IMU and the axles each have this '
                  'many matched subscribers (e.g. the comfort monitor and a recorder)', minimum=0,
                  maximum=100, read_only=True),
    ParameterSpec('wait_for_body_subscribers', 0, 'also hold it until each body and wheel IMU has this many '
                  '(e.g. a recorder: they are published only while someone listens)', minimum=0, maximum=100,
                  read_only=True),
    ParameterSpec('body_height_m', 0.55, 'TF: height of the body CG above the road at rest', 'm', minimum=0.0,
                  maximum=10.0),
    ParameterSpec('seat_height_m', 0.35, 'TF: seat above the body CG at rest', 'm', minimum=-10.0, maximum=10.0),
    ParameterSpec('wheel_radius_m', 0.28, 'TF: wheel centre above the road at rest', 'm', minimum=0.0,
                  maximum=10.0),
)


# -- the vehicle as ROS 2 parameters: ``vehicle.<name>``, for this node and the optimizer node -----
# Defaults are the table's (:data:`halfcar_model.vehicle.PARAMETERS`), so a node starts without a
# file; start-up values and every later change go through the same read_vehicle_block the CLI
# uses for files. With ``nonlinear=True`` also ``vehicle.model`` and the nonlinear elements (an
# empty table is an unset DOUBLE_ARRAY parameter).

#: The table as node parameters (names without the ``vehicle.`` prefix).
VEHICLE_PARAMETERS = vehicle_table.PARAMETERS
#: ``vehicle.model`` and the nonlinear elements as node parameters (validated as a whole by
#: read_vehicle_block: a table's consistency is not a per-parameter rule, so their descriptors
#: carry no range).
ELEMENT_NODE_PARAMETERS = (ParameterSpec(MODEL_KEY, 'linear', 'vehicle model: linear or nonlinear (the elements '
                                         'below apply)', choices=MODELS),) + tuple(
    dataclasses.replace(spec, name=key, minimum=None) for key, spec in KEY_SPECS.items())


def declare_vehicle_parameters(node: Node, nonlinear: bool = False) -> None:
    """Declare the vehicle parameters on a node.

    Declare ``vehicle.*`` on ``node`` (defaults: the table's representative vehicle), with
    ``nonlinear`` also ``vehicle.model`` and the nonlinear elements.
    """
    declare_parameters(node, VEHICLE_PARAMETERS, PREFIX)
    if nonlinear:
        declare_parameters(node, ELEMENT_NODE_PARAMETERS, PREFIX)


def _declared(node: Node) -> list[str]:
    names = [spec.name for spec in vehicle_table.PARAMETERS]
    if node.has_parameter(PREFIX + MODEL_KEY):
        names += list(NONLINEAR_KEYS)
    return names


def vehicle_values(node: Node) -> dict:
    """Return the node's declared ``vehicle.*`` values that are set, by parameter name."""
    out = {}
    for name in _declared(node):
        v = value(node, PREFIX + name)
        out[name] = None if v == [] and name in KEY_SPECS and KEY_SPECS[name].kind == 'double_array' else v
    return out


def vehicle_model_from_parameters(node: Node) -> VehicleModel:
    """Return the node's vehicle and elements, validated as a vehicle file is (ValueError, one line)."""
    return read_vehicle_block(vehicle_values(node), 'parameters')


def vehicle_from_parameters(node: Node) -> Vehicle:
    """Return the linear vehicle of the node's ``vehicle.*`` parameters."""
    return vehicle_model_from_parameters(node).vehicle


def check_vehicle_update(node: Node, params: list[Parameter]) -> SetParametersResult:
    """Parameter callback body.

    Accept a change of ``vehicle.*`` only if the resulting vehicle is valid (the node keeps its old
    values otherwise, and the reason goes back to the caller).
    """
    values = vehicle_values(node)
    changed = False
    for p in params:
        if not p.name.startswith(PREFIX):
            continue
        name = p.name[len(PREFIX):]
        if name not in SPECS and name not in values:
            return SetParametersResult(successful=False, reason=f'unknown vehicle parameter {p.name}')
        values[name] = list(p.value) if isinstance(p.value, (list, tuple)) or type(p.value).__name__ == 'array' \
            else p.value
        changed = True
    if changed:
        try:
            read_vehicle_block(values, 'parameters')
        except VehicleFileError as exc:
            return SetParametersResult(successful=False, reason=str(exc).removeprefix('parameters: '))
    return SetParametersResult(successful=True)


def road_samples(data: bytes) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(t in s, distance in m, elevation in m) of a road block, from its CDR bytes."""
    stamps, position = decode_path(data)
    return stamps * 1e-9, position[:, 0], position[:, 2]


def publish_all(publisher: Publisher, datas: list[bytes]) -> None:
    """Publish serialised messages in order: what ``Publisher.publish`` does for ``bytes``.

    The publisher's handle is held once for all of them: rclpy's per-call type checks and
    handle context cost more than the publishing itself where nobody listens.
    """
    handle = publisher.handle
    with handle:
        publish = handle.publish_raw
        for data in datas:
            publish(data)


def _transform(parent: str, child: str, x: float, z: float, pitch: float = 0.0) -> TransformStamped:
    tf = TransformStamped()
    tf.header.frame_id, tf.child_frame_id = parent, child
    tf.transform.translation.x, tf.transform.translation.z = float(x), float(z)
    # REP 103 (x forward, y left, z up): the body's nose-up pitch is a negative rotation about y
    tf.transform.rotation.y, tf.transform.rotation.w = math.sin(-pitch / 2), math.cos(pitch / 2)
    return tf


class HalfCarModelNode(Node):
    """The halfcar_model node: drives the vehicle over the road it receives and publishes the ride."""

    def __init__(self, **kwargs):
        super().__init__('halfcar_model', **kwargs)
        declare_vehicle_parameters(self, nonlinear=True)
        declare_parameters(self, PARAMETERS)
        check_startup(self, PARAMETERS)
        self.model = vehicle_model_from_parameters(self)   # refused at start-up as a file would be
        self.add_on_set_parameters_callback(self._check_parameters)
        prefix = self.get_parameter('frame_prefix').value
        self.frames = {name: prefix + name for name in (names.ROAD_FRAME, names.BASE_FRAME, names.SEAT_FRAME,
                                                        names.FRONT_AXLE_FRAME, names.REAR_AXLE_FRAME,
                                                        names.FRONT_WHEEL_FRAME, names.REAR_WHEEL_FRAME)}
        f = self.frames
        self._tf_frames = [(f['road'], f['base_link']), (f['base_link'], f['seat']),
                           (f['base_link'], f['front_wheel']), (f['base_link'], f['rear_wheel'])]

        q = profiles.STREAM_QOS
        self.imu_pub = self.create_publisher(Imu, names.SEAT_IMU, q)
        self.body_pubs = {}
        if self.get_parameter('publish_body_imus').value:
            self.body_pubs = {'front': self.create_publisher(Imu, names.BODY_FRONT_IMU, q),
                              'rear': self.create_publisher(Imu, names.BODY_REAR_IMU, q)}
        self.wheel_pubs = {}
        if self.get_parameter('publish_wheel_imus').value:
            self.wheel_pubs = {'front': self.create_publisher(Imu, names.WHEEL_FRONT_IMU, q),
                               'rear': self.create_publisher(Imu, names.WHEEL_REAR_IMU, q)}
        self.axles_pub = self.create_publisher(JointState, names.AXLES, q)
        self.state_pub = self.create_publisher(JointState, names.STATE, q)
        self.static_pub = self.create_publisher(JointState, names.STATIC_TIRE_LOAD, profiles.LATCHED_QOS)
        # ready (for the road's start) once the road subscription has matched a publisher
        self.progress = ProgressReporter(self, ready=lambda: self.road_sub.get_publisher_count() > 0)
        self.tf_pub = self.tf_static_pub = None
        if self.get_parameter('publish_tf').value:
            # as deep as the streams: a sample a recorder missed in transit is re-sent from the
            # publisher's history, which must hold the road's lead of /tf (tf2's usual 100 does not)
            self.tf_pub = self.create_publisher(TFMessage, names.TF, q)
            self.tf_static_pub = self.create_publisher(TFMessage, names.TF_STATIC, profiles.LATCHED_QOS)
        self.road_sub = self.create_subscription(Path, self.get_parameter('road_topic').value, self._on_road,
                                                 profiles.ROAD_QOS, raw=True)
        self.create_service(Trigger, '~/reset', self._on_reset)

        self.ride: StreamingRide | None = None
        self._next_ride = 'first block'      # why the next block starts a ride, while there is none
        self.rides = 0                       # rides started
        self.dropped_blocks = 0              # road blocks that were not the ride's next (see above)
        self._ride_t0 = -np.inf              # the first road stamp of the current ride
        self._last_t = -np.inf
        self._next_state_t = 0.0
        self._pending_vehicle = False
        self.blocks = 0
        self._held: collections.deque = collections.deque()
        self._wanted = self.get_parameter('wait_for_subscribers').value
        self._wanted_body = self.get_parameter('wait_for_body_subscribers').value \
            if self.body_pubs or self.wheel_pubs else 0
        self._released = self._wanted == 0 and self._wanted_body == 0
        if not self._released:
            self.create_timer(0.05, self._check_ready, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self._publish_static()
        road_topic = self.resolve_topic_name(self.get_parameter('road_topic').value)
        self.get_logger().info(f'waiting for the road on {road_topic} ({self.model.model} model)')

    @property
    def vehicle(self):
        """The vehicle the node drives (its model's linear parameters)."""
        return self.model.vehicle

    # -- parameters --------------------------------------------------------------------------
    def _check_parameters(self, params):
        result = check_vehicle_update(self, params)
        if result.successful:
            result = check_changes(PARAMETERS, params)
        if result.successful and any(p.name.startswith(PREFIX) for p in params):
            self._pending_vehicle = True          # applied when the next block arrives
        return result

    def _apply_pending_vehicle(self):
        self._pending_vehicle = False
        model = vehicle_model_from_parameters(self)
        if self.ride is not None and abs(model.vehicle.wheelbase - self.ride.vehicle.wheelbase) > 1e-12:
            self.ride, self._next_ride = None, 'the wheelbase changed'
        elif self.ride is not None:
            self.ride.set_vehicle(model.vehicle, model.elements)
        self.model = model
        self._publish_static()
        self.get_logger().info(f'vehicle parameters updated ({model.model} model): ' + ', '.join(
            f'{k}={getattr(model.vehicle, k):g}' for k in SUSPENSION_NAMES))

    def _ride_time(self) -> float:
        return float(self._last_t) if math.isfinite(self._last_t) else 0.0

    def _publish_static(self):
        msg = JointState()
        set_stamp(msg.header.stamp, self._ride_time())
        msg.name = list(names.TIRE_JOINTS)
        msg.effort = [float(self.vehicle.front_static_load), float(self.vehicle.rear_static_load)]
        self.static_pub.publish(msg)
        if self.tf_static_pub is not None:
            f, v = self.frames, self.vehicle
            self.tf_static_pub.publish(TFMessage(transforms=[
                _transform(f['base_link'], f['front_axle'], v.cg_to_front_axle, 0.0),
                _transform(f['base_link'], f['rear_axle'], -v.cg_to_rear_axle, 0.0)]))

    # -- start-up: hold until the consumers are there -------------------------------------------
    def _check_ready(self):
        if self._released:
            return
        wanted = [(self.imu_pub, self._wanted), (self.axles_pub, self._wanted)] + \
            [(pub, self._wanted_body) for pub in (*self.body_pubs.values(), *self.wheel_pubs.values())]
        if all(p.get_subscription_count() >= n for p, n in wanted):
            self._released = True
            self.get_logger().info(f'{self._wanted} subscriber(s) on the ride topics'
                                   + (f', {self._wanted_body} on the body IMUs' if self._wanted_body else '')
                                   + ': driving')
            while self._held:
                self._process(self._held.popleft())

    # -- rides -------------------------------------------------------------------------------
    def _on_reset(self, request, response):
        self.ride, self._last_t, self._next_ride = None, -np.inf, '~/reset'
        self.progress.reset()
        response.success, response.message = True, 'the next road sample starts a new ride'
        return response

    def _new_ride(self, t, x, why: str):
        dt = np.diff(t)
        if t.size < 2 or not np.all(dt > 0):
            raise ValueError('a road block needs at least two samples with increasing stamps')
        fs, speed = 1.0 / float(np.mean(dt)), float((x[-1] - x[0]) / (t[-1] - t[0]))
        if not (math.isfinite(speed) and speed > 0):
            raise ValueError(f'the road does not advance (speed {speed:g} m/s)')
        self.ride = StreamingRide(self.vehicle, fs, speed, self.model.elements)
        self._next_state_t = t[0]
        self._ride_t0 = float(t[0])
        self.rides += 1
        self.get_logger().info(f'new ride ({why}): {fs:g} Hz, {to_kmh(speed):g} km/h, t0 = {t[0]:g} s '
                               f'({self.model.model})')

    def _road_publishers(self) -> int:
        return self.count_publishers(self.resolve_topic_name(self.get_parameter('road_topic').value))

    def _drop(self, t) -> None:
        """Drop a road block that is not the ride's next one, counted and warned about."""
        self.dropped_blocks += 1
        roads = self._road_publishers()
        self.get_logger().warning(
            f'road block t = {t[0]:.3f}..{t[-1]:.3f} s dropped, not the next of the ride (from t = '
            f'{self._ride_t0:.3f} s, now at {self._last_t:.3f} s); {self.dropped_blocks} dropped so far; '
            + (f'{roads} publishers on the road topic: another road is running?' if roads > 1 else
               'the road went back within its ride'), throttle_duration_sec=DROP_WARNING_PERIOD_S)

    def _ride_change(self, t) -> str | None:
        """Tell why the block at stamps ``t`` starts a new ride.

        Why the block at stamps ``t`` starts a new ride ('' : it continues this one; None: it is
        not this ride's, to drop).
        """
        if self.ride is None:
            return self._next_ride
        if t[0] <= self._last_t:
            if t[0] > self._ride_t0 + 1e-9 or self._road_publishers() > 1:
                return None      # back within the ride, or back at its start while another road is there
            return f'the road went back to t = {t[0]:g} s from {self._last_t:g} s'
        if t[0] > self._last_t + 1.5 / self.ride.fs and self._road_publishers() > 1:
            return None          # a jump ahead while another road is there: the other road's block
        if t.size > 1:
            fs = 1.0 / float(np.mean(np.diff(t)))
            if abs(fs / self.ride.fs - 1) > 1e-6:
                return f'the sample rate changed from {self.ride.fs:g} to {fs:g} Hz'
        return ''

    def _on_road(self, msg: bytes):
        if not self._released:
            self._held.append(msg)
            return
        self._process(msg)

    def _process(self, msg: bytes):
        try:
            t, x, z = road_samples(msg)
            if not t.size:
                return
            if self._pending_vehicle:
                self._apply_pending_vehicle()
            change = self._ride_change(t)
            if change is None:
                self._drop(t)
                return
            if change:
                self._new_ride(t, x, change)
            ride = self.ride
            assert ride is not None, 'a block with no ride starts one (_ride_change)'
            block = ride.push(t, z, x)
        except ValueError as exc:
            self.get_logger().error(f'road block ignored: {exc}')
            return
        self._last_t = t[-1]
        self.blocks += 1
        self._publish(block)
        self.progress.report(to_nanoseconds(t[-1]))

    def _publish(self, block):
        if not len(block):
            return
        n = len(block)
        stamps = to_nanoseconds(block.t)
        gyro = np.zeros((n, 3))
        gyro[:, 1] = -block.states[:, 7]                       # REP 103: nose up is negative about y
        prefix = self.get_parameter('frame_prefix').value

        def specific_force(accel):
            f = np.zeros((n, 3))
            f[:, 2] = accel + GRAVITY
            return f
        seat = imu_messages(stamps, specific_force(block.outputs['seat_accel']), gyro,
                            frame_id=prefix + self.get_parameter('frame_id').value)
        a = block.axles
        axles = joint_state_messages(
            stamps, names.AXLE_JOINTS,
            position=np.column_stack([a['front']['deflection'], a['rear']['deflection'],
                                      a['front']['tire_compression'], a['rear']['tire_compression']]),
            velocity=np.column_stack([a['front']['deflection_rate'], a['rear']['deflection_rate'],
                                      a['front']['tire_compression_rate'], a['rear']['tire_compression_rate']]),
            effort=np.column_stack([a['front']['suspension_force'], a['rear']['suspension_force'],
                                    a['front']['tire_load'], a['rear']['tire_load']]))
        # the body IMUs only when someone listens: they double the messages of a ride
        body = {axle: (pub, imu_messages(stamps, specific_force(block.outputs[f'{axle}_body_accel']), gyro,
                                         frame_id=self.frames[f'{axle}_axle']))
                for axle, pub in self.body_pubs.items() if pub.get_subscription_count()}
        # the hub accelerometers likewise: the unsprung masses translate only (no gyro signal)
        wheel = [(pub, imu_messages(stamps, specific_force(block.outputs[f'{axle}_unsprung_accel']),
                                    frame_id=self.frames[f'{axle}_wheel']))
                 for axle, pub in self.wheel_pubs.items() if pub.get_subscription_count()]
        # stream by stream, each block in one burst: a consumer woken by a stream's first
        # message then finds more of them waiting than when the streams take turns per sample
        for pub, datas in ((self.imu_pub, seat), (self.axles_pub, axles), *body.values(), *wheel):
            publish_all(pub, datas)
        self._publish_states(block, stamps)

    def _publish_states(self, block, stamps):
        period = 1.0 / self.get_parameter('state_rate_hz').value
        due = []
        for i, t in enumerate(block.t.tolist()):
            if t + 1e-9 >= self._next_state_t:
                due.append(i)
                while self._next_state_t <= t + 1e-9:
                    self._next_state_t += period
        if not due or due[-1] != len(block) - 1:
            due.append(len(block) - 1)
        x = block.states[due]
        positions = np.column_stack([x[:, :5], block.distance[due]])
        assert self.ride is not None, 'states are published from a ride'
        velocities = np.column_stack([x[:, 5:], np.full(len(due), self.ride.speed)])
        publish_all(self.state_pub, joint_state_messages(stamps[due], names.STATE_JOINTS + (names.TRAVEL_JOINT,),
                                                         position=positions, velocity=velocities))
        if self.tf_pub is not None and self.tf_pub.get_subscription_count():
            publish_all(self.tf_pub, self._tf(block, due, stamps[due]))

    def _tf(self, block, due, stamps) -> list[bytes]:
        """Return the /tf messages of the body, the seat and the wheels at the samples ``due``.

        /tf at the samples ``due``: the body under the road frame (travel, heave, pitch), the
        seat and the wheels under the body (REP 103: x forward, z up; nose-up pitch is a negative
        rotation about y).
        """
        v, x = self.vehicle, block.states[due]
        zs, zb, theta, z1, z2 = x[:, :5].T
        h = self.get_parameter('body_height_m').value
        r = self.get_parameter('wheel_radius_m').value
        zero = np.zeros(len(due))
        translation = np.stack([
            np.column_stack([block.distance[due] - v.cg_to_front_axle, zero, h + zb]),
            np.column_stack([zero + v.seat_position, zero,
                             self.get_parameter('seat_height_m').value + zs - zb - v.seat_position * theta]),
            np.column_stack([zero + v.cg_to_front_axle, zero, r - h + z1 - zb - v.cg_to_front_axle * theta]),
            np.column_stack([zero - v.cg_to_rear_axle, zero, r - h + z2 - zb + v.cg_to_rear_axle * theta]),
        ], axis=1)
        identity = np.tile([0.0, 0.0, 0.0, 1.0], (len(due), 1))
        body = np.column_stack([zero, np.sin(-theta / 2), zero, np.cos(theta / 2)])
        rotation = np.stack([body, identity, identity, identity], axis=1)
        return tf_messages(stamps, self._tf_frames, translation, rotation)

    def destroy_node(self):
        """Leave the pacing (a last progress report), then destroy the node."""
        self.progress.leave()
        return super().destroy_node()


def main(args=None):
    """Run the halfcar_model node (the ``halfcar_model_node`` executable)."""
    run(HalfCarModelNode, 'halfcar_model_node', args, blas_threads=1)


if __name__ == '__main__':
    main()
