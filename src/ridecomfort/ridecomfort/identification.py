"""Identifying vehicle parameters from measured drives (``ridecomfort identify``).

**Over the measured road** (the profile the drive went over is known): the road is a known
input. For each drive, where it starts on the profile is found by cross-correlation
(:func:`ridecomfort.validation.find_start`); the road under the front wheel is then read from
the profile at the drive's samples. The fit is an output-error fit of the time histories, done
in the frequency domain:

* the model is the *sampled* half-car, :func:`sampled_frequency_response`: the batched
  frequency response of :func:`halfcar_model.frequency.frequency_response` (the closed form
  the optimiser evaluates, here over a batch of candidate vehicles at once) with the rear
  wheel's input delayed by L/v, as the suite's simulation samples it (road held piecewise
  linear between samples: each line sums the FOH images, sinc^2 weighted; the rear delay
  interpolated linearly between samples);
* measured and modelled channels are windowed alike (one Hann window over the whole drive; the
  model's windowed spectrum in closed form, :class:`DriveFit`) and compared line by line over
  the fit band (default 0.5-30 Hz). Windowing both the same way leaves no leakage bias (a
  Welch H1 estimate with 8 s segments is biased by several per cent at the body modes: the
  rear wheel's delay and the impulse response's length are not short against the segment);
  a drive of the suite's simulation is reproduced to 1e-4;
* each line is weighted by its noise: in the first round the noise the H1 estimate leaves
  unexplained (the Welch coherence gamma^2 of the road input with each channel gives the noise
  PSD S_yy (1 - gamma^2)), so lines where the road does not explain the measurement (sensor
  noise, road content the profile does not resolve) count less; from the second round the
  residual's own power spectrum, averaged over 0.5 Hz (a two-step weighted fit: the Welch
  coherence of short segments has a bias floor that makes the strongest lines look noisier
  than they are). The H1 estimates (cross-spectrum / input auto-spectrum) and their coherence
  are part of the result;
* Levenberg-Marquardt in the logarithms of the parameters, with a time shift per drive
  (sub-sample alignment of the drive on the profile; the drive's input is re-read at the
  refined start when the shift exceeds 2 % of a sample). The Jacobian is by forward
  differences, all candidates of one step in one batched evaluation;
* the approximate 95 % interval of each parameter is from the Jacobian at the optimum: the
  covariance ``s^2 A^-1 B A^-1`` (A = J'J; B accounts for the correlation of adjacent
  Hann-windowed lines, -2/3 and 1/6; s^2 = chi^2 / (lines - parameters)). It is statistical
  only: a sensor's gain error, a speed error or a nonlinearity bias the estimate beyond it.

**Only the road's class is known** (``--road iso:C``): the response PSDs (Welch, sixth-octave
band means over the fit band) are fitted in log magnitude to the model's |H|^2 G_q with one
free road-level factor shared by the drives. The road's true spectrum (its shape and its
random deviations from the class) is not known, so this is less accurate; the result says so.

Every parameter of the vehicle table with a mass, inertia, stiffness or damping unit can be
identified (default: the four suspension values); geometry cannot.
"""

from __future__ import annotations

import dataclasses
import math
import time
from typing import TYPE_CHECKING

import numpy as np

from halfcar_model.frequency import frequency_response
from halfcar_model.vehicle import (
    PARAMETER_NAMES,
    SPECS,
    SUSPENSION_NAMES,
    check_damped,
    check_value,
)

if TYPE_CHECKING:
    from halfcar_model.vehicle import Vehicle

from .validation import (
    CHANNELS,
    MeasuredDrive,
    find_start,
    front_input,
    simulate_over,
    welch_segment,
)

