"""Road-free identification: the suspension from the wheels' and the body's own motion, on any road.

**The model.** The sprung part of the vehicle (seat, body bounce and pitch) is driven at each
axle by the suspension force alone. With the motion of the two axles measured (hub
accelerometers on the unsprung masses, or suspension travel sensors), the body's and the
seat's accelerations follow from it through the suspension and the sprung masses
(:func:`halfcar_model.frequency.body_response`): per frequency line ``Y = H(theta) U``, ``U``
the two wheel channels, ``Y`` the body channels (seat, body above the front and the rear
axle). The road, the tyres and the unsprung masses drop out: any road will do, at any speed,
even a varying one.

**Why not least squares.** Both sides are measured with sensor noise. Fitting ``Y - H U`` in
the least-squares sense (or fitting H1 estimates, cross-spectrum over input auto-spectrum) is
biased: the input noise enters the residual as ``-H N_u``, whose power falls as ``|H|`` falls,
so the fit prefers a softer, less damped suspension, and more data does not remove it (the
errors-in-variables bias).

**The estimator: instrumental variables, continuously updated** (GMM, Hansen, Heaton & Yaron
1996):

* output error per drive, body channel i and DFT line k of the fit band: ``e_ik = Y_ik - (H U)_ik``
  (one Hann window over the whole drive; the model's windowed spectrum from the unwindowed
  input DFT by the Hann kernel, as the road method's :class:`~ride_analysis.output_error.DriveFit`);
* instruments: the *other* body channels j != i. Their sensor noise is independent of channel
  i's and of the wheel sensors', so ``E[e_ik conj(Y_jk)] = 0`` at the true parameters, whatever
  the noise on inputs and outputs: the moments ``M_bij = sum over the lines k of band b of
  e_ik conj(Y_jk)``, bands of about :data:`BAND_HZ`;
* each band weighted by the inverse covariance of its moments, estimated from the current
  residuals and instruments, ``nu S_e (x) conj(S_Y)`` (``nu`` for the correlation of adjacent
  Hann lines), and updated with the parameters. A band's term is then its lines times the
  (multiple) coherence between the output error and the instruments: scale-free, and at the
  true parameters its expectation does not depend on them, so the estimate is consistent for
  any noise levels, with no noise model. (A two-step fit whose weights are frozen at a first
  estimate is biased by several per cent at these band widths: frozen weights miss how the
  residual's own noise changes with the parameters. That fit is only the start here.)
* sensor gains: each hub accelerometer's and the seat IMU's gain relative to the body IMUs
  is fitted too. At low frequency the body follows the wheels and the seat follows the body
  (the transmissibility is 1), so a mismatch shows, and one of 1 % would otherwise move a
  stiffness by 1.4 %. A travel sensor's gain cannot be told from its axle's stiffness and
  damping (the body's response to it is proportional to k + j w c): the ratio of the body
  IMU's gain to the travel sensor's goes into both, one to one;
* Levenberg-Marquardt in the logarithms (:func:`~ride_analysis.least_squares.levenberg_marquardt`),
  the Jacobian by forward differences with all candidates in one batched evaluation;
* 95 % intervals: the estimate minimises a sum over (nearly) independent bands, so its
  covariance is the M-estimator sandwich ``A^-1 (sum_b s_b s_b') A^-1`` with A the Hessian of
  the objective and s_b the bands' gradients (finite differences, one batched evaluation);
  ``interval_95`` adds the calibration of the gains that are not fitted (the body IMUs', the
  travel sensors'; +-``gain_tolerance``) through the estimate's derivatives with respect to
  them, ``interval_95_statistical`` leaves it out. A wrong mass or sensor position biases
  beyond both.

The fit statistic (the objective over its degrees of freedom) is about 1 when the linear model
explains the drives to within the sensor noise; well above it, the result says so.
"""

from __future__ import annotations

import math
import time

import numpy as np

from halfcar_model.frequency import body_response
from halfcar_model.vehicle import SUSPENSION_NAMES
from ride_common.constants import AXLES

