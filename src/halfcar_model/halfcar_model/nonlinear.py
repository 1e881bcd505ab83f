"""Nonlinear suspension and tyre elements of the half-car, and their time-domain simulation.

The linear model (``matrices``, ``simulate``) lets a tyre pull on the road and a suspension
travel without limit. The elements here are optional, per axle, each absent by default:

* a tyre that cannot pull (``tire_lift_off``): the total tyre force is never negative, so the
  wheel leaves the road when its dynamic compression exceeds (in rebound) the static one;
* bump (compression) and rebound stops: contact at a travel from static equilibrium, a
  stiffness and optionally a progressive (quadratic) term;
* a damper force-velocity table (piecewise linear, bound and rebound sides) or separate
  bound and rebound coefficients;
* a progressive spring table (dynamic spring force against deflection, piecewise linear).

With every element absent the model is the linear one bit for bit (:func:`simulator_for` then
returns the linear :class:`~halfcar_model.simulate.HalfCarSimulator`).

Sign conventions (those of the linear model, ``docs/derivation.md``)
--------------------------------------------------------------------
* Coordinates are measured from static equilibrium on a flat road, so an element's force is
  its change from the static preload ("dynamic force"); the static loads carry gravity.
* Suspension deflection ``delta = body point - unsprung`` (m): positive = extension
  (rebound), negative = compression (bound). Its rate ``delta_dot`` (m/s) likewise: the
  damper velocity is positive in rebound.
* Suspension force ``f`` (N, dynamic): positive = tension, i.e. the force with which the
  element pulls body and wheel together; the linear element is ``f = k delta + c delta_dot``
  (the ``/vehicle/axles`` effort). It acts with ``-f`` on the body point and ``+f`` on the
  wheel. Tables are written in this convention: a damper table is force (N, + in rebound)
  against deflection rate (m/s, + in rebound); a spring table is the dynamic spring force
  (N, + in extension) against deflection (m, + in extension). Both pass through (0, 0) and
  rise, so their bound (compression) side has negative velocities / deflections and forces.
* Stops: the bump stop touches at ``delta = -bump_stop_travel`` and pushes apart with
  ``k e + p e^2``, ``e = -delta - travel`` its compression (its ``f`` is negative); the
  rebound stop touches at ``delta = +rebound_stop_travel`` and pulls together with
  ``k e + p e^2``, ``e = delta - travel`` (``f`` positive). Travels are one-way, > 0.
* Dynamic tyre compression ``c = road - unsprung`` (m), rate ``c_dot`` (m/s). Tyre load
  positive = compression: linear dynamic load ``k_t c + c_t c_dot`` on the static load G
  (``/vehicle/axles`` tire effort = G + dynamic). With lift-off the total load is
  ``max(0, G + k_t c + c_t c_dot)`` while the total compression ``G / k_t + c`` is positive,
  and 0 otherwise (the wheel is off the road); RDL = (total - G) / G >= -1.
* Beyond a table's end points the end segments continue (linear extrapolation).

Method
------
The equations of motion are the linear model's plus correction forces ``g`` (N) of four
elements: per axle the suspension, ``g_s = f_actual - (k delta + c delta_dot)``, and the tyre,
``g_t = load_actual - (k_t c + c_t c_dot)``. They enter like inputs,
``xdot = A x + B u + B_g g``, ``B_g = [0; M^-1 S]``, ``S = [-e_f, e_z1, -e_r, e_z2]``. Over a
step of length tau the road is a first-order hold (as in the linear simulator) and so is g,
between its values at the two ends:

    x1 = Phi x0 + Gamma0 u0 + Gamma1 (u1 - u0) + Gamma_g0 g0 + Gamma_g1 (g1 - g0),

exact for the linear part; g1 = g(x1) makes the step implicit, solved by Newton's method on
the four forces (each depends on one deflection and its rate, so the Jacobian is 4 x 4). This
is the trapezoidal rule for the correction's convolution only: the local error is
``O(tau^3 g'')``, second order overall, while the linear dynamics stay exact.

Per road sample: the linear step is taken first; if no element is engaged at either end
(every correction exactly 0) it is kept, so a ride on which nothing engages equals the linear
model to rounding. Otherwise the sample is integrated again in ``substeps`` equal sub-steps
(at most 2 ms, and at most 0.2 rad of the stiffest correction's frequency), and a sub-step
across which an element changes regime at a stiffness kink (tyre contact, stop contact,
spring table segment) is redone in ``micro_steps`` (8) micro-steps: the kink's error falls by
8^2 (event refinement). Damping kinks (damper table segment or direction) are not refined:
their slope change is small and second order holds anyway. An engagement that starts and
ends within one sample interval is not seen (at 500 Hz: shorter than 2 ms).

Accuracy against ``solve_ivp`` (Radau, rtol 1e-10, integrated from kink to kink on Newton's
laws written out independently), a 10 cm drop and an 8 cm bump at 40 km/h with the elements
of ``config/emorv_nonlinear.yaml``, defaults, 200 / 500 / 1000 Hz: lift-off durations to
<= 8e-4, peak tyre loads to <= 5e-4, states to <= 2e-3 of their range; halving the sub-step
quarters the error (``benchmarks/bench_nonlinear.py``). Without the refinement at the kinks
the lift-off durations would be off by 1 %.

The kernel is one numba function over a block (no Python loop per sample,
:mod:`halfcar_model._nonlinear_kernel`); state carries across calls, so any chunking of a ride
gives the same samples.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ride_common.constants import AXLES
from road_profile.wheel_inputs import wheel_input_pair

from ._nonlinear_kernel import (
    _C,
    _CB,
    _CR,
    _CT,
    _DF,
    _DMODE,
    _DN,
    _DV,
    _G,
    _K,
    _KB,
    _KR,
    _KT,
    _LIFT,
    _NPAR,
    _PB,
    _PR,
    _S0,
    _SB,
    _SD,
    _SF,
    _SMODE,
    _SN,
    _SR,
    _TOL,
    _ride,
)
from .elements import NonlinearElements
from .matrices import mass_matrix, output_matrices, rigid_placement
from .simulate import HalfCarSimulator, Ride, discretize_foh
from .state_space import state_space
from .vehicle import Vehicle

# -- the simulator -----------------------------------------------------------------------

#: Per-axle event signals (``<axle>_<name>``), the columns of ``step(..., return_events=True)``.
EVENT_SIGNALS = {
    'tire_force': 'N',               # total tyre load, static + dynamic (>= 0 with lift-off)
    'stop_force': 'N',               # bump (< 0) plus rebound (> 0) stop force, tension convention
    'suspension_force': 'N',         # dynamic suspension force, spring + damper + stops
    'tire_contact': '1',             # 1 while the tyre load is > 0
    'bump_stop_contact': '1',        # 1 while the bump stop is compressed
    'rebound_stop_contact': '1',     # 1 while the rebound stop is compressed
}
EVENT_NAMES = tuple(f'{axle}_{name}' for axle in AXLES for name in EVENT_SIGNALS)
#: Default longest sub-step while an element is engaged, s ...
MAX_SUBSTEP = 2e-3
#: ... and at most this phase (rad) of the stiffest correction's frequency (see
#: :func:`correction_frequency`): the trapezoidal error grows as (omega tau)^2.
SUBSTEP_PHASE = 0.2
#: Micro-steps a sub-step with a stiffness kink (regime change) is cut into.
MICRO_STEPS = 8


def correction_frequency(v: Vehicle, el: NonlinearElements) -> float:
    """sqrt(k / m_u) (rad/s) of the stiffest correction on either unsprung mass.

    The tyre stiffness with lift-off (the correction cancels it in flight), a stop's linear stiffness, a
    spring table's largest slope change from the linear stiffness; 0 if none.
    """
    omega = 0.0
    for axle in AXLES:
        e, m = el.axle(axle), float(getattr(v, f'{axle}_unsprung_mass'))
        k = float(getattr(v, f'{axle}_suspension_stiffness'))
        ks = [float(getattr(v, f'{axle}_tire_stiffness')) if e.tire_lift_off else 0.0,
              e.bump_stop_stiffness, e.rebound_stop_stiffness]
        if e.has_spring_table:
            slopes = np.diff(e.spring_force) / np.diff(e.spring_deflection)
            ks.append(float(np.abs(slopes - k).max()))
        omega = max(omega, math.sqrt(max(ks) / m))
    return omega


def _element_vectors(v: Vehicle):
    """e_f, e_r: the suspension deflections' coordinate vectors on q (5)."""
    a, b = float(v.cg_to_front_axle), float(v.cg_to_rear_axle)
    return np.array([0.0, 1.0, a, -1.0, 0.0]), np.array([0.0, 1.0, -b, 0.0, -1.0])


