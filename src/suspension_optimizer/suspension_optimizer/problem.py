"""The suspension design problem: variables, operating point, objective weight and constraints.

Design variables: front and rear suspension stiffness k_f, k_r (N/m) and damping c_f, c_r
(N s/m); everything else comes from the vehicle file. Defaults are the paper's: ISO 8608
class C at 30 km/h, alpha = 0.652, axle natural frequency 1.5-2.0 Hz, damping ratio 0.2-0.4,
3 sigma suspension deflection <= :data:`comfort_eval.safety.ALLOWABLE_TRAVEL` and 3 sigma relative
dynamic load <= 1.

:data:`SETTINGS` is the single description of every setting (name, default, unit, meaning,
admissible range): :func:`problem_from_settings` validates against it, the optimiser node
declares its ROS parameters from it and the CLI generates its options from it.
"""

from __future__ import annotations

import dataclasses

from comfort_eval.safety import ALLOWABLE_TRAVEL
from halfcar_model.frequency import DEFAULT_BAND, DEFAULT_LINES
from halfcar_model.vehicle import Vehicle
from ride_common.constants import AXLES
from ride_common.parameter_spec import ParameterSpec, bounds_pair
from ride_common.units import from_kmh
from road_profile.iso8608 import ROAD_CLASSES, RoadSpectrum

#: Most candidates one half-car sweep may evaluate (grid points ** 4): at the sweep's throughput
#: (see benchmarks/bench_optimizer.py) this is well under a minute; the sweep reports progress
#: and an estimate of the time left on the way.
MAX_CANDIDATES = 2_000_000
#: Most candidate-frequency evaluations of one sweep (candidates x lines).
MAX_WORK = MAX_CANDIDATES * DEFAULT_LINES
#: The paper's comfort weight of the objective.
DEFAULT_ALPHA = 0.652
#: Fastest operating speed the problem admits, km/h.
MAX_SPEED_KMH = 400.0
#: The speeds of the speed sweep (the paper's Table 3 and Figure 15), km/h.
SWEEP_SPEEDS_KMH = (5.0, 10.0, 15.0, 20.0, 25.0, 30.0, 35.0, 40.0)


#: Every setting of the problem, in the order the CLI lists them.
SETTINGS: tuple[ParameterSpec, ...] = (
    ParameterSpec('speed_kmh', 30.0, 'operating speed', 'km/h', kind='number', minimum=0.0, strict_minimum=True,
                  maximum=MAX_SPEED_KMH),
    ParameterSpec('road_class', 'C', 'ISO 8608 road class A-H', kind='choice', choices=tuple(ROAD_CLASSES)),
    ParameterSpec('road_gd_n0', 0.0, 'explicit road G_d(n0) at n0 = 0.1 cycles/m; > 0 overrides road_class '
                  '(0 = use the class)', 'm^3', kind='number', minimum=0.0, maximum=1.0),
    ParameterSpec('road_w', 2.0, 'road waviness w', kind='number', minimum=0.0, strict_minimum=True, maximum=10.0),
    ParameterSpec('alpha', DEFAULT_ALPHA, 'comfort weight alpha in F = alpha aw/aw0 + (1 - alpha)/2 '
                  '(RDL_f/RDL_f0 + RDL_r/RDL_r0)', kind='number', minimum=0.0, maximum=1.0),
    ParameterSpec('grid', 12, 'grid points per design variable (grid^4 designs)', kind='integer', minimum=2,
                  maximum=int(MAX_CANDIDATES ** 0.25)),
    ParameterSpec('frequency_range_hz', (1.5, 2.0), 'axle natural frequency constraint, [low, high]', 'Hz',
                  kind='pair', minimum=1e-3, maximum=100.0),
    ParameterSpec('damping_ratio_range', (0.2, 0.4), 'axle damping ratio constraint, [low, high]', kind='pair',
                  minimum=0.0, maximum=2.0),
    ParameterSpec('allowable_travel_m', ALLOWABLE_TRAVEL, 'allowable suspension travel for 3 sigma deflection', 'm',
                  kind='number', minimum=0.0, strict_minimum=True, maximum=1.0),
    ParameterSpec('max_rdl_3sigma', 1.0, 'bound on 3 sigma relative dynamic load', kind='number', minimum=0.0,
                  strict_minimum=True, maximum=10.0),
    ParameterSpec('front_stiffness_bounds', None, 'narrow the front stiffness search, [low, high] '
                  '([] or [0, 0] = implied by the frequency range)', 'N/m', kind='bounds', minimum=0.0, maximum=1e9),
    ParameterSpec('rear_stiffness_bounds', None, 'narrow the rear stiffness search, [low, high] '
                  '([] or [0, 0] = implied by the frequency range)', 'N/m', kind='bounds', minimum=0.0, maximum=1e9),
    ParameterSpec('front_damping_bounds', None, 'narrow the front damping search, [low, high] '
                  '([] or [0, 0] = implied by the damping-ratio range)', 'N s/m', kind='bounds', minimum=0.0,
                  maximum=1e9),
    ParameterSpec('rear_damping_bounds', None, 'narrow the rear damping search, [low, high] '
                  '([] or [0, 0] = implied by the damping-ratio range)', 'N s/m', kind='bounds', minimum=0.0,
                  maximum=1e9),
    ParameterSpec('band_hz', DEFAULT_BAND, 'response band, [low, high]', 'Hz', kind='pair', minimum=1e-3,
                  maximum=1000.0),
    ParameterSpec('lines', DEFAULT_LINES, 'log-spaced frequency lines', kind='integer', minimum=8, maximum=16384),
    ParameterSpec('weighting', 'exact', 'seat a_w with the exact W_k or the paper\'s basic method', kind='choice',
                  choices=('exact', 'paper')),
)
SETTING_BY_NAME = {s.name: s for s in SETTINGS}
DEFAULTS = {s.name: s.default for s in SETTINGS}


