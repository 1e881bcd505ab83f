"""A bag played by bag_player_node into comfort_eval_node gives the offline analysis' numbers."""

import json

import pytest
from rclpy.parameter import Parameter
from std_srvs.srv import Trigger
from test_bag_analysis import ride, rosbags_bag

from comfort_eval.bag_analysis import analyze_bag
from comfort_eval.comfort_eval_node import ComfortEvalNode
from ride_bag.bag_player_node import BagPlayerNode
from ridecomfort_ros.testing import ros_graph


def test_played_bag_equals_offline_analysis(tmp_path):
    r = ride(2400, seed=9)
    path = rosbags_bag(tmp_path / 'drive', r)
    offline = analyze_bag(path)
    with ros_graph() as g:
        comfort = g.add(ComfortEvalNode(context=g.context))
        player = g.add(BagPlayerNode(context=g.context, parameter_overrides=[
            Parameter('bag', value=str(path)), Parameter('rate', value=10.0), Parameter('start_paused', value=True)]))
        imu_pub = player._publishers_by_topic['/vehicle/seat/imu']
        axles_pub = player._publishers_by_topic['/vehicle/axles']
        static_pub = player._publishers_by_topic['/vehicle/static_tire_load']
        assert g.spin_until(lambda: imu_pub.get_subscription_count() and axles_pub.get_subscription_count()
                            and static_pub.get_subscription_count(), 10)
        assert g.call(g.probe.create_client(Trigger, '/bag_player/resume'), Trigger.Request()).success
        assert g.spin_until(lambda: player.finished.is_set() and comfort.monitor.evaluation is not None
                            and comfort.monitor.evaluation.seat.samples == r.t.size
                            and comfort.monitor.evaluation.rdl['rear'].samples == r.t.size, 30)
        live = json.loads(g.call(g.probe.create_client(Trigger, '/comfort_eval/summary'), Trigger.Request(),
                                 idempotent=True).message)
    for key in ('aw', 'mtvv', 'vdv', 'crest_factor', 'duration_s', 'fs_hz'):
        assert live[key] == pytest.approx(offline.seat[key], rel=1e-9), key
    for axle in ('front', 'rear'):
        assert live['rdl'][axle]['rms'] == pytest.approx(offline.rdl[axle]['rms'], rel=1e-9)
        assert live['deflection'][axle]['rms'] == pytest.approx(offline.deflection[axle]['rms'], rel=1e-9)