def _pack(v: Vehicle, el: NonlinearElements):
    """Return the kernel's per-axle parameter vectors (2, _NPAR) and tables (2, 4, width)."""
    par = np.zeros((2, _NPAR))
    width = max([2] + [len(el.axle(a).damper_velocity) for a in AXLES]
                + [len(el.axle(a).spring_deflection) for a in AXLES])
    tab = np.zeros((2, 4, width))
    for i, axle in enumerate(AXLES):
        e, p = el.axle(axle), par[i]
        p[_K] = float(getattr(v, f'{axle}_suspension_stiffness'))
        p[_C] = float(getattr(v, f'{axle}_suspension_damping'))
        p[_KT] = float(getattr(v, f'{axle}_tire_stiffness'))
        p[_CT] = float(getattr(v, f'{axle}_tire_damping'))
        p[_G] = float(getattr(v, f'{axle}_static_load'))
        p[_S0] = p[_G] / p[_KT]
        p[_LIFT] = float(e.tire_lift_off)
        p[_SB] = e.bump_stop_travel if e.has_bump_stop else math.inf
        p[_KB], p[_PB] = e.bump_stop_stiffness, e.bump_stop_progression
        p[_SR] = e.rebound_stop_travel if e.has_rebound_stop else math.inf
        p[_KR], p[_PR] = e.rebound_stop_stiffness, e.rebound_stop_progression
        if e.has_damper_table:
            p[_DMODE], p[_DN] = 2.0, len(e.damper_velocity)
            tab[i, _DV, :len(e.damper_velocity)] = e.damper_velocity
            tab[i, _DF, :len(e.damper_force)] = e.damper_force
        elif e.has_damper_coefficients:
            p[_DMODE] = 1.0
            p[_CB] = e.damper_bound if e.damper_bound > 0 else p[_C]
            p[_CR] = e.damper_rebound if e.damper_rebound > 0 else p[_C]
        if e.has_spring_table:
            p[_SMODE], p[_SN] = 1.0, len(e.spring_deflection)
            tab[i, _SD, :len(e.spring_deflection)] = e.spring_deflection
            tab[i, _SF, :len(e.spring_force)] = e.spring_force
    return par, tab


