"""Vehicle parameters of the 5-DOF half-car with seat: the table, validation and the file format.

The table :data:`PARAMETERS` is the single source of the parameters: names, units, symbols,
admissible ranges and the defaults (the representative vehicle of ``config/emorv.yaml``, which
a test keeps equal to the table). It drives the validation, the vehicle node's ROS parameter
descriptors, the file writer's comments and the CLI.

The vehicle file is a ROS 2 parameter file (``/**: ros__parameters: vehicle: {...}``) so that
the same file feeds the nodes (``--params-file``) and the CLI; the CLI reads it exactly as rcl
does for the node it names (:mod:`halfcar_model.parameter_file`), and a node validates its
parameters with the same :func:`vehicle_from_mapping`. Every value is SI; axle values are both
wheels of the axle together.
"""

from __future__ import annotations

import dataclasses
import os
from typing import Any, Iterable, Mapping, TypedDict

import numpy as np

from ride_common.constants import GRAVITY
from ride_common.parameter_spec import ParameterSpec

from .elements import KEY_SPECS, NONLINEAR_KEYS, NonlinearElements, elements_from_mapping
from .errors import VehicleFileError
from .modal import modes


#: Smallest admissible masses (kg), inertia (kg m^2), lengths (m) and stiffnesses (N/m): far
#: below any vehicle, even a small robot, but refusing the 1e-9 kg slip that would put a mode
#: at a megahertz. Dampings may be 0 one by one; a vehicle without damping is refused as a
#: whole (:func:`check_damped`). A value beyond a row's maximum is refused as absurd (a unit
#: slip, e.g. g for kg): the maxima are orders of magnitude beyond any road vehicle, not design
#: limits (:data:`_ABSURD` where nothing tighter is evident).
class _Lower(TypedDict):
    minimum: float


class _Range(TypedDict):
    minimum: float
    maximum: float


_ABSURD = 1e9
_MASS: _Lower = dict(minimum=0.01)
_INERTIA: _Lower = dict(minimum=1e-4)
_LENGTH: _Lower = dict(minimum=0.01)
_STIFF: _Range = dict(minimum=1.0, maximum=_ABSURD)
_NONNEG: _Range = dict(minimum=0.0, maximum=_ABSURD)

#: The parameter table, in file order (defaults: the representative vehicle, config/emorv.yaml).
#: The single source for validation, the ROS parameter descriptors of the vehicle node, the file
#: writer's comments and the CLI.
PARAMETERS: tuple[ParameterSpec, ...] = (
    ParameterSpec('body_mass', 420.0, 'sprung body mass (without seat and driver)', 'kg',
                  symbol='m_b', maximum=1e5, **_MASS),
    ParameterSpec('pitch_inertia', 260.0, 'body pitch moment of inertia about the CG', 'kg m^2',
                  symbol='I', maximum=1e6, **_INERTIA),
    ParameterSpec('cg_to_front_axle', 0.80, 'body CG to front axle, horizontal', 'm',
                  symbol='a', maximum=50.0, **_LENGTH),
    ParameterSpec('cg_to_rear_axle', 0.70, 'body CG to rear axle, horizontal', 'm',
                  symbol='b', maximum=50.0, **_LENGTH),
    ParameterSpec('seat_position', 0.10, 'seat ahead of the body CG (negative = behind)', 'm',
                  symbol='l_s', minimum=-50.0, strict_minimum=True, maximum=50.0),
    ParameterSpec('seat_mass', 80.0, 'seat cushion mass plus driver', 'kg', symbol='m_s', maximum=1e4, **_MASS),
    ParameterSpec('seat_stiffness', 30000.0, 'seat cushion stiffness', 'N/m', symbol='k_s', **_STIFF),
    ParameterSpec('seat_damping', 900.0, 'seat cushion damping', 'N s/m', symbol='c_s', **_NONNEG),
    ParameterSpec('front_unsprung_mass', 60.0, 'front axle unsprung mass', 'kg', symbol='m_1', maximum=1e4, **_MASS),
    ParameterSpec('rear_unsprung_mass', 60.0, 'rear axle unsprung mass', 'kg', symbol='m_2', maximum=1e4, **_MASS),
    ParameterSpec('front_tire_stiffness', 180000.0, 'front axle tyre vertical stiffness', 'N/m',
                  symbol='k_t1', **_STIFF),
    ParameterSpec('rear_tire_stiffness', 180000.0, 'rear axle tyre vertical stiffness', 'N/m', symbol='k_t2', **_STIFF),
    ParameterSpec('front_suspension_stiffness', 38000.0, 'front axle suspension stiffness', 'N/m',
                  symbol='k_1', **_STIFF),
    ParameterSpec('rear_suspension_stiffness', 42000.0, 'rear axle suspension stiffness', 'N/m',
                  symbol='k_2', **_STIFF),
    ParameterSpec('front_suspension_damping', 1800.0, 'front axle suspension damping', 'N s/m',
                  symbol='c_1', **_NONNEG),
    ParameterSpec('rear_suspension_damping', 2000.0, 'rear axle suspension damping', 'N s/m', symbol='c_2', **_NONNEG),
    ParameterSpec('front_tire_damping', 0.0, 'front axle tyre damping (optional)', 'N s/m', symbol='c_t1', **_NONNEG),
    ParameterSpec('rear_tire_damping', 0.0, 'rear axle tyre damping (optional)', 'N s/m', symbol='c_t2', **_NONNEG),
)
PARAMETER_NAMES = tuple(p.name for p in PARAMETERS)
SPECS = {p.name: p for p in PARAMETERS}

