"""ISO 2631-1:1997 frequency weightings (Annex A) and the paper's basic weighting.

Analog definition, s = j 2 pi f, omega_i = 2 pi f_i, Q_1 = Q_2 = 1/sqrt(2):

    H_h(s) = s^2 / (s^2 + omega_1 s / Q_1 + omega_1^2)                        band limit, high-pass
    H_l(s) = omega_2^2 / (s^2 + omega_2 s / Q_2 + omega_2^2)                  band limit, low-pass
    H_t(s) = (1 + s / omega_3) / (1 + s / (Q_4 omega_4) + s^2 / omega_4^2)    a-v transition
    H_s(s) = (s^2 + omega_5 s / Q_5 + omega_5^2) / (s^2 + omega_6 s / Q_6 + omega_6^2)   upward step
    W(s)   = H_h H_l H_t H_s

The upward step tends to 1 at high frequency and to (f5/f6)^2 at low frequency: that
normalisation reproduces Table 3 (Wk(1 Hz) = 0.482, Wk(5 Hz) = 1.039); a unit gain at DC would
double every Wk value below about 2 Hz. f3 = inf drops the zero of H_t, no f5/f6 drops H_s.

Digital filter (``docs/iso2631.md``). Bilinear designs squeeze the analog axis into the
Nyquist interval: at 200 Hz they are 88 % off at 80 Hz. Here every analog pole is mapped
exactly (z = exp(s T)), the band-limiting high-pass keeps its exact double zero at DC (so
gravity is removed exactly), and the other numerators, the gain and the band-limiting low-pass
poles are fitted to the analog magnitude in log-magnitude least squares over the evaluation
band (with two Lawson re-weightings towards minimax), then made minimum phase. The analog
weighting is minimum phase, so the phase follows the magnitude: what remains is a constant
lead of about one sample (harmless: every ISO metric is shift invariant) plus a residual.
The measured accuracy of a design is :class:`DigitalWeighting` (``max_error``, ``band_hz``).
"""

from __future__ import annotations

import dataclasses
import functools
import math

import numpy as np

from . import design_cache
from .iir import SosFilter

# scipy.signal and scipy.optimize are imported where the digital filters are designed: the
# frequency-domain functions and the filter itself (comfort_eval.iir) need numpy only, and
# scipy.signal takes more than a second of CPU to import (every node and `ridecomfort` call would
# pay for it); the designs come from an on-disk cache where they were made before
# (comfort_eval.design_cache)

#: Quality factor of the band-limiting Butterworth sections.
Q_BAND = 1.0 / math.sqrt(2.0)
#: A digital weighting is trusted where its magnitude is within this fraction of Annex A.
TRUST_TOLERANCE = 0.01


@dataclasses.dataclass(frozen=True)
class AnnexA:
    """The parameters of one ISO 2631-1 Annex A weighting (Hz; None = that term is absent)."""

    name: str
    use: str
    f1: float
    f2: float
    f3: float | None          # None: f3 = inf, no zero in the a-v transition
    f4: float
    Q4: float
    f5: float | None          # None: no upward step
    Q5: float | None
    f6: float | None
    Q6: float | None
    band: tuple[float, float]  # evaluation band, Hz


#: The parameters of ISO 2631-1:1997 Annex A, and the band each weighting is evaluated over.
WEIGHTINGS: dict[str, AnnexA] = {w.name: w for w in (
    AnnexA('Wk', 'vertical (z) whole-body vibration', 0.4, 100.0, 12.5, 12.5, 0.63, 2.37, 0.91, 3.35, 0.91,
           (0.5, 80.0)),
    AnnexA('Wd', 'horizontal (x, y) whole-body vibration', 0.4, 100.0, 2.0, 2.0, 0.63, None, None, None, None,
           (0.5, 80.0)),
    AnnexA('We', 'rotational (roll, pitch, yaw) vibration', 0.4, 100.0, 1.0, 1.0, 0.63, None, None, None, None,
           (0.5, 80.0)),
    AnnexA('Wf', 'motion sickness (vertical)', 0.08, 0.63, None, 0.25, 0.86, 0.0625, 0.80, 0.1, 0.80,
           (0.1, 0.5)),
)}

