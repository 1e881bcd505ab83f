"""halfcar_model_node in-process over real DDS: its outputs equal the batch simulation."""

from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path
import numpy as np
import pytest
from rcl_interfaces.srv import SetParameters
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Header
from tf2_msgs.msg import TFMessage

from halfcar_model.halfcar_model_node import HalfCarModelNode
from halfcar_model.simulate import simulate
from halfcar_model.vehicle import load_vehicle
from ride_common.constants import GRAVITY
from ridecomfort_ros.stamps import seconds
from ridecomfort_ros.stamps import set_stamp as stamp
from ridecomfort_ros.testing import ros_graph

FS, SPEED = 200.0, 30 / 3.6
RELIABLE = QoSProfile(depth=5000, reliability=ReliabilityPolicy.RELIABLE)


def road(n, seed=0):
    return np.cumsum(np.random.default_rng(seed).normal(size=n)) * 2e-4


def path_block(t, z):
    msg = Path()
    msg.header.frame_id = 'road'
    stamp(msg.header.stamp, float(t[0]))
    for ti, zi in zip(t, z):
        pose = PoseStamped()
        pose.header.frame_id = 'road'
        stamp(pose.header.stamp, float(ti))
        pose.pose.position.x = float(ti * SPEED)
        pose.pose.position.z = float(zi)
        pose.pose.orientation.w = 1.0
        msg.poses.append(pose)
    return msg


class Collector:
    def __init__(self, graph, topic, msg_type, qos=RELIABLE):
        self.msgs = []
        graph.probe.create_subscription(msg_type, topic, self.msgs.append, qos)


def drive(graph, q, block=50, publisher=None, heard=()):
    """Publish the road ``q`` in blocks once the vehicle hears it and the probe hears each of the
    vehicle's publishers ``heard`` (matched on the writer's side: a volatile sample written before
    the match never reaches a late reader)."""
    pub = publisher or graph.probe.create_publisher(
        Path, '/road/profile', QoSProfile(depth=200, reliability=ReliabilityPolicy.RELIABLE))
    assert graph.spin_until(lambda: pub.get_subscription_count() > 0
                            and all(p.get_subscription_count() > 0 for p in heard), 30)
    t = np.arange(q.size) / FS
    for lo in range(0, q.size, block):
        pub.publish(path_block(t[lo:lo + block], q[lo:lo + block]))
        graph.spin_for(0.005)
    return pub


def seat_accel(msgs):
    return np.array([m.linear_acceleration.z for m in msgs]) - GRAVITY


def test_seat_imu_equals_batch_simulation():
    q = road(2000)
    ref = simulate(load_vehicle(), q, FS, SPEED)
    with ros_graph() as g:
        node = g.add(HalfCarModelNode(context=g.context))
        imu = Collector(g, '/vehicle/seat/imu', Imu)
        axles = Collector(g, '/vehicle/axles', JointState)
        static = Collector(g, '/vehicle/static_tire_load', JointState,
                           QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                                      durability=DurabilityPolicy.TRANSIENT_LOCAL))
        drive(g, q, block=37, heard=(node.imu_pub, node.axles_pub))
        assert g.spin_until(lambda: len(imu.msgs) == ref.t.size and len(axles.msgs) == ref.t.size, 20)
        assert node.blocks == int(np.ceil(q.size / 37))
        np.testing.assert_allclose(seat_accel(imu.msgs), ref.outputs['seat_accel'], rtol=0, atol=1e-9)
        t = np.array([m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for m in imu.msgs])
        np.testing.assert_allclose(t, ref.t + np.ceil(load_vehicle().wheelbase * FS / SPEED) / FS, atol=1e-9)
        assert {m.header.frame_id for m in imu.msgs} == {'seat'}
        assert all(m.orientation_covariance[0] == -1.0 for m in imu.msgs)
        # axles: deflection and total tyre load; RDL = load / static - 1
        assert g.spin_until(lambda: static.msgs, 5)
        G = np.array(static.msgs[-1].effort)
        v = load_vehicle()
        np.testing.assert_allclose(G, [v.front_static_load, v.rear_static_load], rtol=1e-12)
        defl = np.array([m.position[0] for m in axles.msgs])
        rdl_r = np.array([m.effort[3] for m in axles.msgs]) / G[1] - 1
        np.testing.assert_allclose(defl, ref.outputs['front_deflection'], atol=1e-12)
        np.testing.assert_allclose(rdl_r, ref.outputs['rear_rdl'], atol=1e-9)