@dataclasses.dataclass(frozen=True)
class Constraints:
    """Admissible designs (the paper's constraints; every value configurable)."""

    natural_frequency_hz: tuple[float, float] = DEFAULTS['frequency_range_hz']   # axle f = sqrt(k/m)/(2 pi)
    damping_ratio: tuple[float, float] = DEFAULTS['damping_ratio_range']        # axle zeta = c/(2 sqrt(k m))
    allowable_travel_m: float = DEFAULTS['allowable_travel_m']                  # bound on 3 sigma deflection
    max_rdl_3sigma: float = DEFAULTS['max_rdl_3sigma']                          # bound on 3 sigma RDL (contact)

    def __post_init__(self):
        for attr, setting in (('natural_frequency_hz', 'frequency_range_hz'),
                              ('damping_ratio', 'damping_ratio_range'), ('allowable_travel_m', 'allowable_travel_m'),
                              ('max_rdl_3sigma', 'max_rdl_3sigma')):
            object.__setattr__(self, attr, SETTING_BY_NAME[setting].normalize(getattr(self, attr)))

    def describe(self) -> dict:
        """Return the constraints as JSON keys."""
        return {
            'natural_frequency_hz': list(self.natural_frequency_hz),
            'damping_ratio': list(self.damping_ratio),
            'deflection_3sigma_max_m': self.allowable_travel_m,
            'rdl_3sigma_max': self.max_rdl_3sigma,
        }


