"""Validating the model against measured drives: the test half of the study (its Figure 15 b).

:func:`validate_drive` simulates the vehicle at a drive's speed over the measured road (MR, the
profile the drive went over; the drive's start on it from :mod:`.drive_start`) and over a
synthetic road of its ISO 8608 class (SR), and compares per channel: a_w (W_k, ISO 2631-1) and
RMS of test, MR and SR with their relative errors, the Welch PSDs over 0.5-80 Hz, the coherence
of MR with the test, and the third-octave bands where the model over- or under-predicts.
:func:`validate` runs several drives (:mod:`.measured_drive`) and tabulates a_w against speed.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from .drive_start import locate
from .measured_drive import CHANNELS, MeasuredDrive, load_road
from .spectra import band_means, checked_band, deviating_bands, third_octave_bands, welch_segment

#: The PSD band of the comparison (the W_k band of ISO 2631-1), Hz.
VALIDATION_BAND = (0.5, 80.0)
#: Bands where the model is off by more than this are reported as over/under-predicted, dB.
TOLERANCE_DB = 1.0
#: Bands where the test's coherence with MR is below this are not judged (noise, unmodelled).
COHERENT = 0.5


def _metrics(x, fs) -> dict:
    from comfort_eval.evaluator import evaluate

    return {'aw': float(evaluate(x, fs, 'Wk').aw), 'rms': float(np.std(x))}


def _error(model: float, test: float) -> float:
    return model / test - 1.0 if test > 0 else math.nan


def compare_channel(
    test, models: dict, fs: float, band, segment: int, tolerance_db: float
) -> dict:
    """Validate one channel of :func:`validate_drive`.

    Test against each model signal (``models``: 'mr', 'sr' -> array or None). Over- and
    under-prediction is looked for in the *coherent* bands only: where the test is coherent with MR
    (band-mean coherence at least :data:`COHERENT`; all bands without MR), i.e. where the test is
    the road's response and not sensor noise or what the model leaves out.
    """
    import scipy.signal

    kw: dict[str, Any] = dict(fs=fs, window='hann', nperseg=segment, detrend='constant')
    f, g_test = scipy.signal.welch(test, **kw)
    inside = (f >= band[0]) & (f <= band[1])
    center, low, high = third_octave_bands(band)
    test_bands = band_means(f, g_test, low, high)
    result: dict[str, Any] = {'test': _metrics(test, fs)}
    psd: dict[str, np.ndarray | None] = {'freq_hz': f[inside], 'test': g_test[inside]}
    bands: dict[str, Any] = {'centre_hz': center, 'lo_hz': low, 'hi_hz': high, 'test': test_bands}
    coherent = np.ones(center.size, dtype=bool)
    if models.get('mr') is not None:
        _, coherence = scipy.signal.coherence(test, models['mr'], **kw)
        psd['coherence_mr'] = coherence[inside]
        bands['coherence_mr'] = band_means(f, coherence, low, high)
        coherent = np.nan_to_num(bands['coherence_mr']) >= COHERENT
    bands['coherent'] = coherent
    over: dict[str, dict | None] = {}
    under: dict[str, dict | None] = {}
    for key, x in models.items():
        if x is None:
            result[key] = None
            psd[key] = bands[key] = bands[f'{key}_db'] = None
            over[key] = under[key] = None
            continue
        m = _metrics(x, fs)
        m.update(
            aw_error=_error(m['aw'], result['test']['aw']),
            rms_error=_error(m['rms'], result['test']['rms']),
        )
        result[key] = m
        _, g = scipy.signal.welch(x, **kw)
        psd[key] = g[inside]
        bands[key] = band_means(f, g, low, high)
        with np.errstate(divide='ignore', invalid='ignore'):
            bands[f'{key}_db'] = 10 * np.log10(bands[key] / test_bands)
        runs = deviating_bands(
            np.where(coherent, bands[f'{key}_db'], np.nan), low, high, tolerance_db
        )
        over[key], under[key] = runs['over'], runs['under']
    result.update(psd=psd, bands=bands, model_over=over, model_under=under)
    return result


def sr_class(road_source, road) -> str | None:
    """Return the ISO 8608 class of the synthetic road (SR).

    The given class, or the class of the measured road's fit with w = 2 (None when the profile could
    not be fitted).
    """
    if road_source.kind == 'iso':
        return road_source.what
    return road.info.get('iso_class_w2') or road.info.get('iso_class')


def validate_drive(
    vehicle,
    road_source,
    road,
    drive: MeasuredDrive,
    seed: int = 0,
    band=VALIDATION_BAND,
    tolerance_db: float = TOLERANCE_DB,
) -> dict:
    """Validate a measured drive against the model over the measured and a synthetic road.

    Test (the measured drive) against the model over the measured road (MR; ``road`` the processed
    profile, None for an ``iso:`` road) and over a synthetic road of its class (SR, from ``seed``),
    per channel (see the module docstring).
    """
    from halfcar_model.ride import drive as drive_over

    band, warnings = checked_band(drive, band)
    segment = welch_segment(drive, band)
    warnings = list(drive.warnings) + warnings
    result = drive.describe()
    mr = None
    if road is not None:
        sim, start, notes = locate(drive, road=road, vehicle=vehicle)
        warnings += notes
        mr = {
            name: sim.ride.outputs[CHANNELS[name][0]][start.lag : start.lag + drive.samples]
            for name in drive.channels
        }
        result['start'] = start.as_dict()
    else:
        result['start'] = None
    cls = sr_class(road_source, road)
    sr = None
    if cls is None:
        warnings.append(
            f'{road_source.text}: the profile has no ISO 8608 fit: no synthetic road (SR)'
        )
    else:
        ride = drive_over(vehicle, cls, drive.speed, drive.fs, drive.duration_s, seed=seed).ride
        sr = {name: ride.outputs[CHANNELS[name][0]][: drive.samples] for name in drive.channels}
    result['sr_road'] = (
        None if cls is None else {'iso_class': cls, 'seed': seed, 'source': f'iso:{cls}'}
    )
    result['channels'] = {
        name: compare_channel(
            drive.accel[name],
            {
                'mr': None if mr is None else mr[name] - mr[name].mean(),
                'sr': None if sr is None else sr[name] - sr[name].mean(),
            },
            drive.fs,
            band,
            segment,
            tolerance_db,
        )
        for name in drive.channels
    }
    result['band_hz'] = list(band)
    result['warnings'] = warnings
    return result


def speed_table(drives: list[dict], channel: str = 'seat') -> dict:
    """a_w of test, MR and SR against speed (the paper's Figure 15 b), drives sorted by speed."""
    rows = sorted((d for d in drives if channel in d['channels']), key=lambda d: d['speed_kmh'])

    def column(key, field='aw'):
        return [
            None if r['channels'][channel][key] is None else r['channels'][channel][key][field]
            for r in rows
        ]

    return {
        'channel': channel,
        'speeds_kmh': [r['speed_kmh'] for r in rows],
        'bags': [r['bag'] for r in rows],
        'test': column('test'),
        'mr': column('mr'),
        'sr': column('sr'),
        'mr_error': column('mr', 'aw_error'),
        'sr_error': column('sr', 'aw_error'),
    }


@dataclasses.dataclass(frozen=True, kw_only=True)
class ValidationResult:
    """The result of :func:`validate`.

    :meth:`as_dict` is the ``ridecomfort validate --json`` document (before the verb's ``vehicle``),
    keys in the order of the fields.

    Attributes
    ----------
    road : dict
        ``source`` (the ``--road`` text) and ``mr``: the measured road (``source``, ISO 8608
        ``iso_class``, ``iso_class_w2``, ``Gd_n0`` m^3, ``w``, ``length_m``), None for iso.
    band_hz : list of float
        The comparison band, Hz.
    tolerance_db : float
        The band deviation that counts as a model over or under the test, dB.
    drives : list of dict
        :func:`validate_drive` per drive: test against MR and SR per channel (a_w and RMS
        m/s^2 and their errors, PSDs, third-octave bands), the start on the road, warnings.
    speed_table : dict
        Seat a_w of test, MR and SR against the drives' speeds (km/h).
    warnings : list of str
        The drives' warnings.
    """

    road: dict
    band_hz: list[float]
    tolerance_db: float
    drives: list[dict]
    speed_table: dict
    warnings: list[str]

    def as_dict(self) -> dict:
        """Return the ``validate --json`` document, the fields in order."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}


def validate(
    vehicle,
    road_source,
    drives: list[MeasuredDrive],
    road=None,
    seed: int = 0,
    band=VALIDATION_BAND,
    tolerance_db: float = TOLERANCE_DB,
) -> ValidationResult:
    """Validate each drive (:func:`validate_drive`) and make the speed table.

    ``road`` the processed profile of a FILE road (read with :func:`~.measured_drive.load_road` when
    not given).
    """
    if road is None and road_source.kind != 'iso':
        road = load_road(road_source)
    results = [
        validate_drive(vehicle, road_source, road, d, seed, band, tolerance_db) for d in drives
    ]
    return ValidationResult(
        road={
            'source': road_source.text,
            'mr': None
            if road is None
            else {
                **{
                    key: road.info[key]
                    for key in ('source', 'iso_class', 'iso_class_w2', 'Gd_n0', 'w')
                    if key in road.info
                },
                'length_m': road.length_m,
            },
        },
        band_hz=results[0]['band_hz'] if results else list(band),
        tolerance_db=tolerance_db,
        drives=results,
        speed_table=speed_table(results),
        warnings=[w for r in results for w in r['warnings']],
    )
