"""One row type for every parameter table: the vehicle's, the nonlinear elements', the nodes' and the optimiser's.

A :class:`ParameterSpec` says once what a parameter is (default, meaning, unit, symbol) and what
a value must satisfy (kind, bounds, choices, a rule of its own); the tables of rows drive the
validation, the nodes' ROS descriptors (:mod:`ridecomfort_ros.parameters` builds them), the
vehicle file's comments and the CLI. Pure Python, so the numerical core and the CLI validate
without ROS.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Callable

#: The kinds of value a row may hold. The ROS 2 parameter types (``bool`` ... ``string_array``)
#: are what a node declares and rclpy type-checks; ``number``, ``choice``, ``pair`` and ``bounds``
#: are the optimiser's settings, read from text and YAML (the CLI, study files) and normalized.
KINDS = {
    'bool': 'a ROS 2 bool',
    'integer': 'a whole number (a ROS 2 integer; a whole float such as 12.0 normalizes to 12)',
    'double': 'a ROS 2 double: a finite number',
    'number': 'a finite number, an int or a float (normalizes to a float)',
    'string': 'a ROS 2 string (``choices``: one of them exactly)',
    'choice': 'one of ``choices``, any case, surrounding blanks ignored (normalizes to the choice)',
    'pair': '[low, high] with low < high, both finite and within minimum..maximum',
    'bounds': 'a pair, or none: None, [] or [0, 0]',
    'bool_array': 'a ROS 2 bool array',
    'integer_array': 'a ROS 2 integer array (the bounds apply to every item)',
    'double_array': 'a ROS 2 double array: finite items (the bounds apply to every item)',
    'string_array': 'a ROS 2 string array',
}
#: The kind of a default's Python type (arrays: of their first item).
_KIND_OF_TYPE = ((bool, 'bool'), (int, 'integer'), (float, 'double'), (str, 'string'))


def _kind_of(default: Any) -> str:
    """Return the kind a default's type implies ('' when it implies none, e.g. an empty list)."""
    if isinstance(default, (list, tuple)):
        return _kind_of(default[0]) + '_array' if default else ''
    return next((kind for cls, kind in _KIND_OF_TYPE if isinstance(default, cls)), '')


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def pair_problem(pair: Any, lower: float = 0.0, upper: float = math.inf) -> str | None:
    """Why ``pair`` is not an interval [low, high] within ``lower``..``upper``, or None."""
    try:
        lo, hi = (float(x) for x in pair)
    except (TypeError, ValueError):
        return f'expected [low, high], got {pair!r}'
    if not (math.isfinite(lo) and math.isfinite(hi)):
        return f'bounds must be finite numbers, got {list(pair)!r}'
    if not lo < hi:
        return f'empty or inverted bounds [{lo:g}, {hi:g}] (need low < high)'
    if lo < lower:
        return f'lower bound {lo:g} is below {lower:g}'
    if hi > upper:
        return f'upper bound {hi:g} is above {upper:g}'
    return None


def bounds_pair(name: str, pair: Any, lower: float = 0.0, upper: float = math.inf) -> tuple[float, float]:
    """Return ``pair`` as ``(low, high)`` floats; ValueError naming ``name`` if :func:`pair_problem` refuses it."""
    why = pair_problem(pair, lower, upper)
    if why:
        raise ValueError(f'{name}: {why}')
    lo, hi = (float(x) for x in pair)
    return lo, hi