#: The suspension design variables (what the optimiser changes and the nodes may retune).
SUSPENSION_NAMES = ('front_suspension_stiffness', 'rear_suspension_stiffness',
                    'front_suspension_damping', 'rear_suspension_damping')


@dataclasses.dataclass(frozen=True)
class Vehicle:
    """Parameters of the half-car with seat (SI units, axle values).

    Every field may also be a numpy array: the frequency-domain functions broadcast over
    them, which is how the optimiser evaluates many candidate designs at once.
    """

    body_mass: Any
    pitch_inertia: Any
    cg_to_front_axle: Any
    cg_to_rear_axle: Any
    seat_position: Any
    seat_mass: Any
    seat_stiffness: Any
    seat_damping: Any
    front_unsprung_mass: Any
    rear_unsprung_mass: Any
    front_tire_stiffness: Any
    rear_tire_stiffness: Any
    front_suspension_stiffness: Any
    rear_suspension_stiffness: Any
    front_suspension_damping: Any
    rear_suspension_damping: Any
    front_tire_damping: Any = 0.0
    rear_tire_damping: Any = 0.0

    # -- derived quantities -------------------------------------------------------------
    @property
    def wheelbase(self):
        """L = a + b, m."""
        return self.cg_to_front_axle + self.cg_to_rear_axle

    @property
    def front_sprung_mass(self):
        """Static sprung mass on the front axle, m_f = m_b b/L + m_s (b + l_s)/L, kg."""
        L = self.wheelbase
        return (self.body_mass * self.cg_to_rear_axle / L
                + self.seat_mass * (self.cg_to_rear_axle + self.seat_position) / L)

    @property
    def rear_sprung_mass(self):
        """Static sprung mass on the rear axle, m_r = m_b a/L + m_s (a - l_s)/L, kg."""
        L = self.wheelbase
        return (self.body_mass * self.cg_to_front_axle / L
                + self.seat_mass * (self.cg_to_front_axle - self.seat_position) / L)

    @property
    def front_static_load(self):
        """Static front tyre load G_1 = g [m_1 + m_f], N."""
        return GRAVITY * (self.front_unsprung_mass + self.front_sprung_mass)

    @property
    def rear_static_load(self):
        """Static rear tyre load G_2 = g [m_2 + m_r], N."""
        return GRAVITY * (self.rear_unsprung_mass + self.rear_sprung_mass)

    def axle(self, which: str) -> dict:
        """Return an axle's natural frequency, damping ratio and static sprung mass.

        Axle natural frequency f = sqrt(k/m)/(2 pi) (Hz), damping ratio c/(2 sqrt(k m)),
        and the static sprung mass m (kg) of the ``'front'`` or ``'rear'`` axle.
        """
        m = self.front_sprung_mass if which == 'front' else self.rear_sprung_mass
        k = getattr(self, f'{which}_suspension_stiffness')
        c = getattr(self, f'{which}_suspension_damping')
        return {
            'natural_frequency_hz': np.sqrt(k / m) / (2 * np.pi),
            'damping_ratio': c / (2 * np.sqrt(k * m)),
            'sprung_mass_kg': m,
        }

    def as_dict(self) -> dict[str, float]:
        """Return the parameters as plain floats, in table order."""
        return {name: _plain(getattr(self, name)) for name in PARAMETER_NAMES}

    def replace(self, **changes) -> 'Vehicle':
        """Return a copy with some parameters changed (names from the table, values checked)."""
        unknown = set(changes) - set(PARAMETER_NAMES)
        if unknown:
            raise VehicleFileError(f'unknown vehicle parameter(s): {", ".join(sorted(unknown))}')
        return dataclasses.replace(self, **changes)