from .identification import FIT_BAND, RoadFreeIdentification, result_head, seat_aw_summary
from .least_squares import LOG_STEP, Z_95, correlation_warnings, intervals, levenberg_marquardt
from .measured_drive import CHANNELS
from .model_response import (
    MAX_FACTOR,
    check_parameters,
    checked_vehicle,
    scaled_vehicle,
    vehicle_batch,
)
from .roadfree_report import drive_reports, fit_statistic, sensor_gains
from .spectra import checked_band
from .wheel_drive import WheelDrive

#: What the road-free model holds: the suspension, the seat and the sprung masses (the tyres
#: and the unsprung masses drop out with the road).
ROAD_FREE_PARAMETERS = SUSPENSION_NAMES + (
    'seat_stiffness',
    'seat_damping',
    'seat_mass',
    'body_mass',
    'pitch_inertia',
)
#: Width of the bands the moments are summed over, Hz ...
BAND_HZ = 1.0
#: ... and at least this many DFT lines each (a band's weight is estimated from its lines).
MIN_BAND_LINES = 16
#: A drive must give at least this many bands.
MIN_BANDS = 4
#: Correlation of a Hann-windowed DFT of white noise at lags 0, 1 and 2 lines.
HANN_RHO = (1.0, -2.0 / 3.0, 1.0 / 6.0)
#: Ridge added to the moments' correlation matrix of a band (bounds its condition number).
RIDGE = 1e-9
#: The sensors of a drive by the names of their gains: the body channels, the hub IMUs
#: (``<axle>_wheel``) and the travel sensors (``<axle>_travel``).
SENSOR_NAMES = ('seat', 'front_body', 'rear_body', 'front_wheel', 'rear_wheel', 'front_travel',
                'rear_travel')
#: The gains fitted (against the body IMUs): the hub IMUs' (when used) and the seat's.
FITTED_GAINS = ('front_wheel', 'rear_wheel', 'seat')
#: Default calibration of the gains that are not fitted: known to +-1 % (95 %).
GAIN_TOLERANCE = 0.01
#: Step (log gain) of the derivative of the estimate with respect to a sensor's gain.
GAIN_STEP = 1e-3
#: A fitted gain stays within this factor of 1.
MAX_GAIN = 1.25
#: Levenberg-Marquardt: the start's most iterations, and the step (log) that ends both fits.
START_ITERATIONS = 20
TOLERANCE = 1e-7
#: Steps of the finite-difference Hessian of the objective, in standard deviations of its
#: Gauss-Newton approximation.
HESSIAN_SCALE = 0.5


# -- one drive, ready for the fit ---------------------------------------------------------------