def test_parameter_change_takes_effect_on_next_block_and_bad_values_are_refused():
    q = road(1200, seed=3)
    v = load_vehicle()
    with ros_graph() as g:
        node = g.add(HalfCarModelNode(context=g.context))
        client = g.probe.create_client(SetParameters, '/halfcar_model/set_parameters')
        bad = SetParameters.Request(
            parameters=[Parameter('vehicle.front_suspension_stiffness', value=-5.0).to_parameter_msg()])
        result = g.call(client, bad, idempotent=True).results[0]
        assert not result.successful and 'front_suspension_stiffness' in result.reason
        assert node.get_parameter('vehicle.front_suspension_stiffness').value == v.front_suspension_stiffness
        geometry = SetParameters.Request(parameters=[Parameter('vehicle.seat_position', value=3.0).to_parameter_msg()])
        assert 'wheelbase' in g.call(client, geometry, idempotent=True).results[0].reason

        imu = Collector(g, '/vehicle/seat/imu', Imu)
        pub = drive(g, q[:600], block=100, heard=(node.imu_pub,))
        assert g.spin_until(lambda: node.blocks == 6, 10)
        soft = SetParameters.Request(
            parameters=[Parameter('vehicle.front_suspension_stiffness', value=25000.0).to_parameter_msg()])
        assert g.call(client, soft, idempotent=True).results[0].successful
        t = np.arange(q.size) / FS
        for lo in range(600, 1200, 100):
            pub.publish(path_block(t[lo:lo + 100], q[lo:lo + 100]))
            g.spin_for(0.005)
        k0 = int(np.ceil(v.wheelbase * FS / SPEED))
        assert g.spin_until(lambda: len(imu.msgs) == q.size - k0, 10)
        got = seat_accel(imu.msgs)
        before = simulate(v, q, FS, SPEED).outputs['seat_accel']
        np.testing.assert_allclose(got[:600 - k0], before[:600 - k0], atol=1e-9)
        assert np.abs(got[600 - k0 + 50:] - before[600 - k0 + 50:]).max() > 1e-3   # the softer car rides differently


def test_waits_without_road():
    with ros_graph() as g:
        node = g.add(HalfCarModelNode(context=g.context))
        g.spin_for(0.3)
        assert node.blocks == 0 and node.ride is None


LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)


def stamps_of(msgs):
    return np.array([m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for m in msgs])


