"""Nonlinear suspension and tyre elements of a vehicle file: the table, validation, the keys.

All optional, per axle (``front_<name>``, ``rear_<name>``), each absent by default, selected
by ``model: nonlinear``: a tyre that cannot pull, bump and rebound stops, a damper
force-velocity table or bound/rebound coefficients, a progressive spring table. The signs
are the linear model's (see :mod:`halfcar_model.nonlinear`, which simulates them): deflection
= body point - unsprung (+ = extension), suspension force + = tension, tyre compression =
road - unsprung, tyre load + = compression.

Light on purpose (no numba, no scipy): every vehicle file is read through it.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Mapping, Sequence

import numpy as np

from ride_common.constants import AXLES
from ride_common.parameter_spec import ParameterSpec

from .errors import VehicleFileError

MODELS = ('linear', 'nonlinear')


# -- the parameter table ------------------------------------------------------------------------

#: The per-axle nonlinear elements, in file order (keys ``front_<name>``, ``rear_<name>``). A
#: row's default is the value meaning "absent" (a ROS node declares every key with it), its kind
#: the ROS 2 parameter type (bool, double, double_array); doubles must be >= their minimum, the
#: tables see :func:`axle_problem`. The single source for validation, the vehicle file, and the
#: ROS parameter descriptors.
ELEMENT_PARAMETERS: tuple[ParameterSpec, ...] = (
    ParameterSpec('tire_lift_off', False,
                  'the tyre cannot pull: total load >= 0, the wheel leaves the road when the '
                  'dynamic compression exceeds the static one in rebound', '-'),
    ParameterSpec('bump_stop_travel', 0.0,
                  'compression from static equilibrium at which the bump stop touches', 'm', minimum=0.0),
    ParameterSpec('bump_stop_stiffness', 0.0,
                  'bump stop stiffness (0 = no bump stop)', 'N/m', minimum=0.0),
    ParameterSpec('bump_stop_progression', 0.0,
                  'bump stop quadratic term: force k e + p e^2 at stop compression e', 'N/m^2', minimum=0.0),
    ParameterSpec('rebound_stop_travel', 0.0,
                  'extension from static equilibrium at which the rebound stop touches', 'm', minimum=0.0),
    ParameterSpec('rebound_stop_stiffness', 0.0,
                  'rebound stop stiffness (0 = no rebound stop)', 'N/m', minimum=0.0),
    ParameterSpec('rebound_stop_progression', 0.0,
                  'rebound stop quadratic term: force k e + p e^2 at stop compression e', 'N/m^2', minimum=0.0),
    ParameterSpec('damper_velocity', (),
                  'damper table: deflection rates, + = rebound, increasing, containing 0.0', 'm/s',
                  kind='double_array'),
    ParameterSpec('damper_force', (),
                  'damper table: forces at those rates, + = rebound (tension), non-decreasing, '
                  '0.0 at 0.0', 'N', kind='double_array'),
    ParameterSpec('damper_bound', 0.0,
                  'damper coefficient in bound (compression), 0 = the linear one', 'N s/m', minimum=0.0),
    ParameterSpec('damper_rebound', 0.0,
                  'damper coefficient in rebound (extension), 0 = the linear one', 'N s/m', minimum=0.0),
    ParameterSpec('spring_deflection', (),
                  'spring table: deflections from static equilibrium, + = extension, increasing, '
                  'containing 0.0', 'm', kind='double_array'),
    ParameterSpec('spring_force', (),
                  'spring table: dynamic spring force (change from the static preload), '
                  '+ = extension (tension), increasing, 0.0 at 0.0', 'N', kind='double_array'),
)
#: The model selector key: ``linear`` (default) or ``nonlinear`` (the elements apply).
MODEL_KEY = 'model'
#: The spec of every per-axle key, ``front_bump_stop_travel`` -> its row.
KEY_SPECS = {f'{axle}_{spec.name}': spec for axle in AXLES for spec in ELEMENT_PARAMETERS}
#: Every key this module reads from a vehicle block (``vehicle_from_mapping`` must accept them).
NONLINEAR_KEYS = (MODEL_KEY,) + tuple(KEY_SPECS)


@dataclasses.dataclass(frozen=True)
class AxleElements:
    """The nonlinear elements of one axle (SI units, axle values; see the module docstring for the signs).

    The neutral value of every field means "absent".
    """

    tire_lift_off: bool = False
    bump_stop_travel: float = 0.0
    bump_stop_stiffness: float = 0.0
    bump_stop_progression: float = 0.0
    rebound_stop_travel: float = 0.0
    rebound_stop_stiffness: float = 0.0
    rebound_stop_progression: float = 0.0
    damper_velocity: tuple[float, ...] = ()
    damper_force: tuple[float, ...] = ()
    damper_bound: float = 0.0
    damper_rebound: float = 0.0
    spring_deflection: tuple[float, ...] = ()
    spring_force: tuple[float, ...] = ()

    def __post_init__(self):
        for name in ('damper_velocity', 'damper_force', 'spring_deflection', 'spring_force'):
            object.__setattr__(self, name, tuple(float(v) for v in getattr(self, name)))
        problem = axle_problem(self)
        if problem:
            raise ValueError(f'{problem[0]}: {problem[1]}')

    @property
    def has_bump_stop(self) -> bool:
        """Whether the bump stop is present (a stiffness or a progression)."""
        return self.bump_stop_stiffness > 0 or self.bump_stop_progression > 0

    @property
    def has_rebound_stop(self) -> bool:
        """Whether the rebound stop is present (a stiffness or a progression)."""
        return self.rebound_stop_stiffness > 0 or self.rebound_stop_progression > 0

    @property
    def has_damper_table(self) -> bool:
        """Whether the damper is given as a force-velocity table."""
        return bool(self.damper_velocity)

    @property
    def has_damper_coefficients(self) -> bool:
        """Whether the damper is given as bound and rebound coefficients."""
        return self.damper_bound > 0 or self.damper_rebound > 0

    @property
    def has_spring_table(self) -> bool:
        """Whether the spring is given as a force-deflection table."""
        return bool(self.spring_deflection)

    @property
    def present(self) -> tuple[str, ...]:
        """Return the names of the elements present.

        The names of the elements present (``tire_lift_off``, ``bump_stop``,
        ``rebound_stop``, ``damper_table``, ``damper_coefficients``, ``spring_table``).
        """
        return tuple(name for name, on in (
            ('tire_lift_off', self.tire_lift_off), ('bump_stop', self.has_bump_stop),
            ('rebound_stop', self.has_rebound_stop), ('damper_table', self.has_damper_table),
            ('damper_coefficients', self.has_damper_coefficients),
            ('spring_table', self.has_spring_table)) if on)

    @property
    def is_linear(self) -> bool:
        """No element present: the axle is the linear model's."""
        return not (self.tire_lift_off or self.has_bump_stop or self.has_rebound_stop
                    or self.has_damper_table or self.has_damper_coefficients
                    or self.has_spring_table)


