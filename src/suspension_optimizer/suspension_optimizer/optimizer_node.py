"""suspension_optimizer_node: the optimiser as a ROS 2 service.

Services
  ~/optimize   std_srvs/Trigger   run the optimisation set by the parameters; ``success`` and
                                  ``message`` carry the JSON of ``ridecomfort optimize --json``.
                                  A request while one runs gets success=false at once.
Publishes
  ~/progress   std_msgs/String    JSON ``{"fraction", "message"}`` while it works
  ~/result     std_msgs/String    the latest result JSON, transient local (late joiners get it)
Parameters
  the problem (``speed_kmh``, ``road_class``, ``alpha``, ``grid``, constraints, bounds, band ...,
  see :data:`suspension_optimizer.problem.SETTINGS`), the base vehicle ``vehicle.*`` (the same
  ``--params-file config/emorv.yaml`` as the vehicle node), ``apply_optimum`` and
  ``target_node``: when set, the optimum goes to that node's suspension parameters through
  its parameter service.

The work runs in the service callback on a multi-threaded executor, so parameter changes,
the progress topic and other requests are served meanwhile.
"""

from __future__ import annotations

import json
import threading
import time

from rcl_interfaces.msg import SetParametersResult
from rcl_interfaces.srv import SetParameters
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup, ReentrantCallbackGroup
from rclpy.executors import MultiThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from ridecomfort_ros import contract
from ridecomfort_ros.jsonable import dumps
from ridecomfort_ros.parameters import (NodeParameter, check_changes, check_startup, declare_parameters,
                                        values)
from ridecomfort_ros.runtime import run
from std_msgs.msg import String
from std_srvs.srv import Trigger

from halfcar_model.ros_parameters import check_vehicle_update, declare_vehicle_parameters, vehicle_from_parameters
from halfcar_model.vehicle import PREFIX, SUSPENSION_NAMES

from .optimize import optimize
from .problem import SETTINGS, problem_from_settings


def _ros_default(setting):
    """A setting's default as a typed ROS parameter value: "no bounds" is [0.0, 0.0] (a typed
    double array cannot be empty), pairs are lists of doubles."""
    if setting.kind == 'bounds':
        return [0.0, 0.0]
    if setting.kind == 'pair':
        return [float(x) for x in setting.default]
    return setting.default


def _setting_rule(setting):
    return lambda value: setting.why_invalid(value)


#: The problem's settings as node parameters (one table: :data:`suspension_optimizer.problem.SETTINGS`),
#: then the node's own.
PARAMETERS = tuple(NodeParameter(s.name, _ros_default(s), s.description, s.unit, check=_setting_rule(s))
                   for s in SETTINGS) + (
    NodeParameter('apply_optimum', False, 'after a feasible optimum, set it on target_node'),
    NodeParameter('target_node', '/halfcar_model', 'node whose vehicle.* suspension parameters receive the '
                  'optimum', check=lambda v: None if v.strip('/') else 'must name a node'),
    NodeParameter('sensitivity', False, 'add sensitivity maps'),
    NodeParameter('speed_sweep', False, 'add the speed sweep'),
)
SETTING_NAMES = tuple(s.name for s in SETTINGS)


