"""The graph as a ROS user starts it: namespaces, and a deterministic start in any order.

In-process over real DDS: road, vehicle and comfort nodes (one executor, as separate nodes),
each with the start-up handshake of :mod:`ridecomfort.graph.definition`.
"""

import itertools

from offline import offline_drive
import pytest
from rclpy.parameter import Parameter
from tf2_msgs.msg import TFMessage

from comfort_eval.comfort_eval_node import ComfortEvalNode
from halfcar_model.halfcar_model_node import HalfCarModelNode
from halfcar_model.vehicle import load_vehicle
from ride_comfort_interfaces.msg import ComfortMetrics
from ridecomfort.graph.definition import frame_prefix, handshake
from ridecomfort_ros.testing import ros_graph
from road_profile.road_profile_node import RoadProfileNode
from road_profile.wheel_inputs import TransportDelay, delay_samples

FS, SPEED_KMH, LENGTH_M = 200.0, 30.0, 50.0
TIMEOUT = 120.0


def road_parameters(seed, road_class='C'):
    return [Parameter(name, value=value) for name, value in (
        ('source', 'iso'), ('road_class', road_class), ('seed', seed), ('speed_kmh', SPEED_KMH),
        ('sample_rate_hz', FS), ('length_m', LENGTH_M), ('mode', 'fast'), *handshake(False)['road'].items())]


def make(role, g, namespace=None, seed=1, road_class='C'):
    ns = {'namespace': namespace} if namespace else {}
    if role == 'road':
        return RoadProfileNode(context=g.context, parameter_overrides=road_parameters(seed, road_class), **ns)
    if role == 'vehicle':
        return HalfCarModelNode(context=g.context, parameter_overrides=[
            Parameter('wait_for_subscribers', value=handshake(False)['vehicle']['wait_for_subscribers']),
            Parameter('frame_prefix', value=frame_prefix(namespace or ''))], **ns)
    return ComfortEvalNode(context=g.context, **ns)


def first_seat_stamp(vehicle):
    """The first seat sample is the road's first sample under the rear wheel: index first_index."""
    return TransportDelay(delay_samples(vehicle.wheelbase, SPEED_KMH / 3.6, FS)).first_index / FS


def evaluated_all(comfort, n):
    ev = comfort.monitor.evaluation
    return ev is not None and ev.samples >= n and ev.last_axle_t is not None and ev.last_axle_t >= ev.last_t


@pytest.mark.parametrize('order', [('road', 'vehicle', 'comfort'), ('comfort', 'road', 'vehicle'),
                                   ('vehicle', 'comfort', 'road')])
def test_first_seat_sample_is_the_first_sample_of_the_road_in_any_start_order(order):
    """The nodes come up one after the other with time to discover each other and run in
    between: whichever is first, the comfort monitor hears the ride from its first sample."""
    vehicle = load_vehicle()
    ride, ref = offline_drive(vehicle, 'C', 1, SPEED_KMH, FS, LENGTH_M)
    with ros_graph() as g:
        nodes = {}
        for role in order:
            nodes[role] = g.add(make(role, g))
            g.spin_for(1.5)                        # the earlier nodes run, and would race ahead
        comfort = nodes['comfort']
        assert g.spin_until(lambda: evaluated_all(comfort, ride.t.size), TIMEOUT)
        ev = comfort.monitor.evaluation
        assert ev.first_t == pytest.approx(first_seat_stamp(vehicle), abs=1e-9)
        assert ev.samples == ride.t.size
        assert comfort.monitor.summary()['aw'] == pytest.approx(ref['aw'], rel=1e-9)


def test_two_namespaced_vehicles_in_one_graph_do_not_mix():
    """/car1 and /car2, each a road, a vehicle and a comfort monitor with the default (relative)
    names: each monitor evaluates its own vehicle's road, and their TF frames differ."""
    vehicle = load_vehicle()
    roads = {'/car1': ('C', 3), '/car2': ('D', 5)}
    with ros_graph() as g:
        seats = {ns: [] for ns in roads}
        frames = set()
        for ns in roads:
            g.probe.create_subscription(ComfortMetrics, f'{ns}/comfort/seat', seats[ns].append, 100)
        g.probe.create_subscription(TFMessage, '/tf', lambda m: frames.update(t.child_frame_id for t in m.transforms),
                                    100)
        comforts = {}
        for ns, (road_class, seed) in roads.items():
            comforts[ns] = g.add(make('comfort', g, ns))
            g.add(make('vehicle', g, ns))
            g.add(make('road', g, ns, seed, road_class))
        refs = {ns: offline_drive(vehicle, c, s, SPEED_KMH, FS, LENGTH_M) for ns, (c, s) in roads.items()}
        assert g.spin_until(lambda: all(evaluated_all(comforts[ns], refs[ns][0].t.size) for ns in roads), TIMEOUT)
        for ns in roads:
            got = comforts[ns].monitor.summary()
            assert got['samples'] == refs[ns][0].t.size
            assert got['aw'] == pytest.approx(refs[ns][1]['aw'], rel=1e-9)
        assert g.spin_until(lambda: all(seats[ns] for ns in roads), TIMEOUT)
        for ns in roads:
            assert {m.imu_topic for m in seats[ns]} == {f'{ns}/vehicle/seat/imu'}
        a, b = (refs[ns][1]['aw'] for ns in roads)
        assert abs(a / b - 1) > 0.05                # class C and D: the two rides really differ
        assert g.spin_until(lambda: {f'{p}/{f}' for p, f in itertools.product(('car1', 'car2'), ('base_link', 'seat'))}
                            <= frames, TIMEOUT)


def test_the_transport_holds_a_fast_drives_lead_of_every_sample_stream():
    """A recorder's shared-memory port has a descriptor for the whole lead of every stream, not
    Fast DDS's 512 (ridecomfort_ros/data/fastdds_loopback.xml, which also says how many of a
    burst's messages the writer's segment holds)."""
    import re

    from ridecomfort.graph.definition import FAST_ROAD_PARAMETERS, SAMPLE_TOPICS
    from ridecomfort_ros.transport import loopback_profile_path
    from road_profile.road_profile_node import PARAMETERS
    lead = next(p.default for p in PARAMETERS if p.name == 'max_lead_samples')
    lead = min(lead, int(FAST_ROAD_PARAMETERS['max_lead_s'] * FS))
    burst = (lead + FAST_ROAD_PARAMETERS['block_size']) * len(SAMPLE_TOPICS)
    capacity = int(re.search(r'<port_queue_capacity>(\d+)</port_queue_capacity>',
                             loopback_profile_path().read_text()).group(1))
    assert capacity >= burst