@dataclasses.dataclass(frozen=True)
class Problem:
    """One optimisation: the vehicle, operating point, objective and search settings.

    ``stiffness_bounds`` / ``damping_bounds`` (N/m, N s/m) optionally narrow the search per
    axle, ``{'front': (lo, hi), 'rear': (lo, hi)}``; by default the search covers exactly what
    the frequency and damping-ratio constraints admit. Build it with :func:`problem_from_settings`.
    """

    vehicle: Vehicle
    speed_kmh: float = DEFAULTS['speed_kmh']
    road: RoadSpectrum = dataclasses.field(default_factory=lambda: RoadSpectrum.from_class(DEFAULTS['road_class']))
    road_label: str = DEFAULTS['road_class']
    alpha: float = DEFAULTS['alpha']
    constraints: Constraints = dataclasses.field(default_factory=Constraints)
    grid: int = DEFAULTS['grid']
    band_hz: tuple[float, float] = DEFAULTS['band_hz']
    lines: int = DEFAULTS['lines']
    weighting: str = DEFAULTS['weighting']     # 'exact' Wk, or 'paper' basic method
    stiffness_bounds: dict | None = None
    damping_bounds: dict | None = None
    refine_starts: int = 4

    def __post_init__(self):
        for name in ('speed_kmh', 'alpha', 'grid', 'band_hz', 'lines', 'weighting'):
            object.__setattr__(self, name, SETTING_BY_NAME[name].normalize(getattr(self, name)))
        if self.grid ** 4 * self.lines > MAX_WORK:
            raise ValueError(f'grid {self.grid} at {self.lines} lines asks for {self.grid ** 4:,} designs x '
                             f'{self.lines} lines, more than the {MAX_WORK:,} one sweep may evaluate '
                             f'(use a smaller grid or fewer lines)')
        for field in ('stiffness_bounds', 'damping_bounds'):
            bounds = getattr(self, field)
            if bounds:
                for axle, pair in bounds.items():
                    if axle not in AXLES:
                        raise ValueError(f'{field}: unknown axle {axle!r}')
                    bounds_pair(f'{axle} {field.split("_")[0]} bounds', pair, 0.0)

    @property
    def speed(self) -> float:
        """m/s."""
        return from_kmh(self.speed_kmh)

    @property
    def candidates(self) -> int:
        """Designs of the half-car grid sweep."""
        return self.grid ** 4

    def with_vehicle(self, vehicle: Vehicle) -> 'Problem':
        """Return the problem for another vehicle."""
        return dataclasses.replace(self, vehicle=vehicle)

    def describe_road(self) -> dict:
        """Return the design road as JSON keys (``iso_class`` for a class road)."""
        info: dict[str, float | str] = {'Gd_n0': self.road.gd_n0, 'w': self.road.w, 'n0': self.road.n0}
        if self.road_label:
            info = {'iso_class': self.road_label, **info}
        return info


def problem_from_settings(vehicle: Vehicle, settings: dict) -> Problem:
    """Build a :class:`Problem` from a flat mapping of :data:`SETTINGS` names (missing names take the defaults).

    Every value is validated with a one-line reason.
    """
    unknown = set(settings) - set(SETTING_BY_NAME)
    if unknown:
        raise ValueError(f'unknown optimiser setting(s): {", ".join(sorted(unknown))}')
    s = {name: SETTING_BY_NAME[name].normalize(value) for name, value in {**DEFAULTS, **settings}.items()}
    if s['road_gd_n0'] > 0:
        road, label = RoadSpectrum(s['road_gd_n0'], s['road_w']), ''
    else:
        road, label = RoadSpectrum.from_class(s['road_class'], s['road_w']), s['road_class']

    def bounds(kind):
        given = {axle: s[f'{axle}_{kind}_bounds'] for axle in AXLES if s[f'{axle}_{kind}_bounds']}
        return given or None

    return Problem(
        vehicle=vehicle, speed_kmh=s['speed_kmh'], road=road, road_label=label, alpha=s['alpha'],
        constraints=Constraints(s['frequency_range_hz'], s['damping_ratio_range'], s['allowable_travel_m'],
                                s['max_rdl_3sigma']),
        grid=s['grid'], band_hz=s['band_hz'], lines=s['lines'], weighting=s['weighting'],
        stiffness_bounds=bounds('stiffness'), damping_bounds=bounds('damping'))


def road_settings(kind: str, what: str | None, road_w: float | None = None) -> dict:
    """Return the design-road settings of a road.

    ``road_class`` of an ISO 8608 class (``kind`` 'iso', ``what`` the class), else ``road_gd_n0`` and
    ``road_w`` of the spectrum fitted to the profile file ``what`` (None: the shipped measured road);
    ``road_w`` given: that waviness instead of the fit's.
    """
    if kind == 'iso':
        return {'road_class': what}
    from road_profile.analysis import analyze_road_file
    fit = analyze_road_file(what)[1]
    return {'road_gd_n0': fit['Gd_n0'], 'road_w': fit['w'] if road_w is None else road_w}
