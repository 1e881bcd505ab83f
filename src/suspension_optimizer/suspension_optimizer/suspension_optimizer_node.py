"""suspension_optimizer_node: the optimiser as a ROS 2 action (and service).

Actions
  ~/optimize   ride_comfort_interfaces/action/Optimize   the goal may override the problem (zero
                                  or empty fields: the node's parameters); feedback: the fraction
                                  done and what is being done; cancellable; result: the reference,
                                  quarter-car and half-car designs (typed) and the JSON. A goal while
                                  an optimisation runs is rejected.
Services
  ~/optimize   std_srvs/Trigger   run the optimisation set by the parameters; ``success`` and
                                  ``message`` carry the JSON of ``ridecomfort optimize --json``.
                                  A request while one runs gets success=false at once.
Publishes
  ~/progress   std_msgs/String    JSON ``{"fraction", "message"}`` while it works
  ~/result     std_msgs/String    the latest result JSON, transient local (late joiners get it)

Parameters
----------
  the problem (``speed_kmh``, ``road_class``, ``alpha``, ``grid``, constraints, bounds, band ...,
  see :data:`suspension_optimizer.problem.SETTINGS`), the base vehicle ``vehicle.*`` (the same
  ``--params-file config/emorv.yaml`` as the vehicle node), ``apply_optimum`` and
  ``target_node``: when set, the optimum goes to that node's suspension parameters through
  its parameter service.

The work runs in the service or action callback on a multi-threaded executor, so parameter
changes, the progress topic, cancel requests and other requests are served meanwhile.
"""

from __future__ import annotations

import json
import threading
import time

from rcl_interfaces.msg import SetParametersResult
from rcl_interfaces.srv import SetParameters
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup, ReentrantCallbackGroup
from rclpy.executors import MultiThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from std_msgs.msg import String
from std_srvs.srv import Trigger

from halfcar_model.halfcar_model_node import (
    check_vehicle_update,
    declare_vehicle_parameters,
    vehicle_from_parameters,
)
from halfcar_model.vehicle import PREFIX, SUSPENSION_NAMES
from ride_comfort_interfaces.action import Optimize
from ride_comfort_interfaces.msg import Design
from ride_common import names
from ride_common.jsonable import dumps
from ride_common.parameter_spec import ParameterSpec
from ridecomfort_ros import profiles
from ridecomfort_ros.parameters import check_changes, check_startup, declare_parameters, values
from ridecomfort_ros.runtime import run
from ridecomfort_ros.services import call_idempotent, wait_for_future

from .optimize import optimize
from .problem import SETTINGS, problem_from_settings


def _node_default(setting):
    """Return a setting's default as a typed ROS parameter value.

    "no bounds" is [0.0, 0.0] (a typed double array cannot be empty), pairs are lists of doubles.
    """
    if setting.kind == 'bounds':
        return [0.0, 0.0]
    if setting.kind == 'pair':
        return [float(x) for x in setting.default]
    return setting.default


#: The problem's settings as node parameters (one table: :data:`suspension_optimizer.problem.SETTINGS`;
#: a value is checked by its setting's row), then the node's own.
PARAMETERS = tuple(ParameterSpec(s.name, _node_default(s), s.description, s.unit, check=s.why_invalid)
                   for s in SETTINGS) + (
    ParameterSpec('apply_optimum', True, 'after a feasible optimum, set it on target_node'),
    ParameterSpec('target_node', 'halfcar_model', 'node whose vehicle.* suspension parameters receive the '
                  'optimum (relative: in the optimiser\'s namespace)',
                  check=lambda v: None if v.strip('/') else 'must name a node'),
    ParameterSpec('sensitivity', False, 'add sensitivity maps'),
    ParameterSpec('speed_sweep', False, 'add the speed sweep'),
)
SETTING_NAMES = tuple(s.name for s in SETTINGS)
#: Optimize goal fields that override the setting of the same name when non-zero / non-empty.
GOAL_SETTINGS = ('speed_kmh', 'road_class', 'road_gd_n0', 'road_w', 'alpha', 'grid')


class Canceled(Exception):
    """Raised from the progress callback when the action's client cancels the goal."""


def design_message(report) -> Design:
    """Return a :class:`~suspension_optimizer.optimize.DesignReport` as a Design message."""
    m = Design(objective=float(report.objective), feasible=bool(report.feasible))
    for name in SUSPENSION_NAMES:
        setattr(m, name, float(report.parameters[name]))
    for name in ('seat_aw', 'front_rdl_rms', 'rear_rdl_rms', 'front_deflection_rms', 'rear_deflection_rms'):
        setattr(m, name, float(getattr(report.metrics, name)))
    return m