#: The paper's basic-evaluation (vertical) weighting is defined over this band, Hz.
BASIC_BAND = (0.5, 80.0)


def weighting_parameters(name: str) -> AnnexA:
    """Return the Annex A parameters of weighting ``name`` ('Wk', 'Wd', 'We', 'Wf'; case-insensitive)."""
    key = str(name).strip().capitalize()
    if key not in WEIGHTINGS:
        raise ValueError(f'unknown frequency weighting {name!r} (use one of {", ".join(WEIGHTINGS)})')
    return WEIGHTINGS[key]


def analog_sections(name: str) -> list[tuple[np.ndarray, np.ndarray]]:
    """Return the biquads ``(b, a)`` in s (descending powers, length 3) of H_h, H_l, H_t and H_s."""
    p = weighting_parameters(name)
    w1, w2, w4 = (2 * math.pi * f for f in (p.f1, p.f2, p.f4))
    sections = [
        ([1.0, 0.0, 0.0], [1.0, w1 / Q_BAND, w1 ** 2]),
        ([0.0, 0.0, w2 ** 2], [1.0, w2 / Q_BAND, w2 ** 2]),
        ([0.0, 0.0 if p.f3 is None else 1.0 / (2 * math.pi * p.f3), 1.0],
         [1.0 / w4 ** 2, 1.0 / (p.Q4 * w4), 1.0]),
    ]
    if p.f5 is not None:
        assert p.f6 is not None and p.Q5 is not None and p.Q6 is not None, 'the step comes whole'
        w5, w6 = 2 * math.pi * p.f5, 2 * math.pi * p.f6
        sections.append(([1.0, w5 / p.Q5, w5 ** 2], [1.0, w6 / p.Q6, w6 ** 2]))
    return [(np.array(b), np.array(a)) for b, a in sections]


def frequency_response(name: str, f) -> np.ndarray:
    """Complex Annex A weighting W(j 2 pi f) at frequencies ``f`` (Hz, any shape); dimensionless."""
    s = 2j * math.pi * np.asarray(f, dtype=float)
    H = np.ones_like(s)
    for b, a in analog_sections(name):
        H = H * (np.polyval(b, s) / np.polyval(a, s))
    return H


def basic_weighting(f) -> np.ndarray:
    """Return the paper's basic-evaluation vertical weighting (real).

    0.5 for 0.5-2 Hz, f/4 for 2-4 Hz, 1 for 4-12.5 Hz, 12.5/f for 12.5-80 Hz and 0 outside 0.5-80 Hz.
    """
    f = np.asarray(f, dtype=float)
    w = np.select([f < BASIC_BAND[0], f < 2.0, f < 4.0, f <= 12.5, f <= BASIC_BAND[1]],
                  [0.0, 0.5, f / 4.0, 1.0, 12.5 / np.where(f > 0, f, 1.0)], 0.0)
    return w


# -- digital weighting filter ----------------------------------------------------------------

@dataclasses.dataclass(frozen=True)
class DigitalWeighting:
    """A digital weighting for one sample rate and its measured accuracy against Annex A.

    ``band_hz`` is the part of the evaluation band over which the magnitude is within
    :data:`TRUST_TOLERANCE` of the analog weighting (the whole band at fs >= 200 Hz for
    Wk/Wd/We); ``max_error`` the worst relative magnitude error over ``band_hz``;
    ``delay_samples`` the constant delay (negative: a lead) best fitting the phase difference
    and ``phase_error_deg`` the worst phase difference left after removing it;
    ``error_to_nyquist`` the worst magnitude error over the rest of the band the sampling
    carries (up to fs/2), where the design is not trusted to 1 %.
    """

    name: str
    fs: float
    sos: np.ndarray
    band_hz: tuple[float, float]
    max_error: float
    delay_samples: float
    phase_error_deg: float
    error_to_nyquist: float = 0.0       # worst magnitude error from band_hz's top to fs/2 (or the band's)

    @property
    def full_band(self) -> bool:
        """Whether the design holds the weighting's whole band (the rate is high enough)."""
        return self.band_hz[1] >= weighting_parameters(self.name).band[1]

    def response(self, f) -> np.ndarray:
        """Complex response of the digital filter at frequencies ``f`` (Hz)."""
        f = np.asarray(f, dtype=float)
        import scipy.signal
        _, h = scipy.signal.sosfreqz(self.sos, worN=f.ravel(), fs=self.fs)
        return h.reshape(f.shape)