#: Default fit band, Hz: the body, seat and wheel modes with margin; above it a real vehicle
#: has structural modes and the road profile no content.
FIT_BAND = (0.5, 30.0)
#: FOH images summed on each side of a line (3: the fit of a simulated drive is exact to 1e-4).
IMAGES = 3
#: Coherence is capped here so that a noise-free drive still has finite weights.
COHERENCE_CAP = 1.0 - 1e-6
#: Forward-difference steps: log parameter, and time shift (samples).
LOG_STEP = 1e-6
SHIFT_STEP = 1e-3
#: Correlation of adjacent (1, 2 apart) lines of a Hann-windowed DFT of white noise.
HANN_LINE_CORRELATION = (-2.0 / 3.0, 1.0 / 6.0)
#: A parameter may move by at most this factor from its initial value.
MAX_FACTOR = 20.0
#: Units of the parameters that can be identified.
IDENTIFIABLE_UNITS = ('kg', 'kg m^2', 'N/m', 'N s/m')
#: Time shifts above this (samples) re-read the drive's input at the refined start.
REALIGN_SAMPLES = 0.02
#: Rounds of the fit: the images' reference vehicle, the weights and the drives' starts are
#: updated between them.
MAX_ROUNDS = 6
#: Bandwidth over which the residual's power is averaged into the noise of a line, Hz.
REWEIGHT_HZ = 0.5
#: ... until the parameters move less than this (log) in a round.
ROUND_TOLERANCE = 1e-4
Z_95 = 1.959963984540054


# -- the sampled model ----------------------------------------------------------------------------



@dataclasses.dataclass(frozen=True, kw_only=True)
class Identification:
    """What every identification method finds; :meth:`as_dict` is the ``ridecomfort identify
    --json`` document (before the verb's own keys), keys in the order of the fields, the
    method's fields after these.

    Attributes
    ----------
    method : str
        ``'road'`` (over the measured road or its class) or ``'road-free'``.
    method_description : str
        The method in a sentence.
    less_accurate : bool
        True when only the road class was known.
    parameters : list of str
        The vehicle parameters identified (:data:`halfcar_model.vehicle.PARAMETER_NAMES`).
    identified, initial : dict
        Parameter name -> identified / initial value (SI: N/m, N s/m, kg, kg m^2).
    interval_95 : dict
        Parameter name -> [low, high], the 95 % interval (SI).
    change_percent : dict
        Parameter name -> identified / initial - 1, %.
    log_sd : dict
        Parameter name -> standard deviation of the natural logarithm of the estimate.
    identified_vehicle : Vehicle
        The initial vehicle with the identified values (not in :meth:`as_dict`).
    """

    method: str
    method_description: str
    less_accurate: bool
    parameters: list[str]
    identified: dict[str, float]
    interval_95: dict[str, list[float]]
    initial: dict[str, float]
    change_percent: dict[str, float]
    log_sd: dict[str, float]
    identified_vehicle: Vehicle = dataclasses.field(repr=False, metadata={'json': False})

    def as_dict(self) -> dict:
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self) if f.metadata.get('json', True)}


@dataclasses.dataclass(frozen=True, kw_only=True)
class RoadIdentification(Identification):
    """The output-error fit over the measured road (:func:`identify`).

    Attributes
    ----------
    residual : dict
        Channel -> relative RMS spectral residual (|test - model| / |test|), over all drives.
    seat_aw : dict
        ``test``, ``identified``, ``initial``: seat a_w, m/s^2 (a list per drive if several).
    drives : list of dict
        Per drive: the drive, its start on the road, time shift s, fit lines, residual, seat
        a_w, and the H1 estimates (``freq_hz``; per channel ``abs``, ``coherence``, ``model_abs``).
    band_hz : list of float
        The fit band, Hz.
    chi2_per_line : float
        Weighted residual sum of squares per degree of freedom.
    weights : dict
        The first drive's line weights.
    iterations, rounds, evaluations : int
        Levenberg-Marquardt iterations, weighting rounds, model evaluations.
    elapsed_s : float
        Wall time, s.
    timing_s : dict
        ``start_and_input_s``, ``fit_s``: wall time of the parts, s.
    warnings : list of str
        What the user should know about the inputs and the fit.
    """

    residual: dict[str, float]
    seat_aw: dict
    drives: list[dict]
    band_hz: list[float]
    chi2_per_line: float
    weights: dict
    iterations: int
    rounds: int
    evaluations: int
    elapsed_s: float
    timing_s: dict[str, float]
    warnings: list[str]


