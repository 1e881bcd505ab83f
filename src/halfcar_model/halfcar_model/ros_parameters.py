"""The vehicle as ROS 2 parameters: ``vehicle.<name>`` with descriptors (unit, meaning, range).

Shared by every node that needs the vehicle (the vehicle node, the optimiser node), so a
``--params-file config/emorv.yaml`` fills them all the same way. Defaults are the table's
(:data:`halfcar_model.vehicle.PARAMETERS`), so a node starts without any file; the values it
starts with and every later change are validated by the same
:func:`~halfcar_model.vehicle.read_vehicle_block` the CLI uses for files. With
``nonlinear=True`` the node also declares ``vehicle.model`` and the nonlinear elements
(:mod:`halfcar_model.elements`; an empty table is an unset DOUBLE_ARRAY parameter).
"""

from __future__ import annotations

from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter
from ridecomfort_ros.parameters import NodeParameter, declare_parameters, value

from .elements import KEY_SPECS, MODEL_KEY, MODELS, NONLINEAR_KEYS
from .vehicle import (PARAMETERS, PREFIX, SPECS, Vehicle, VehicleFileError, VehicleModel, read_vehicle_block)

#: The table as node parameters (names without the ``vehicle.`` prefix).
VEHICLE_PARAMETERS = tuple(
    NodeParameter(spec.name, float(spec.default), f'{spec.symbol}: {spec.description}', spec.unit,
                  minimum=spec.minimum, maximum=spec.maximum, strict_minimum=spec.strict)
    for spec in PARAMETERS)
_ROS_DEFAULT = {'bool': False, 'double': 0.0, 'double_array': Parameter.Type.DOUBLE_ARRAY}
#: ``vehicle.model`` and the nonlinear elements as node parameters (validated as a whole by
#: read_vehicle_block: a table's consistency is not a per-parameter rule).
ELEMENT_NODE_PARAMETERS = (NodeParameter(MODEL_KEY, 'linear', 'vehicle model: linear or nonlinear (the elements '
                                         'below apply)', choices=MODELS),) + tuple(
    NodeParameter(key, _ROS_DEFAULT[spec.kind], spec.description, spec.unit)
    for key, spec in KEY_SPECS.items())


def declare_vehicle_parameters(node: Node, nonlinear: bool = False) -> None:
    """Declare ``vehicle.*`` on ``node`` (defaults: the table's representative vehicle), with
    ``nonlinear`` also ``vehicle.model`` and the nonlinear elements."""
    declare_parameters(node, VEHICLE_PARAMETERS, PREFIX)
    if nonlinear:
        declare_parameters(node, ELEMENT_NODE_PARAMETERS, PREFIX)


def _declared(node: Node) -> list[str]:
    names = [spec.name for spec in PARAMETERS]
    if node.has_parameter(PREFIX + MODEL_KEY):
        names += list(NONLINEAR_KEYS)
    return names


def vehicle_values(node: Node) -> dict:
    out = {}
    for name in _declared(node):
        v = value(node, PREFIX + name)
        out[name] = None if v == [] and name in KEY_SPECS and KEY_SPECS[name].kind == 'double_array' else v
    return out


def vehicle_model_from_parameters(node: Node) -> VehicleModel:
    """The node's vehicle and elements, validated as a vehicle file is (ValueError, one line)."""
    return read_vehicle_block(vehicle_values(node), 'parameters')


def vehicle_from_parameters(node: Node) -> Vehicle:
    return vehicle_model_from_parameters(node).vehicle


def check_vehicle_update(node: Node, params: list[Parameter]) -> SetParametersResult:
    """Parameter callback body: accept a change of ``vehicle.*`` only if the resulting vehicle
    is valid (the node keeps its old values otherwise, and the reason goes back to the caller)."""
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