def _sigmoid(u):
    return 0.5 * (1.0 + math.tanh(0.5 * u))


class _MagnitudeFit:
    """Log-magnitude least squares of the digital cascade against the analog weighting.

    Fixed: every pole but the low-pass's, mapped by z = exp(s T), and the high-pass numerator
    (1 - z^-1)^2. Free: ln(gain), each other section's numerator (1, b1, b2), and the low-pass
    pole pair as radius r = sigmoid(u), angle theta (so the poles stay inside the unit circle).
    """

    def __init__(self, name: str, fs: float):
        params = weighting_parameters(name)
        T = 1.0 / fs
        sections = analog_sections(name)
        self.dens, nums = [], []
        for i, (b, a) in enumerate(sections):
            poles = np.roots(a)
            if i == 1 and abs(poles[0].imag) * T > 0.9 * math.pi:
                # low-pass poles beyond Nyquist: start from the bilinear image instead
                import scipy.signal
                bz, az = scipy.signal.bilinear(b, a, fs)
                self.dens.append(az / az[0])
                nums.append(np.pad(bz / bz[0], (0, 3 - len(bz))))
                continue
            self.dens.append(np.real(np.poly(np.exp(poles * T))))
            zeros = np.roots(np.trim_zeros(b, 'f'))
            nb = np.real(np.poly(np.exp(zeros * T))) if i and zeros.size else np.array([1.0])
            nums.append(np.pad(nb, (0, 3 - len(nb))))
        self.n_free = len(sections) - 1
        lo, hi = params.band
        top = 0.45 * fs
        self.f = np.geomspace(params.f1 / 8.0, top, 600)
        self.in_band = (self.f >= lo) & (self.f <= hi)
        # outside the evaluation band the fit only keeps the shape (the band limiting)
        self.base_weight = np.where(self.in_band, 1.0, 0.05)
        self.target = np.log(np.abs(frequency_response(name, self.f)))
        zinv = np.exp(-2j * math.pi * self.f / fs)
        self.Z1, self.Z2 = zinv, zinv * zinv
        d0 = self.dens[0]
        # |1 - z^-1|^2 = 4 sin^2(w/2), written so it keeps its precision near DC
        self.fixed = np.log(4.0 * np.sin(math.pi * self.f / fs) ** 2) - np.log(
            np.abs(1.0 + d0[1] * self.Z1 + d0[2] * self.Z2))
        for d in self.dens[2:]:
            self.fixed = self.fixed - np.log(np.abs(1.0 + d[1] * self.Z1 + d[2] * self.Z2))
        p = np.roots(self.dens[1])
        r = min(abs(p[0]), 0.999)
        start = [0.0]
        for nb in nums[1:]:
            start += [nb[1], nb[2]]
        start += [math.log(r / (1.0 - r)), abs(np.angle(p[0]))]
        x0 = np.array(start)
        x0[0] = np.median(-self.residual(x0, np.ones_like(self.f)))
        self.x0 = x0

    def _parts(self, x):
        N = [1.0 + x[1 + 2 * k] * self.Z1 + x[2 + 2 * k] * self.Z2 for k in range(self.n_free)]
        r, theta = _sigmoid(x[-2]), x[-1]
        D = 1.0 - 2.0 * r * math.cos(theta) * self.Z1 + r * r * self.Z2
        return N, D, r, theta

    def residual(self, x, weight):
        N, D, _, _ = self._parts(x)
        log_h = x[0] + self.fixed + sum(np.log(np.abs(n)) for n in N) - np.log(np.abs(D))
        return weight * (log_h - self.target)

    def jacobian(self, x, weight):
        N, D, r, theta = self._parts(x)
        cols = [np.ones_like(self.f)]
        for n in N:
            cols += [(self.Z1 / n).real, (self.Z2 / n).real]
        da1, da2 = -(self.Z1 / D).real, -(self.Z2 / D).real
        dr = r * (1.0 - r)
        cols += [da1 * (-2.0 * math.cos(theta) * dr) + da2 * (2.0 * r * dr), da1 * (2.0 * r * math.sin(theta))]
        return np.column_stack(cols) * weight[:, None]

    def solve(self, lawson_steps: int = 2):
        x, weight = self.x0, self.base_weight.copy()
        for step in range(lawson_steps + 1):
            if step:
                e = np.abs(self.residual(x, np.ones_like(self.f)))
                weight = weight * np.where(self.in_band, np.sqrt(e / e[self.in_band].max()) + 0.05, 1.0)
                weight = np.where(self.in_band, weight / weight[self.in_band].max(), self.base_weight)
            import scipy.optimize
            x = scipy.optimize.least_squares(self.residual, x, jac=self.jacobian, args=(weight,), method='lm',
                                             xtol=1e-12, ftol=1e-12, max_nfev=100).x
        return self.sos(x)

    def sos(self, x) -> np.ndarray:
        rows = [np.r_[math.exp(x[0]) * np.array([1.0, -2.0, 1.0]), self.dens[0]]]
        r, theta = _sigmoid(x[-2]), x[-1]
        for k in range(self.n_free):
            zeros = np.roots([1.0, x[1 + 2 * k], x[2 + 2 * k]])
            # reflect zeros outside the unit circle: same magnitude (gain |q|), minimum phase
            outside = np.abs(zeros) > 1.0
            gain = float(np.prod(np.abs(zeros[outside])))
            zeros[outside] = 1.0 / np.conj(zeros[outside])
            b = np.real(np.poly(zeros)) * gain            # two roots always: leading coefficient 1
            a = np.array([1.0, -2.0 * r * math.cos(theta), r * r]) if k == 0 else self.dens[k + 1]
            rows.append(np.r_[b, a])
        return np.array(rows)


