"""The roads a ride drives over: a synthetic ISO 8608 class (``iso:C``) or a profile file.

One spelling for the whole suite: ``iso:<class>`` (A-H) is a synthetic road of that class,
anything else a profile file. :func:`parse_road` reads the spelling, :func:`synthetic_road`
and :func:`profile_road` make the :class:`Road` (distance and elevation, m, with what was done
to it), which :func:`halfcar_model.ride.drive` drives.

* ``iso``: synthesised from a seed with :mod:`road_profile.synthesis` at a spacing the caller
  chooses (the simulation uses v / fs: one road sample per time step), over the default band
  (0.011 cycles/m up to what the spacing carries), and fitted per ISO 8608;
* ``file``: the profile de-averaged and detrended (resampled, high-passed if asked) as ISO 8608
  describes (:mod:`road_profile.measured`), with its ISO 8608 analysis.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from .iso8608 import ROAD_CLASSES, RoadSpectrum
from .limits import MAX_ROAD_SAMPLES

#: Seed of an ``iso:`` road when none is given.
DEFAULT_SEED = 0


@dataclasses.dataclass(frozen=True)
class RoadSource:
    """A road as the user names it: ``kind`` 'iso' (``what`` = class A-H) or 'file' (a path)."""

    kind: str
    what: str

    @property
    def text(self) -> str:
        """The source as the user writes it (``iso:CLASS`` or the file)."""
        return f'iso:{self.what}' if self.kind == 'iso' else self.what

    @property
    def spectrum(self) -> RoadSpectrum:
        """The nominal spectrum of an iso road (w = 2)."""
        if self.kind != 'iso':
            raise ValueError(f'{self.text} is a profile file, not an ISO 8608 class')
        return RoadSpectrum.from_class(self.what)


def parse_road(text: str) -> RoadSource:
    """``iso:<class>`` -> the class (case-insensitive, A-H); anything else -> a profile file."""
    text = str(text)
    if text.lower().startswith('iso:'):
        name = text[4:].strip().upper()
        if name not in ROAD_CLASSES:
            raise ValueError(f'unknown ISO 8608 road class in {text!r} (use iso:A ... iso:H)')
        return RoadSource('iso', name)
    if not text:
        raise ValueError('a road is iso:CLASS or a profile file')
    return RoadSource('file', text)


@dataclasses.dataclass(frozen=True)
class Road:
    """A road ready to drive.

    ``distance`` (m, increasing) and ``elevation`` (m), with ``info`` (its source, generator or
    processing, and its ISO 8608 fit) and ``warnings``.
    """

    distance: np.ndarray
    elevation: np.ndarray
    info: dict
    warnings: tuple[str, ...] = ()

    @property
    def length_m(self) -> float:
        """Length of the road, m."""
        return float(self.distance[-1] - self.distance[0])


def synthetic_road(name: str, samples: int, dx: float, seed: int = DEFAULT_SEED,
                   method: str = 'spectral', envelope_m: float | None = None) -> Road:
    """Synthesise a road of an ISO 8608 class.

    ``samples`` samples at spacing ``dx`` (m) of a synthetic road of ISO 8608 class ``name``
    (w = 2), generated from ``seed`` by ``method`` ('spectral' or 'harmonic').
    """
    from .fit import fit_profile
    from .synthesis import RoadStream, generate
    samples = int(samples)
    if not 2 <= samples <= MAX_ROAD_SAMPLES:
        raise ValueError(f'a road of {samples:,} samples: it needs 2 to {MAX_ROAD_SAMPLES:,}')
    if not (math.isfinite(dx) and dx > 0):
        raise ValueError(f'the spacing must be > 0 m, got {dx!r}')
    spectrum = RoadSpectrum.from_class(name)
    warnings: tuple[str, ...]
    if method == 'spectral':
        stream = RoadStream(spectrum, dx, seed=seed, envelope_m=envelope_m)
        z, band, warnings = stream.next(samples), stream.band, ()
    else:
        road = generate(spectrum, (samples - 1) * dx, dx, method=method, seed=seed, envelope_m=envelope_m)
        z, band, warnings = road.elevation, road.band, tuple(road.warnings)
    x = np.arange(samples) * dx
    info = {'source': f'iso:{name}', 'nominal': {'iso_class': name, **spectrum.describe()},
            'generator': {'method': method, 'seed': seed, 'band': list(band), 'spacing_m': dx,
                          'envelope_m': envelope_m},
            'length_m': float(x[-1]), 'warnings': list(warnings)}
    try:
        info.update(fit_profile(z, dx).as_dict())
    except ValueError as exc:
        info['fit_error'] = str(exc)
    return Road(x, z, info, warnings)


def profile_road(path=None, elevation_unit: str | None = None, resample_dx: float | None = None,
                 highpass_m: float | None = None, envelope_m: float | None = None,
                 force: bool = False) -> Road:
    """Read and analyse a measured profile file as a road to drive.

    The processed profile file ``path`` (default: the shipped measured road) with its ISO 8608
    analysis (a profile too short to fit is still driven; ``fit_error`` says why).
    """
    from .analysis import analyze_road
    from .measured import load_measured_road
    from .synthesis import envelope
    road = load_measured_road(path, elevation_unit=elevation_unit, dx=resample_dx, highpass_m=highpass_m)
    info: dict[str, Any] = {'source': road.source}
    info.update(analyze_road(road, force=force, require_fit=False))
    z = road.elevation if envelope_m is None else envelope(road.elevation, road.dx, envelope_m)
    info['envelope_m'] = envelope_m
    return Road(road.distance, z, info, tuple(info.get('warnings', ())))
