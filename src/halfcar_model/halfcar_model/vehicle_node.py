"""halfcar_model_node: steps the 5-DOF half-car on each road block and publishes its ride.

Subscribes
  road/profile             nav_msgs/Path   road under the front wheel: pose.position.x = distance
                                           along the road (m), .z = elevation (m), stamp t = s/v
Publishes (one message per road sample that has both wheels on the road)
  vehicle/seat/imu         sensor_msgs/Imu frame ``seat``: linear_acceleration.z = g + seat
                                           acceleration (specific force, as an accelerometer reads it,
                                           REP 145), angular_velocity.y = pitch rate (REP 103: nose up
                                           is negative about y); no orientation (covariance[0] = -1)
  vehicle/axles            sensor_msgs/JointState  joints front_suspension, rear_suspension:
                                           position = dynamic deflection (m, body point - unsprung),
                                           velocity = its rate (m/s), effort = dynamic suspension force (N);
                                           joints front_tire, rear_tire: position = dynamic tyre
                                           compression (m), velocity = its rate (m/s), effort = total
                                           vertical tyre load, static + dynamic (N)
  vehicle/state            sensor_msgs/JointState  the five coordinates, position (m, rad) and
                                           velocity (m/s, rad/s), at ``state_rate_hz`` and at the end of
                                           every block
  vehicle/static_tire_load sensor_msgs/JointState transient local: effort = static tyre load (N)
                                           of front_tire and rear_tire (for RDL = load / static - 1)
Services
  ~/reset                  std_srvs/Trigger  start a new ride (the next road sample is t = 0 of it)

The physics is :class:`halfcar_model.streaming.StreamingRide`; this node only turns its blocks
into messages. The sample rate and speed come from the road messages (stamps and distances). A
road whose stamps go back in time, or whose rate changes, starts a new ride. Changing any
``vehicle.*`` parameter takes effect on the next block, continuing from the current state.
"""

from __future__ import annotations

import numpy as np
from nav_msgs.msg import Path
from rclpy.node import Node
from ridecomfort_ros import contract
from ridecomfort_ros.parameters import NodeParameter, check_changes, check_startup, declare_parameters
from ridecomfort_ros.runtime import run
from ridecomfort_ros.stamps import seconds, set_stamp
from road_profile.units import to_kmh
from sensor_msgs.msg import Imu, JointState
from std_srvs.srv import Trigger

from .ros_parameters import check_vehicle_update, declare_vehicle_parameters, vehicle_from_parameters
from .streaming import StreamingRide
from .vehicle import GRAVITY, PREFIX, SUSPENSION_NAMES

PARAMETERS = (
    NodeParameter('road_topic', contract.ROAD_PROFILE, 'nav_msgs/Path topic with the road under the front '
                  'wheel', read_only=True),
    NodeParameter('frame_id', contract.SEAT_FRAME, 'frame of the seat IMU'),
    NodeParameter('state_rate_hz', 50.0, 'rate of vehicle/state in ride time (also sent at the end of every '
                  'block)', 'Hz', minimum=0.0, strict_minimum=True, maximum=1e6),
)


