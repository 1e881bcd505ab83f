"""Synthetic ISO 8608 roads: harmonic superposition, and an endless filtered-white-noise stream.

Band. ISO 8608 classifies over 0.011-2.83 cycles/m, but a simulation road should carry the
w law as far as the vehicle needs: at 30 km/h an 80 Hz response needs n = 80 / 8.33 = 9.6
cycles/m. The default band is therefore (0.011, 1 / (2 dx)): from the lowest ISO frequency up to
everything the spacing carries (50 cycles/m at 1 cm). Pass ``band`` to restrict it, e.g.
``(0.011, 2.83)`` for the classification band, or ``f_max / v`` as the upper edge.

``method='harmonic'``, random-phase harmonic superposition over a record of N samples:

    z(x) = sum_i sqrt(2 G_d(n_i) dn) cos(2 pi n_i x + phi_i),   n_i = i dn in the band, dn = 1/(N dx)

phi_i uniform on [0, 2 pi). Every line of the band is present with its exact power; the road is
periodic with period N dx. On the sample grid the sum is an inverse real FFT (evaluated so, and
tested against the direct sum).

``method='spectral'``, filtered white noise: unit Gaussian noise e_k through a fixed FIR kernel h
with 2 dx |H(n)|^2 = G_d(n), so z is a stationary Gaussian road with that PSD. The kernel is
designed by frequency sampling on a fine grid, centred (zero phase), cut to K taps and
Kaiser-windowed (beta 10); K spans 8 periods of the lowest frequency it must carry, which keeps
|H|^2 within 0.05 dB of the target over the band for 1 <= w <= 3 (0.12 dB at w = 4; see
``docs/iso8608.md``). Outside
the band the target is tapered to zero over one octave (a raised cosine in log n) instead of
cut, which is what lets the kernel be short: the band itself is exact. Filtering is overlap-save
in fixed blocks of a noise sequence generated per block index from the seed, so
:class:`RoadStream` hands out consecutive chunks of one endless road: any chunking gives the
same samples, memory stays at a few kernel lengths, and there is no seam.

Tyre enveloping (optional, off by default): a moving average over a contact length, e.g. the
0.25 m of the IRI, of m = the odd number of samples nearest length / dx. Both generators apply
it as its exact frequency response D(n) = sin(pi n m dx) / (m sin(pi n dx)) to the amplitudes,
so an enveloped road equals the moving average of the plain one (circular for the harmonic road).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from .iso8608 import CLASSIFICATION_BAND, RoadSpectrum
from .limits import MAX_ROAD_SAMPLES

METHODS = ('spectral', 'harmonic')
#: Default lower edge of a simulation road's band, cycles/m (ISO 8608's lowest).
DEFAULT_N_LO = CLASSIFICATION_BAND[0]
#: The FIR kernel spans this many periods of the lowest frequency it carries (n_lo / 2).
KERNEL_PERIODS = 8
#: Kaiser window of the FIR kernel.
KAISER_BETA = 10.0
#: Most taps of the FIR kernel (its FFT is twice as long): a spacing this fine for the band's
#: lowest frequency is refused before anything is allocated.
MAX_KERNEL_TAPS = 1 << 23


def simulation_band(dx: float, band=None) -> tuple[float, float]:
    """Return the band (cycles/m) of a road sampled every ``dx`` m.

    ``band`` checked against the spacing, default (0.011, Nyquist = 1 / (2 dx)); an upper edge of None
    means Nyquist.
    """
    if not (math.isfinite(dx) and dx > 0):
        raise ValueError(f'the spacing must be > 0 m, got {dx!r}')
    nyquist = 0.5 / dx
    lo, hi = (DEFAULT_N_LO, None) if band is None else band
    hi = nyquist if hi is None else float(hi)
    lo = float(lo)
    if not (math.isfinite(lo) and math.isfinite(hi) and 0 < lo < hi):
        raise ValueError(f'a band needs 0 < low < high cycles/m, got ({lo!r}, {hi!r})')
    if hi > nyquist * (1 + 1e-12):
        raise ValueError(f'the band reaches {hi:g} cycles/m but a spacing of {dx:g} m carries at '
                         f'most {nyquist:g} cycles/m (1 / (2 dx))')
    return lo, min(hi, nyquist)


def check_seed(seed) -> int:
    """Return a seed for numpy's SeedSequence: an integer >= 0."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f'the seed must be an integer >= 0, got {seed!r}')
    return int(seed)