def _plain(value):
    return float(value) if np.ndim(value) == 0 else np.asarray(value, dtype=float).tolist()


# -- validation and files ---------------------------------------------------------------------

#: The node whose parameters a vehicle file is read for (the vehicle node's name).
DEFAULT_NODE = 'halfcar_model'
#: The prefix of the vehicle's parameters on a node and in a parameter file.
PREFIX = 'vehicle.'
#: Smallest modal damping ratio of an admissible vehicle: below it a mode rings for ever and
#: every response RMS is a property of the frequency grid, not of the vehicle.
MIN_MODAL_DAMPING = 1e-3


def default_vehicle() -> Vehicle:
    """Return the representative vehicle of the table (the values of ``config/emorv.yaml``)."""
    return Vehicle(**{p.name: p.default for p in PARAMETERS})


def check_value(name: str, value) -> str | None:
    """Why ``value`` is not admissible for parameter ``name``, or None if it is."""
    return SPECS[name].reason(value)


def check_geometry(values: Mapping[str, float]) -> str | None:
    """Why the seat position is outside the wheelbase, or None."""
    L = values['cg_to_front_axle'] + values['cg_to_rear_axle']
    if not abs(values['seat_position']) < L:
        return (f'seat_position: |{values["seat_position"]!r}| must be < the wheelbase '
                f'a + b = {L:g}')
    return None


def check_damped(vehicle: Vehicle) -> str | None:
    """Why the vehicle is (nearly) undamped, or None.

    Every mode needs a damping ratio of at least :data:`MIN_MODAL_DAMPING`.
    """
    worst = min(modes(vehicle), key=lambda m: m['damping_ratio'])
    if not worst['damping_ratio'] >= MIN_MODAL_DAMPING:
        return (f'the vehicle is undamped: its {worst["dominant_dof"]} mode at '
                f'{worst["frequency_hz"]:.3g} Hz has damping ratio {worst["damping_ratio"]:.2g} '
                f'(at least {MIN_MODAL_DAMPING:g} needed; give the suspension or seat some damping)')
    return None


@dataclasses.dataclass(frozen=True)
class VehicleModel:
    """What a vehicle file describes.

    The linear model's parameters and, when the file says ``model: nonlinear``, the nonlinear elements
    (:mod:`halfcar_model.elements`; None: the linear model, bit for bit).
    """

    vehicle: Vehicle
    elements: Any = None

    @property
    def model(self) -> str:
        """The model the vehicle runs: ``'linear'`` or ``'nonlinear'``."""
        return 'linear' if self.elements is None else 'nonlinear'


def read_vehicle_block(values: Mapping[str, Any], source: str = 'vehicle',
                       where: Mapping[str, str] | None = None) -> VehicleModel:
    """Validate a flat mapping of vehicle parameters.

    Validate a flat mapping of vehicle parameter names to values (a file's ``vehicle`` block
    or a node's ``vehicle.*`` parameters): the :class:`VehicleModel`.

    Missing parameters take the table's defaults, as a node's undeclared overrides do. Unknown
    keys are an error (a typo must not silently fall back to a default); integers are refused
    because a ROS 2 double parameter refuses them too (write ``420.0``). ``where`` names the
    place (``file:line``) of each value for the messages; ``source`` is used otherwise.
    """
    if not isinstance(values, Mapping):
        raise VehicleFileError(f'{source}: the vehicle block must be a mapping of parameters')
    where = where or {}
    for key in values:
        if key not in SPECS and key not in NONLINEAR_KEYS:
            raise VehicleFileError(f'{where.get(key, source)}: unknown key {PREFIX}{key} '
                                   f'(known: {", ".join(PARAMETER_NAMES)} and the nonlinear elements)')
    checked = {}
    for spec in PARAMETERS:
        if spec.name not in values:
            checked[spec.name] = spec.default
            continue
        value, at = values[spec.name], where.get(spec.name, source)
        if isinstance(value, int) and not isinstance(value, bool):
            raise VehicleFileError(
                f'{at}: {PREFIX}{spec.name}: {value!r} is an integer; write {value}.0 '
                '(ROS 2 double parameters refuse integers)')
        why = check_value(spec.name, value)
        if why:
            raise VehicleFileError(f'{at}: {PREFIX}{spec.name}: {_short(why)}')
        checked[spec.name] = float(value)
    why = check_geometry(checked)
    if why:
        raise VehicleFileError(f'{where.get("seat_position", source)}: {PREFIX}{why}')
    vehicle = Vehicle(**checked)
    why = check_damped(vehicle)
    if why:
        raise VehicleFileError(f'{source}: {why}')
    elements = elements_from_mapping({k: v for k, v in values.items() if k in NONLINEAR_KEYS}, source)
    return VehicleModel(vehicle, elements)


