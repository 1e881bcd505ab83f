"""The ISO 8608 straight line through a displacement PSD, and the road's class.

    log10 G_d(n) = log10 G_d(n0) - w log10(n / n0)          n0 = 0.1 cycles/m

fitted by least squares in log-log coordinates twice: with w free (the road's waviness) and
with w = 2 fixed (the fit the ISO 8608 classes are defined for; its G_d(n0) gives the class).

Band means, not raw bins. The line is fitted to the one-third-octave (or octave) band means
of the Welch PSD, as ISO 8608 smooths the spectrum before it fits:

* raw bins are spaced linearly, so a raw-bin fit over 0.011-2.83 cycles/m puts half its
  weight in the top octave and three quarters in the top two; band means weight every octave
  alike, which is what a line in log-log coordinates means;
* the mean is taken of the PSD itself and the log after: the log of a chi-square distributed
  bin is biased low (by 2.5 dB for a single periodogram), the log of a band mean much less.

On a real road, whose spectrum is not a straight line, the two differ by up to a class
(``docs/iso8608.md`` gives the figures of the shipped measured road). The raw-bin line is
reported beside the band fit for comparison.

A band with few bins is not represented by its centre: its mean is compared with the model's
mean over the same bins, i.e. the band sits at n_eff = (mean n_k^-w)^(-1/w), recomputed with
the fitted w until it settles. A pure power law is then recovered exactly.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from .iso8608 import CLASSIFICATION_BAND, N0, classify
from .psd import (
    BANDS_PER_OCTAVE,
    MIN_BINS,
    MIN_SEGMENTS,
    BandPSD,
    SpatialPSD,
    band_average,
    fractional_octave_bands,
    welch_psd,
)

#: Fewest bands (or bins) a fit is made from: two parameters and one degree of freedom.
MIN_POINTS = 3


@dataclasses.dataclass(frozen=True)
class LineFit:
    """The levels and slopes of one line fit to a PSD, with their goodness.

    G_d(n0) (m^3) and w of the free fit with its R^2 (log-log), the level of the w = 2 fit
    with its R^2, the number of points (bands or bins) and the band they span (cycles/m).
    """

    gd_n0: float
    w: float
    r2: float
    gd_n0_w2: float
    r2_w2: float
    points: int
    n_range: tuple[float, float]
    n0: float = N0

    @property
    def iso_class(self) -> str:
        """The class whose range holds the free fit's G_d(n0) (nominal when w != 2)."""
        return classify(self.gd_n0)

    @property
    def iso_class_w2(self) -> str:
        """The ISO 8608 class: from the w = 2 fit."""
        return classify(self.gd_n0_w2)

    def as_dict(self) -> dict:
        """Return the fit as the JSON keys of ``road fit``."""
        return {'Gd_n0': self.gd_n0, 'w': self.w, 'iso_class': self.iso_class,
                'Gd_n0_w2': self.gd_n0_w2, 'iso_class_w2': self.iso_class_w2,
                'r2': self.r2, 'r2_w2': self.r2_w2, 'points': self.points,
                'n_range': list(self.n_range)}


def fit_line(n, G, n0: float = N0) -> LineFit:
    """Least-squares ISO 8608 line through points (n cycles/m, G m^3), free w and w = 2."""
    n, G = np.asarray(n, dtype=float), np.asarray(G, dtype=float)
    if n.size < MIN_POINTS:
        raise ValueError(f'a fit needs at least {MIN_POINTS} points, got {n.size}')
    if not (np.all(n > 0) and np.all(G > 0) and np.all(np.isfinite(G))):
        raise ValueError('the PSD to fit must be positive and finite')
    x, y = np.log10(n / n0), np.log10(G)
    return _line(x, y, x, n0, (float(n.min()), float(n.max())))