def _accuracy(name: str, fs: float, sos: np.ndarray):
    """Return the accuracy of a design against the analog weighting.

    (trusted band, worst magnitude error in it, delay in samples, residual phase in degrees,
    worst magnitude error up to fs/2).
    """
    lo, hi = weighting_parameters(name).band
    top = min(hi, 0.5 * fs * (1 - 1e-9))
    if top <= lo:
        raise ValueError(f'sample rate {fs:g} Hz is too low for weighting {name} (band {lo:g}-{hi:g} Hz)')
    f = np.geomspace(lo, top, 2000)
    import scipy.signal
    _, h = scipy.signal.sosfreqz(sos, worN=f, fs=fs)
    ratio = h / frequency_response(name, f)
    err = np.abs(ratio) - 1.0
    bad = np.flatnonzero(np.abs(err) > TRUST_TOLERANCE)
    n_ok = bad[0] if bad.size else f.size
    if n_ok < f.size // 10:
        if fs > 100 * hi:          # poles crowd z = 1: the design loses its precision at low frequencies
            raise ValueError(f'sample rate {fs:g} Hz is too high for weighting {name}: the digital filter '
                             f'misses Annex A by more than {100 * TRUST_TOLERANCE:g} % from {lo:g} Hz on '
                             f'(resample the record to a lower rate)')
        raise ValueError(f'sample rate {fs:g} Hz is too low for weighting {name}: the digital filter is '
                         f'within {100 * TRUST_TOLERANCE:g} % of Annex A only up to {f[max(n_ok - 1, 0)]:.3g} Hz')
    f_hi = hi if n_ok == f.size and top >= hi else float(f[n_ok - 1])
    beyond = float(np.abs(err).max())
    f, ratio, err = f[:n_ok], ratio[:n_ok], err[:n_ok]
    phase = np.unwrap(np.angle(ratio))
    w = 2 * math.pi * f
    delay = -float(np.sum(w * phase) / np.sum(w * w))         # least-squares constant delay, s
    residual = phase + w * delay
    return (lo, f_hi), float(np.abs(err).max()), delay * fs, float(np.degrees(np.abs(residual).max())), beyond


