"""Identification when only the road's ISO 8608 class is known.

Response PSDs (Welch, sixth-octave band means) fitted in log magnitude to the model's |H|^2 G_q with
one free road level shared by the drives (less accurate than a fit over the measured road; it says
so).
"""

from __future__ import annotations

import math
import time

import numpy as np

from halfcar_model.frequency import frequency_response
from halfcar_model.vehicle import SUSPENSION_NAMES
from ride_common.argument_error import ArgumentNote

from .identification import FIT_BAND, ClassIdentification, result_head, seat_aw_summary
from .least_squares import LOG_STEP, correlation_warnings, intervals, levenberg_marquardt
from .measured_drive import CHANNELS, MeasuredDrive
from .model_response import (
    MAX_FACTOR,
    aw_wk,
    check_parameters,
    checked_vehicle,
    sampled_frequency_response,
    vehicle_batch,
)
from .spectra import checked_band, welch_segment

#: Bands per octave of the log-PSD fit.
CLASS_BANDS_PER_OCTAVE = 6


class _ClassOnly:
    """The class-only fit: residuals in dB of band-mean PSDs, model over test.

    ``x`` = [log factors (p), log road level, log noise floor per channel]; the model is road level
    x |H|^2 G_q + a white noise floor.
    """

    def __init__(self, vehicle, names, spectrum, drives, band):
        import scipy.signal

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
            psds = []
            for c in d.channels:
                f, g = scipy.signal.welch(
                    d.accel[c], fs=d.fs, window='hann', nperseg=segment, detrend='constant'
                )
                psds.append(g)
            inside = (f >= edges[0]) & (f < edges[-1])
            f, G = f[inside], np.stack(psds)[:, inside]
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
        """Return the initial point.

        The vehicle as given, the road level matching the mean band PSD, each noise floor 30 dB
        under the channel's quietest band.
        """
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


def _common_band(drives, band) -> tuple[tuple[float, float], list[str]]:
    """Return the fit band every drive's sample rate carries, and the drives' warnings."""
    warnings, bands = [], []
    for d in drives:
        b, notes = checked_band(d, band, 'fit band')
        warnings += list(d.warnings) + notes
        bands.append(b)
    return (max(b[0] for b in bands), min(b[1] for b in bands)), warnings


def _drive_reports(problem: _ClassOnly, r, vehicles: dict, fitted) -> tuple[dict, list[dict]]:
    """Return the per-drive reports and the residuals of each channel over all drives.

    Per drive: the band residuals (dB) per channel, the seat a_w of the test and of each of
    ``vehicles`` (frequency domain, on the ``fitted`` road spectrum); and the residuals of each
    channel over all drives.
    """
    from comfort_eval.metrics import aw_from_psd
    from halfcar_model.frequency import frequency_grid

    f = frequency_grid((0.5, 80.0), 256)
    residual_sq: dict[str, list[np.ndarray]] = {}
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
        for key, v in vehicles.items():
            H = frequency_response(v, f, speed=d.speed, outputs=('seat_accel',))['seat_accel']
            aw[key] = float(aw_from_psd(f, np.abs(H) ** 2 * fitted.temporal(f, d.speed)))
        per_drive.append(
            {
                **d.describe(),
                'residual_db': per,
                'seat_aw': {'test': aw_wk(d.accel['seat'], d.fs), **aw},
            }
        )
    return residual_sq, per_drive


def identify_class_only(
    vehicle,
    road_class: str,
    drives: list[MeasuredDrive],
    parameters=SUSPENSION_NAMES,
    band=FIT_BAND,
) -> ClassIdentification:
    """Identify ``parameters`` when only the road's ISO 8608 class is known.

    A log-PSD fit with one free road level (less accurate; see the module docstring).
    """
    from road_profile.iso8608 import RoadSpectrum


    t0 = time.perf_counter()
    names = check_parameters(vehicle, parameters)
    band, warnings = _common_band(drives, band)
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
    identified = checked_vehicle(vehicle, names, factors)
    dof = max(r.size - x.size, 1)
    s2 = float(r @ r) / dof
    covariance = s2 * np.linalg.pinv(J.T @ J)
    floors = {c: float(math.exp(x[p + 1 + i])) for i, c in enumerate(problem.channels)}
    estimate = {n: float(getattr(identified, n)) for n in names}
    interval, log_sd = intervals(names, estimate, covariance)
    warnings += correlation_warnings(names, covariance)
    fitted = RoadSpectrum(spectrum.gd_n0 * level, spectrum.w)
    residual_sq, per_drive = _drive_reports(problem, r, {'identified': identified, 'initial': vehicle}, fitted)
    seat_aw = seat_aw_summary(per_drive)
    warnings.append(ArgumentNote(
        'only the road class is known: the parameters come from a fit of response PSD '
        'magnitudes with a free road level, less accurate than a fit over the measured road '
        '(give ', 'road', ' FILE, the profile driven, when you have it)'
    ))
    return ClassIdentification(
        method='road',
        method_description=f'road class only (iso:{road_class}): log-PSD fit with one free '
        'road level; less accurate',
        less_accurate=True,
        **result_head(vehicle, names, factors, estimate, interval, log_sd),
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