class NonlinearHalfCarSimulator:
    """Block-wise time-domain simulation of the half-car with nonlinear elements.

    The interface of :class:`~halfcar_model.simulate.Simulator`: ``step(u)`` takes road inputs
    (N, 2), m, at ``fs`` and returns the outputs (N, n_outputs) in the order of
    ``output_names`` (``matrices.OUTPUT_NAMES``; tyre loads and RDL are the actual, clipped
    ones), with ``return_states`` also the physical states [q, qdot] (N, 10), with
    ``return_events`` also the event signals (N, 12) in the order of :data:`EVENT_NAMES`. The
    first sample sets the initial state: static equilibrium on the road, at rest.

    ``max_substep`` (s) bounds the sub-steps of a sample interval with an element engaged
    (default: 2 ms, shorter if the stiffest correction needs it, see :data:`SUBSTEP_PHASE`);
    ``micro_steps`` is the refinement of a sub-step with a stiffness kink (see the module
    docstring). ``active_samples``, ``refined_substeps`` and ``unconverged_steps`` count the
    work done so far.
    """

    def __init__(self, vehicle: Vehicle, elements: NonlinearElements, fs: float,
                 max_substep: float | None = None, micro_steps: int = MICRO_STEPS):
        fs = float(fs)
        if not (math.isfinite(fs) and fs > 0):
            raise ValueError(f'sample rate must be > 0 Hz, got {fs!r}')
        if int(micro_steps) < 1:
            raise ValueError(f'micro_steps must be >= 1, got {micro_steps!r}')
        self.vehicle, self.elements, self.fs = vehicle, elements, fs
        self.ss = ss = state_space(vehicle)
        self.output_names, self.event_names = ss.output_names, EVENT_NAMES
        nx = ss.A.shape[0]
        n = nx // 2
        M = mass_matrix(vehicle)
        Minv = np.linalg.inv(M)
        ef, er = _element_vectors(vehicle)
        S = np.zeros((n, 4))
        S[:, 0], S[3, 1], S[:, 2], S[4, 3] = -ef, 1.0, -er, 1.0
        Bg = np.vstack([np.zeros((n, 4)), Minv @ S])
        # element coordinates e = P x + Q u + R udot: [delta, delta_dot, c, c_dot] per axle
        Pphys, Qphys, R = np.zeros((8, nx)), np.zeros((8, 2)), np.zeros((8, 2))
        for a, (evec, dof) in enumerate(((ef, 3), (er, 4))):
            Pphys[4 * a, :n] = evec
            Pphys[4 * a + 1, n:] = evec
            Pphys[4 * a + 2, dof], Qphys[4 * a + 2, a] = -1.0, 1.0
            Pphys[4 * a + 3, n + dof], R[4 * a + 3, a] = -1.0, 1.0
        self._P = Pphys
        self._Q = Pphys @ ss.input_shift + Qphys
        self._R = R
        h = 1.0 / fs
        if max_substep is None:
            omega = correction_frequency(vehicle, elements)
            max_substep = min(MAX_SUBSTEP, SUBSTEP_PHASE / omega) if omega > 0 else MAX_SUBSTEP
        if not (math.isfinite(max_substep) and max_substep > 0):
            raise ValueError(f'the longest sub-step must be > 0 s, got {max_substep!r}')
        self.max_substep = float(max_substep)
        self.substeps = max(1, int(math.ceil(h / max_substep - 1e-9)))
        self.micro_steps = int(micro_steps)
        # step matrices of the sample interval, a sub-step and a micro-step
        taus = (h, h / self.substeps, h / (self.substeps * self.micro_steps))
        self._steps = np.stack([self._step_matrices(ss.A, ss.B, Bg, tau) for tau in taus])
        self._wmat = np.ascontiguousarray(self._P @ self._steps[:, :, nx + 8:])
        # outputs: the linear ones plus the corrections' accelerations; tyre rows exact
        _, _, Ca, Du, Dv = output_matrices(vehicle)
        self._H = Ca @ Minv @ S
        self._tire_axle = np.full(len(self.output_names), -1, dtype=np.int64)
        self._tire_div = np.ones(len(self.output_names))
        static = [float(vehicle.front_static_load), float(vehicle.rear_static_load)]
        for o, name in enumerate(self.output_names):
            for a, axle in enumerate(AXLES):
                if name == f'{axle}_tire_load':
                    self._tire_axle[o] = a
                elif name == f'{axle}_rdl':
                    self._tire_axle[o], self._tire_div[o] = a, static[a]
            if self._tire_axle[o] < 0 and (np.any(Du[o]) or np.any(Dv[o])):
                raise NotImplementedError(f'output {name} depends on the tyre forces; its '
                                          'nonlinear form is not defined here')
        self._params = _pack(vehicle, elements)
        self._C, self._D, self._E, self._shift = (np.ascontiguousarray(m, dtype=float)
                                                  for m in (ss.C, ss.D, ss.E, ss.input_shift))
        self._H = np.ascontiguousarray(self._H)
        self._tol = _TOL * max(static)
        self._x: np.ndarray | None = None
        self._carry = np.zeros(12)
        self._fresh = False
        self._counters = np.zeros(4, dtype=np.int64)

    @staticmethod
    def _step_matrices(A, B, Bg, tau):
        """[Phi | Gamma0 | Gamma1 | Gamma_g0 - Gamma_g1 | Gamma_g1] of a step tau (nx, nx + 12).

        The FOH discretisation with the four corrections as further inputs.
        """
        Phi, G0, G1 = discretize_foh(A, np.hstack([B, Bg]), tau)
        m = B.shape[1]
        return np.hstack([Phi, G0[:, :m], G1[:, :m], G0[:, m:] - G1[:, m:], G1[:, m:]])

    @property
    def started(self) -> bool:
        """Whether the simulation has a state (started or resumed)."""
        return self._x is not None

    @property
    def last_input(self):
        """The road input (front, rear, m) of the last sample, or None before the start."""
        return None if self._x is None else self._carry[0:2].copy()

    @property
    def active_samples(self) -> int:
        """Sample intervals integrated with an element engaged, so far."""
        return int(self._counters[0])

    @property
    def refined_substeps(self) -> int:
        """Sub-steps refined into micro-steps at a regime change, so far."""
        return int(self._counters[1])

    @property
    def unconverged_steps(self) -> int:
        """Steps whose Newton iteration stopped at its limit before converging.

        Steps whose Newton iteration stopped at its limit before converging (0 in every
        case tested; a non-zero count asks for a shorter ``max_substep``).
        """
        return int(self._counters[3])

    def start(self, u0, x0=None):
        """Set the state at the first sample.

        Physical ``x0 = [q, qdot]`` if given, else static equilibrium on the road ``u0`` at rest (every
        element at its static length).
        """
        u0 = np.asarray(u0, dtype=float).reshape(2)
        if x0 is None:
            x0 = np.concatenate([rigid_placement(self.vehicle, u0), np.zeros(5)])
        x0 = np.asarray(x0, dtype=float).reshape(-1)
        self._x = x0 - self.ss.input_shift @ u0
        self._carry = np.zeros(12)
        self._carry[0:2] = u0
        self._carry[2:10] = self._P @ self._x + self._Q @ u0
        self._fresh = True

    def resume(self, u_last, x_last):
        """Continue a ride from its last sample (physical state ``x_last`` on road ``u_last``).

        The next step starts after it.
        """
        self.start(u_last, x_last)
        self._fresh = False

    def step(self, u, return_states: bool = False, return_events: bool = False):
        """Advance over a block of inputs u (N, 2).

        Outputs (N, n_out), and with the flags the physical states (N, 10) and the event signals (N,
        12), in that order.
        """
        u = np.ascontiguousarray(np.asarray(u, dtype=float).reshape(-1, 2))
        n = u.shape[0]
        y = np.empty((n, len(self.output_names)))
        xs = np.empty((n if return_states else 0, self._x.size if self._x is not None else 10))
        ev = np.empty((n if return_events else 0, len(EVENT_NAMES)))
        if n:
            if not self.started:
                self.start(u[0])
            par, tab = self._params
            _ride(u, self.fs, self._x, self._carry, self._fresh, self._steps, self._wmat,
                  self.substeps, self.micro_steps, self._P, self._Q, self._R, self._C, self._D,
                  self._E, self._H, self._tire_axle, self._tire_div, self._shift, self._tol,
                  par, tab, y, xs, ev, self._counters)
            self._fresh = False
        out: tuple[np.ndarray, ...] = (y,)
        if return_states:
            out += (xs,)
        if return_events:
            out += (ev,)
        return out if len(out) > 1 else y


