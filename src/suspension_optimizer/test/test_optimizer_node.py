"""suspension_optimizer_node in-process over real DDS: the service returns the optimiser's
result, refuses a concurrent request, follows parameter changes and applies the optimum."""

import contextlib
import json
import threading

import pytest
from rclpy.executors import MultiThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String
from std_srvs.srv import Trigger

from halfcar_model.vehicle import load_vehicle
from halfcar_model.vehicle_node import HalfCarModelNode
from ridecomfort_ros.testing import ros_graph
from suspension_optimizer.optimize import optimize
from suspension_optimizer.optimizer_node import SuspensionOptimizerNode
from suspension_optimizer.problem import problem_from_settings


@contextlib.contextmanager
def served(graph, node):
    """Spin ``node`` on its own multi-threaded executor, as its main() does."""
    executor = MultiThreadedExecutor(num_threads=4, context=graph.context)
    executor.add_node(node)
    thread = threading.Thread(target=executor.spin, daemon=True)
    thread.start()
    try:
        yield node
    finally:
        executor.shutdown()
        thread.join(timeout=5)
        node.destroy_node()


def test_service_returns_the_optimisers_result_and_refuses_a_concurrent_request():
    with ros_graph() as g:
        node = SuspensionOptimizerNode(context=g.context, parameter_overrides=[Parameter('grid', value=7)])
        with served(g, node):
            latched = []
            g.probe.create_subscription(String, '/suspension_optimizer/result', latched.append,
                                        QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                                                   durability=DurabilityPolicy.TRANSIENT_LOCAL))
            progress = []
            g.probe.create_subscription(String, '/suspension_optimizer/progress', progress.append, 50)
            client = g.probe.create_client(Trigger, '/suspension_optimizer/optimize')
            assert g.spin_until(client.service_is_ready, 10)
            first = client.call_async(Trigger.Request())
            assert g.spin_until(lambda: progress, 20)          # it is working now
            second = g.call(client, Trigger.Request())
            assert not second.success and 'busy' in second.message
            # parameters are served meanwhile
            assert node.get_parameter('grid').value == 7
            assert g.spin_until(first.done, 60)
            answer = first.result()
            assert answer.success
            got = json.loads(answer.message)
            ref = optimize(problem_from_settings(load_vehicle(), {'grid': 7}))
            assert got['optimum']['parameters'] == pytest.approx(ref['optimum'].parameters, rel=1e-9)
            assert got['quarter_car']['objective'] == pytest.approx(ref['quarter_car'].objective, rel=1e-9)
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
        with served(g, node):
            client = g.probe.create_client(Trigger, '/suspension_optimizer/optimize')
            result = g.call(client, Trigger.Request(), timeout=60)
            got = json.loads(result.message)
            assert got['applied']['successful'], got['applied']
            for name, value in got['optimum']['parameters'].items():
                assert vehicle.get_parameter(f'vehicle.{name}').value == pytest.approx(value)
