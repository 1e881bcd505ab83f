"""The spectral analysis validation and identification share.

Welch segments long enough for a band, a band limited to what the sample rate carries, third-octave
bands and their means.
"""

from __future__ import annotations

import math

import numpy as np

from .measured_drive import MeasuredDrive

#: Welch segments span this many periods of the lowest frequency of the band (4 at 0.5 Hz: 8 s,
#: 0.125 Hz lines) ...
SEGMENT_PERIODS = 4.0
#: ... and a drive must hold at least this many half-overlapping segments.
MIN_SEGMENTS = 3


def welch_segment(drive: MeasuredDrive, band) -> int:
    """Return the samples per Welch segment for ``band`` (Hz): :data:`SEGMENT_PERIODS` periods of its low end.

    Raises ValueError (one line) for a drive too short for :data:`MIN_SEGMENTS` of them.
    """
    lo = float(band[0])
    segment = int(round(SEGMENT_PERIODS / lo * drive.fs))
    needed = (MIN_SEGMENTS + 1) * segment // 2
    if drive.samples < needed:
        raise ValueError(
            f'{drive.path}: the drive lasts {drive.duration_s:.3g} s; the band from {lo:g} Hz '
            f'needs at least {needed / drive.fs:.3g} s ({MIN_SEGMENTS} Welch segments of '
            f'{segment / drive.fs:.3g} s, half overlapping)'
        )
    return segment


def checked_band(
    drive: MeasuredDrive, band, what: str = 'band'
) -> tuple[tuple[float, float], list[str]]:
    """``band`` (Hz) limited to 0.45 fs, with a warning when it had to be."""
    lo, hi = float(band[0]), float(band[1])
    top = 0.45 * drive.fs
    if lo >= top:
        raise ValueError(
            f'{drive.path}: the {what} starts at {lo:g} Hz, above what {drive.fs:g} Hz '
            'sampling carries'
        )
    if hi > top:
        return (lo, top), [
            f'{drive.path}: the {what} ends at {top:.4g} Hz, 0.45 of the {drive.fs:g} Hz '
            f'sample rate, not {hi:g} Hz'
        ]
    return (lo, hi), []


def third_octave_bands(band) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Return (centre, low, high) of the third-octave bands whose centres lie within ``band`` (Hz).

    The bands are base 10 (IEC 61260: 10^(k/10) Hz).
    """
    k = np.arange(
        math.ceil(10 * math.log10(band[0]) - 1e-9), math.floor(10 * math.log10(band[1]) + 1e-9) + 1
    )
    center = 10.0 ** (k / 10)
    return center, center * 10**-0.05, center * 10**0.05


def band_means(f, psd, low, high) -> np.ndarray:
    """Mean PSD over the lines of each band [low, high) (NaN where a band has no line)."""
    out = np.full(low.size, np.nan)
    for i, (lo, hi) in enumerate(zip(low, high)):
        inside = (f >= lo) & (f < hi)
        if np.any(inside):
            out[i] = float(np.mean(psd[inside]))
    return out


def deviating_bands(ratio_db, low, high, tolerance_db: float) -> dict:
    """Return the runs of adjacent bands where the model deviates from the test by more than ``tolerance_db``.

    Above (``over``) or below (``under``): each ``{'lo_hz', 'hi_hz', 'worst_db'}``.
    """
    out: dict[str, list[dict]] = {'over': [], 'under': []}
    for kind, sign in (('over', 1.0), ('under', -1.0)):
        run = None
        for i, r in enumerate(ratio_db):
            if math.isfinite(r) and sign * r > tolerance_db:
                if run is None:
                    run = {'lo_hz': float(low[i]), 'hi_hz': float(high[i]), 'worst_db': float(r)}
                else:
                    run['hi_hz'] = float(high[i])
                    run['worst_db'] = (
                        float(r) if sign * r > sign * run['worst_db'] else run['worst_db']
                    )
            elif run is not None:
                out[kind].append(run)
                run = None
        if run is not None:
            out[kind].append(run)
    return out
