"""Identification over the measured road.

The output-error fit of the drives' time histories in the frequency domain (see
:mod:`.identification`): each drive prepared as a :class:`DriveFit`, the joint problem over the
parameters and one time shift per drive, the rounds of Levenberg-Marquardt with reweighting and
realignment, and the per-drive report.
"""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np

from halfcar_model.vehicle import SUSPENSION_NAMES

from .drive_start import front_input, locate, simulate_over
from .identification import FIT_BAND, RoadIdentification, result_head, seat_aw_summary
from .least_squares import (
    LOG_STEP,
    correlation_warnings,
    intervals,
    levenberg_marquardt,
    sandwich_covariance,
)
from .measured_drive import CHANNELS, MeasuredDrive
from .model_response import (
    IMAGES,
    MAX_FACTOR,
    aw_wk,
    check_parameters,
    checked_vehicle,
    moving_mean,
    sampled_frequency_response,
    scaled_vehicle,
    vehicle_batch,
)
from .spectra import checked_band, welch_segment

#: Coherence is capped here so that a noise-free drive still has finite weights.
COHERENCE_CAP = 1.0 - 1e-6
#: Forward-difference step of a drive's time shift, samples.
SHIFT_STEP = 1e-3
#: Time shifts above this (samples) re-read the drive's input at the refined start.
REALIGN_SAMPLES = 0.02
#: Rounds of the fit: the images' reference vehicle, the weights and the drives' starts are
#: updated between them.
MAX_ROUNDS = 6
#: Bandwidth over which the residual's power is averaged into the noise of a line, Hz.
REWEIGHT_HZ = 0.5
#: ... until the parameters move less than this (log) in a round.
ROUND_TOLERANCE = 1e-4