@dataclasses.dataclass(frozen=True)
class NonlinearElements:
    """The nonlinear elements of both axles."""

    front: AxleElements = dataclasses.field(default_factory=lambda: AxleElements())
    rear: AxleElements = dataclasses.field(default_factory=lambda: AxleElements())

    @property
    def is_linear(self) -> bool:
        """Whether both axles are linear (every element absent)."""
        return self.front.is_linear and self.rear.is_linear

    def axle(self, which: str) -> AxleElements:
        """Return the ``'front'`` or ``'rear'`` axle's elements."""
        if which not in AXLES:
            raise ValueError(f'axle must be "front" or "rear", got {which!r}')
        return getattr(self, which)

    def as_mapping(self) -> dict[str, Any]:
        """Return the file / ROS parameter keys (``model: nonlinear`` and every ``<axle>_<name>``, arrays as lists).

        :func:`elements_from_mapping` of it gives these elements back.
        """
        out: dict[str, Any] = {MODEL_KEY: 'nonlinear'}
        for axle in AXLES:
            e = self.axle(axle)
            for spec in ELEMENT_PARAMETERS:
                value = getattr(e, spec.name)
                out[f'{axle}_{spec.name}'] = list(value) if spec.kind == 'double_array' else value
        return out


def _table_problem(x, f, xname, fname, strict_force):
    if len(x) != len(f):
        return xname, f'{len(x)} values but {fname} has {len(f)}; give both tables equally long'
    if not x:
        return None
    if len(x) < 2:
        return xname, f'a table needs at least 2 points, got {list(x)}'
    if any(b <= a for a, b in zip(x[:-1], x[1:])):
        return xname, f'must increase strictly, got {list(x)}'
    if 0.0 not in x:
        return xname, f'must contain the point 0.0 (static equilibrium), got {list(x)}'
    if f[x.index(0.0)] != 0.0:
        return fname, f'must be 0.0 where {xname} is 0.0 (static equilibrium), got {list(f)}'
    rising = (lambda a, b: b > a) if strict_force else (lambda a, b: b >= a)
    if not all(rising(a, b) for a, b in zip(f[:-1], f[1:])):
        how = 'increase strictly' if strict_force else 'not decrease'
        return fname, f'must {how} with {xname}, got {list(f)}'
    return None