class SuspensionOptimizerNode(Node):

    def __init__(self, **kwargs):
        super().__init__('suspension_optimizer', **kwargs)
        declare_parameters(self, PARAMETERS)
        declare_vehicle_parameters(self)
        check_startup(self, PARAMETERS)
        problem_from_settings(vehicle_from_parameters(self), self.settings())   # refused at start-up
        self.add_on_set_parameters_callback(self._check_parameters)

        self.progress_pub = self.create_publisher(String, contract.OPTIMIZER_PROGRESS, 10)
        self.result_pub = self.create_publisher(String, contract.OPTIMIZER_RESULT, contract.LATCHED_QOS)
        self._work = ReentrantCallbackGroup()
        self.create_service(Trigger, '~/optimize', self._on_optimize, callback_group=self._work)
        self._apply_group = MutuallyExclusiveCallbackGroup()
        self._lock = threading.Lock()
        self._busy_since: float | None = None
        self.runs = 0

    def settings(self) -> dict:
        current = values(self, PARAMETERS)
        return {name: current[name] for name in SETTING_NAMES}

    def _check_parameters(self, params):
        result = check_vehicle_update(self, params)
        if result.successful:
            result = check_changes(PARAMETERS, params)
        if not result.successful:
            return result
        settings = self.settings()
        for p in params:
            if p.name in settings:
                settings[p.name] = list(p.value) if isinstance(p.value, (list, tuple)) or \
                    type(p.value).__name__ == 'array' else p.value
        try:
            problem_from_settings(vehicle_from_parameters(self), settings)
        except ValueError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    def _publish_progress(self, fraction: float, message: str):
        self.progress_pub.publish(String(data=json.dumps({'fraction': round(fraction, 4), 'message': message})))

    def _on_optimize(self, request, response):
        with self._lock:
            if self._busy_since is not None:
                response.success = False
                response.message = (f'busy: an optimisation is running (started '
                                    f'{time.monotonic() - self._busy_since:.1f} s ago); try again when it is done')
                return response
            self._busy_since = time.monotonic()
        try:
            problem = problem_from_settings(vehicle_from_parameters(self), self.settings())
            self.get_logger().info(f'optimising: grid {problem.grid}, {problem.speed_kmh:g} km/h, '
                                   f'road {problem.road_label or problem.road.gd_n0}, alpha {problem.alpha}')
            result = optimize(problem, progress=self._publish_progress,
                              sensitivity=self.get_parameter('sensitivity').value,
                              speed_sweep=self.get_parameter('speed_sweep').value)
            if self.get_parameter('apply_optimum').value:
                result['applied'] = self._apply(result)
            text = dumps(result)
            self.result_pub.publish(String(data=text))
            response.success, response.message = True, text
            self.runs += 1
            best = result['optimum']
            self.get_logger().info(f'done in {result["elapsed_s"]:.2f} s: objective {best.objective:.4f}, '
                                   f'feasible {best.feasible}')
        except ValueError as exc:
            response.success, response.message = False, f'error: {exc}'
        finally:
            with self._lock:
                self._busy_since = None
        return response

    def _apply(self, result: dict) -> dict:
        """Send the optimum to the target node's parameter service (waits up to 10 s)."""
        target = self.get_parameter('target_node').value.rstrip('/')
        best = result['optimum']
        if not best.feasible:
            return {'node': target, 'successful': False, 'reason': 'the optimum is not feasible; not applied'}
        client = self.create_client(SetParameters, f'{target}/set_parameters', callback_group=self._apply_group)
        try:
            if not client.wait_for_service(timeout_sec=5.0):
                return {'node': target, 'successful': False, 'reason': f'{target}/set_parameters is not available'}
            params = [Parameter(PREFIX + name, value=float(best.parameters[name])).to_parameter_msg()
                      for name in SUSPENSION_NAMES]
            done = threading.Event()
            future = client.call_async(SetParameters.Request(parameters=params))
            future.add_done_callback(lambda _: done.set())
            if not done.wait(10.0):
                return {'node': target, 'successful': False, 'reason': 'no answer from the parameter service'}
            answers = future.result().results
            failed = [r.reason for r in answers if not r.successful]
            return {'node': target, 'successful': not failed, 'reason': '; '.join(failed),
                    'parameters': dict(best.parameters)}
        finally:
            self.destroy_client(client)


def main(args=None):
    # multi-threaded: the service works while parameters, progress and other requests are served
    run(SuspensionOptimizerNode, 'suspension_optimizer_node', args, lambda: MultiThreadedExecutor(num_threads=4))


if __name__ == '__main__':
    main()