class DriveFit:
    """A measured drive over a known road, prepared for the output-error fit.

    It holds the road input's spectrum over the fit band, the windowed measured spectra there, and
    the per-line noise from the H1 coherence.

    The model's windowed spectrum. With y = h * q (the sampled model's impulse response and the
    road under the front wheel, the linear convolution including the road before the drive),
    the Hann-windowed DFT of y over the drive's n samples is, to the window's edges,

        Y_w(k) = 1/2 H(k) Q(k) - 1/4 H(k-1) Q(k-1) - 1/4 H(k+1) Q(k+1),

    the Hann kernel applied to H Q, with Q the plain DFT of the input over the drive and H the
    sampled frequency response at the DFT lines k fs / n (the Hann window is a three-term
    cosine). What this leaves out is the circular wrap at the drive's ends, where the window is
    nearly zero; removing the straight line from the input's first to its last sample (a ramp
    gives no acceleration) makes the input periodic there, and then the form is within 1e-4 of
    the windowed linear convolution (a test checks it against the time-domain simulation). One
    evaluation of a candidate is then the frequency response on the fit lines and three
    products: a batch of candidates is one broadcast call.

    The FOH images of the model (:func:`~.model_response.sampled_frequency_response`, the orders m != 0) matter
    only near and above the fit band's top and change little with the parameters: they are
    taken from a reference vehicle (:meth:`set_reference`, the fit's current estimate, updated
    until it no longer moves), the central term from each candidate.
    """

    def __init__(
        self, drive: MeasuredDrive, road, front_start_m: float, band, channels, reference=None
    ):
        import scipy.fft
        import scipy.signal

        self.drive, self.band, self.channels = drive, band, tuple(channels)
        self.outputs = tuple(CHANNELS[c][0] for c in self.channels)
        self.front_start_m = float(front_start_m)
        fs, n = drive.fs, drive.samples
        self.fs, self.n, self.speed = fs, n, drive.speed
        q, _ = front_input(road, drive.speed, fs, front_start_m, n, 0)
        self.q_window = q
        ramp = q[0] + (q[-1] - q[0]) * np.arange(n) / (n - 1)
        f = np.fft.rfftfreq(n, 1.0 / fs)
        self.lines = np.flatnonzero((f >= band[0]) & (f <= band[1]))
        if self.lines.size < 8 or self.lines[0] < 1 or self.lines[-1] + 1 >= f.size:
            raise ValueError(
                f'{drive.path}: the fit band {band[0]:g}-{band[1]:g} Hz holds too few lines'
            )
        self.f = f[self.lines]
        around = np.concatenate(([self.lines[0] - 1], self.lines, [self.lines[-1] + 1]))
        self.f_around = f[around]
        self.Q = scipy.fft.rfft(q - ramp)[around]
        window = scipy.signal.windows.hann(n, sym=False)
        y = np.stack([drive.accel[c] for c in self.channels])
        self.Y = scipy.fft.rfft(window * (y - y.mean(axis=1, keepdims=True)), axis=1)[
            :, self.lines
        ]
        self._noise(y, welch_segment(drive, band), float(np.sum(window**2)))
        self.images: np.ndarray | None = None
        if reference is not None:
            self.set_reference(reference)

    def set_reference(self, vehicle):
        """Take the FOH images (orders m != 0) from ``vehicle`` (scalar parameters)."""
        orders = [m for m in range(-IMAGES, IMAGES + 1) if m]
        H = sampled_frequency_response(
            vehicle, self.f_around, self.speed, self.fs, self.outputs, orders=orders
        )
        self.images = np.stack([np.broadcast_to(H[o], self.f_around.shape) for o in self.outputs])

    def _noise(self, y, segment, window_power):
        """Return H1 = S_qy / S_qq, the coherence per channel and the noise std per fit line.

        Both come from Welch over the first differences of input and output (the same filter on
        both leaves H1 and gamma^2 as they are and whitens the road's steep spectrum); the noise std
        per fit line is sqrt(S_yy (1 - gamma^2) fs/2 sum w^2), the expected |DFT| of the
        unexplained part.
        """
        import scipy.signal

        kw = dict(fs=self.fs, window='hann', nperseg=segment, detrend='constant')
        dq = np.diff(self.q_window)
        fw, Sqq = scipy.signal.welch(dq, **kw)
        scale = self.fs / 4 * window_power  # per real component: half the complex line power
        sigma, h1, coherence = [], [], []
        for row in y:
            dy = np.diff(row)
            _, Sdd = scipy.signal.welch(dy, **kw)
            _, Sqy = scipy.signal.csd(dq, dy, **kw)
            _, Syy = scipy.signal.welch(row, **kw)
            with np.errstate(divide='ignore', invalid='ignore'):
                g2 = np.clip(np.abs(Sqy) ** 2 / (Sqq * Sdd), 0.0, COHERENCE_CAP)
                h1.append(Sqy / Sqq)
            g2 = np.nan_to_num(g2)
            coherence.append(g2)
            noise = np.maximum(Syy * (1.0 - g2), 1e-30)
            sigma.append(
                np.sqrt(
                    np.exp(np.interp(np.log(self.f), np.log(np.maximum(fw, 1e-12)), np.log(noise)))
                    * scale
                )
            )
        self.sigma = np.stack(sigma)
        self.weights = 'coherence'
        inside = (fw >= self.band[0]) & (fw <= self.band[1])
        self.welch_f = fw[inside]
        self.h1 = np.stack(h1)[:, inside]
        self.coherence = np.stack(coherence)[:, inside]

    def spectra(self, vehicle, shifts=None) -> np.ndarray:
        """Return the model's windowed spectra over the fit lines for a vehicle batch.

        The vehicle's values are arrays (B, 1) or scalars; the result is (B, channels, lines), m/s^2
        per DFT line; ``shifts`` (B,) delays the model by that many samples.
        """
        if self.images is None:
            scalar = {
                k: float(np.ravel(x)[0])
                for k, x in dataclasses.asdict(vehicle).items()
                if np.ndim(x)
            }
            self.set_reference(vehicle.replace(**scalar) if scalar else vehicle)
        H = sampled_frequency_response(
            vehicle, self.f_around, self.speed, self.fs, self.outputs, orders=[0]
        )
        H = (
            np.stack(
                [
                    np.broadcast_to(
                        H[o], np.broadcast_shapes(np.shape(H[o]), (1, self.f_around.size))
                    )
                    for o in self.outputs
                ],
                axis=-2,
            )
            + self.images
        )  # (B, ch, lines + 2)
        if shifts is not None:
            H = H * np.exp(
                -2j
                * np.pi
                * np.asarray(shifts, dtype=float)[:, None, None]
                * self.f_around
                / self.fs
            )
        HQ = H * self.Q
        return 0.5 * HQ[..., 1:-1] - 0.25 * (HQ[..., :-2] + HQ[..., 2:])

    def reweight(self, vehicle, shift: float = 0.0):
        """Set the weights from the fit itself.

        The noise per line is the residual's power spectrum against ``vehicle`` (scalar parameters),
        averaged over :data:`REWEIGHT_HZ` around each line. It replaces the coherence estimate,
        whose Welch bias floor (its segments are short) makes the strongest lines look noisier than
        they are.
        """
        E = self.Y - self.spectra(vehicle, [shift])[0]
        width = max(9, 2 * int(round(REWEIGHT_HZ * self.n / self.fs / 2)) + 1)
        power = moving_mean(np.abs(E) ** 2, width)
        self.sigma = np.sqrt(np.maximum(power, 1e-30 * np.max(power)) / 2)  # per real component
        self.weights = 'residual'

    def residuals(self, vehicle, shifts=None) -> np.ndarray:
        """Weighted residuals (B, 2 channels lines): real parts, then imaginary parts."""
        r = (self.Y - self.spectra(vehicle, shifts)) / self.sigma
        r = r.reshape(r.shape[0], -1)
        return np.concatenate((r.real, r.imag), axis=1)