def vehicle_from_mapping(values: Mapping[str, Any], source: str = 'vehicle',
                         where: Mapping[str, str] | None = None) -> Vehicle:
    """Return the linear vehicle of a validated vehicle block (see :func:`read_vehicle_block`)."""
    return read_vehicle_block(values, source, where).vehicle


def _short(text: str, limit: int = 200) -> str:
    """Return a message cut to ``limit`` characters: a value echoed back must not flood the terminal."""
    return text if len(text) <= limit else text[:limit - 3] + '...'


def load_vehicle_model(paths: str | os.PathLike | Iterable | None = None,
                       node: str = DEFAULT_NODE, model: str | None = None) -> VehicleModel:
    """Return the vehicle model a node gets from parameter files.

    The vehicle that node ``node`` gets from the parameter file(s) ``paths`` (rcl's rules:
    ``/**`` and node-specific entries, later files win; see :mod:`halfcar_model.parameter_file`),
    validated, with its nonlinear elements; no file: the table's representative vehicle.

    ``model`` ('linear' or 'nonlinear') overrides the files' ``vehicle.model`` key: 'nonlinear'
    gives the files' elements even where they say ``model: linear`` (all absent if they have
    none), 'linear' none.
    """
    if model is not None and model not in ('linear', 'nonlinear'):
        raise ValueError(f'model must be "linear" or "nonlinear", got {model!r}')
    if paths is None:
        if model == 'nonlinear':
            return VehicleModel(default_vehicle(), NonlinearElements())
        return VehicleModel(default_vehicle())
    from .parameter_file import ParameterFiles  # yaml and its reader: only for a file

    files = [paths] if isinstance(paths, (str, os.PathLike)) else list(paths)
    params = ParameterFiles(files).for_node(node)
    block = {name[len(PREFIX):]: v for name, v in params.items() if name.startswith(PREFIX)}
    source = ', '.join(map(str, files))
    if not block:
        raise VehicleFileError(f'{source}: no {PREFIX}* parameters for node '
                               f'{node if node.startswith("/") else "/" + node} '
                               '(expected "/**: ros__parameters: vehicle: ...")')
    values = {k: v.value for k, v in block.items()}
    if model is not None and values.get('model', 'linear') in ('linear', 'nonlinear'):
        values['model'] = model         # (a bad value in the file is still reported)
    return read_vehicle_block(values, source, {k: v.where for k, v in block.items()})


def load_vehicle(paths: str | os.PathLike | Iterable | None = None, node: str = DEFAULT_NODE) -> Vehicle:
    """Return the (linear) vehicle of :func:`load_vehicle_model`."""
    return load_vehicle_model(paths, node).vehicle


def vehicle_yaml(vehicle: Vehicle, header: str = '', elements=None) -> str:
    """Write the vehicle as a parameter file.

    The vehicle (and its nonlinear elements, if any) as a parameter file in the layout of
    ``config/emorv.yaml``.
    """
    lines = [f'# {line}' if line else '#' for line in header.splitlines()]
    lines += ['/**:', '  ros__parameters:', '    vehicle:']
    for spec in PARAMETERS:
        value = repr(float(getattr(vehicle, spec.name)))
        lines.append(f'      {spec.name}: {value:<12} # {spec.unit}, {spec.symbol}: {spec.description}')
    if elements is not None:
        for key, value in elements.as_mapping().items():
            text = ('[' + ', '.join(repr(float(v)) for v in value) + ']' if isinstance(value, list)
                    else str(value).lower() if isinstance(value, bool) else repr(value) if isinstance(value, float)
                    else str(value))
            key_spec = KEY_SPECS.get(key)
            note = f'  # {key_spec.unit}, {key_spec.description}' if key_spec else ''
            lines.append(f'      {key}: {text}{note}')
    return '\n'.join(lines) + '\n'