def band_starts(lines: int, width: int) -> np.ndarray:
    """Start indices of the bands of ``lines`` consecutive lines, ``width`` or ``width + 1`` each."""
    count = lines // width
    sizes = np.full(count, lines // count)
    sizes[: lines - sizes.sum()] += 1
    return np.concatenate(([0], np.cumsum(sizes)[:-1]))


class RoadFreeFit:
    """One drive prepared for the fit.

    It holds the windowed body spectra and the unwindowed wheel spectra over the fit band, its bands
    and their instrument covariances (see the module docstring); evaluates the whitened moments of a
    batch of candidates.
    """

    def __init__(self, wd: WheelDrive, band):
        import scipy.fft
        import scipy.signal

        d = wd.drive
        fs, n = d.fs, d.samples
        self.wd, self.band, self.fs, self.n = wd, tuple(band), fs, n
        self.channels = d.channels
        self.outputs = tuple(CHANNELS[c][0] for c in self.channels)
        self.sensors = tuple(wd.sensors[a] for a in AXLES)
        self.sensor_names = self.channels + tuple(
            f'{a}_wheel' if kind == 'imu' else f'{a}_travel' for a, kind in zip(AXLES, self.sensors)
        )
        f = np.fft.rfftfreq(n, 1.0 / fs)
        lines = np.flatnonzero((f >= band[0]) & (f <= band[1]))
        width = max(MIN_BAND_LINES, int(round(BAND_HZ * n / fs)))
        if lines.size < MIN_BANDS * width or lines[0] < 1 or lines[-1] + 1 >= f.size:
            need = MIN_BANDS * MIN_BAND_LINES / (band[1] - band[0])
            raise ValueError(
                f'{d.path}: the drive lasts {d.duration_s:.3g} s: road-free identification over '
                f'{band[0]:g}-{band[1]:g} Hz needs at least {need:.3g} s'
            )
        self.lines = lines
        self.f = f[lines]
        self.f_around = f[lines[0] - 1 : lines[-1] + 2]
        self.starts = band_starts(lines.size, width)
        self.sizes = np.diff(np.concatenate((self.starts, [lines.size])))
        m = self.sizes.astype(float)
        self.nu = m + 2 * (m - 1) * HANN_RHO[1] ** 2 + 2 * (m - 2) * HANN_RHO[2] ** 2
        window = scipy.signal.windows.hann(n, sym=False)
        y = np.stack([d.accel[c] for c in self.channels])
        self.Y = scipy.fft.rfft(window * y, axis=1)[:, lines]
        u = np.stack([wd.inputs[a] for a in AXLES])
        self.U_all = scipy.fft.rfft(u, axis=1)
        self.U = self.U_all[:, lines[0] - 1 : lines[-1] + 2]
        c = len(self.channels)
        self.pairs = [(i, j) for i in range(c) for j in range(c) if i != j]
        self._I = np.array([i for i, _ in self.pairs])
        self._J = np.array([j for _, j in self.pairs])
        # the instruments' band covariance (they are the measured body channels themselves)
        self.S_R = self._band_mean(self.Y[:, None, :] * self.Y[None, :, :].conj())
        self.fixed: np.ndarray | None = None

    @property
    def bands(self) -> int:
        """Return the number of bands of the fit."""
        return self.starts.size

    def _band_mean(self, x) -> np.ndarray:
        """Mean over each band's lines (last axis): (..., bands)."""
        return np.add.reduceat(x, self.starts, axis=-1) / self.sizes

    def _input_gains(self, gains: dict, batch: int) -> np.ndarray:
        """Return the wheel channels' gains, (B, 2).

        ``<axle>_wheel`` of a hub IMU, ``<axle>_travel`` of a travel sensor; absent = 1.
        """
        out = np.ones((batch, 2))
        for a, (axle, kind) in enumerate(zip(AXLES, self.sensors)):
            name = f'{axle}_wheel' if kind == 'imu' else f'{axle}_travel'
            if name in gains:
                out[:, a] = gains[name]
        return out

    def model(self, vehicle, gains: dict, batch: int = 1) -> np.ndarray:
        """Return the model's windowed body spectra (B, channels, lines) for a vehicle batch and gains.

        The sensors' gains are name -> (B,) (:data:`SENSOR_NAMES`, absent = 1); the spectra are the
        Hann kernel on H U over the unwindowed input spectra.
        """
        H = body_response(vehicle, self.f_around, self.sensors, self.outputs)
        U = self.U[None] / self._input_gains(gains, batch)[:, :, None]  # (B, 2, lines + 2)
        HU = np.stack([H[o][0] * U[:, 0] + H[o][1] * U[:, 1] for o in self.outputs], axis=1)
        return 0.5 * HU[..., 1:-1] - 0.25 * (HU[..., :-2] + HU[..., 2:])

    def errors(self, vehicle, gains: dict, batch: int = 1) -> np.ndarray:
        """Output errors (B, channels, lines), each body channel over its gain."""
        scale = np.ones((batch, len(self.channels)))
        for i, c in enumerate(self.channels):
            if c in gains:
                scale[:, i] = 1.0 / np.asarray(gains[c])
        return scale[:, :, None] * self.Y[None] - self.model(vehicle, gains, batch)

    def _cholesky(self, S_e) -> np.ndarray:
        """Return Cholesky factors of the moments' covariance for the output error's band covariance.

        The factors are (B, bands, pairs, pairs), ``S_e`` is (B, channels, channels, bands).
        """
        out, inst = self._I, self._J
        # E[M_a conj(M_b)] = nu S_e[out_a, out_b] conj(S_R[inst_a, inst_b]) (Isserlis; the
        # output error is independent of the instruments at the true parameters)
        omega = (
            self.nu[None, :, None, None]
            * np.moveaxis(S_e[:, out[:, None], out[None, :], :], -1, 1)
            * np.moveaxis(self.S_R[inst[None, :], inst[:, None], :], -1, 0)[None]
        )
        # in correlation form with a small ridge: the instruments are nearly collinear (one road
        # drives them all), and the moments along their noise-only combination carry nothing
        d = np.sqrt(np.maximum(np.einsum('...ii->...i', omega).real, 1e-300))
        corr = omega / (d[..., :, None] * d[..., None, :])
        corr = corr + RIDGE * np.eye(len(self.pairs))
        return d[..., :, None] * np.linalg.cholesky(corr)

    def freeze_weights(self) -> None:
        """Freeze the start's weights.

        They are the output error's covariance taken as the outputs' own band powers (consistent,
        not efficient; see the module docstring).
        """
        power = self._band_mean(np.abs(self.Y) ** 2)  # (channels, bands)
        c = len(self.channels)
        S = np.zeros((1, c, c, self.bands), dtype=complex)
        S[0, np.arange(c), np.arange(c)] = power
        self.fixed = self._cholesky(S)

    def band_residuals(self, vehicle, gains: dict, batch: int = 1, fixed: bool = False) -> np.ndarray:
        """Return the whitened moments (B, bands, 2 pairs).

        Real parts, then imaginary parts, times sqrt 2 (unit variance each). ``fixed``: with the
        start's weights, else continuously updated.
        """
        E = self.errors(vehicle, gains, batch)
        moments = np.add.reduceat(
            E[:, self._I, :] * self.Y[None, self._J, :].conj(), self.starts, axis=-1
        )  # (B, pairs, bands)
        if fixed:
            if self.fixed is None:
                raise RuntimeError('the fixed weights are not set: call freeze_weights() first')
            L = self.fixed
        else:
            S_e = self._band_mean(E[:, :, None, :] * E[:, None, :, :].conj())
            L = self._cholesky(S_e)
        r = np.linalg.solve(L, np.moveaxis(moments, 1, 2)[..., None])[..., 0]
        return math.sqrt(2.0) * np.concatenate((r.real, r.imag), axis=-1)

    def predicted_seat(self, vehicle, gains: dict) -> np.ndarray:
        """Return the seat's acceleration that ``vehicle`` (scalar) gives on the measured wheel channels.

        In m/s^2 over the drive's samples (circular over the drive), as the seat IMU would read it.
        """
        f = np.fft.rfftfreq(self.n, 1.0 / self.fs)
        H = body_response(vehicle, f[1:], self.sensors, ('seat_accel',))['seat_accel']
        g = self._input_gains(gains, 1)[0]
        S = np.zeros(f.size, dtype=complex)
        S[1:] = H[0] * self.U_all[0, 1:] / g[0] + H[1] * self.U_all[1, 1:] / g[1]
        return float(gains.get('seat', 1.0)) * np.fft.irfft(S, self.n)


# -- the joint fit ----------------------------------------------------------------------------


class _Problem:
    """The road-free fit over all drives.

    ``x`` = [log factors of the parameters (p), log gains of the sensors ``gain_names``].
    """

    def __init__(self, vehicle, names, fits: list[RoadFreeFit], gain_names):
        self.vehicle, self.names, self.fits = vehicle, names, fits
        self.p, self.gain_names = len(names), tuple(gain_names)
        self.size = self.p + len(self.gain_names)
        self.evaluations = 0
        self.fixed = False

    def split(self, X, offsets=None):
        """Return the vehicle batch and gains (name -> (B,)) of the candidates X (B, size).

        ``offsets`` name -> (B,) log gains of sensors that are not fitted.
        """
        X = np.atleast_2d(X)
        gains = {name: np.exp(X[:, self.p + k]) for k, name in enumerate(self.gain_names)}
        gains.update({name: np.exp(o) for name, o in (offsets or {}).items()})
        return vehicle_batch(self.vehicle, self.names, np.exp(X[:, : self.p])), gains

    def band_residuals(self, X, offsets=None) -> list[np.ndarray]:
        X = np.atleast_2d(X)
        v, gains = self.split(X, offsets)
        self.evaluations += X.shape[0]
        return [fit.band_residuals(v, gains, X.shape[0], self.fixed) for fit in self.fits]

    def residuals_batch(self, X) -> np.ndarray:
        return np.concatenate(
            [r.reshape(r.shape[0], -1) for r in self.band_residuals(X)], axis=1
        )

    def residuals(self, x) -> np.ndarray:
        return self.residuals_batch(x[None])[0]

    def jacobian(self, x):
        X = x[None] + np.vstack([np.zeros(self.size), LOG_STEP * np.eye(self.size)])
        R = self.residuals_batch(X)
        return R[0], (R[1:] - R[0]).T / LOG_STEP

    def band_objectives(self, X, offsets=None) -> np.ndarray:
        """Each band's share of the objective (B, all bands of all drives)."""
        return np.concatenate(
            [np.sum(r**2, axis=-1) for r in self.band_residuals(X, offsets)], axis=1
        )

    def covariances(self, x, J, unfitted=()) -> tuple[np.ndarray, np.ndarray]:
        """Return the covariance of x and its derivatives with respect to the unfitted log gains.

        They are (q, q) and (q, len(unfitted)); the gains are those of the ``unfitted`` sensors.

        Covariance: the sandwich A^-1 (sum_b s_b s_b') A^-1, A the Hessian of the objective and
        s_b the bands' gradients. Derivatives: -A^-1 d^2Q/dx dg (the estimate's implicit
        function). All by central differences in one batch of candidates, taken in the
        coordinates that whiten the Gauss-Newton approximation 2 J'J (``J`` the residuals'
        Jacobian at x) with steps of :data:`HESSIAN_SCALE` there: the parameters are strongly
        correlated, and steps along the raw axes would mix large and small curvatures.
        """
        q = x.size
        lam, V = np.linalg.eigh(2.0 * J.T @ J)
        T = V / np.sqrt(np.maximum(lam, 1e-12 * lam.max()))  # x = x_hat + T z
        h, eye = HESSIAN_SCALE, np.eye(q)
        Z = [np.zeros(q)] + [s * h * eye[i] for i in range(q) for s in (1, -1)]
        pairs = [(i, j) for i in range(q) for j in range(i + 1, q)]
        Z += [s * h * (eye[i] + eye[j]) for i, j in pairs for s in (1, -1)]
        base = len(Z)
        gradient = [s * h * eye[i] for i in range(q) for s in (1, -1)]  # at each gain offset
        offsets = {name: np.zeros(base + 4 * q * len(unfitted)) for name in unfitted}
        for k, name in enumerate(unfitted):
            for m, sign in enumerate((1, -1)):
                first = base + (2 * k + m) * 2 * q
                offsets[name][first : first + 2 * q] = sign * GAIN_STEP
                Z += gradient
        Qb = self.band_objectives(x[None] + np.array(Z) @ T.T, offsets)
        Q = Qb.sum(axis=1)
        A = np.zeros((q, q))
        score = np.zeros((Qb.shape[1], q))
        for i in range(q):
            A[i, i] = (Q[1 + 2 * i] - 2 * Q[0] + Q[2 + 2 * i]) / h**2
            score[:, i] = (Qb[1 + 2 * i] - Qb[2 + 2 * i]) / (2 * h)
        k = 1 + 2 * q
        for i, j in pairs:
            # Q(z + h e_i + h e_j) + Q(z - h e_i - h e_j) - 2 Q(z) = h^2 (A_ii + A_jj + 2 A_ij)
            A[i, j] = A[j, i] = 0.5 * ((Q[k] + Q[k + 1] - 2 * Q[0]) / h**2 - A[i, i] - A[j, j])
            k += 2
        Ainv = np.linalg.pinv(A)
        mixed = np.zeros((q, len(unfitted)))
        for k in range(len(unfitted)):
            g = [Q[base + (2 * k + m) * 2 * q :][: 2 * q] for m in (0, 1)]
            grad = [(gm[0::2] - gm[1::2]) / (2 * h) for gm in g]  # dQ/dz at +- the gain step
            mixed[:, k] = (grad[0] - grad[1]) / (2 * GAIN_STEP)
        covariance = T @ (Ainv @ (score.T @ score) @ Ainv) @ T.T
        return covariance, -T @ (Ainv @ mixed)


def check_road_free_parameters(vehicle, names) -> tuple[str, ...]:
    """:func:`~ride_analysis.model_response.check_parameters`, and in the road-free model."""
    names = check_parameters(vehicle, names)
    outside = [n for n in names if n not in ROAD_FREE_PARAMETERS]
    if outside:
        raise ValueError(
            f'{", ".join(outside)}: not in the road-free model (the measured wheel motion '
            'replaces the road, the tyres and the unsprung masses; it holds '
            f'{", ".join(ROAD_FREE_PARAMETERS)}): identify it over the road the drive went over'
        )
    return names


def _checked_gain_tolerance(gain_tolerance: float | None) -> float:
    """Return the calibration of the gains not fitted (default :data:`GAIN_TOLERANCE`), 0 .. 0.5."""
    gain_tolerance = GAIN_TOLERANCE if gain_tolerance is None else float(gain_tolerance)
    if not (0.0 <= gain_tolerance < 0.5):
        raise ValueError(f'the gain tolerance must be 0 .. 0.5, got {gain_tolerance!r}')
    return gain_tolerance


def _prepare(vehicle, names, drives, band, fit_gains: bool) -> tuple[_Problem, set, list[str]]:
    """Return the joint problem over the drives, the sensors present and the drives' warnings.

    Each drive is prepared as a :class:`RoadFreeFit` over the band its rate carries.
    """
    warnings, fits = [], []
    for wd in drives:
        b, notes = checked_band(wd.drive, band, 'fit band')
        warnings += list(wd.warnings) + notes
        fits.append(RoadFreeFit(wd, b))
    present = {name for fit in fits for name in fit.sensor_names}
    gain_names = [g for g in FITTED_GAINS if g in present] if fit_gains else []
    return _Problem(vehicle, names, fits, gain_names), present, warnings


def _fit(problem: _Problem):
    """Fit the start, then the estimate, within the bounds of the factors and the gains.

    The start has its weights frozen at the outputs' own band powers, the estimate continuously
    updated weights; returns (x, residuals, Jacobian, iterations of both).
    """
    p, q = problem.p, problem.size
    g_bound = math.log(MAX_GAIN)
    bounds = (
        np.concatenate([np.full(p, -math.log(MAX_FACTOR)), np.full(q - p, -g_bound)]),
        np.concatenate([np.full(p, math.log(MAX_FACTOR)), np.full(q - p, g_bound)]),
    )
    for fit in problem.fits:
        fit.freeze_weights()
    problem.fixed = True
    x, _, _, start_iterations = levenberg_marquardt(
        problem.residuals, problem.jacobian, np.zeros(problem.size), bounds, START_ITERATIONS, TOLERANCE
    )
    problem.fixed = False
    x, r, J, iterations = levenberg_marquardt(
        problem.residuals, problem.jacobian, x, bounds, tolerance=TOLERANCE
    )
    return x, r, J, start_iterations + iterations


def identify_road_free(
    vehicle,
    drives: list[WheelDrive],
    parameters=SUSPENSION_NAMES,
    band=FIT_BAND,
    fit_gains: bool = True,
    gain_tolerance: float | None = GAIN_TOLERANCE,
) -> RoadFreeIdentification:
    """Identify ``parameters`` of ``vehicle`` from ``drives`` with their wheel channels, no road needed.

    ``vehicle`` holds the initial values; its masses and geometry are taken as given (see the module
    docstring); ``method`` 'road-free'. ``fit_gains``: fit the hub accelerometers' and the seat
    IMU's gains relative to the body IMUs. ``gain_tolerance``: the calibration (95 %, relative) of
    the gains not fitted, which ``interval_95`` includes (``interval_95_statistical`` does not).
    """
    gain_tolerance = _checked_gain_tolerance(gain_tolerance)
    t0 = time.perf_counter()
    names = check_road_free_parameters(vehicle, parameters)
    if not drives:
        raise ValueError('no drive to identify from')
    problem, present, warnings = _prepare(vehicle, names, drives, band, fit_gains)
    fits, gain_names = problem.fits, problem.gain_names
    p, q = problem.p, problem.size
    timing = {'read_and_prepare_s': time.perf_counter() - t0}
    x, r, J, iterations = _fit(problem)
    timing['fit_s'] = time.perf_counter() - t0 - timing['read_and_prepare_s']
    unfitted = [name for name in SENSOR_NAMES if name in present and name not in gain_names]
    statistical, sensitivity = problem.covariances(x, J, unfitted)
    spread = (gain_tolerance / Z_95) ** 2
    covariance = statistical + spread * sensitivity @ sensitivity.T
    timing['intervals_s'] = time.perf_counter() - t0 - sum(timing.values())

    factors = np.exp(x[:p])
    identified = checked_vehicle(vehicle, names, factors)
    estimate = {n: float(getattr(identified, n)) for n in names}
    interval, log_sd = intervals(names, estimate, covariance)
    interval_statistical, log_sd_statistical = intervals(names, estimate, statistical)
    warnings += correlation_warnings(names, statistical)
    statistic = fit_statistic(r, q, warnings)
    sensor_gain, gains = sensor_gains(problem, x, statistical, warnings)

    # per channel residual, per drive the seat a_w of test, identified and initial vehicle
    v_id = scaled_vehicle(vehicle, names, factors)
    residual, per_drive = drive_reports(fits, r, vehicle, v_id, gains)
    seat_aw = seat_aw_summary(per_drive)
    return RoadFreeIdentification(
        method='road-free',
        method_description=(
            'road-free: the body and seat channels fitted to the measured wheel motion through '
            'the suspension (frequency-domain instrumental variables, continuously updated '
            'weights; consistent under noise on every channel)'
        ),
        less_accurate=False,
        **result_head(vehicle, names, factors, estimate, interval, log_sd),
        interval_95_statistical=interval_statistical,
        log_sd_statistical=log_sd_statistical,
        gain_tolerance=gain_tolerance,
        # the sensors read g times the truth; the fit divided by g: the effect is the opposite
        gain_sensitivity={
            n: {c: -float(sensitivity[i, k]) for k, c in enumerate(unfitted)}
            for i, n in enumerate(names)
        },
        wheel_sensors={
            axle: sorted({wd.sensors[axle] for wd in drives}) for axle in AXLES
        },
        sensor_gain=sensor_gain,
        residual=residual,
        fit_statistic=statistic,
        seat_aw=seat_aw,
        seat_aw_note='identified and initial: the seat the model gives on the measured wheel motion',
        drives=per_drive,
        band_hz=list(fits[0].band),
        band_width_hz=float(fits[0].sizes[0] * fits[0].fs / fits[0].n),
        iterations=iterations,
        evaluations=problem.evaluations,
        elapsed_s=time.perf_counter() - t0,
        timing_s=timing,
        warnings=warnings,
        identified_vehicle=identified,
    )