def road_samples(msg: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(t in s, distance in m, elevation in m) of a road block."""
    n = len(msg.poses)
    t, x, z = np.empty(n), np.empty(n), np.empty(n)
    for i, pose in enumerate(msg.poses):
        t[i] = seconds(pose.header.stamp)
        x[i], z[i] = pose.pose.position.x, pose.pose.position.z
    return t, x, z


class HalfCarModelNode(Node):

    def __init__(self, **kwargs):
        super().__init__('halfcar_model', **kwargs)
        declare_vehicle_parameters(self)
        declare_parameters(self, PARAMETERS)
        check_startup(self, PARAMETERS)
        self.vehicle = vehicle_from_parameters(self)           # refused at start-up as a file would be
        self.add_on_set_parameters_callback(self._check_parameters)

        self.imu_pub = self.create_publisher(Imu, contract.SEAT_IMU, contract.STREAM_QOS)
        self.axles_pub = self.create_publisher(JointState, contract.AXLES, contract.STREAM_QOS)
        self.state_pub = self.create_publisher(JointState, contract.STATE, contract.STREAM_QOS)
        self.static_pub = self.create_publisher(JointState, contract.STATIC_TIRE_LOAD, contract.LATCHED_QOS)
        self.create_subscription(Path, self.get_parameter('road_topic').value, self._on_road, contract.ROAD_QOS)
        self.create_service(Trigger, '~/reset', self._on_reset)

        self.ride: StreamingRide | None = None
        self._last_t = -np.inf
        self._next_state_t = 0.0
        self._pending_vehicle = False
        self.blocks = 0
        self._publish_static_loads()
        self.get_logger().info(f'waiting for the road on {self.resolve_topic_name(self.get_parameter("road_topic").value)}')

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
        vehicle = vehicle_from_parameters(self)
        if self.ride is not None and abs(vehicle.wheelbase - self.ride.vehicle.wheelbase) > 1e-12:
            self.get_logger().info('wheelbase changed: starting a new ride')
            self.ride = None
        elif self.ride is not None:
            self.ride.set_vehicle(vehicle)
        self.vehicle = vehicle
        self._publish_static_loads()
        self.get_logger().info('vehicle parameters updated: ' + ', '.join(
            f'{k}={getattr(vehicle, k):g}' for k in SUSPENSION_NAMES))

    def _publish_static_loads(self):
        msg = JointState()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.name = list(contract.TIRE_JOINTS)
        msg.effort = [float(self.vehicle.front_static_load), float(self.vehicle.rear_static_load)]
        self.static_pub.publish(msg)

    # -- rides -------------------------------------------------------------------------------
    def _on_reset(self, request, response):
        self.ride, self._last_t = None, -np.inf
        response.success, response.message = True, 'the next road sample starts a new ride'
        return response

    def _new_ride(self, t, x):
        dt = np.diff(t)
        if t.size < 2 or not np.all(dt > 0):
            raise ValueError('a road block needs at least two samples with increasing stamps')
        fs, speed = 1.0 / float(np.mean(dt)), float((x[-1] - x[0]) / (t[-1] - t[0]))
        if not speed > 0:
            raise ValueError(f'the road does not advance (speed {speed:g} m/s)')
        self.ride = StreamingRide(self.vehicle, fs, speed)
        self._next_state_t = t[0]
        self.get_logger().info(f'new ride: {fs:g} Hz, {to_kmh(speed):g} km/h, t0 = {t[0]:g} s')

    def _on_road(self, msg: Path):
        if not msg.poses:
            return
        t, x, z = road_samples(msg)
        try:
            if self._pending_vehicle:
                self._apply_pending_vehicle()
            starts_over = t[0] <= self._last_t
            if self.ride is not None and not starts_over and t.size > 1:
                fs = 1.0 / float(np.mean(np.diff(t)))
                starts_over = abs(fs / self.ride.fs - 1) > 1e-6
            if self.ride is None or starts_over:
                self._new_ride(t, x)
            block = self.ride.push(t, z)
        except ValueError as exc:
            self.get_logger().error(f'road block ignored: {exc}')
            return
        self._last_t = t[-1]
        self.blocks += 1
        self._publish(block)

    def _publish(self, block):
        if not len(block):
            return
        frame = self.get_parameter('frame_id').value
        seat = block.outputs['seat_accel'] + GRAVITY
        pitch_rate = block.states[:, 7]
        a = block.axles
        position = np.column_stack([a['front']['deflection'], a['rear']['deflection'],
                                    a['front']['tire_compression'], a['rear']['tire_compression']]).tolist()
        velocity = np.column_stack([a['front']['deflection_rate'], a['rear']['deflection_rate'],
                                    a['front']['tire_compression_rate'],
                                    a['rear']['tire_compression_rate']]).tolist()
        effort = np.column_stack([a['front']['suspension_force'], a['rear']['suspension_force'],
                                  a['front']['tire_load'], a['rear']['tire_load']]).tolist()
        imu, axles = Imu(), JointState()
        imu.header.frame_id = frame
        imu.orientation_covariance[0] = -1.0          # no orientation estimate
        axles.name = list(contract.AXLE_JOINTS)
        period = 1.0 / self.get_parameter('state_rate_hz').value
        last = len(block) - 1
        for i, t in enumerate(block.t.tolist()):
            set_stamp(imu.header.stamp, t)
            imu.linear_acceleration.z = float(seat[i])
            imu.angular_velocity.y = float(-pitch_rate[i])
            self.imu_pub.publish(imu)
            axles.header.stamp = imu.header.stamp
            axles.position, axles.velocity, axles.effort = position[i], velocity[i], effort[i]
            self.axles_pub.publish(axles)
            if t + 1e-9 >= self._next_state_t or i == last:
                self._publish_state(imu.header.stamp, block.states[i])
                while self._next_state_t <= t + 1e-9:
                    self._next_state_t += period

    def _publish_state(self, when, x):
        msg = JointState()
        msg.header.stamp = when
        msg.name = list(contract.STATE_JOINTS)
        msg.position = x[:5].tolist()
        msg.velocity = x[5:].tolist()
        self.state_pub.publish(msg)


def main(args=None):
    run(HalfCarModelNode, 'halfcar_model_node', args)


if __name__ == '__main__':
    main()