@dataclasses.dataclass(frozen=True, kw_only=True)
class ClassIdentification(Identification):
    """The fit of response PSDs with one free road level when only the road class is known
    (:func:`identify_class_only`).

    Attributes
    ----------
    residual : dict
        Channel -> RMS of the band-mean PSD error, dB (``residual_unit``).
    residual_unit : str
        The unit of ``residual``.
    road_level_factor : float
        The fitted road level over the class's nominal one.
    noise_floor_psd : dict
        Channel -> fitted white noise floor, (m/s^2)^2/Hz.
    road : dict
        ``iso_class``, the ``nominal`` and the ``fitted`` spectrum.
    seat_aw : dict
        ``test``, ``identified``, ``initial`` seat a_w, m/s^2 (a list per drive if several).
    seat_aw_note : str
        How ``identified`` and ``initial`` are computed.
    drives : list of dict
        Per drive: the drive, ``residual_db``, ``seat_aw``.
    band_hz : list of float
        The fit band, Hz.
    chi2_per_band : float
        Residual sum of squares per degree of freedom, dB^2.
    iterations : int
        Levenberg-Marquardt iterations.
    elapsed_s : float
        Wall time, s.
    warnings : list of str
        What the user should know about the inputs and the fit.
    """

    residual: dict[str, float]
    residual_unit: str
    road_level_factor: float
    noise_floor_psd: dict[str, float]
    road: dict
    seat_aw: dict
    seat_aw_note: str
    drives: list[dict]
    band_hz: list[float]
    chi2_per_band: float
    iterations: int
    elapsed_s: float
    warnings: list[str]


def sampled_frequency_response(
    vehicle, freq_hz, speed: float, fs: float, outputs, images: int = IMAGES, orders=None
) -> dict:
    """Frequency response (per metre of front-wheel road *samples*) of the outputs of a ride
    sampled at ``fs`` (Hz), as the suite's simulation computes it: the road piecewise linear
    between samples (first-order hold: the continuous response H(f + m fs) weighted by
    sinc^2((f + m fs) / fs), summed over the images m = -``images`` ... ``images``, or over
    ``orders``) and the rear wheel's input the front's delayed by D = L fs / v samples,
    interpolated linearly between them. ``vehicle`` may hold arrays (a batch of candidates,
    broadcasting against ``freq_hz``)."""
    from road_profile.wheel_inputs import delay_samples

    f = np.asarray(freq_hz, dtype=float)
    D = delay_samples(float(vehicle.wheelbase), speed, fs)
    whole, frac = int(math.floor(D)), D - math.floor(D)
    z = np.exp(-2j * np.pi * f / fs)
    rear = z**whole * ((1.0 - frac) + frac * z)
    # all images in one broadcast call: an image axis before the lines, on the vehicle's arrays too
    orders = np.arange(-images, images + 1) if orders is None else np.asarray(orders, dtype=float)
    fm = f[..., None, :] + fs * orders[:, None]
    batch = vehicle.replace(
        **{
            name: np.asarray(value)[..., None]
            for name, value in dataclasses.asdict(vehicle).items()
            if np.ndim(value)
        }
    )
    H = frequency_response(batch, fm, inputs=(1.0, rear[..., None, :]), outputs=outputs)
    hold = np.sinc(fm / fs) ** 2
    return {name: np.sum(H[name] * hold, axis=-2) for name in outputs}


def check_parameters(vehicle, names) -> tuple[str, ...]:
    """The parameters to identify, checked: in the vehicle table, of an identifiable unit, and
    with a positive initial value (they are fitted in logarithms)."""
    names = tuple(dict.fromkeys(n.strip() for n in names if n.strip()))
    if not names:
        raise ValueError('no parameter to identify')
    unknown = [n for n in names if n not in SPECS]
    if unknown:
        raise ValueError(
            f'{", ".join(unknown)}: not in the vehicle table (parameters: '
            f'{", ".join(PARAMETER_NAMES)})'
        )
    for name in names:
        spec = SPECS[name]
        if spec.unit not in IDENTIFIABLE_UNITS:
            raise ValueError(
                f'{name} ({spec.unit}) is geometry, which identify does not fit; choose masses, '
                'inertia, stiffnesses or dampings'
            )
        if not float(getattr(vehicle, name)) > 0:
            raise ValueError(
                f'{name} is {float(getattr(vehicle, name)):g} in the vehicle file: identify needs '
                'a positive initial value (it fits logarithms)'
            )
    return names


