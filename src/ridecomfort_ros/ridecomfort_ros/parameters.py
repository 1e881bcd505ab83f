"""Node parameters from one table.

Declaration with descriptors, and the same checks at start-up and on every later change.

rclpy enforces a descriptor's range and type, but not everything a parameter must satisfy: a
NaN passes any range (every comparison with it is false), a choice among strings has no
descriptor, and the checks run only on *changes*, not on the values a node starts with. Each
node therefore describes its parameters once, as :class:`NodeParameter` rows, and
:func:`declare_parameters` declares them, :func:`check_startup` refuses bad start-up values
with one line, and :func:`check_changes` is the body of its set-parameters callback.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Callable, Iterable, Mapping

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy.exceptions import ParameterUninitializedException
from rclpy.parameter import Parameter

#: Largest finite bound a ROS range descriptor can carry here (ranges must be finite).
_FLOAT_LIMIT = 1e300
_INT_LIMIT = 2 ** 62


@dataclasses.dataclass(frozen=True)
class NodeParameter:
    """One node parameter: default (its type is the parameter's), meaning, unit and what a value must satisfy.

    ``minimum``/``maximum`` are inclusive unless ``strict_minimum``; floats must also be finite. ``choices``
    restricts strings. ``check(value)`` returns why a value is refused (or None) for rules a range cannot say.
    ``default`` may be a ``Parameter.Type`` for a parameter without a default (e.g. an optional string list).
    """

    name: str
    default: Any
    description: str
    unit: str = ''
    minimum: float | None = None
    maximum: float | None = None
    strict_minimum: bool = False
    choices: tuple = ()
    read_only: bool = False
    check: Callable[[Any], str | None] | None = None

    def descriptor(self) -> ParameterDescriptor:
        """Return the ParameterDescriptor: the description with unit and choices, the range, read-only."""
        text = self.description + (f' [{self.unit}]' if self.unit else '')
        if self.choices:
            text += ' (one of: ' + ', '.join(map(str, self.choices)) + ')'
        d = ParameterDescriptor(description=text, read_only=self.read_only)
        lo = -math.inf if self.minimum is None else self.minimum
        hi = math.inf if self.maximum is None else self.maximum
        if isinstance(self.default, bool) or (lo == -math.inf and hi == math.inf):
            return d
        if isinstance(self.default, float):
            d.floating_point_range = [FloatingPointRange(
                from_value=max(float(lo), -_FLOAT_LIMIT), to_value=min(float(hi), _FLOAT_LIMIT), step=0.0)]
        elif isinstance(self.default, int):
            d.integer_range = [IntegerRange(from_value=int(max(lo, -_INT_LIMIT)),
                                            to_value=int(min(hi, _INT_LIMIT)), step=1)]
        return d

    def why_invalid(self, value) -> str | None:
        """Why ``value`` is not admissible for this parameter, or None."""
        values = value if isinstance(value, (list, tuple)) else [value]
        if isinstance(self.default, float) or isinstance(self.default, list) and \
                self.default and isinstance(self.default[0], float):
            if any(isinstance(v, float) and not math.isfinite(v) for v in values):
                return f'{self.name} must be finite, got {value!r}'
        if self.choices and value not in self.choices:
            return f'{self.name} must be one of {", ".join(map(str, self.choices))}, got {value!r}'
        for v in values:
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                continue
            if self.minimum is not None:
                if self.strict_minimum and not v > self.minimum:
                    return f'{self.name} must be > {self.minimum:g}{self._unit()}, got {value!r}'
                if not v >= self.minimum:
                    return f'{self.name} must be >= {self.minimum:g}{self._unit()}, got {value!r}'
            if self.maximum is not None and not v <= self.maximum:
                return f'{self.name} must be <= {self.maximum:g}{self._unit()}, got {value!r}'
        if self.check is not None:
            why = self.check(value)
            if why:
                return f'{self.name}: {why}'
        return None

    def _unit(self) -> str:
        return f' {self.unit}' if self.unit else ''


def _given_type_error(node, spec: NodeParameter) -> str | None:
    """Return a clear one-line reason when a start-up override has the wrong type.

    rclpy's own exception names Python types and the declared type in its internal spelling.
    """
    given = getattr(node, '_parameter_overrides', {}).get(spec.name)
    if given is None or isinstance(spec.default, Parameter.Type):
        return None
    value = given.value
    if isinstance(spec.default, float) and isinstance(value, int) and not isinstance(value, bool):
        return f'{spec.name}: {value!r} is an integer; write {value}.0 (a double parameter)'
    expected = Parameter.Type.from_parameter_value(spec.default)
    if given.type_ != expected:
        kind = expected.name.lower()
        return f'{spec.name}: expected {"an" if kind[0] in "aeiou" else "a"} {kind} value, got {value!r}'
    return None


def declare_parameters(node, table: Iterable[NodeParameter], prefix: str = '') -> None:
    """Declare every row of ``table`` on ``node`` (names prefixed by ``prefix``).

    Start-up overrides of the wrong type are refused with one line (ValueError).
    """
    for spec in table:
        spec = dataclasses.replace(spec, name=prefix + spec.name) if prefix else spec
        why = _given_type_error(node, spec)
        if why:
            raise ValueError(why)
        node.declare_parameter(spec.name, spec.default, spec.descriptor())


def value(node, name: str):
    """Return a parameter's value; an unset parameter without a default (a list) is []."""
    try:
        v = node.get_parameter(name).value
    except ParameterUninitializedException:
        return []
    return list(v) if isinstance(v, (list, tuple)) or type(v).__name__ == 'array' else v


def values(node, table: Iterable[NodeParameter], prefix: str = '') -> dict[str, Any]:
    """{name: value} of the table's parameters (names without ``prefix``)."""
    return {spec.name: value(node, prefix + spec.name) for spec in table}


def string_list(node, name: str) -> list[str]:
    """Return a STRING_ARRAY parameter as a list without empty entries ([] when unset).

    Declared with ``Parameter.Type.STRING_ARRAY`` (no default) so that ``-p name:=[a,b]``
    type-checks; an empty list given on the command line leaves such a parameter unset.
    """
    return [s for s in value(node, name) if s]


def first_problem(table: Iterable[NodeParameter], current: Mapping[str, Any]) -> str | None:
    """Why the values ``current`` (name -> value) break a row of ``table``, or None."""
    for spec in table:
        if spec.name in current:
            why = spec.why_invalid(current[spec.name])
            if why:
                return why
    return None


def check_startup(node, table: Iterable[NodeParameter], prefix: str = '') -> None:
    """Raise ValueError (one line) if a value the node starts with breaks its table."""
    table = list(table)
    why = first_problem(table, values(node, table, prefix))
    if why:
        raise ValueError(prefix + why if prefix else why)


def check_changes(table: Iterable[NodeParameter], params: list[Parameter],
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
