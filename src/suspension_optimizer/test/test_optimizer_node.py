"""suspension_optimizer_node in-process over real DDS: the service and the action return the
optimiser's result, refuse a concurrent request, follow parameter changes, cancel, and apply the
optimum."""

import json

from action_msgs.msg import GoalStatus
import pytest
from rclpy.action import ActionClient
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String
from std_srvs.srv import Trigger

from halfcar_model.halfcar_model_node import HalfCarModelNode
from halfcar_model.vehicle import load_vehicle
from ride_comfort_interfaces.action import Optimize
from ridecomfort_ros.testing import ros_graph, spun_in_thread
from suspension_optimizer.optimize import optimize
from suspension_optimizer.problem import problem_from_settings
from suspension_optimizer.suspension_optimizer_node import SuspensionOptimizerNode


def test_service_returns_the_optimizers_result_and_follows_parameter_changes():
    with ros_graph() as g:
        node = SuspensionOptimizerNode(context=g.context, parameter_overrides=[Parameter('grid', value=7)])
        with spun_in_thread(node):
            latched = []
            g.probe.create_subscription(String, '/suspension_optimizer/result', latched.append,
                                        QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                                                   durability=DurabilityPolicy.TRANSIENT_LOCAL))
            progress = []
            g.probe.create_subscription(String, '/suspension_optimizer/progress', progress.append, 50)
            client = g.probe.create_client(Trigger, '/suspension_optimizer/optimize')
            assert g.spin_until(client.service_is_ready, 10)
            first = client.call_async(Trigger.Request())
            assert g.spin_until(first.done, 120)
            assert g.spin_until(lambda: progress, 30)           # it reported while it worked
            answer = first.result()
            assert answer.success
            got = json.loads(answer.message)
            ref = optimize(problem_from_settings(load_vehicle(), {'grid': 7}))
            assert got['optimum']['parameters'] == pytest.approx(ref.optimum.parameters, rel=1e-9)
            assert got['quarter_car']['objective'] == pytest.approx(ref.quarter_car.objective, rel=1e-9)
            assert g.spin_until(lambda: latched, 5)
            assert json.loads(latched[-1].data)['optimum'] == got['optimum']

            # a parameter change takes effect on the next run; a bad one is refused
            assert not node.set_parameters([Parameter('alpha', value=1.7)])[0].successful
            assert node.set_parameters([Parameter('speed_kmh', value=20.0)])[0].successful
            again = json.loads(g.call(client, Trigger.Request(), timeout=60).message)
            assert again['speed_kmh'] == 20.0


def test_applies_the_optimum_to_the_vehicle_node():
    with ros_graph() as g:
        vehicle = g.add(HalfCarModelNode(context=g.context))
        node = SuspensionOptimizerNode(context=g.context, parameter_overrides=[
            Parameter('grid', value=5), Parameter('apply_optimum', value=True)])
        with spun_in_thread(node):
            client = g.probe.create_client(Trigger, '/suspension_optimizer/optimize')
            result = g.call(client, Trigger.Request(), timeout=60)
            got = json.loads(result.message)
            assert got['applied']['successful'], got['applied']
            for name, value in got['optimum']['parameters'].items():
                assert vehicle.get_parameter(f'vehicle.{name}').value == pytest.approx(value)


def _send_goal(g, client, goal, feedback):
    assert g.spin_until(lambda: client.server_is_ready(), 30)
    sent = client.send_goal_async(goal, feedback_callback=lambda f: feedback.append(f.feedback))
    assert g.spin_until(sent.done, 30)
    return sent.result()


def test_action_overrides_the_problem_gives_feedback_and_typed_designs():
    with ros_graph() as g:
        node = SuspensionOptimizerNode(context=g.context, parameter_overrides=[Parameter('grid', value=9),
                                                                               Parameter('apply_optimum', value=False)])
        with spun_in_thread(node):
            client = ActionClient(g.probe, Optimize, '/suspension_optimizer/optimize')
            feedback = []
            handle = _send_goal(g, client, Optimize.Goal(speed_kmh=40.0, road_class='D', grid=6), feedback)
            assert handle.accepted
            done = handle.get_result_async()
            assert g.spin_until(done.done, 120)
            result = done.result().result
            assert done.result().status == GoalStatus.STATUS_SUCCEEDED and result.success
            ref = optimize(problem_from_settings(load_vehicle(), {'grid': 6, 'speed_kmh': 40.0, 'road_class': 'D'}))
            for name, value in ref.optimum.parameters.items():
                assert getattr(result.optimum, name) == pytest.approx(value, rel=1e-9)
            assert result.quarter_car.objective == pytest.approx(ref.quarter_car.objective, rel=1e-9)
            assert result.reference.objective == pytest.approx(1.0)      # the reference scores 1 by definition
            assert result.optimum.seat_aw == pytest.approx(ref.optimum.metrics.seat_aw, rel=1e-9)
            assert json.loads(result.result_json)['speed_kmh'] == 40.0
            assert feedback and all(0.0 <= f.fraction <= 1.0 for f in feedback)
            assert node.get_parameter('grid').value == 9                 # the goal did not change the node


def test_action_cancel_and_a_goal_while_busy_is_rejected():
    with ros_graph() as g:
        node = SuspensionOptimizerNode(context=g.context, parameter_overrides=[Parameter('apply_optimum', value=False)])
        with spun_in_thread(node):
            client = ActionClient(g.probe, Optimize, '/suspension_optimizer/optimize')
            feedback = []
            handle = _send_goal(g, client, Optimize.Goal(grid=30), feedback)    # 810 000 designs: a while
            assert handle.accepted
            assert g.spin_until(lambda: feedback, 60)                  # it is working
            second = _send_goal(g, client, Optimize.Goal(grid=4), [])
            assert not second.accepted
            trigger = g.call(g.probe.create_client(Trigger, '/suspension_optimizer/optimize'), Trigger.Request())
            assert not trigger.success and 'busy' in trigger.message
            cancel = handle.cancel_goal_async()
            assert g.spin_until(cancel.done, 30)
            done = handle.get_result_async()
            assert g.spin_until(done.done, 120)
            assert done.result().status == GoalStatus.STATUS_CANCELED
            assert done.result().result.message == 'canceled'
            # free again
            third = _send_goal(g, client, Optimize.Goal(grid=4), [])
            assert third.accepted
            final = third.get_result_async()
            assert g.spin_until(final.done, 120) and final.result().result.success
