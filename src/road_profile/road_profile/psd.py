"""Spatial displacement PSD of a road profile.

Welch estimate, ISO 8608 band averaging, and the conversion to the temporal PSD seen at a speed.

    G_d(n)   one-sided displacement PSD, m^3, n in cycles/m
    G_q(f) = G_d(f / v) / v,  f = n v             one-sided temporal PSD, m^2/Hz

Resolution. A Welch segment of length L_s has bins 1/L_s apart; the Hann window's main lobe
spans +-2 bins, so bins below ``MIN_BINS / L_s`` still carry the leakage of the mean and the
longest waves. :func:`welch_segment` picks the segment that resolves the lowest frequency of the
band asked for at that bin (``L_s >= MIN_BINS / n_lo``) and spends the rest of the record on
averages, with at least ``MIN_SEGMENTS`` segments; a record shorter than that resolves only
``n >= MIN_BINS / L_s``, and the fit reports the band it could use.

Bands. ISO 8608 smooths the narrow-band PSD in octave or one-third-octave bands before it fits
the straight line; the band centres here are the exact base-2 series ``2^(k/b)`` cycles/m, for
which the classification range 0.011-2.83 cycles/m is exactly the octaves centred on
2^-6 ... 2^1 (edges 2^-6.5 = 0.01105 and 2^1.5 = 2.828), or 24 one-third octaves.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

#: Lowest resolved bin of a Welch segment (see the module docstring).
MIN_BINS = 4
#: Fewest Welch segments: one periodogram of a short record is too erratic to fit (on the
#: shipped 544 m road a single segment gives R^2 = 0.78, three give 0.98).
MIN_SEGMENTS = 3
#: Bands per octave: 1 (octave) or 3 (one-third octave).
BANDS_PER_OCTAVE = {'octave': 1, 'third-octave': 3}


@dataclasses.dataclass(frozen=True)
class SpatialPSD:
    """A Welch estimate of a profile's spatial PSD.

    A Welch estimate: bins ``n`` (cycles/m), ``G`` (m^3), from ``segments`` averages of
    segments ``segment_m`` long on a profile sampled every ``dx`` metres.
    """

    n: np.ndarray
    G: np.ndarray
    dx: float
    segment_m: float
    segments: int

    @property
    def n_resolved(self) -> float:
        """Lowest spatial frequency the segment resolves, MIN_BINS / L_s (cycles/m)."""
        return MIN_BINS / self.segment_m

    @property
    def n_nyquist(self) -> float:
        """Nyquist spatial frequency of the sampling, cycles/m."""
        return 0.5 / self.dx


def welch_segment(samples: int, dx: float, n_lo: float) -> int:
    """Return the samples per Welch segment.

    As many 50 %-overlapped segments of at least ``MIN_BINS / n_lo`` metres as tile the record, but
    never fewer than ``MIN_SEGMENTS`` (a shorter record gets shorter segments and resolves only n >=
    MIN_BINS / L_s).
    """
    need = math.ceil(MIN_BINS / (n_lo * dx))
    segments = max(MIN_SEGMENTS, 2 * samples // need - 1)   # K segments at 50 % span (K+1) L_s / 2
    return max(1, int(2 * samples // (segments + 1)))


def welch_psd(z, dx: float, n_lo: float = 0.011, segment_m: float | None = None) -> SpatialPSD:
    """One-sided displacement PSD of a uniformly sampled profile ``z`` (m, spacing ``dx`` m).

    Welch, periodic Hann window, 50 % overlap, each segment de-averaged (the estimate of
    ``scipy.signal.welch`` with its defaults, in numpy: the CLI is spared scipy.signal's import time).
    ``segment_m`` overrides the segment length chosen by :func:`welch_segment` for resolving ``n_lo``
    (cycles/m).
    """
    z = np.asarray(z, dtype=float)
    if not dx > 0:
        raise ValueError(f'the spacing must be > 0 m, got {dx!r}')
    if segment_m is not None:
        if not segment_m > 0:
            raise ValueError(f'the Welch segment must be > 0 m, got {segment_m!r}')
        nperseg = min(z.size, max(8, int(round(segment_m / dx))))
    else:
        nperseg = welch_segment(z.size, dx, n_lo)
    if nperseg < 8:
        raise ValueError(f'{z.size} samples are too few for a PSD estimate')
    step = nperseg - nperseg // 2
    segments = sliding_window_view(z, nperseg)[::step]
    window = 0.5 - 0.5 * np.cos(2 * np.pi * np.arange(nperseg) / nperseg)      # periodic Hann
    X = np.fft.rfft((segments - segments.mean(axis=1, keepdims=True)) * window, axis=1)
    G = np.mean(X.real ** 2 + X.imag ** 2, axis=0) * (2.0 * dx / np.sum(window ** 2))
    G[0] /= 2                                   # one-sided: DC and Nyquist are not doubled
    if nperseg % 2 == 0:
        G[-1] /= 2
    return SpatialPSD(n=np.fft.rfftfreq(nperseg, dx), G=G, dx=float(dx), segment_m=nperseg * dx,
                      segments=int(segments.shape[0]))


@dataclasses.dataclass(frozen=True)
class BandPSD:
    """A PSD averaged in fractional-octave bands.

    Centre, lower and upper edge (cycles/m), the mean ``G`` of the bins in each band (m^3) and the bins'
    index range ``[start, stop)`` in the narrow-band estimate (which :mod:`road_profile.fit` uses for
    the bins' effective frequency).
    """

    center: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    G: np.ndarray
    start: np.ndarray
    stop: np.ndarray
    bands_per_octave: int

    @property
    def bins(self) -> np.ndarray:
        """Number of Welch bins in each band."""
        return self.stop - self.start


def fractional_octave_bands(n_lo: float, n_hi: float, bands_per_octave: int = 3):
    """(centre, lower, upper) of the base-2 bands ``2^(k/b)`` lying wholly in [n_lo, n_hi]."""
    b = int(bands_per_octave)
    half = 1.0 / (2 * b)
    # 1e-9: 0.011 and 2.83 are the rounded edges 2^-6.5 and 2^1.5 of the ISO range
    k = np.arange(math.ceil(b * math.log2(n_lo) + 0.5 - 1e-9),
                  math.floor(b * math.log2(n_hi) - 0.5 + 1e-9) + 1)
    center = 2.0 ** (k / b)
    return center, center * 2.0 ** -half, center * 2.0 ** half


def band_average(psd: SpatialPSD, n_lo: float, n_hi: float, bands: str = 'third-octave') -> BandPSD:
    """Average the Welch bins in octave or one-third-octave bands.

    The Welch bins averaged in the octave or one-third-octave bands of [n_lo, n_hi] that the
    estimate resolves (lower edge >= ``psd.n_resolved``, upper edge <= Nyquist) and that hold
    at least one bin; a bin belongs to the band with ``lower <= n < upper``.
    """
    if bands not in BANDS_PER_OCTAVE:
        raise ValueError(f'bands must be one of {", ".join(BANDS_PER_OCTAVE)}, got {bands!r}')
    b = BANDS_PER_OCTAVE[bands]
    lo = max(n_lo, psd.n_resolved)
    hi = min(n_hi, psd.n_nyquist)
    if not lo < hi:
        empty = np.empty(0)
        return BandPSD(empty, empty, empty, empty, empty.astype(int), empty.astype(int), b)
    center, lower, upper = fractional_octave_bands(lo, hi, b)
    start = np.searchsorted(psd.n, lower, side='left')
    stop = np.searchsorted(psd.n, upper, side='left')
    keep = stop > start
    center, lower, upper, start, stop = (a[keep] for a in (center, lower, upper, start, stop))
    if not keep.any():
        return BandPSD(center, lower, upper, np.empty(0), start, stop, b)
    csum = np.concatenate(([0.0], np.cumsum(psd.G)))
    G = (csum[stop] - csum[start]) / (stop - start)
    return BandPSD(center, lower, upper, G, start, stop, b)


def spatial_to_temporal(n, G_d, speed: float) -> tuple[np.ndarray, np.ndarray]:
    """(f, G_q): a spatial PSD (cycles/m, m^3) as the temporal PSD at ``speed`` (m/s).

    F = n v (Hz), G_q = G_d / v (m^2/Hz). Same law as :meth:`RoadSpectrum.temporal`, for measured
    spectra.
    """
    if not (math.isfinite(speed) and speed > 0):
        raise ValueError(f'speed must be > 0 m/s, got {speed!r}')
    return np.asarray(n, dtype=float) * speed, np.asarray(G_d, dtype=float) / speed