class SuspensionOptimizerNode(Node):
    """The suspension_optimizer node: optimises the suspension on request (service and action)."""

    def __init__(self, **kwargs):
        super().__init__('suspension_optimizer', **kwargs)
        declare_parameters(self, PARAMETERS)
        declare_vehicle_parameters(self)
        check_startup(self, PARAMETERS)
        problem_from_settings(vehicle_from_parameters(self), self.settings())   # refused at start-up
        self.add_on_set_parameters_callback(self._check_parameters)

        self.progress_pub = self.create_publisher(String, names.OPTIMIZER_PROGRESS, 10)
        self.result_pub = self.create_publisher(String, names.OPTIMIZER_RESULT, profiles.LATCHED_QOS)
        self._work = ReentrantCallbackGroup()
        self.create_service(Trigger, '~/optimize', self._on_optimize, callback_group=self._work)
        self._action = ActionServer(self, Optimize, '~/optimize', self._execute_goal, callback_group=self._work,
                                    goal_callback=self._on_goal, cancel_callback=lambda _: CancelResponse.ACCEPT)
        self._apply_group = MutuallyExclusiveCallbackGroup()
        self._lock = threading.Lock()
        self._busy_since: float | None = None
        self.runs = 0

    def settings(self) -> dict:
        """Return the problem's settings from the node's parameters now."""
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

    def _claim(self) -> str | None:
        """Mark an optimisation as running; the reason it cannot start, if one already runs."""
        with self._lock:
            if self._busy_since is not None:
                return (f'busy: an optimisation is running (started {time.monotonic() - self._busy_since:.1f} s '
                        f'ago); try again when it is done')
            self._busy_since = time.monotonic()
        return None

    def _release(self):
        with self._lock:
            self._busy_since = None

    def _run(self, settings: dict, progress, sensitivity: bool, speed_sweep: bool):
        """One optimisation with ``settings`` (raises ValueError for a bad problem).

        The result and its document (with ``applied`` when the optimum was applied as configured), the
        document published (latched).
        """
        problem = problem_from_settings(vehicle_from_parameters(self), settings)
        self.get_logger().info(f'optimising: grid {problem.grid}, {problem.speed_kmh:g} km/h, '
                               f'road {problem.road_label or problem.road.gd_n0}, alpha {problem.alpha}')
        result = optimize(problem, progress=progress, sensitivity=sensitivity, speed_sweep=speed_sweep)
        document = result.as_dict()
        if self.get_parameter('apply_optimum').value:
            document['applied'] = self._apply(result.optimum)
        self.result_pub.publish(String(data=dumps(document)))
        self.runs += 1
        best = result.optimum
        self.get_logger().info(f'done in {result.elapsed_s:.2f} s: objective {best.objective:.4f}, '
                               f'feasible {best.feasible}')
        return result, document

    def _on_optimize(self, request, response):
        busy = self._claim()
        if busy:
            response.success, response.message = False, busy
            return response
        try:
            _, document = self._run(self.settings(), self._publish_progress,
                                    self.get_parameter('sensitivity').value,
                                    self.get_parameter('speed_sweep').value)
            response.success, response.message = True, dumps(document)
        except ValueError as exc:
            response.success, response.message = False, f'error: {exc}'
        finally:
            self._release()
        return response

    # -- the Optimize action -------------------------------------------------------------------
    def _on_goal(self, goal):
        busy = self._claim()
        if busy:
            self.get_logger().info(f'goal rejected: {busy}')
            return GoalResponse.REJECT
        return GoalResponse.ACCEPT

    def goal_settings(self, goal) -> dict:
        """Return the node's settings with the goal's non-zero / non-empty fields instead."""
        settings = self.settings()
        for name in GOAL_SETTINGS:
            value = getattr(goal, name)
            if value:
                settings[name] = value
        return settings

    def _execute_goal(self, goal_handle):
        goal = goal_handle.request
        result = Optimize.Result()

        def progress(fraction: float, message: str):
            if goal_handle.is_cancel_requested:
                raise Canceled
            self._publish_progress(fraction, message)
            goal_handle.publish_feedback(Optimize.Feedback(fraction=float(fraction), message=message))

        try:
            out, document = self._run(self.goal_settings(goal), progress,
                                      goal.sensitivity or self.get_parameter('sensitivity').value,
                                      goal.speed_sweep or self.get_parameter('speed_sweep').value)
        except Canceled:
            goal_handle.canceled()
            result.success, result.message = False, 'canceled'
            return result
        except ValueError as exc:
            goal_handle.abort()
            result.success, result.message = False, f'error: {exc}'
            return result
        finally:
            self._release()
        best = out.optimum
        result.success = True
        result.message = (f'objective {best.objective:.4f} (reference 1), feasible {best.feasible}, '
                          f'{out.evaluations} designs in {out.elapsed_s:.2f} s')
        result.reference, result.quarter_car, result.optimum = (
            design_message(d) for d in (out.reference, out.quarter_car, out.optimum))
        result.result_json = dumps(document)
        goal_handle.succeed()
        return result

    def _apply(self, best) -> dict:
        """Send the optimum to the target node's parameter service.

        Send the optimum (a :class:`~.optimize.DesignReport`) to the target node's parameter
        service (waits up to 10 s).
        """
        target = self.resolve_service_name(self.get_parameter('target_node').value.rstrip('/'))
        if not best.feasible:
            return {'node': target, 'successful': False, 'reason': 'the optimum is not feasible; not applied'}
        client = self.create_client(SetParameters, f'{target}/set_parameters', callback_group=self._apply_group)
        try:
            if not client.wait_for_service(timeout_sec=5.0):
                return {'node': target, 'successful': False, 'reason': f'{target}/set_parameters is not available'}
            params = [Parameter(PREFIX + name, value=float(best.parameters[name])).to_parameter_msg()
                      for name in SUSPENSION_NAMES]
            # setting the same values again changes nothing: sent again if the reply was lost
            answer = call_idempotent(client, SetParameters.Request(parameters=params), wait_for_future, 10.0)
            if answer is None:
                return {'node': target, 'successful': False, 'reason': 'no answer from the parameter service'}
            answers = answer.results
            failed = [r.reason for r in answers if not r.successful]
            return {'node': target, 'successful': not failed, 'reason': '; '.join(failed),
                    'parameters': dict(best.parameters)}
        finally:
            self.destroy_client(client)


def main(args=None):
    # multi-threaded: the service works while parameters, progress and other requests are served
    """Run the suspension_optimizer node (the ``suspension_optimizer_node`` executable)."""
    run(SuspensionOptimizerNode, 'suspension_optimizer_node', args, lambda: MultiThreadedExecutor(num_threads=4))


if __name__ == '__main__':
    main()