class _OutputError:
    """The joint output-error problem: x = [log factors (p), time shifts per drive (samples)]."""

    def __init__(self, vehicle, names, fits: list[DriveFit]):
        self.vehicle, self.names, self.fits = vehicle, names, fits
        self.p = len(names)
        self.evaluations = 0

    def _split(self, x):
        return np.exp(x[: self.p]), x[self.p :]

    def residuals(self, x) -> np.ndarray:
        factors, shifts = self._split(x)
        v = vehicle_batch(self.vehicle, self.names, factors[None])
        self.evaluations += 1
        return np.concatenate(
            [fit.residuals(v, [shifts[j]])[0] for j, fit in enumerate(self.fits)]
        )

    def jacobian(self, x):
        """Return the residuals and their forward-difference Jacobian.

        Per drive one batch of the base, the p parameter steps and that drive's shift step.
        """
        p, D = self.p, len(self.fits)
        steps = np.vstack([np.zeros(p), LOG_STEP * np.eye(p), np.zeros(p)])
        factors = np.exp(x[:p] + steps)
        v = vehicle_batch(self.vehicle, self.names, factors)
        self.evaluations += p + 2
        rows, cols = [], []
        for j, fit in enumerate(self.fits):
            shifts = np.full(p + 2, x[p + j])
            shifts[-1] += SHIFT_STEP
            R = fit.residuals(v, shifts)
            Jj = np.zeros((R.shape[1], p + D))
            Jj[:, :p] = (R[1 : p + 1] - R[0]).T / LOG_STEP
            Jj[:, p + j] = (R[-1] - R[0]) / SHIFT_STEP
            rows.append(R[0])
            cols.append(Jj)
        return np.concatenate(rows), np.vstack(cols)

    def blocks(self):
        out, start = [], 0
        for fit in self.fits:
            for _ in range(2):  # real parts, imaginary parts
                for _ in fit.channels:
                    out.append((start, fit.lines.size))
                    start += fit.lines.size
        return out


def _prepare(vehicle, road, drives, band):
    """Locate each drive on the road and prepare it for the fit.

    Returns (fits, starts, the initial vehicle's seat accelerations over the whole road, warnings).
    """
    warnings, fits, starts, initial_seat = [], [], [], []
    for d in drives:
        b, notes = checked_band(d, band, 'fit band')
        warnings += list(d.warnings) + notes
        sim, start, notes = locate(d, vehicle, road)
        warnings += notes
        starts.append(start)
        initial_seat.append(sim.ride.outputs['seat_accel'])
        fits.append(DriveFit(d, road, start.front_start_m, b, d.channels))
    return fits, starts, initial_seat, warnings


def _fit_rounds(problem: _OutputError, road, fits: list[DriveFit]):
    """Run the rounds of the fit.

    The images' reference vehicle, the weights and the drives' starts are updated between them;
    returns (x, residuals, Jacobian, iterations, rounds); ``fits`` realigned in place.
    """
    vehicle, names = problem.vehicle, problem.names
    p, D = len(names), len(fits)
    bounds = (
        np.concatenate([np.full(p, -math.log(MAX_FACTOR)), np.full(D, -4.0)]),
        np.concatenate([np.full(p, math.log(MAX_FACTOR)), np.full(D, 4.0)]),
    )
    x = np.zeros(p + D)
    iterations = rounds = 0
    for rounds in range(1, MAX_ROUNDS + 1):
        reference = scaled_vehicle(vehicle, names, np.exp(x[:p]))
        for fit in fits:
            fit.set_reference(reference)
        before = x.copy()
        x, r, J, its = levenberg_marquardt(problem.residuals, problem.jacobian, x, bounds)
        iterations += its
        moved = [j for j in range(D) if abs(x[p + j]) > REALIGN_SAMPLES]
        for j in moved:  # read the road again at the refined start
            fit = fits[j]
            fits[j] = DriveFit(
                fit.drive,
                road,
                fit.front_start_m - x[p + j] * fit.speed / fit.fs,
                fit.band,
                fit.channels,
                reference,
            )
            x[p + j] = 0.0
        if rounds == 1 or moved:  # the next round weighs by the residual's spectrum
            current = scaled_vehicle(vehicle, names, np.exp(x[:p]))
            for j, fit in enumerate(fits):
                if rounds == 1 or j in moved:
                    fit.set_reference(current)
                    fit.reweight(current, x[p + j])
        elif np.max(np.abs(x[:p] - before[:p])) < ROUND_TOLERANCE:
            break
    if moved:
        r, J = problem.jacobian(x)
    return x, r, J, iterations, rounds