def axle_problem(e: AxleElements) -> tuple[str, str] | None:
    """Return the first inconsistency between the keys of one axle as (key name, reason), or None."""
    for name in ('bump_stop_travel', 'bump_stop_stiffness', 'bump_stop_progression',
                 'rebound_stop_travel', 'rebound_stop_stiffness', 'rebound_stop_progression',
                 'damper_bound', 'damper_rebound'):
        value = getattr(e, name)
        if not (math.isfinite(value) and value >= 0):
            return name, f'must be a finite number >= 0, got {value!r}'
    for arr in ('damper_velocity', 'damper_force', 'spring_deflection', 'spring_force'):
        values = getattr(e, arr)
        if not all(math.isfinite(v) for v in values):
            return arr, f'must be finite numbers, got {list(values)}'
    for stop in ('bump', 'rebound'):
        present = getattr(e, f'has_{stop}_stop')
        travel = getattr(e, f'{stop}_stop_travel')
        if present and not travel > 0:
            return f'{stop}_stop_travel', f'must be > 0 m with a {stop} stop, got {travel!r}'
        if not present and travel > 0:
            return (f'{stop}_stop_stiffness', f'is 0 but {stop}_stop_travel is {travel!r}: give a '
                    'stiffness (or progression) > 0, or remove the travel')
    problem = (_table_problem(e.damper_velocity, e.damper_force, 'damper_velocity',
                              'damper_force', False)
               or _table_problem(e.spring_deflection, e.spring_force, 'spring_deflection',
                                 'spring_force', True))
    if problem:
        return problem
    if e.has_damper_table and e.has_damper_coefficients:
        return 'damper_bound', ('give either the damper table (damper_velocity, damper_force) '
                                'or the coefficients (damper_bound, damper_rebound), not both')
    return None


#: The nonlinear model of a vehicle whose file gives no element: tyres that cannot pull (the
#: one nonlinearity every vehicle has, and the only one that needs no data beyond the linear
#: model's; stops and tables need their travels and curves).
TIRE_LIFT_OFF_ONLY = NonlinearElements(AxleElements(tire_lift_off=True),
                                       AxleElements(tire_lift_off=True))


def nonlinear_model_elements(elements: NonlinearElements | None) -> NonlinearElements:
    """Return the elements the nonlinear model runs with.

    ``elements``, or :data:`TIRE_LIFT_OFF_ONLY` when none is present (None, or every element absent).
    """
    return TIRE_LIFT_OFF_ONLY if elements is None or elements.is_linear else elements


def stop_force(e: AxleElements, deflection) -> np.ndarray:
    """Return one axle's bump plus rebound stop force at given deflections.

    The bump plus rebound stop force (N, tension convention: bump < 0, rebound > 0, 0 out of
    contact) of one axle at suspension deflections ``deflection`` (m from static equilibrium,
    + = extension): ``-(k e + p e^2)`` at bump stop compression ``e = -delta - travel > 0``,
    ``+(k e + p e^2)`` at rebound stop compression ``e = delta - travel > 0``. The law the
    simulation applies (``nonlinear``), for a recorded deflection (``bag analyze``).
    """
    delta = np.asarray(deflection, dtype=float)
    force = np.zeros_like(delta)
    if e.has_bump_stop:
        pen = np.maximum(-delta - e.bump_stop_travel, 0.0)
        force -= (e.bump_stop_stiffness + e.bump_stop_progression * pen) * pen
    if e.has_rebound_stop:
        pen = np.maximum(delta - e.rebound_stop_travel, 0.0)
        force += (e.rebound_stop_stiffness + e.rebound_stop_progression * pen) * pen
    return force