def scaled_vehicle(vehicle, names, factors):
    """``vehicle`` with ``names`` multiplied by ``factors`` (p,): scalar parameters."""
    return vehicle.replace(
        **{name: float(getattr(vehicle, name)) * float(f) for name, f in zip(names, factors)}
    )


def vehicle_batch(vehicle, names, factors):
    """``vehicle`` with ``names`` multiplied by ``factors`` (B, p): a vehicle of (B, 1) arrays."""
    factors = np.atleast_2d(factors)
    return vehicle.replace(
        **{
            name: (float(getattr(vehicle, name)) * factors[:, i])[:, None]
            for i, name in enumerate(names)
        }
    )


# -- one drive, ready for the output-error fit ----------------------------------------------------


def moving_mean(x, width: int) -> np.ndarray:
    """Centred moving mean over ``width`` (odd) samples along the last axis, the ends padded
    with the end values."""
    half = width // 2
    padded = np.concatenate(
        (np.repeat(x[..., :1], half, axis=-1), x, np.repeat(x[..., -1:], half, axis=-1)), axis=-1
    )
    c = np.cumsum(padded, axis=-1)
    c = np.concatenate((np.zeros(c.shape[:-1] + (1,)), c), axis=-1)
    return (c[..., width:] - c[..., :-width]) / width