def _drive_report(fit: DriveFit, start, shift: float, vehicle, identified, v_id, road, initial_seat):
    """Return one drive's part of the result.

    Also its per-channel squared error and energy of the identified model's spectra.
    """
    Ym = fit.spectra(v_id, [shift])[0]
    sims = {
        'identified': simulate_over(identified, road, fit.drive).ride.outputs['seat_accel'],
        'initial': initial_seat,
    }
    residual, sums = {}, {}
    for i, c in enumerate(fit.channels):
        e, m = (
            float(np.sum(np.abs(fit.Y[i] - Ym[i]) ** 2)),
            float(np.sum(np.abs(fit.Y[i]) ** 2)),
        )
        sums[c] = (e, m)
        residual[c] = math.sqrt(e / m) if m > 0 else math.nan
    Hm = sampled_frequency_response(identified, fit.welch_f, fit.speed, fit.fs, fit.outputs)
    report = {
        **fit.drive.describe(),
        'start': start.moved_to(vehicle, fit.speed, fit.fs, fit.front_start_m).as_dict(),
        'time_shift_s': float(shift / fit.fs),
        'fit_lines': int(fit.lines.size),
        'residual': residual,
        'seat_aw': {
            'test': aw_wk(fit.drive.accel['seat'], fit.fs),
            **{
                key: aw_wk(x[start.lag : start.lag + fit.drive.samples], fit.fs)
                for key, x in sims.items()
            },
        },
        'h1': {
            'freq_hz': fit.welch_f,
            **{
                c: {
                    'abs': np.abs(fit.h1[i]),
                    'coherence': fit.coherence[i],
                    'model_abs': np.abs(Hm[fit.outputs[i]]),
                }
                for i, c in enumerate(fit.channels)
            },
        },
    }
    return report, sums


def identify(
    vehicle, road, drives: list[MeasuredDrive], parameters=SUSPENSION_NAMES, band=FIT_BAND
) -> RoadIdentification:
    """Identify ``parameters`` of ``vehicle`` from ``drives`` over the processed profile ``road``.

    ``vehicle`` holds the initial values; see :mod:`.identification`.
    """
    t0 = time.perf_counter()
    names = check_parameters(vehicle, parameters)
    fits, starts, initial_seat, warnings = _prepare(vehicle, road, drives, band)
    timing = {'start_and_input_s': time.perf_counter() - t0}
    problem = _OutputError(vehicle, names, fits)
    x, r, J, iterations, rounds = _fit_rounds(problem, road, fits)
    p, D = len(names), len(fits)
    timing['fit_s'] = time.perf_counter() - t0 - timing['start_and_input_s']
    factors = np.exp(x[:p])
    identified = checked_vehicle(vehicle, names, factors)
    dof = max(r.size - (p + D), 1)
    s2 = float(r @ r) / dof
    covariance = sandwich_covariance(J, problem.blocks(), s2)
    estimate = {n: float(getattr(identified, n)) for n in names}
    interval, log_sd = intervals(names, estimate, covariance)
    warnings += correlation_warnings(names, covariance)

    # per-channel residual and the a_w of test, identified and initial vehicle
    v_id = vehicle_batch(vehicle, names, factors[None])
    channels = tuple(dict.fromkeys(c for f in fits for c in f.channels))
    num = {c: 0.0 for c in channels}
    den = {c: 0.0 for c in channels}
    per_drive = []
    for j, (fit, start) in enumerate(zip(fits, starts)):
        report, sums = _drive_report(fit, start, x[p + j], vehicle, identified, v_id, road, initial_seat[j])
        for c, (e, m) in sums.items():
            num[c] += e
            den[c] += m
        per_drive.append(report)
    seat_aw = seat_aw_summary(per_drive)
    return RoadIdentification(
        method='road',
        method_description=(
            'measured road: output-error fit of the time histories (frequency domain; lines '
            'weighted by '
            'the H1 coherence, then by the residual)'
        ),
        less_accurate=False,
        **result_head(vehicle, names, factors, estimate, interval, log_sd),
        residual={c: math.sqrt(num[c] / den[c]) if den[c] > 0 else math.nan for c in channels},
        seat_aw=seat_aw,
        drives=per_drive,
        band_hz=list(fits[0].band),
        chi2_per_line=s2,
        weights=fits[0].weights,
        iterations=iterations,
        rounds=rounds,
        evaluations=problem.evaluations,
        elapsed_s=time.perf_counter() - t0,
        timing_s=timing,
        warnings=warnings,
        identified_vehicle=identified,
    )