def _line(x, y, x_w2, n0, n_range) -> LineFit:
    """Free fit of y = a - w x, and the w = 2 fit y = a2 - 2 x_w2 (abscissae may differ)."""
    ss_tot = float(np.sum((y - y.mean()) ** 2))
    slope, a = np.polyfit(x, y, 1)
    res = y - (a + slope * x)
    a2 = float(np.mean(y + 2.0 * x_w2))
    res2 = y - (a2 - 2.0 * x_w2)
    r2 = 1.0 - float(res @ res) / ss_tot if ss_tot > 0 else 1.0
    r2_w2 = 1.0 - float(res2 @ res2) / ss_tot if ss_tot > 0 else float(res2 @ res2 == 0)
    return LineFit(gd_n0=float(10.0 ** a), w=float(-slope), r2=r2, gd_n0_w2=float(10.0 ** a2),
                   r2_w2=r2_w2, points=int(y.size), n_range=n_range, n0=n0)


def effective_frequency(psd: SpatialPSD, bands: BandPSD, w: float) -> np.ndarray:
    """n_eff = (mean over a band's bins of n^-w)^(-1/w).

    Where the line's value equals its band mean (the geometric mean of the bins for w = 0).
    """
    n = psd.n[np.concatenate([np.arange(a, b) for a, b in zip(bands.start, bands.stop)])]
    offsets = np.concatenate(([0], np.cumsum(bands.bins)[:-1]))
    if abs(w) < 1e-9:
        return np.exp(np.add.reduceat(np.log(n), offsets) / bands.bins)
    return (np.add.reduceat(n ** -w, offsets) / bands.bins) ** (-1.0 / w)


def fit_bands(psd: SpatialPSD, bands: BandPSD, n0: float = N0) -> LineFit:
    """Return the ISO 8608 line through the band means (each band at its effective frequency)."""
    if bands.G.size < MIN_POINTS:
        raise ValueError(f'a fit needs at least {MIN_POINTS} bands, got {bands.G.size}')
    if not np.all(bands.G > 0):
        raise ValueError('the PSD is zero in part of the band: is the profile flat?')
    y = np.log10(bands.G)
    x_w2 = np.log10(effective_frequency(psd, bands, 2.0) / n0)
    w = 2.0
    for _ in range(50):
        fit = _line(np.log10(effective_frequency(psd, bands, w) / n0), y, x_w2, n0,
                    (float(bands.lower[0]), float(bands.upper[-1])))
        if abs(fit.w - w) < 1e-10:
            break
        w = fit.w
    return fit


def fit_bins(psd: SpatialPSD, n_lo: float, n_hi: float, n0: float = N0) -> LineFit:
    """Return the same line through the raw Welch bins in [n_lo, n_hi) (for comparison only)."""
    inside = (psd.n >= n_lo) & (psd.n < n_hi)
    if inside.sum() < MIN_POINTS:
        raise ValueError(f'a fit needs at least {MIN_POINTS} bins, got {int(inside.sum())}')
    fit = fit_line(psd.n[inside], psd.G[inside], n0)
    return dataclasses.replace(fit, n_range=(float(n_lo), float(n_hi)))


@dataclasses.dataclass(frozen=True)
class ProfileFit:
    """The ISO 8608 analysis of a profile.

    The band fit (the result), the raw-bin fit beside it, the Welch estimate and its band means.
    """

    fit: LineFit
    raw: LineFit
    psd: SpatialPSD
    bands: BandPSD
    samples: int
    dx: float
    band: tuple[float, float]
    bands_name: str

    def as_dict(self) -> dict:
        """Return the ``road fit`` JSON: G_d in m^3, n in cycles/m."""
        f = self.fit
        return {
            'Gd_n0': f.gd_n0, 'w': f.w, 'iso_class': f.iso_class,
            'Gd_n0_w2': f.gd_n0_w2, 'iso_class_w2': f.iso_class_w2,
            'n_range': list(f.n_range), 'samples': self.samples, 'spacing_m': self.dx,
            'r2': f.r2, 'r2_w2': f.r2_w2, 'n0': f.n0,
            'method': f'least squares in log-log through {self.bands_name} band means of a Welch PSD',
            'band_requested': list(self.band),
            'welch': {'segment_m': self.psd.segment_m, 'segments': self.psd.segments,
                      'window': 'hann', 'overlap': 0.5, 'n_resolved': self.psd.n_resolved},
            'bands': {'n': self.bands.center, 'G': self.bands.G, 'bins': self.bands.bins},
            'raw_bins': self.raw.as_dict(),
        }


