"""Time-domain simulation of the half-car: exact discretisation, vectorised, block-wise.

Discretisation. A densely sampled road is piecewise linear between samples, so the road
input is held with a first-order hold (FOH) and the step is exact for it:

    x[k+1] = Phi x[k] + Gamma0 u[k] + Gamma1 (u[k+1] - u[k]),

with Phi, Gamma0, Gamma1 from one matrix exponential of the block matrix
``[[A, B, 0], [0, 0, I/T], [0, 0, 0]] T``. (A zero-order hold would lag the road by half a
sample; ``docs/derivation.md`` gives the measured errors of both against the frequency
domain.)

Vectorisation. A has distinct eigenvalues for any physical vehicle, so in modal coordinates
``xi = V^-1 x`` the recursion splits into scalar first-order recursions, one per mode
(complex conjugate modes run once and doubled on output). With the shifted state
``w = xi - V^-1 Gamma1 u[k]`` a sample needs only the previous input:

    w[k] = lambda w[k-1] + b u[k-1],   y[k] = M' [w[k], u[k], u[k] - u[k-1]],

with ``b = V^-1 (lambda Gamma1 + Gamma0 - Gamma1)`` per mode and
``M`` collecting C, D, the tyre-damping feedthrough E (road velocity as the backward
difference) and the shift back. A compiled kernel (numba, ``_kernels``; built ahead of time by the
set-up, :mod:`.compiled`) runs this in blocks of
:attr:`Simulator.CHUNK` samples that stay in L1 cache: the drive and the outputs are long
vectorised loops over time, only the recursion (four fused multiply-adds per mode and sample,
all modes interleaved) is sequential. The state carries across calls, so a ride fed block by
block equals the same ride in one call. A near-defective A (ill-conditioned V) falls back to
a kernel of the same structure stepping the dense Phi in physical coordinates.

Run-in. The simulation starts at rest in static equilibrium on the road under both wheels
(the rigid placement on ``u[0]``, zero velocity): both wheels are on the road from t = 0.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from road_profile.wheel_inputs import wheel_input_pair

from .matrices import OUTPUT_NAMES, rigid_placement
from .state_space import StateSpace, state_space
from .vehicle import Vehicle

#: Above this condition number of the eigenvector matrix the modal recursion would lose
#: accuracy (near-defective A); the simulator then steps the state in physical coordinates.
MAX_EIGENVECTOR_CONDITION = 1e8


#: Pade approximants of exp of degree m: numerator coefficients b_0..b_m (the denominator's are
#: the same with alternating signs) and the 1-norm up to which each is exact in double
#: precision after scaling (Higham 2005, "The scaling and squaring method for the matrix
#: exponential revisited", Table 2.3).
_PADE = {
    3: (1.495585217958292e-2, (120.0, 60.0, 12.0, 1.0)),
    5: (2.539398330063230e-1, (30240.0, 15120.0, 3360.0, 420.0, 30.0, 1.0)),
    7: (9.504178996162932e-1, (17297280.0, 8648640.0, 1995840.0, 277200.0, 25200.0, 1512.0, 56.0, 1.0)),
    9: (2.097847961257068, (17643225600.0, 8821612800.0, 2075673600.0, 302702400.0, 30270240.0,
                            2162160.0, 110880.0, 3960.0, 90.0, 1.0)),
    13: (5.371920351148152, (64764752532480000.0, 32382376266240000.0, 7771770303897600.0,
                             1187353796428800.0, 129060195264000.0, 10559470521600.0, 670442572800.0,
                             33522128640.0, 1323241920.0, 40840800.0, 960960.0, 16380.0, 182.0, 1.0)),
}


def expm(M: np.ndarray) -> np.ndarray:
    """Return the matrix exponential of ``M`` by scaling and squaring with a Pade approximant.

    As in Higham (2005) and scipy.linalg.expm before its 2009 refinements, in numpy: scipy.linalg
    takes most of a CPU second to import, which the vehicle node paid before its first block.
    """
    M = np.asarray(M, dtype=float)
    ident = np.eye(M.shape[0])
    norm = float(np.abs(M).sum(axis=0).max()) if M.size else 0.0
    squarings = 0
    for m in (3, 5, 7, 9):
        if norm <= _PADE[m][0]:
            break
    else:
        m = 13
        squarings = max(0, int(np.ceil(np.log2(norm / _PADE[13][0])))) if norm > 0 else 0
        M = M / 2.0 ** squarings
    b = _PADE[m][1]
    M2 = M @ M
    if m == 13:
        M4 = M2 @ M2
        M6 = M4 @ M2
        U = M @ (M6 @ (b[13] * M6 + b[11] * M4 + b[9] * M2) + b[7] * M6 + b[5] * M4 + b[3] * M2 + b[1] * ident)
        V = M6 @ (b[12] * M6 + b[10] * M4 + b[8] * M2) + b[6] * M6 + b[4] * M4 + b[2] * M2 + b[0] * ident
    else:
        powers = [ident, M2]
        while len(powers) <= m // 2:
            powers.append(powers[-1] @ M2)
        U = M @ sum(b[2 * k + 1] * powers[k] for k in range(m // 2 + 1))
        V = sum(b[2 * k] * powers[k] for k in range(m // 2 + 1))
    E = np.linalg.solve(V - U, V + U)
    for _ in range(squarings):
        E = E @ E
    return E


def discretize_foh(A: np.ndarray, B: np.ndarray, dt: float):
    """(Phi, Gamma0, Gamma1) of the exact first-order-hold discretisation with step dt (s)."""
    n, m = B.shape
    blk = np.zeros((n + 2 * m, n + 2 * m))
    blk[:n, :n] = A * dt
    blk[:n, n:n + m] = B * dt
    blk[n:n + m, n + m:] = np.eye(m)
    E = expm(blk)
    return E[:n, :n], E[:n, n:n + m], E[:n, n + m:]


class Simulator:
    """Block-wise time-domain simulation of a state-space model with road inputs.

    ``step(u)`` takes a block of inputs (N, 2), m, sampled at ``fs`` and returns the outputs
    (N, n_outputs) at those samples, with the state carried to the next call. The first
    sample of the first block sets the initial state (see :meth:`start`).
    """

    #: samples per internal chunk: keeps the temporaries (the chunk's z columns) in L1 cache
    CHUNK = 128

    def __init__(self, ss: StateSpace, fs: float, initial_state=None):
        if not fs > 0:
            raise ValueError(f'sample rate must be > 0 Hz, got {fs!r}')
        self.ss, self.fs = ss, float(fs)
        self._initial_state = initial_state          # callable u0 -> physical x0
        n, m = ss.B.shape
        Phi, G0, G1 = discretize_foh(ss.A, ss.B, 1.0 / fs)
        lam, V = np.linalg.eig(ss.A)
        self.modal = bool(np.linalg.cond(V) < MAX_EIGENVECTOR_CONDITION)
        # recursion on w = x - G1 u:  w[k] = Phi w[k-1] + (Phi G1 + G0 - G1) u[k-1]
        if self.modal:
            # one of each conjugate pair (doubled on output) plus the real modes, as real and
            # imaginary parts; the modal w is Vinv (x - G1 u), x = Re(V w) + G1 u
            keep = lam.imag >= 0
            Vinv = np.linalg.inv(V)[keep]
            pole = np.exp(lam[keep] / fs)
            drive = pole[:, None] * (Vinv @ G1) + Vinv @ (G0 - G1)
            Vw = V[:, keep] * np.where(lam[keep].imag > 0, 2.0, 1.0)
            self._transition = np.vstack([pole.real, pole.imag])
            self._drive = np.hstack([drive.real.T, drive.imag.T])
            self._to_state = Vinv
            state_rows = np.vstack([Vw.real.T, -Vw.imag.T])          # Re(Vw w) = rows' [wr, wi]
        else:
            self._transition = Phi
            self._drive = (Phi @ G1 + G0 - G1).T
            self._to_state = np.eye(n)
            state_rows = np.eye(n)
        # z[k] = [w, u[k], u[k] - u[k-1]] -> outputs and physical states; tyre-damping
        # feedthrough: road velocity as the backward difference at each sample
        self._y_map = np.vstack([state_rows @ ss.C.T, (ss.C @ G1 + ss.D).T, ss.E.T * fs])
        self._x_map = np.vstack([state_rows, (G1 + ss.input_shift).T, np.zeros((m, n))])
        for name in ('_transition', '_drive', '_y_map', '_x_map'):
            setattr(self, name, np.ascontiguousarray(getattr(self, name), dtype=float))
        self._G1 = G1
        from .compiled import kernel  # built by the set-up, else numba on first use
        self._kernel = kernel('halfcar_model._kernels', 'modal_foh' if self.modal else 'physical_foh')
        # kernel scratch: one chunk of z columns, one of outputs or states; rows padded off a
        # multiple of 4 KiB apart (rows loaded right after others are stored would alias)
        self._chunk = int(self.CHUNK)
        self._block = np.empty((self._y_map.shape[0], self._chunk + 8))
        self._acc = np.empty((max(self._y_map.shape[1], n), self._chunk + 8))
        self._input_shift = ss.input_shift
        self._x: np.ndarray | None = None        # w at the last sample: modal [re, im] or physical
        self._u_last = None
        self._fresh = False   # the next sample is the initial sample itself
        self._n_in = m

    @property
    def started(self) -> bool:
        """Whether the simulation has a state (started or resumed)."""
        return self._u_last is not None

    def start(self, u0, x0=None):
        """Set the state at the first sample.

        ``x0`` if given, else the model's initial-state rule (for the half-car: static equilibrium on
        the road, at rest). States are physical, ``[q, qdot]``.
        """
        u0 = np.array(u0, dtype=float).reshape(-1)             # a copy: stepped in place
        if x0 is None:
            x0 = self._initial_state(u0) if self._initial_state else np.zeros(self.ss.A.shape[0])
        x0 = np.asarray(x0, dtype=float) - self._input_shift @ u0     # physical -> model state
        w = self._to_state @ (x0 - self._G1 @ u0)
        self._x = np.ascontiguousarray(np.concatenate([w.real, w.imag]) if self.modal else w,
                                       dtype=float)
        self._u_last = u0
        self._fresh = True

    def resume(self, u_last, x_last):
        """Continue a ride from its last sample, e.g. after a parameter change.

        ``x_last`` is the physical state there and ``u_last`` the road input; the next step starts after
        it.
        """
        self.start(u_last, x_last)
        self._fresh = False

    @property
    def last_input(self):
        """The road input (front, rear, m) of the last sample, or None before the start."""
        return None if self._u_last is None else self._u_last.copy()

    def step(self, u, return_states: bool = False):
        """Advance over a block of inputs u (N, n_in).

        Returns outputs (N, n_out) and, with ``return_states``, the physical states [q, qdot] (N,
        n_states).
        """
        u = np.ascontiguousarray(u, dtype=float).reshape(-1, self._n_in)
        n = u.shape[0]
        y = np.empty((n, self._y_map.shape[1]))
        x = np.empty((n, self._x_map.shape[1] if return_states else 0))
        if n:
            if not self.started:
                self.start(u[0])
            # the very first sample of a ride is the initial state itself (its road slope 0)
            self._kernel(u, self._u_last, not self._fresh, self._transition, self._drive,
                         self._x, self._y_map, y, self._x_map, x, self._block, self._acc,
                         self._chunk)
            self._fresh = False
        return (y, x) if return_states else y


@dataclasses.dataclass
class Ride:
    """Result of a time-domain ride: time (s), the wheel inputs (m) and the outputs."""

    t: np.ndarray
    q_front: np.ndarray
    q_rear: np.ndarray
    outputs: dict[str, np.ndarray]
    states: np.ndarray | None = None
    fs: float = 0.0


class HalfCarSimulator(Simulator):
    """The half-car's :class:`Simulator`.

    The half-car's :class:`Simulator`: outputs :data:`~halfcar_model.matrices.OUTPUT_NAMES`,
    starting in static equilibrium on the road under both wheels.
    """

    def __init__(self, vehicle: Vehicle, fs: float):
        self.vehicle = vehicle
        ss = state_space(vehicle)
        n = ss.A.shape[0] // 2
        super().__init__(ss, fs, initial_state=lambda u0: np.concatenate(
            [rigid_placement(vehicle, u0), np.zeros(n)]))


def simulate(vehicle: Vehicle, q_front, fs: float, speed: float, states: bool = False) -> Ride:
    """Ride over a road sampled under the front wheel at ``fs`` (Hz) while driving at ``speed`` (m/s).

    The rear wheel gets the same road L/v later; time 0 is the first front sample with a rear partner
    (:func:`road_profile.wheel_inputs.wheel_input_pair`).
    """
    q1, q2 = wheel_input_pair(q_front, fs, vehicle.wheelbase, speed)
    if q1.size < 2:
        raise ValueError('the road is shorter than the wheelbase: no sample has both wheels on it')
    sim = HalfCarSimulator(vehicle, fs)
    res = sim.step(np.column_stack([q1, q2]), return_states=states)
    y, x = res if states else (res, None)
    return Ride(t=np.arange(q1.size) / fs, q_front=q1, q_rear=q2,
                outputs={name: y[:, i] for i, name in enumerate(OUTPUT_NAMES)}, states=x, fs=fs)