def band_taper(n, band, nyquist: float) -> np.ndarray:
    """Return the band taper of a synthetic road's spectrum.

    1 inside ``band``, falling to 0 over one octave outside it as sin^2 of the log-frequency
    distance (below the band always; above it only when the band ends below ``nyquist``).
    """
    n = np.asarray(n, dtype=float)
    lo, hi = band
    t = ((n >= lo) & (n <= hi)).astype(float)
    below = (n > lo / 2) & (n < lo)
    t[below] = np.sin(0.5 * np.pi * np.log2(n[below] / (lo / 2))) ** 2
    top = min(2 * hi, nyquist)
    if top > hi:
        above = (n > hi) & (n < top)
        t[above] = np.cos(0.5 * np.pi * np.log2(n[above] / hi) / np.log2(top / hi)) ** 2
    return t


def envelope_samples(length_m: float, dx: float) -> int:
    """Return the odd number of samples nearest ``length_m / dx`` (at least 1): a centred average."""
    if not (math.isfinite(length_m) and length_m > 0):
        raise ValueError(f'the tyre contact length must be > 0 m, got {length_m!r}')
    return 2 * int(round((length_m / dx - 1) / 2)) + 1 if length_m > dx else 1


def moving_average_response(n, m: int, dx: float) -> np.ndarray:
    """D(n) = sin(pi n m dx) / (m sin(pi n dx)): the centred m-sample moving average (real)."""
    n = np.asarray(n, dtype=float)
    if m == 1:
        return np.ones_like(n)
    den = m * np.sin(np.pi * n * dx)
    with np.errstate(invalid='ignore', divide='ignore'):
        D = np.sin(np.pi * n * m * dx) / den
    return np.where(np.abs(den) < 1e-300, 1.0, D)


def envelope(z, dx: float, length_m: float) -> np.ndarray:
    """Tyre enveloping of a finite profile.

    The centred moving average over ``length_m``; the ends repeat the end samples (the profile keeps its
    length).
    """
    m = envelope_samples(length_m, dx)
    z = np.asarray(z, dtype=float)
    if m == 1:
        return z.copy()
    half = m // 2
    padded = np.concatenate((np.full(half, z[0]), z, np.full(half, z[-1])))
    c = np.concatenate(([0.0], np.cumsum(padded)))
    return (c[m:] - c[:-m]) / m


def _envelope_factor(n, dx, envelope_m):
    return 1.0 if envelope_m is None else moving_average_response(n, envelope_samples(envelope_m, dx), dx)