@dataclasses.dataclass(frozen=True)
class ParameterSpec:
    """One parameter: default, meaning, unit and what a value must satisfy.

    ``kind`` is one of :data:`KINDS`; left empty it is the default's type (``1.0``: 'double',
    ``3``: 'integer', ``[1.0]``: 'double_array'); an empty array default needs it given (a ROS node
    declares such a row without a value). ``minimum``/``maximum`` bound numbers (every item of an
    array, both ends of a pair), inclusive unless ``strict_minimum``. ``choices`` restricts the
    value, ``check(value)`` says why a value is refused (or None) for a rule a range cannot say,
    ``read_only`` is the node's descriptor's, ``symbol`` the formula letter (vehicle file, CLI).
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
    kind: str = ''
    symbol: str = ''

    def __post_init__(self):
        kind = self.kind or _kind_of(self.default)
        if kind not in KINDS:
            raise ValueError(f'{self.name}: kind must be one of {", ".join(KINDS)} (none implied by the '
                             f'default {self.default!r}), got {self.kind!r}')
        object.__setattr__(self, 'kind', kind)

    def why_invalid(self, value: Any) -> str | None:
        """Why ``value`` is not admissible, naming the parameter (``'gain must be > 0 N/m, got 0.0'``), or None."""
        problem = self._problem(value)
        return None if problem is None else self.name + problem[0] + problem[1]

    def reason(self, value: Any) -> str | None:
        """Why ``value`` is not admissible, without the name (``'must be > 0 N/m, got 0.0'``), or None."""
        problem = self._problem(value)
        return None if problem is None else problem[1]

    def normalize(self, value: Any) -> Any:
        """Return ``value`` checked and in its canonical form; ValueError (:meth:`why_invalid`) if refused.

        'number' and 'double' give a float, 'integer' an int, 'choice' the choice as the row
        spells it, 'pair' and 'bounds' a ``(low, high)`` tuple of floats ('bounds': None for none),
        the other kinds the value itself.
        """
        why = self.why_invalid(value)
        if why:
            raise ValueError(why)
        if self.kind == 'choice':
            return self._choice(value)
        if self.kind in ('pair', 'bounds'):
            if self.kind == 'bounds' and self._no_bounds(value):
                return None
            lo, hi = (float(x) for x in value)
            return lo, hi
        if self.kind == 'integer':
            return int(value)
        if self.kind in ('number', 'double'):
            return float(value)
        return value

    # -- the rules ----------------------------------------------------------------------------

    def _problem(self, value: Any) -> tuple[str, str] | None:
        """Return ``(joint, reason)`` of a refused value (joint: ' ' before 'must be', ': ' otherwise), or None."""
        if self.kind == 'choice':
            problem = None if self._choice(value) is not None else (' ', self._choices_text(value))
        elif self.kind in ('pair', 'bounds'):
            problem = self._pair_problem(value)
        elif self.kind in ('integer', 'double', 'number'):
            problem = self._number_problem(value)
        else:
            problem = self._other_problem(value)
        if problem is None and self.check is not None:
            why = self.check(value)
            if why:
                return ': ', why
        return problem

    def _number_problem(self, value: Any) -> tuple[str, str] | None:
        if not _is_number(value):
            return ' ', f'must be a number, got {value!r}'
        if self.kind == 'integer':
            if not (isinstance(value, int) or (math.isfinite(value) and float(value).is_integer())):
                return ' ', f'must be a whole number, got {value!r}'
            value = int(value)
        elif not math.isfinite(value):
            return ' ', f'must be {"finite" if self.kind == "double" else "a finite number"}, got {value!r}'
        if self.choices and value not in self.choices:
            return ' ', self._choices_text(value)
        return self._bound_problem(value, value)

    def _other_problem(self, value: Any) -> tuple[str, str] | None:
        """Bools, strings and arrays: their type is rclpy's to check; finite items, choices, bounds per item."""
        items = value if isinstance(value, (list, tuple)) else [value]
        if self.kind == 'double_array' and any(isinstance(v, float) and not math.isfinite(v) for v in items):
            return ' ', f'must be finite, got {value!r}'
        if self.choices and value not in self.choices:
            return ' ', self._choices_text(value)
        for v in items:
            if _is_number(v):
                problem = self._bound_problem(v, value)
                if problem:
                    return problem
        return None

    def _bound_problem(self, v: float, shown: Any) -> tuple[str, str] | None:
        unit = f' {self.unit}' if self.unit else ''
        if self.minimum is not None:
            if self.strict_minimum and not v > self.minimum:
                return ' ', f'must be > {self.minimum:g}{unit}, got {shown!r}'
            if not v >= self.minimum:
                return ' ', f'must be >= {self.minimum:g}{unit}, got {shown!r}'
        if self.maximum is not None and not v <= self.maximum:
            return ' ', f'must be <= {self.maximum:g}{unit}, got {shown!r}'
        return None

    def _pair_problem(self, value: Any) -> tuple[str, str] | None:
        if self.kind == 'bounds' and self._no_bounds(value):
            return None
        items = list(value) if isinstance(value, (list, tuple)) else value
        if not isinstance(items, list) or len(items) != 2:
            return ' ', f'must be [low, high], got {value!r}'
        lower = -math.inf if self.minimum is None else self.minimum
        upper = math.inf if self.maximum is None else self.maximum
        why = pair_problem(items, lower, upper)
        return None if why is None else (': ', why)

    @staticmethod
    def _no_bounds(value: Any) -> bool:
        """Whether a 'bounds' value means none: None, [] or [0, 0]."""
        items = list(value) if isinstance(value, (list, tuple)) else value
        return value is None or items == [] or (isinstance(items, list) and len(items) == 2
                                                and all(v == 0 for v in items))

    def _choice(self, value: Any) -> Any:
        """Return the choice ``value`` names ('choice': any case, blanks stripped), or None."""
        canon = {str(c).upper(): c for c in self.choices}
        return canon.get(str(value).strip().upper())

    def _choices_text(self, value: Any) -> str:
        return f'must be one of {", ".join(map(str, self.choices))}, got {value!r}'
