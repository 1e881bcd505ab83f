"""A profile file's ISO 8608 analysis: read, process, fit, check it is plausible.

The chain behind ``ridecomfort road fit`` and ``ridecomfort simulate --road FILE``; its result
is the ``road fit`` JSON.
"""

from __future__ import annotations

from typing import Any

from ride_common.argument_error import ArgumentError

from .fit import fit_profile
from .iso8608 import CLASSIFICATION_BAND
from .measured import ProcessedProfile, implausibility, load_measured_road


def analyze_road(road: ProcessedProfile, band=CLASSIFICATION_BAND, bands: str = 'third-octave',
                 segment_m: float | None = None, force: bool = False, require_fit: bool = True) -> dict:
    """Return the ISO 8608 fit of a processed profile with what was done to it (the ``road fit`` result).

    An implausible profile (mm read as m) is an error unless ``force``; a profile too short to fit is an
    error unless not ``require_fit`` (then ``fit_error`` says why).
    """
    warnings: list[str] = []
    result: dict[str, Any]
    try:
        fit = fit_profile(road.elevation, road.dx, band=band, bands=bands, segment_m=segment_m)
    except ValueError as exc:
        if require_fit:
            raise ValueError(f'{road.source}: {exc}') from None
        fit, result = None, {'fit_error': str(exc)}
    why = implausibility(road, fit.fit.gd_n0_w2 if fit else None)
    if why:
        if not force:
            raise ArgumentError(why + '; force to go on', ('force',))
        warnings.append(why)
    if fit:
        result = fit.as_dict()
    result.update({'file': road.source, 'samples_read': road.info['samples_read'],
                   'resampled': road.info['resampled'], 'units': road.info['units'],
                   'grade_percent': road.info['grade_percent'],
                   'mean_elevation_m': road.info['mean_elevation_m'], 'range_m': road.info['range_m'],
                   'highpass_m': road.info['highpass_m'], 'warnings': warnings})
    if not fit:
        result.update({'samples': road.info['samples'], 'spacing_m': road.dx})
    return result


def analyze_road_file(path=None, elevation_unit=None, resample_dx=None, highpass_m=None,
                      band=CLASSIFICATION_BAND, bands='third-octave', segment_m=None,
                      force=False) -> tuple[ProcessedProfile, dict]:
    """Read, process and fit a profile file: (the processed road, the ``road fit`` result)."""
    road = load_measured_road(path, elevation_unit=elevation_unit, dx=resample_dx, highpass_m=highpass_m)
    return road, analyze_road(road, band, bands, segment_m, force)