class HarmonicRoad:
    """Random-phase harmonic superposition on a record of ``samples`` samples ``dx`` apart.

    Attributes: ``n`` (cycles/m), ``amplitude`` (m) and ``phase`` (rad) of the lines,
    ``period_m`` = samples * dx.
    """

    def __init__(self, spectrum: RoadSpectrum, samples: int, dx: float, band=None, seed: int = 0,
                 envelope_m: float | None = None):
        self.band = simulation_band(dx, band)
        if samples < 2:
            raise ValueError(f'a road needs at least 2 samples, got {samples}')
        self.spectrum, self.samples, self.dx, self.seed = spectrum, int(samples), float(dx), check_seed(seed)
        self.period_m = self.samples * self.dx
        dn = 1.0 / self.period_m
        lo, hi = self.band
        i = np.arange(max(1, math.ceil(lo / dn - 1e-9)), math.floor(hi / dn + 1e-9) + 1)
        i = i[2 * i < self.samples]               # below Nyquist: a Nyquist line has no phase
        if i.size == 0:
            raise ValueError(f'a {self.period_m:g} m record has no harmonic (spacing {dn:g} '
                             f'cycles/m) in the band {lo:g}-{hi:g} cycles/m: make the road longer')
        self.index = i
        self.n = i * dn
        self.amplitude = np.sqrt(2.0 * spectrum.spatial(self.n) * dn) * _envelope_factor(self.n, dx, envelope_m)
        self.phase = np.random.default_rng(np.random.SeedSequence(self.seed)).uniform(0.0, 2 * np.pi, i.size)

    def elevation_samples(self) -> np.ndarray:
        """Z at x_k = k dx, k = 0..samples-1 (m), by the inverse real FFT."""
        X = np.zeros(self.samples // 2 + 1, dtype=complex)
        X[self.index] = 0.5 * self.samples * self.amplitude * np.exp(1j * self.phase)
        return np.fft.irfft(X, self.samples)

    def elevation(self, x, block: int = 4096) -> np.ndarray:
        """Z at arbitrary positions x (m), by the direct sum of the lines (slow: tests)."""
        x = np.asarray(x, dtype=float).ravel()
        out = np.empty_like(x)
        for a in range(0, x.size, block):
            arg = 2 * np.pi * np.outer(x[a:a + block], self.n) + self.phase
            out[a:a + block] = np.cos(arg) @ self.amplitude
        return out

    @property
    def warnings(self) -> list[str]:
        """What the record cannot carry of its band (too short for its longest waves)."""
        lo = self.band[0]
        # a record at least one longest wave long carries that wave's band with its own lines
        # (the lowest harmonic sits within a line spacing above the edge); a shorter one cannot
        if self.period_m * lo < 1.0 - 1e-9:
            return [f'the road is {self.period_m:g} m, shorter than the longest wave of the band '
                    f'(1/{lo:g} = {1 / lo:.4g} m): its lowest harmonic is {self.n[0]:.4g} cycles/m']
        return []


def fast_length(n: int) -> int:
    """Return the smallest 5-smooth length >= n (2^a 3^b 5^c), on which the FFT is fastest.

    What ``scipy.fft.next_fast_len(n, real=True)`` returns, here so that the road (and the road node)
    need only numpy's FFT, not scipy.fft's import.
    """
    if n <= 6:
        return max(int(n), 1)
    best = 1 << (int(n) - 1).bit_length()
    p5 = 1
    while p5 < best:
        p35 = p5
        while p35 < best:
            p2 = 1 << max(0, (-(-int(n) // p35) - 1).bit_length())        # 2^a >= n / p35
            best = min(best, p2 * p35)
            p35 *= 3
        p5 *= 5
    return best


def fir_kernel(spectrum: RoadSpectrum, dx: float, band=None, envelope_m: float | None = None) -> np.ndarray:
    """Return the FIR kernel that shapes white noise into the road's PSD.

    The centred FIR kernel h (odd length K) with 2 dx |H(n)|^2 = G_d(n) T(n) D(n)^2 (T the
    :func:`band_taper`, D the tyre envelope): unit white noise through h has the one-sided PSD
    G_d(n) over the band (m^3).
    """
    lo, hi = simulation_band(dx, band)
    half = math.ceil(KERNEL_PERIODS / (0.5 * lo * dx) / 2)
    K = 2 * half + 1
    if K > MAX_KERNEL_TAPS:
        raise ValueError(f'a spacing of {dx:g} m is too fine for a band from {lo:g} cycles/m: the road filter '
                         f'would need {K:,} taps (at most {MAX_KERNEL_TAPS:,}); use a coarser spacing, a '
                         f'higher lower band edge, or method harmonic')
    M = fast_length(4 * half)                               # design grid, finer than the kernel
    n = np.fft.rfftfreq(M, dx)
    G = np.zeros_like(n)
    G[1:] = spectrum.spatial(n[1:]) * band_taper(n[1:], (lo, hi), 0.5 / dx)
    H = np.sqrt(G / (2.0 * dx)) * _envelope_factor(n, dx, envelope_m)
    h = np.roll(np.fft.irfft(H, M), M // 2)[M // 2 - half: M // 2 + half + 1]
    return h * np.kaiser(K, KAISER_BETA)


class RoadStream:
    """An endless ISO 8608 road in consecutive chunks.

    ``next(n)`` returns the next n elevations (m) at spacing ``dx``; chunks concatenated equal one long
    call, for any chunk sizes.

    Seeded white noise (block b of the noise from ``SeedSequence(seed, spawn_key=(b,))``)
    through the FIR kernel of :func:`fir_kernel`, overlap-save in fixed internal blocks, so
    memory is a few kernel lengths however long the road (``nbytes``).
    """

    def __init__(self, spectrum: RoadSpectrum, dx: float, band=None, seed: int = 0,
                 envelope_m: float | None = None):
        self.band = simulation_band(dx, band)
        self.spectrum, self.dx, self.seed, self.envelope_m = spectrum, float(dx), check_seed(seed), envelope_m
        self.kernel = fir_kernel(spectrum, dx, self.band, envelope_m)
        K = self.kernel.size
        self._nfft = fast_length(2 * K - 1)
        self.block = self._nfft - K + 1                      # valid outputs per FFT, >= K
        self._H = np.fft.rfft(self.kernel, self._nfft)
        self._next_block = 0
        self._noise_ahead = self.noise(0)
        self._buffer = np.empty(0)
        self.samples_out = 0

    def noise(self, b: int) -> np.ndarray:
        """Block b of the unit white noise (``block`` samples), independent of the chunking."""
        rng = np.random.default_rng(np.random.SeedSequence(self.seed, spawn_key=(int(b),)))
        return rng.standard_normal(self.block)

    def _produce(self) -> np.ndarray:
        K = self.kernel.size
        ahead = self.noise(self._next_block + 1)
        segment = np.concatenate((self._noise_ahead, ahead[:K - 1]))
        y = np.fft.irfft(np.fft.rfft(segment, self._nfft) * self._H, self._nfft)
        self._noise_ahead = ahead
        self._next_block += 1
        return y[K - 1:K - 1 + self.block]

    def next(self, n: int) -> np.ndarray:
        """Return the next ``n`` elevations of the road (m)."""
        n = int(n)
        if n < 0:
            raise ValueError(f'the number of samples must be >= 0, got {n}')
        pieces, have = [self._buffer], self._buffer.size
        while have < n:
            pieces.append(self._produce())
            have += pieces[-1].size
        joined = np.concatenate(pieces) if len(pieces) > 1 else self._buffer
        out, self._buffer = joined[:n].copy(), joined[n:].copy()
        self.samples_out += n
        return out

    @property
    def position_m(self) -> float:
        """Distance of the next sample from the start of the road (m)."""
        return self.samples_out * self.dx

    @property
    def nbytes(self) -> int:
        """Memory held between calls (bytes): kernel, its transform, noise and buffer."""
        return self.kernel.nbytes + self._H.nbytes + self._noise_ahead.nbytes + self._buffer.nbytes


@dataclasses.dataclass(frozen=True)
class SyntheticRoad:
    """A generated road: ``distance`` and ``elevation`` (m) with how it was made."""

    distance: np.ndarray
    elevation: np.ndarray
    dx: float
    spectrum: RoadSpectrum
    method: str
    seed: int
    band: tuple[float, float]
    envelope_m: float | None
    warnings: tuple[str, ...] = ()

    def describe(self) -> dict:
        """Return how the road was made, as JSON keys."""
        return {'method': self.method, 'seed': self.seed, 'samples': int(self.elevation.size),
                'length_m': float(self.distance[-1]), 'spacing_m': self.dx, 'band': list(self.band),
                'envelope_m': self.envelope_m, 'nominal': self.spectrum.describe(),
                'warnings': list(self.warnings)}

    def summary(self, iso_class: str | None = None) -> dict:
        """Return the ``ridecomfort road generate --json`` keys (but ``out``).

        They are the class it was made of (if given), the spectrum, :meth:`describe` and the
        elevation's RMS ``rms_m``, m.
        """
        head = {} if iso_class is None else {'iso_class': iso_class}
        return {**head, 'Gd_n0': self.spectrum.gd_n0, 'w': self.spectrum.w, 'n0': self.spectrum.n0,
                **self.describe(), 'rms_m': float(np.std(self.elevation))}


def generate(spectrum: RoadSpectrum, length_m: float, dx: float, method: str = 'spectral', band=None,
             seed: int = 0, envelope_m: float | None = None) -> SyntheticRoad:
    """Return a road ``length_m`` long at spacing ``dx`` (samples at 0, dx, ... length).

    The first chunk of :class:`RoadStream` (``'spectral'``) or a :class:`HarmonicRoad` (``'harmonic'``).
    """
    if not (math.isfinite(length_m) and length_m > 0):
        raise ValueError(f'the road length must be > 0 m, got {length_m!r}')
    band = simulation_band(dx, band)
    count = length_m / dx + 1.0                   # a float: 1e8 m / 1e-310 m is inf, no int to round
    if not count < MAX_ROAD_SAMPLES + 0.5:
        raise ValueError(f'{length_m:g} m at a spacing of {dx:g} m is {count:,.0f} samples, more than the '
                         f'{MAX_ROAD_SAMPLES:,} one road may have (a shorter road or a coarser spacing)')
    samples = int(round(count))
    if samples < 2:
        raise ValueError(f'{length_m:g} m at a spacing of {dx:g} m is one sample: a road needs at least 2 '
                         '(a longer road or a finer spacing)')
    warnings: tuple[str, ...]
    if method == 'spectral':
        z, warnings = RoadStream(spectrum, dx, band, seed, envelope_m).next(samples), ()
    elif method == 'harmonic':
        road = HarmonicRoad(spectrum, samples, dx, band, seed, envelope_m)
        z, warnings = road.elevation_samples(), tuple(road.warnings)
    else:
        raise ValueError(f'unknown generation method {method!r} (use {" or ".join(METHODS)})')
    return SyntheticRoad(distance=np.arange(samples) * dx, elevation=z, dx=float(dx), spectrum=spectrum,
                         method=method, seed=int(seed), band=band, envelope_m=envelope_m,
                         warnings=warnings)