class DriveFit:
    """A measured drive over a known road, prepared for the output-error fit: the road input's
    spectrum over the fit band, the windowed measured spectra there, and the per-line noise
    from the H1 coherence.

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

    The FOH images of the model (:func:`sampled_frequency_response`, the orders m != 0) matter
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
        self.images = None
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
        """H1 = S_qy / S_qq and the coherence per channel (Welch, the first differences of input
        and output: the same filter on both leaves H1 and gamma^2 as they are and whitens the
        road's steep spectrum), and the noise std per fit line, sqrt(S_yy (1 - gamma^2) fs/2
        sum w^2), the expected |DFT| of the unexplained part."""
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
        """The model's windowed spectra over the fit lines for a vehicle batch (arrays (B, 1) or
        scalars): (B, channels, lines), m/s^2 per DFT line; ``shifts`` (B,) delays the model by
        that many samples."""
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
        """Weights from the fit itself: the noise per line is the residual's power spectrum
        against ``vehicle`` (scalar parameters), averaged over :data:`REWEIGHT_HZ` around each
        line. It replaces the coherence estimate, whose Welch bias floor (its segments are short)
        makes the strongest lines look noisier than they are."""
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


# -- Levenberg-Marquardt --------------------------------------------------------------------------


def levenberg_marquardt(
    residuals, jacobian, x0, bounds, max_iterations: int = 60, tolerance: float = 1e-9
):
    """Minimise ``|r(x)|^2``: ``residuals(x) -> r``, ``jacobian(x) -> (r, J)``; x clipped to
    ``bounds`` (low, high arrays). Stops when a step is below ``tolerance`` or the linearised
    model promises less than 1e-12 of the cost. Returns (x, r, J, iterations)."""
    x = np.clip(np.asarray(x0, dtype=float), *bounds)
    r, J = jacobian(x)
    cost = float(r @ r)
    lam = 1e-4
    iterations = 0
    for iterations in range(1, max_iterations + 1):
        A = J.T @ J
        g = J.T @ r
        d = np.maximum(np.diag(A), 1e-300)
        improved = converged = False
        for _ in range(16):
            step = np.clip(x - np.linalg.solve(A + lam * np.diag(d), g), *bounds) - x
            promised = -(2.0 * g @ step + step @ A @ step)
            if np.max(np.abs(step)) < tolerance or promised <= 1e-12 * cost:
                converged = True
                break
            r_trial = residuals(x + step)
            c_trial = float(r_trial @ r_trial)
            if c_trial < cost:
                improved = True
                break
            lam *= 10.0
        if converged or not improved:
            break
        x, lam = x + step, max(lam / 10.0, 1e-12)
        if np.max(np.abs(step)) < 1e3 * tolerance:  # converged: keep the last Jacobian
            r = r_trial
            break
        r, J = jacobian(x)
        cost = float(r @ r)
    return x, r, J, iterations


def sandwich_covariance(J, blocks, s2: float) -> np.ndarray:
    """``s2 A^-1 B A^-1`` with A = J'J and B = J' C J, C the line correlation of a Hann window
    within each block (``blocks``: (start, length) of consecutive lines in J's rows)."""
    A = J.T @ J
    B = A.copy()
    for start, length in blocks:
        Jb = J[start : start + length]
        for lag, rho in enumerate(HANN_LINE_CORRELATION, start=1):
            if length > lag:
                cross = Jb[:-lag].T @ Jb[lag:]
                B += rho * (cross + cross.T)
    Ainv = np.linalg.pinv(A)
    return s2 * Ainv @ B @ Ainv


# -- identify over the measured road --------------------------------------------------------------


def _aw(x, fs) -> float:
    from comfort_eval.evaluator import evaluate

    return float(evaluate(x, fs, 'Wk').aw)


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
        """Residuals and their forward-difference Jacobian: per drive one batch of the base, the
        p parameter steps and that drive's shift step."""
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


def refined_start(start, fit: DriveFit, vehicle):
    """The drive's start after the fit's realignment: lag and fraction of a sample from the
    front wheel's refined position."""
    from halfcar_model.ride import first_ride_index

    exact = fit.front_start_m / (fit.speed / fit.fs) - first_ride_index(vehicle, fit.speed, fit.fs)
    lag = int(round(exact))
    return dataclasses.replace(
        start,
        lag=lag,
        fraction=float(exact - lag),
        front_start_m=fit.front_start_m,
        start_offset_m=fit.front_start_m - float(vehicle.wheelbase),
    )


def _intervals(names, estimate, covariance) -> tuple[dict, dict]:
    sd = np.sqrt(np.maximum(np.diag(covariance)[: len(names)], 0.0))
    interval = {
        n: [float(estimate[n] * math.exp(-Z_95 * s)), float(estimate[n] * math.exp(Z_95 * s))]
        for n, s in zip(names, sd)
    }
    return interval, {n: float(s) for n, s in zip(names, sd)}


def _head(vehicle, names, factors, estimate, interval, log_sd) -> dict:
    """The fields every method's :class:`Identification` has, from the fit's log factors'
    exponentials ``factors`` of the ``vehicle``'s initial values."""
    return {
        'parameters': list(names),
        'identified': estimate,
        'interval_95': interval,
        'initial': {n: float(getattr(vehicle, n)) for n in names},
        'change_percent': {n: 100.0 * (float(f) - 1.0) for n, f in zip(names, factors)},
        'log_sd': log_sd,
    }


def _correlation_warnings(names, covariance) -> list[str]:
    p = len(names)
    c = covariance[:p, :p]
    sd = np.sqrt(np.maximum(np.diag(c), 1e-300))
    rho = c / np.outer(sd, sd)
    out = []
    for i in range(p):
        for j in range(i + 1, p):
            if abs(rho[i, j]) > 0.99:
                out.append(
                    f'{names[i]} and {names[j]} can hardly be told apart from these channels '
                    f'(correlation {rho[i, j]:+.3f}): fix one of them'
                )
    return out


def _checked_vehicle(vehicle, names, factors):
    values = {n: float(getattr(vehicle, n)) * float(f) for n, f in zip(names, factors)}
    for n, value in values.items():
        why = check_value(n, value)
        if why:
            raise ValueError(
                f'the fit left {n} out of range ({why}): the drives do not determine it'
            )
    out = vehicle.replace(**values)
    why = check_damped(out)
    if why:
        raise ValueError(f'the identified vehicle is not admissible: {why}')
    return out


def identify(
    vehicle, road, drives: list[MeasuredDrive], parameters=SUSPENSION_NAMES, band=FIT_BAND
) -> RoadIdentification:
    """Identify ``parameters`` of ``vehicle`` (the initial values) from ``drives`` over the
    processed profile ``road`` (see the module docstring)."""
    from .validation import LOW_CORRELATION, checked_band

    t0 = time.perf_counter()
    names = check_parameters(vehicle, parameters)
    timing = {}
    warnings, fits, starts, initial_seat = [], [], [], []
    for d in drives:
        b, notes = checked_band(d, band, 'fit band')
        warnings += list(d.warnings) + notes
        sim = simulate_over(vehicle, road, d)
        start = find_start(d, sim.ride.outputs, vehicle)
        if start.correlation < LOW_CORRELATION:
            warnings.append(
                f'{d.path}: the drive matches the road poorly (correlation '
                f'{start.correlation:.2f}): '
                'is it the road driven, and the speed right?'
            )
        starts.append(start)
        initial_seat.append(sim.ride.outputs['seat_accel'])
        fits.append(DriveFit(d, road, start.front_start_m, b, d.channels))
    timing['start_and_input_s'] = time.perf_counter() - t0
    problem = _OutputError(vehicle, names, fits)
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
    timing['fit_s'] = time.perf_counter() - t0 - timing['start_and_input_s']
    factors = np.exp(x[:p])
    identified = _checked_vehicle(vehicle, names, factors)
    dof = max(r.size - (p + D), 1)
    s2 = float(r @ r) / dof
    covariance = sandwich_covariance(J, problem.blocks(), s2)
    estimate = {n: float(getattr(identified, n)) for n in names}
    interval, log_sd = _intervals(names, estimate, covariance)
    warnings += _correlation_warnings(names, covariance)

    # per-channel residual and the a_w of test, identified and initial vehicle
    v_id = vehicle_batch(vehicle, names, factors[None])
    channels = tuple(dict.fromkeys(c for f in fits for c in f.channels))
    num = {c: 0.0 for c in channels}
    den = {c: 0.0 for c in channels}
    per_drive = []
    for j, (fit, start) in enumerate(zip(fits, starts)):
        shift = [x[p + j]]
        Ym = fit.spectra(v_id, shift)[0]
        sims = {
            'identified': simulate_over(identified, road, fit.drive).ride.outputs['seat_accel'],
            'initial': initial_seat[j],
        }
        residual = {}
        for i, c in enumerate(fit.channels):
            e, m = (
                float(np.sum(np.abs(fit.Y[i] - Ym[i]) ** 2)),
                float(np.sum(np.abs(fit.Y[i]) ** 2)),
            )
            num[c] += e
            den[c] += m
            residual[c] = math.sqrt(e / m) if m > 0 else math.nan
        Hm = sampled_frequency_response(identified, fit.welch_f, fit.speed, fit.fs, fit.outputs)
        per_drive.append(
            {
                **fit.drive.describe(),
                'start': refined_start(start, fit, vehicle).as_dict(),
                'time_shift_s': float(x[p + j] / fit.fs),
                'fit_lines': int(fit.lines.size),
                'residual': residual,
                'seat_aw': {
                    'test': _aw(fit.drive.accel['seat'], fit.fs),
                    **{
                        key: _aw(x[start.lag : start.lag + fit.drive.samples], fit.fs)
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
        )
    one = len(per_drive) == 1
    seat_aw = {
        key: (per_drive[0]['seat_aw'][key] if one else [d['seat_aw'][key] for d in per_drive])
        for key in ('test', 'identified', 'initial')
    }
    return RoadIdentification(
        method='road',
        method_description=(
            'measured road: output-error fit of the time histories (frequency domain; lines '
            'weighted by '
            'the H1 coherence, then by the residual)'
        ),
        less_accurate=False,
        **_head(vehicle, names, factors, estimate, interval, log_sd),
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


# -- identify from the road class only ------------------------------------------------------------

#: Bands per octave of the log-PSD fit.
CLASS_BANDS_PER_OCTAVE = 6


class _ClassOnly:
    """x = [log factors (p), log road level, log noise floor per channel]: residuals in dB of
    band-mean PSDs, model (road level x |H|^2 G_q + a white noise floor) over test."""

    def __init__(self, vehicle, names, spectrum, drives, band):
        import scipy.signal
        from .validation import welch_segment

        self.vehicle, self.names, self.spectrum = vehicle, names, spectrum
        self.p = len(names)
        self.channels = tuple(dict.fromkeys(c for d in drives for c in d.channels))
        self.items = []
        lo, hi = band
        count = int(math.floor(CLASS_BANDS_PER_OCTAVE * math.log2(hi / lo)))
        edges = lo * 2.0 ** (np.arange(count + 1) / CLASS_BANDS_PER_OCTAVE)
        for d in drives:
            segment = welch_segment(d, band)
            outputs = tuple(CHANNELS[c][0] for c in d.channels)
            f, G = None, []
            for c in d.channels:
                f, g = scipy.signal.welch(
                    d.accel[c], fs=d.fs, window='hann', nperseg=segment, detrend='constant'
                )
                G.append(g)
            inside = (f >= edges[0]) & (f < edges[-1])
            f, G = f[inside], np.stack(G)[:, inside]
            which = np.searchsorted(edges, f, side='right') - 1
            used = np.unique(which)
            measured = np.stack([[np.mean(g[which == k]) for k in used] for g in G])
            self.items.append(
                {
                    'drive': d,
                    'f': f,
                    'which': which,
                    'used': used,
                    'outputs': outputs,
                    'rows': [self.channels.index(c) for c in d.channels],
                    'measured_db': 10 * np.log10(np.maximum(measured, 1e-300)),
                    'Gq': spectrum.temporal(f, d.speed),
                }
            )
        self.edges = edges

    @property
    def size(self) -> int:
        return self.p + 1 + len(self.channels)

    def start(self) -> np.ndarray:
        """The initial point: the vehicle as given, the road level matching the mean band PSD,
        each noise floor 30 dB under the channel's quietest band."""
        x = np.zeros(self.size)
        x[self.p + 1 :] = -60.0
        x[self.p] = -float(np.mean(self.residuals(x))) * math.log(10) / 10
        for i, c in enumerate(self.channels):
            quietest = min(
                float(np.min(it['measured_db'][it['rows'].index(i)]))
                for it in self.items
                if i in it['rows']
            )
            x[self.p + 1 + i] = (quietest - 30.0) * math.log(10) / 10
        return x

    def model_db(self, X):
        X = np.atleast_2d(X)
        factors, level = np.exp(X[:, : self.p]), np.exp(X[:, self.p])
        floors = np.exp(X[:, self.p + 1 :])
        v = vehicle_batch(self.vehicle, self.names, factors)
        out = []
        for it in self.items:
            d = it['drive']
            H = sampled_frequency_response(v, it['f'], d.speed, d.fs, it['outputs'])
            rows = []
            for o, row in zip(it['outputs'], it['rows']):
                g = (np.abs(H[o]) ** 2) * it['Gq'] * level[:, None] + floors[:, row, None]
                means = np.stack(
                    [np.mean(g[:, it['which'] == k], axis=1) for k in it['used']], axis=1
                )
                rows.append(10 * np.log10(np.maximum(means, 1e-300)))
            out.append(np.stack(rows, axis=1))  # (B, ch, bands)
        return out

    def residuals_batch(self, X):
        return np.concatenate(
            [
                (m - it['measured_db'][None]).reshape(m.shape[0], -1)
                for m, it in zip(self.model_db(X), self.items)
            ],
            axis=1,
        )

    def residuals(self, x):
        return self.residuals_batch(x[None])[0]

    def jacobian(self, x):
        P = x.size
        X = x[None] + np.vstack([np.zeros(P), LOG_STEP * np.eye(P)])
        R = self.residuals_batch(X)
        return R[0], (R[1:] - R[0]).T / LOG_STEP


def identify_class_only(
    vehicle,
    road_class: str,
    drives: list[MeasuredDrive],
    parameters=SUSPENSION_NAMES,
    band=FIT_BAND,
) -> ClassIdentification:
    """Identify ``parameters`` when only the road's ISO 8608 class is known: a log-PSD fit with
    one free road level (less accurate; see the module docstring)."""
    from comfort_eval.metrics import aw_from_psd
    from halfcar_model.frequency import frequency_grid
    from road_profile.iso8608 import RoadSpectrum

    from .validation import checked_band

    t0 = time.perf_counter()
    names = check_parameters(vehicle, parameters)
    warnings = []
    bands = []
    for d in drives:
        b, notes = checked_band(d, band, 'fit band')
        warnings += list(d.warnings) + notes
        bands.append(b)
    band = (max(b[0] for b in bands), min(b[1] for b in bands))
    spectrum = RoadSpectrum.from_class(road_class)
    problem = _ClassOnly(vehicle, names, spectrum, drives, band)
    p = len(names)
    x0 = problem.start()
    nc = len(problem.channels)
    bounds = (
        np.concatenate([np.full(p, -math.log(MAX_FACTOR)), [-30.0], np.full(nc, -80.0)]),
        np.concatenate([np.full(p, math.log(MAX_FACTOR)), [30.0], np.full(nc, 10.0)]),
    )
    x, r, J, iterations = levenberg_marquardt(problem.residuals, problem.jacobian, x0, bounds)
    factors, level = np.exp(x[:p]), math.exp(x[p])
    identified = _checked_vehicle(vehicle, names, factors)
    dof = max(r.size - x.size, 1)
    s2 = float(r @ r) / dof
    covariance = s2 * np.linalg.pinv(J.T @ J)
    floors = {c: float(math.exp(x[p + 1 + i])) for i, c in enumerate(problem.channels)}
    estimate = {n: float(getattr(identified, n)) for n in names}
    interval, log_sd = _intervals(names, estimate, covariance)
    warnings += _correlation_warnings(names, covariance)
    fitted = RoadSpectrum(spectrum.gd_n0 * level, spectrum.w)
    f = frequency_grid((0.5, 80.0), 256)
    residual_sq = {}
    per_drive = []
    offset = 0
    for it in problem.items:
        d = it['drive']
        nb = it['used'].size
        per = {}
        for c in d.channels:
            e = r[offset : offset + nb]
            offset += nb
            residual_sq.setdefault(c, []).append(e)
            per[c] = float(np.sqrt(np.mean(e**2)))
        aw = {}
        for key, v in (('identified', identified), ('initial', vehicle)):
            H = frequency_response(v, f, speed=d.speed, outputs=('seat_accel',))['seat_accel']
            aw[key] = float(aw_from_psd(f, np.abs(H) ** 2 * fitted.temporal(f, d.speed)))
        per_drive.append(
            {
                **d.describe(),
                'residual_db': per,
                'seat_aw': {'test': _aw(d.accel['seat'], d.fs), **aw},
            }
        )
    one = len(per_drive) == 1
    seat_aw = {
        key: (per_drive[0]['seat_aw'][key] if one else [q['seat_aw'][key] for q in per_drive])
        for key in ('test', 'identified', 'initial')
    }
    warnings.append(
        'only the road class is known: the parameters come from a fit of response PSD '
        'magnitudes with a free road level, less accurate than a fit over the measured road '
        '(give --road FILE, the profile driven, when you have it)'
    )
    return ClassIdentification(
        method='road',
        method_description=f'road class only (iso:{road_class}): log-PSD fit with one free '
        'road level; less accurate',
        less_accurate=True,
        **_head(vehicle, names, factors, estimate, interval, log_sd),
        residual={
            c: float(np.sqrt(np.mean(np.concatenate(v) ** 2))) for c, v in residual_sq.items()
        },
        residual_unit='dB (RMS of the band-mean PSD error)',
        road_level_factor=level,
        noise_floor_psd=floors,
        road={
            'iso_class': road_class,
            'nominal': spectrum.describe(),
            'fitted': fitted.describe(),
        },
        seat_aw=seat_aw,
        seat_aw_note='identified and initial: frequency domain on the fitted road level',
        drives=per_drive,
        band_hz=list(band),
        chi2_per_band=s2,
        iterations=iterations,
        elapsed_s=time.perf_counter() - t0,
        warnings=warnings,
        identified_vehicle=identified,
    )
