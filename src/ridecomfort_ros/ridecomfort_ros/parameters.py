"""Node parameters from one table: declaration with descriptors, and the same checks at start-up and on every change.

The rows are :class:`ride_common.parameter_spec.ParameterSpec` (which says what a value must satisfy,
without ROS); this module adds what needs rclpy: the declared value and descriptor of a row.

rclpy enforces a descriptor's range and type, but not everything a parameter must satisfy: a
NaN passes any range (every comparison with it is false), a choice among strings has no
descriptor, and the checks run only on *changes*, not on the values a node starts with. Each
node therefore describes its parameters once, as :class:`ParameterSpec` rows, and
:func:`declare_parameters` declares them, :func:`check_startup` refuses bad start-up values
with one line, and :func:`check_changes` is the body of its set-parameters callback.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Iterable, Mapping

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy.exceptions import ParameterUninitializedException
from rclpy.parameter import Parameter

from ride_common.parameter_spec import ParameterSpec

#: Largest finite bound a ROS range descriptor can carry here (ranges must be finite).
_FLOAT_LIMIT = 1e300
_INT_LIMIT = 2 ** 62


def ros_default(spec: ParameterSpec) -> Any:
    """Return the value a node declares for ``spec``.

    An array without a default is its ``Parameter.Type`` (declared unset: a typed empty array
    cannot be given as a value); other arrays are lists.
    """
    if spec.kind.endswith('_array'):
        return list(spec.default) if spec.default else Parameter.Type[spec.kind.upper()]
    return spec.default


def descriptor(spec: ParameterSpec) -> ParameterDescriptor:
    """Return the ParameterDescriptor: the symbol, description, unit and choices, the range, read-only."""
    text = (f'{spec.symbol}: ' if spec.symbol else '') + spec.description + (f' [{spec.unit}]' if spec.unit else '')
    if spec.choices:
        text += ' (one of: ' + ', '.join(map(str, spec.choices)) + ')'
    d = ParameterDescriptor(description=text, read_only=spec.read_only)
    lo = -math.inf if spec.minimum is None else spec.minimum
    hi = math.inf if spec.maximum is None else spec.maximum
    if lo == -math.inf and hi == math.inf:
        return d
    if spec.kind in ('double', 'number'):
        d.floating_point_range = [FloatingPointRange(
            from_value=max(float(lo), -_FLOAT_LIMIT), to_value=min(float(hi), _FLOAT_LIMIT), step=0.0)]
    elif spec.kind == 'integer':
        d.integer_range = [IntegerRange(from_value=int(max(lo, -_INT_LIMIT)),
                                        to_value=int(min(hi, _INT_LIMIT)), step=1)]
    return d


def _given_type_error(node, spec: ParameterSpec) -> str | None:
    """Return a clear one-line reason when a start-up override has the wrong type.

    rclpy's own exception names Python types and the declared type in its internal spelling.
    """
    given = getattr(node, '_parameter_overrides', {}).get(spec.name)
    default = ros_default(spec)
    if given is None or isinstance(default, Parameter.Type):
        return None
    value = given.value
    if isinstance(default, float) and isinstance(value, int) and not isinstance(value, bool):
        return f'{spec.name}: {value!r} is an integer; write {value}.0 (a double parameter)'
    expected = Parameter.Type.from_parameter_value(default)
    if given.type_ != expected:
        kind = expected.name.lower()
        return f'{spec.name}: expected {"an" if kind[0] in "aeiou" else "a"} {kind} value, got {value!r}'
    return None


def declare_parameters(node, table: Iterable[ParameterSpec], prefix: str = '') -> None:
    """Declare every row of ``table`` on ``node`` (names prefixed by ``prefix``).

    Start-up overrides of the wrong type are refused with one line (ValueError).
    """
    for spec in table:
        spec = dataclasses.replace(spec, name=prefix + spec.name) if prefix else spec
        why = _given_type_error(node, spec)
        if why:
            raise ValueError(why)
        node.declare_parameter(spec.name, ros_default(spec), descriptor(spec))


def value(node, name: str):
    """Return a parameter's value; an unset parameter without a default (a list) is []."""
    try:
        v = node.get_parameter(name).value
    except ParameterUninitializedException:
        return []
    return list(v) if isinstance(v, (list, tuple)) or type(v).__name__ == 'array' else v


def values(node, table: Iterable[ParameterSpec], prefix: str = '') -> dict[str, Any]:
    """{name: value} of the table's parameters (names without ``prefix``)."""
    return {spec.name: value(node, prefix + spec.name) for spec in table}


def string_list(node, name: str) -> list[str]:
    """Return a STRING_ARRAY parameter as a list without empty entries ([] when unset).

    Declared with ``Parameter.Type.STRING_ARRAY`` (no default) so that ``-p name:=[a,b]``
    type-checks; an empty list given on the command line leaves such a parameter unset.
    """
    return [s for s in value(node, name) if s]


def first_problem(table: Iterable[ParameterSpec], current: Mapping[str, Any]) -> str | None:
    """Why the values ``current`` (name -> value) break a row of ``table``, or None."""
    for spec in table:
        if spec.name in current:
            why = spec.why_invalid(current[spec.name])
            if why:
                return why
    return None


def check_startup(node, table: Iterable[ParameterSpec], prefix: str = '') -> None:
    """Raise ValueError (one line) if a value the node starts with breaks its table."""
    table = list(table)
    why = first_problem(table, values(node, table, prefix))
    if why:
        raise ValueError(prefix + why if prefix else why)


def check_changes(table: Iterable[ParameterSpec], params: list[Parameter],
                  prefix: str = '') -> SetParametersResult:
    """Set-parameters callback body: refuse a change that breaks a row of ``table``."""
    rows = {prefix + spec.name: spec for spec in table}
    for p in params:
        spec = rows.get(p.name)
        if spec is not None:
            v = list(p.value) if isinstance(p.value, (list, tuple)) else p.value
            why = spec.why_invalid(v)
            if why:
                return SetParametersResult(successful=False, reason=prefix + why if prefix else why)
    return SetParametersResult(successful=True)