def test_body_imus_tf_static_load_and_progress_in_ride_time():
    """The body IMUs above the axles are the simulation's body acceleration at x = +a and -b
    (gravity included, frames front_axle / rear_axle), the hub IMUs its unsprung masses'
    (frames front_wheel / rear_wheel, the frames /tf places); /tf places the body over the road with
    the simulated heave and pitch at the state rate; every stamp is ride time, the latched
    static tyre load and ~/progress included."""
    q = road(800, seed=3)
    v = load_vehicle()
    ref = simulate(v, q, FS, SPEED, states=True)
    delay = np.ceil(v.wheelbase * FS / SPEED) / FS                  # the seat's first stamp
    with ros_graph() as g:
        node = g.add(HalfCarModelNode(context=g.context,
                                      parameter_overrides=[Parameter('state_rate_hz', value=20.0)]))
        front = Collector(g, '/vehicle/body/front/imu', Imu)
        rear = Collector(g, '/vehicle/body/rear/imu', Imu)
        wheels = {axle: Collector(g, f'/vehicle/wheel/{axle}/imu', Imu) for axle in ('front', 'rear')}
        tf = Collector(g, '/tf', TFMessage, QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE))
        tf_static = Collector(g, '/tf_static', TFMessage, LATCHED)
        static = Collector(g, '/vehicle/static_tire_load', JointState, LATCHED)
        progress = Collector(g, '/halfcar_model/progress', Header, LATCHED)
        assert g.spin_until(lambda: tf_static.msgs and static.msgs, 30)
        drive(g, q, heard=(*node.body_pubs.values(), *node.wheel_pubs.values(), node.tf_pub))
        assert g.spin_until(lambda: all(len(c.msgs) == ref.t.size for c in (front, rear, *wheels.values())), 30)
        for msgs, axle in ((front.msgs, 'front'), (rear.msgs, 'rear')):
            np.testing.assert_allclose(seat_accel(msgs), ref.outputs[f'{axle}_body_accel'], atol=1e-9)
            assert {m.header.frame_id for m in msgs} == {f'{axle}_axle'}
            np.testing.assert_allclose(stamps_of(msgs), ref.t + delay, atol=1e-9)
        for axle, wheel in wheels.items():
            np.testing.assert_allclose(seat_accel(wheel.msgs), ref.outputs[f'{axle}_unsprung_accel'], atol=1e-9)
            assert {m.header.frame_id for m in wheel.msgs} == {f'{axle}_wheel'}
            np.testing.assert_allclose(stamps_of(wheel.msgs), ref.t + delay, atol=1e-9)
            assert all(m.angular_velocity.y == 0.0 for m in wheel.msgs)
        # the axle frames sit at x = +a and -b under base_link
        static_tf = {t.child_frame_id: t for m in tf_static.msgs for t in m.transforms}
        assert static_tf['front_axle'].transform.translation.x == pytest.approx(v.cg_to_front_axle)
        assert static_tf['rear_axle'].transform.translation.x == pytest.approx(-v.cg_to_rear_axle)
        assert static_tf['front_axle'].header.frame_id == 'base_link'
        # /tf: at least every 1/20 s of ride, the body's heave and pitch as simulated
        assert g.spin_until(lambda: tf.msgs and stamps_of([m.transforms[0] for m in tf.msgs])[-1]
                            == pytest.approx(ref.t[-1] + delay), 30)
        body = [m.transforms[0] for m in tf.msgs]
        t_tf = stamps_of(body)
        assert np.all(np.diff(t_tf) > 0) and np.diff(t_tf).max() <= 1 / 20.0 + 1e-9
        k = np.rint((t_tf - delay) * FS).astype(int)
        zb, theta = ref.states[k, 1], ref.states[k, 2]
        assert {(b.header.frame_id, b.child_frame_id) for b in body} == {('road', 'base_link')}
        np.testing.assert_allclose([b.transform.translation.z for b in body], 0.55 + zb, atol=1e-12)
        np.testing.assert_allclose([b.transform.rotation.y for b in body], np.sin(-theta / 2), atol=1e-12)
        np.testing.assert_allclose([b.transform.translation.x for b in body],
                                   (k + round(delay * FS)) * SPEED / FS - v.cg_to_front_axle, atol=1e-9)
        assert {t.child_frame_id for m in tf.msgs for t in m.transforms} == {'base_link', 'seat', 'front_wheel',
                                                                           'rear_wheel'}
        # ride time everywhere: the static load re-sent after the ride's vehicle change is stamped in it
        assert static.msgs[-1].header.stamp.sec < 1000                      # not wall time
        assert g.spin_until(lambda: progress.msgs and seconds(progress.msgs[-1].stamp)
                            == pytest.approx(ref.t[-1] + delay), 30)


def test_a_road_going_back_within_the_ride_is_dropped_and_back_to_its_start_starts_a_new_ride():
    """One road publisher: blocks that go back in time but not to the ride's first stamp (or
    repeat it) are not the ride's next and are dropped, counted; one back at t = 0 is the road
    starting again: a second ride, from its first sample, equal to the batch simulation."""
    q = road(600, seed=4)
    ref = simulate(load_vehicle(), q, FS, SPEED)
    delay = np.ceil(load_vehicle().wheelbase * FS / SPEED) / FS
    with ros_graph() as g:
        node = g.add(HalfCarModelNode(context=g.context))
        imu = Collector(g, '/vehicle/seat/imu', Imu)
        pub = drive(g, q, heard=(node.imu_pub,))
        assert g.spin_until(lambda: len(imu.msgs) == ref.t.size, 20)
        t = np.arange(q.size) / FS
        for lo in (300, 550):                                   # back within the ride, a repeat
            pub.publish(path_block(t[lo:lo + 50], q[lo:lo + 50]))
        assert g.spin_until(lambda: node.dropped_blocks == 2, 20)
        assert node.rides == 1 and len(imu.msgs) == ref.t.size
        drive(g, q, publisher=pub)                              # the road again from t = 0
        assert g.spin_until(lambda: len(imu.msgs) == 2 * ref.t.size, 20)
        assert (node.rides, node.dropped_blocks) == (2, 2)
        stamps = np.array([seconds(m.header.stamp) for m in imu.msgs])
        for ride in (stamps[:ref.t.size], stamps[ref.t.size:]):
            np.testing.assert_allclose(ride, ref.t + delay, atol=1e-9)
        np.testing.assert_allclose(seat_accel(imu.msgs[ref.t.size:]), ref.outputs['seat_accel'], atol=1e-9)