def stop_law(elements: NonlinearElements | None):
    """Return the stop force of ``elements`` as ``(axle, deflection) -> N``.

    It is :func:`stop_force` (no elements: no stops, 0 N), for the stop contact of a recorded
    deflection.
    """
    elements = elements or NonlinearElements()
    return lambda axle, deflection: stop_force(elements.axle(axle), deflection)


def _looks_numeric(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _check_key(spec: ParameterSpec, key: str, value, source: str):
    """Return the value of one key checked for its ROS type; VehicleFileError otherwise."""
    where = f'{source}: vehicle.{key}'
    if spec.kind == 'bool':
        if not isinstance(value, bool):
            raise VehicleFileError(f'{where}: must be true or false, got {value!r}')
        return value
    if spec.kind == 'double':
        if isinstance(value, str) and _looks_numeric(value):
            raise VehicleFileError(f'{where}: {value!r} is text (YAML reads 1.5e6 as a string); '
                                   'write 1500000.0 or 1.5e+6')
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise VehicleFileError(f'{where}: must be a number, got {value!r}')
        if isinstance(value, int):
            raise VehicleFileError(f'{where}: {value!r} is an integer; write {value}.0 '
                                   '(ROS 2 double parameters refuse integers)')
        if not math.isfinite(value):
            raise VehicleFileError(f'{where}: must be finite, got {value!r}')
        if spec.minimum is not None and not value >= spec.minimum:
            raise VehicleFileError(f'{where}: must be >= {spec.minimum:g}, got {value!r}')
        return float(value)
    # double_array
    if isinstance(value, (str, bytes, Mapping)) or not isinstance(value, (Sequence, np.ndarray)) \
            and not hasattr(value, 'typecode'):
        raise VehicleFileError(f'{where}: must be a list of numbers, got {value!r}')
    items = list(value)
    for item in items:
        if isinstance(item, bool) or not isinstance(item, (int, float, np.floating)):
            raise VehicleFileError(f'{where}: must be a list of numbers, got {items!r}')
        if isinstance(item, (int, np.integer)):
            raise VehicleFileError(f'{where}: {item!r} in {items!r} is an integer; write {item}.0 '
                                   '(ROS 2 double arrays refuse integers)')
        if not math.isfinite(item):
            raise VehicleFileError(f'{where}: must be finite numbers, got {items!r}')
    return tuple(float(v) for v in items)


def elements_from_mapping(values: Mapping[str, Any],
                          source: str = 'vehicle') -> NonlinearElements | None:
    """Validate the nonlinear-element keys of a vehicle block.

    The elements, or None for ``model: linear`` (the default when the key is absent).

    Reads only :data:`NONLINEAR_KEYS` (the vehicle's own keys are ``vehicle_from_mapping``'s,
    which owns the unknown-key check). The element keys are validated whatever the model, so a
    bad value fails even while the model is linear. Types are ROS 2's: bool, double (no
    integers), double array (empty = absent); None (a declared, unset ROS parameter) is absent.
    Errors are one-line :class:`VehicleFileError` messages naming source, key and value.
    """
    if not isinstance(values, Mapping):
        raise VehicleFileError(f'{source}: the vehicle block must be a mapping of parameters')
    model = values.get(MODEL_KEY)
    model = 'linear' if model is None else model
    if model not in MODELS:
        raise VehicleFileError(f'{source}: vehicle.{MODEL_KEY}: must be "linear" or "nonlinear", '
                               f'got {model!r}')
    axles = {}
    for axle in AXLES:
        checked = {}
        for spec in ELEMENT_PARAMETERS:
            key = f'{axle}_{spec.name}'
            if values.get(key) is not None:         # None: a declared but unset ROS parameter
                checked[spec.name] = _check_key(spec, key, values[key], source)
        try:
            axles[axle] = AxleElements(**checked)
        except ValueError:
            problem = axle_problem(_unchecked_axle(checked))
            assert problem is not None, 'AxleElements refuses only what axle_problem names'
            name, why = problem
            key = f'{axle}_{name}'
            raise VehicleFileError(f'{source}: vehicle.{key}: {why}') from None
    return NonlinearElements(**axles) if model == 'nonlinear' else None


def _unchecked_axle(checked: Mapping[str, Any]) -> AxleElements:
    """Return an AxleElements built without its consistency check (to report the problem)."""
    e = object.__new__(AxleElements)
    for field in dataclasses.fields(AxleElements):
        object.__setattr__(e, field.name, checked.get(field.name, field.default))
    return e
