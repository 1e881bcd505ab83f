"""The vehicle as ROS 2 parameters: ``vehicle.<name>`` with descriptors (unit, meaning, range).

Shared by every node that needs the vehicle (the vehicle node, the optimiser node), so a
``--params-file config/emorv.yaml`` fills them all the same way. Defaults are the table's
(:data:`halfcar_model.vehicle.PARAMETERS`), so a node starts without any file; the values it
starts with and every later change are validated by the same
:func:`~halfcar_model.vehicle.vehicle_from_mapping` the CLI uses for files.
"""

from __future__ import annotations

from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter
from ridecomfort_ros.parameters import NodeParameter, declare_parameters

from .vehicle import PARAMETERS, PREFIX, SPECS, Vehicle, VehicleFileError, vehicle_from_mapping

#: The table as node parameters (names without the ``vehicle.`` prefix).
VEHICLE_PARAMETERS = tuple(
    NodeParameter(spec.name, float(spec.default), f'{spec.symbol}: {spec.description}', spec.unit,
                  minimum=spec.minimum, maximum=spec.maximum, strict_minimum=spec.strict)
    for spec in PARAMETERS)


def declare_vehicle_parameters(node: Node) -> None:
    """Declare ``vehicle.*`` on ``node`` (defaults: the table's representative vehicle)."""
    declare_parameters(node, VEHICLE_PARAMETERS, PREFIX)


def vehicle_values(node: Node) -> dict[str, float]:
    return {spec.name: node.get_parameter(PREFIX + spec.name).value for spec in PARAMETERS}


def vehicle_from_parameters(node: Node) -> Vehicle:
    """The node's vehicle, validated as a vehicle file is (ValueError with one line)."""
    return vehicle_from_mapping(vehicle_values(node), 'parameters')


def check_vehicle_update(node: Node, params: list[Parameter]) -> SetParametersResult:
    """Parameter callback body: accept a change of ``vehicle.*`` only if the resulting vehicle
    is valid (the node keeps its old values otherwise, and the reason goes back to the caller)."""
    values = vehicle_values(node)
    changed = False
    for p in params:
        if not p.name.startswith(PREFIX):
            continue
        name = p.name[len(PREFIX):]
        if name not in SPECS:
            return SetParametersResult(successful=False, reason=f'unknown vehicle parameter {p.name}')
        values[name] = p.value
        changed = True
    if changed:
        try:
            vehicle_from_mapping(values, 'parameters')
        except VehicleFileError as exc:
            return SetParametersResult(successful=False, reason=str(exc).removeprefix('parameters: '))
    return SetParametersResult(successful=True)