def fit_profile(z, dx: float, band: tuple[float, float] = CLASSIFICATION_BAND,
                bands: str = 'third-octave', segment_m: float | None = None,
                n0: float = N0) -> ProfileFit:
    """Fit a processed profile to ISO 8608.

    ISO 8608 analysis of a uniformly sampled, de-averaged and detrended profile ``z`` (m)
    with spacing ``dx`` (m): Welch PSD, band means over the part of ``band`` (cycles/m) the
    record resolves, the band fit and the raw-bin fit.
    """
    z = np.asarray(z, dtype=float)
    requested = _check_band(band)
    if not dx > 0:
        raise ValueError(f'the spacing must be > 0 m, got {dx!r}')
    n_lo, n_hi = requested[0], min(requested[1], 0.5 / dx)
    if bands not in BANDS_PER_OCTAVE:
        raise ValueError(f'bands must be one of {", ".join(BANDS_PER_OCTAVE)}, got {bands!r}')
    try:
        psd = welch_psd(z, dx, n_lo=n_lo, segment_m=segment_m)
    except ValueError as exc:
        raise ValueError(f'{exc}; the fit needs {required(dx, band, bands)}') from None
    means = band_average(psd, n_lo, n_hi, bands)
    if means.G.size < MIN_POINTS:
        raise ValueError(
            f'{z.size} samples over {(z.size - 1) * dx:g} m at {dx:g} m resolve '
            f'n = {psd.n_resolved:.3g}-{psd.n_nyquist:.3g} cycles/m: fewer than {MIN_POINTS} '
            f'{bands} bands of {n_lo:g}-{n_hi:g} cycles/m (the fit needs {required(dx, band, bands)})')
    fit = fit_bands(psd, means, n0)
    raw = fit_bins(psd, means.lower[0], means.upper[-1], n0)
    return ProfileFit(fit=fit, raw=raw, psd=psd, bands=means, samples=int(z.size), dx=float(dx),
                      band=requested, bands_name=bands)


def required(dx: float, band=CLASSIFICATION_BAND, bands: str = 'third-octave') -> str:
    """Describe what a profile sampled every ``dx`` m needs for a fit in ``band``, as text."""
    n_lo, n_hi = _check_band(band)
    nyquist = 0.5 / dx
    _, lower, upper = fractional_octave_bands(n_lo, n_hi if math.isfinite(n_hi) else nyquist,
                                              BANDS_PER_OCTAVE[bands])
    if lower.size < MIN_POINTS:
        return f'a band holding at least {MIN_POINTS} {bands} bands'
    carried = upper <= nyquist
    if carried.sum() < MIN_POINTS:
        return f'a spacing of at most {0.5 / upper[MIN_POINTS - 1]:.3g} m'
    # the record is cut into MIN_SEGMENTS half-overlapping segments of 2 L / (MIN_SEGMENTS + 1)
    length = MIN_BINS / lower[carried][-MIN_POINTS] * (MIN_SEGMENTS + 1) / 2
    return f'at least {length:.3g} m, i.e. {int(np.ceil(length / dx))} samples'


def _check_band(band) -> tuple[float, float]:
    """(low, high) cycles/m; a high of None means no limit but the spacing's."""
    try:
        n_lo, n_hi = (math.inf if b is None and i else float(b) for i, b in enumerate(band))
    except (TypeError, ValueError):
        raise ValueError(f'a band is (low, high) in cycles/m, got {band!r}') from None
    if not (math.isfinite(n_lo) and 0 < n_lo < n_hi):
        raise ValueError(f'a band needs 0 < low < high cycles/m, got {band!r}')
    return n_lo, n_hi