@functools.lru_cache(maxsize=64)
def design_weighting(name: str, fs: float) -> DigitalWeighting:
    """Return the digital weighting ``name`` at sample rate ``fs`` (Hz) with its measured accuracy.

    Cached per (name, fs) in the process and on disk (:mod:`comfort_eval.design_cache`): the
    design is a least-squares fit with scipy (a tenth of a second, and scipy's import), a cached
    one reads with numpy alone.
    """
    name = weighting_parameters(name).name
    fs = float(fs)
    if not (math.isfinite(fs) and fs > 0):
        raise ValueError(f'sample rate must be a positive number of Hz, got {fs!r}')
    lo, hi = weighting_parameters(name).band
    if 0.45 * fs < 2 * lo:
        raise ValueError(f'sample rate {fs:g} Hz is too low for weighting {name}: its band starts at {lo:g} Hz')
    cached = design_cache.load(name, fs)
    if cached is not None:
        sos = cached.pop('sos')
        sos.setflags(write=False)
        return DigitalWeighting(name, fs, sos, **cached)
    sos = _MagnitudeFit(name, fs).solve()
    sos.setflags(write=False)
    band, max_error, delay, phase, beyond = _accuracy(name, fs, sos)
    design_cache.store(name, fs, sos, band_hz=band, max_error=max_error, delay_samples=delay,
                       phase_error_deg=phase, error_to_nyquist=beyond)
    return DigitalWeighting(name, fs, sos, band, max_error, delay, phase, beyond)


def weighting_sos(name: str, fs: float) -> np.ndarray:
    """Second-order sections (n, 6), scipy layout [b0 b1 b2 1 a1 a2], of weighting ``name`` at ``fs``."""
    return np.array(design_weighting(name, fs).sos)


class WeightingFilter:
    """Stateful digital weighting: ``process(block)`` filters consecutive blocks of one signal.

    The first sample of the first block sets the filter state to the steady state for that
    sample's value held since t = -inf: a constant offset (gravity, 9.80665 m/s^2 on a
    vertical accelerometer) then produces no start-up transient at all, and the high-pass's
    exact zero at DC removes it from the weighted output. A signal split into blocks comes out
    the same as in one call.
    """

    def __init__(self, name: str, fs: float):
        self.design = design_weighting(weighting_parameters(name).name, float(fs))
        self.name, self.fs = self.design.name, self.design.fs
        self.sos = np.array(self.design.sos)
        self._filter = SosFilter(self.sos)            # numpy only: no scipy on the live path
        self._started = False

    @property
    def band_hz(self) -> tuple[float, float]:
        """The design's trusted band, Hz."""
        return self.design.band_hz

    @property
    def started(self) -> bool:
        """Whether the filter has seen a sample (its state is set)."""
        return self._started

    def reset(self):
        """Forget the state: the next sample starts a new signal."""
        self._started = False

    def process(self, block) -> np.ndarray:
        """Return the weighted signal for ``block`` (1-D, same unit as the input)."""
        x = np.asarray(block, dtype=float).reshape(-1)
        if x.size == 0:
            return x.copy()
        if not self._started:
            self._filter.start(x[0])
            self._started = True
        return self._filter.process(x)


def fill_design_cache(rates=design_cache.COMMON_RATES_HZ) -> list[str]:
    """Design every weighting at ``rates`` into :mod:`comfort_eval.design_cache` (the set-up's step).

    Returns what it did, a line each (a rate a weighting cannot be designed at is said, not an error).
    """
    lines = []
    for name in WEIGHTINGS:
        for fs in rates:
            try:
                design_weighting(name, float(fs))
            except ValueError as exc:
                lines.append(f'{name} at {fs:g} Hz: not designed ({exc})')
    return lines