def simulator_for(vehicle: Vehicle, fs: float, elements: NonlinearElements | None = None,
                  **options):
    """Return the simulator of the vehicle's model.

    The linear :class:`HalfCarSimulator` when there are no elements (or none is present), else
    :class:`NonlinearHalfCarSimulator`.
    """
    if elements is None or elements.is_linear:
        return HalfCarSimulator(vehicle, fs)
    return NonlinearHalfCarSimulator(vehicle, elements, fs, **options)


@dataclasses.dataclass
class NonlinearRide(Ride):
    """A :class:`~halfcar_model.simulate.Ride` with the event signals (:data:`EVENT_NAMES`)."""

    events: dict[str, np.ndarray] = dataclasses.field(default_factory=dict)


def simulate_nonlinear(vehicle: Vehicle, elements: NonlinearElements, q_front, fs: float,
                       speed: float, states: bool = False, **options) -> NonlinearRide:
    """:func:`halfcar_model.simulate.simulate` with the nonlinear elements.

    The ride over a road sampled under the front wheel at ``fs`` (Hz) at ``speed`` (m/s), with its event
    signals.
    """
    q1, q2 = wheel_input_pair(q_front, fs, vehicle.wheelbase, speed)
    if q1.size < 2:
        raise ValueError('the road is shorter than the wheelbase: no sample has both wheels on it')
    sim = NonlinearHalfCarSimulator(vehicle, elements, fs, **options)
    res = sim.step(np.column_stack([q1, q2]), return_states=states, return_events=True)
    y, x, ev = res if states else (res[0], None, res[1])
    return NonlinearRide(t=np.arange(q1.size) / fs, q_front=q1, q_rear=q2,
                         outputs={name: y[:, i] for i, name in enumerate(sim.output_names)},
                         states=x, fs=fs,
                         events={name: ev[:, i] for i, name in enumerate(EVENT_NAMES)})


