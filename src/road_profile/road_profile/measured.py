"""Measured road profiles: reading, checking and ISO 8608 pre-processing.

Files. Either a CSV with a header naming the columns and their unit, ``distance_m`` or
``distance_mm`` and ``elevation_m`` or ``elevation_mm`` (other columns are ignored), or
headerless two-column text (whitespace or comma separated): distance in m, elevation in m (or
in mm with ``elevation_unit='mm'``). Blank lines and ``#`` comments are skipped; every other
line is a sample, and any line that is not one (a missing column, a non-number, NaN/inf, a
distance that does not increase) is an error naming the file and line.

Processing (:func:`process_profile`), as ISO 8608 describes:

1. spacing: a profile whose steps agree within 0.1 % is uniform (the rounding of the distance
   column); any other profile is resampled by linear interpolation onto a uniform grid at its
   median step (or the ``dx`` asked for), and the result says so;
2. de-average and detrend: the least-squares line through the elevations is removed (the mean
   and the grade, reported);
3. optionally a high-pass removing wavelengths longer than ``highpass_m``: a zero-phase
   Butterworth filter (order 2 run forward and backward, -6 dB at 1 / highpass_m).

Plausibility. A detrended elevation range of over 1 m together with a w = 2 level above the top
of class H is not a road in metres; it is almost surely a file in millimetres read as metres,
and :func:`implausibility` says so. (The range alone is no test: the shipped 544 m road spans
1.19 m after detrending, its vertical curve.)

The whole chain, read, process and fit, is :func:`road_profile.analysis.analyze_road_file`.
"""

from __future__ import annotations

import dataclasses
from importlib import resources
import math
import os
from pathlib import Path

import numpy as np

from .iso8608 import ROAD_CLASSES
from .limits import MAX_ROAD_SAMPLES

#: Header names: the column they name (their unit is the suffix).
HEADER_COLUMNS = {'distance_m': 'distance', 'distance_mm': 'distance',
                  'elevation_m': 'elevation', 'elevation_mm': 'elevation'}
#: Metres per unit.
UNITS = {'m': 1.0, 'mm': 1e-3}
#: Steps within this fraction of the median step count as uniform.
SPACING_TOLERANCE = 1e-3
#: Above this detrended elevation range (m) a profile is suspect of being in mm ...
MAX_PLAUSIBLE_RANGE_M = 1.0
#: ... if its w = 2 level is also above class H (the classes span a factor 2 either side of
#: their geometric mean; H is open above, here closed by the same rule), m^3.
MAX_PLAUSIBLE_GD_N0 = 2.0 * ROAD_CLASSES['H'].geometric_mean

DEFAULT_ROAD = 'data/measured_road_profile_1.txt'
#: Largest |distance| (m) and |elevation| (m, after the unit) a profile may hold: far beyond any
#: road on Earth, so a larger number is a unit or scaling slip (and doubles stay far from
#: overflow in the differences and the spectra).
MAX_ABS_DISTANCE_M = 1e9
MAX_ABS_ELEVATION_M = 1e7
#: Largest profile file read, bytes: the text, its lines and the numbers take several times
#: the file's size in memory (the shipped 544 m road is 30 kB; 256 MiB is some 10 million samples).
MAX_FILE_BYTES = 256 << 20


def default_measured_road() -> Path:
    """Return the shipped measured road.

    A profilometer record, 544 m at 0.25 m (attribution in ``data/measured_road_profile_1.README.md``).
    """
    return Path(str(resources.files(__package__).joinpath(DEFAULT_ROAD)))


@dataclasses.dataclass(frozen=True)
class Profile:
    """A profile as read: distance and elevation in m (absolute, as in the file)."""

    distance: np.ndarray
    elevation: np.ndarray
    source: str
    units: dict
    header: bool


def _is_content(line: str) -> bool:
    s = line.strip()
    return bool(s) and not s.startswith('#')


def _split(line: str, delimiter):
    return [t.strip() for t in line.split(delimiter)] if delimiter else line.split()


def _is_number(token: str) -> bool:
    try:
        float(token)
    except ValueError:
        return False
    return True


def read_profile(path, elevation_unit: str | None = None) -> Profile:
    """Read a profile file (see the module docstring).

    ``elevation_unit`` ('m' or 'mm') is the unit of a headerless file's elevations (a header names its
    own).
    """
    source = os.fspath(path)
    if elevation_unit is not None and elevation_unit not in UNITS:
        raise ValueError(f'the elevation unit must be m or mm, got {elevation_unit!r}')
    try:
        size = Path(path).stat().st_size
        if size > MAX_FILE_BYTES:
            raise ValueError(f'{source}: {size:,} bytes is more than the {MAX_FILE_BYTES:,} a profile file '
                             'may have here (split it or take every n-th sample)')
        text = Path(path).read_text(encoding='utf-8')
    except UnicodeDecodeError as exc:
        raise ValueError(f'{source}: not a text file ({exc.reason} at byte {exc.start})') from None
    lines = text.splitlines()
    first = next((i for i, line in enumerate(lines) if _is_content(line)), None)
    if first is None:
        raise ValueError(f'{source}: empty file: no data lines')
    delimiter = ',' if ',' in lines[first] else None
    tokens = _split(lines[first], delimiter)
    header = not any(_is_number(t) for t in tokens)      # a data line with a bad cell is data
    if header:
        names = [t.lower() for t in tokens]
        columns = _header_columns(names, source, first + 1, lines[first].strip())
        units = {col: names[i].rsplit('_', 1)[1] for col, i in columns.items()}
        if elevation_unit is not None and elevation_unit != units['elevation']:
            raise ValueError(f'{source} line {first + 1}: the header gives the elevation in '
                             f'{units["elevation"]}, but the elevation unit asked for is {elevation_unit}')
        start = first + 1
    else:
        columns = {'distance': 0, 'elevation': 1}
        units = {'distance': 'm', 'elevation': elevation_unit or 'm'}
        start = first
    if not any(_is_content(line) for line in lines[start:]):
        raise ValueError(f'{source}: a header (line {first + 1}) but no data lines')
    raw_x, raw_z = _parse(lines, start, delimiter, columns, not header, source)
    _check_samples(raw_x, raw_z, lines, start, source, units)
    return Profile(distance=raw_x * UNITS[units['distance']], elevation=raw_z * UNITS[units['elevation']],
                   source=source, units=units, header=header)


def _header_columns(names, source, line_no, text) -> dict:
    found = {}
    for i, name in enumerate(names):
        if name in HEADER_COLUMNS:
            col = HEADER_COLUMNS[name]
            if col in found:
                raise ValueError(f'{source} line {line_no}: two {col} columns in the header {text!r}')
            found[col] = i
    if len(found) < 2:
        raise ValueError(f'{source} line {line_no}: the header needs a distance_m or distance_mm and '
                         f'an elevation_m or elevation_mm column, got {text!r}')
    return found


def _parse(lines, start, delimiter, columns, exact, source) -> tuple[np.ndarray, np.ndarray]:
    """(distance, elevation) of the data rows.

    numpy's parser, and on any failure a line-by-line scan that names the first bad line. ``exact``:
    every row has exactly the two columns (headerless); else the rows need the header's distance and
    elevation columns only.
    """
    used = (columns['distance'], columns['elevation'])
    try:
        data = np.loadtxt(lines[start:], delimiter=delimiter, comments='#', ndmin=2, dtype=float,
                          usecols=None if exact else used)
        if not exact or data.shape[1] == 2:            # usecols keeps their order
            return data[:, 0], data[:, 1]
    except ValueError:
        pass
    names = {i: col for col, i in columns.items()}
    need = max(used) + 1
    for no, line in enumerate(lines[start:], start + 1):
        if not _is_content(line):
            continue
        tokens = _split(line.split('#', 1)[0], delimiter)
        if (len(tokens) != 2) if exact else (len(tokens) < need):
            what = '2 columns (distance, elevation)' if exact else f'at least {need} columns (as the header)'
            raise ValueError(f'{source} line {no}: expected {what}, got {len(tokens)}: {line.strip()!r}')
        for i in used:
            if not _is_number(tokens[i]):
                raise ValueError(f'{source} line {no}: {names[i]} {tokens[i]!r} is not a number')
    raise ValueError(f'{source}: the data cannot be read as numbers')


def _line_of_row(lines, start, row) -> int:
    """File line number (1-based) of data row ``row``."""
    count = -1
    for no, line in enumerate(lines[start:], start + 1):
        if _is_content(line):
            count += 1
            if count == row:
                return no
    return len(lines)


def _check_samples(x, z, lines, start, source, units):
    for name, values in (('distance', x), ('elevation', z)):
        bad = np.flatnonzero(~np.isfinite(values))
        if bad.size:
            raise ValueError(f'{source} line {_line_of_row(lines, start, bad[0])}: {name} is '
                             f'{float(values[bad[0]])!r}, not a finite number')
    for name, values, limit in (('distance', x, MAX_ABS_DISTANCE_M), ('elevation', z, MAX_ABS_ELEVATION_M)):
        bad = np.flatnonzero(np.abs(values) * UNITS[units[name]] > limit)
        if bad.size:
            raise ValueError(f'{source} line {_line_of_row(lines, start, bad[0])}: {name} '
                             f'{float(values[bad[0]]):g} {units[name]} is beyond the {limit:g} m any road may have '
                             '(a unit or scaling error?)')
    if x.size < 2:
        raise ValueError(f'{source}: only {x.size} sample: a profile needs at least 2')
    step = np.diff(x)
    bad = np.flatnonzero(step <= 0)
    if bad.size:
        k = bad[0] + 1
        line, prev = _line_of_row(lines, start, k), _line_of_row(lines, start, k - 1)
        u = units['distance']
        if step[bad[0]] == 0:
            raise ValueError(f'{source} line {line}: duplicate distance {x[k]:g} {u} (line {prev} has it too)')
        raise ValueError(f'{source} line {line}: distance {x[k]:g} {u} is less than {x[k - 1]:g} {u} on '
                         f'line {prev}: distances must increase')


@dataclasses.dataclass(frozen=True)
class ProcessedProfile:
    """A profile ready for ISO 8608 analysis and the simulation.

    Uniform ``distance`` (m, from the first measured distance), de-averaged and detrended ``elevation``
    (m), spacing ``dx`` (m) and ``info``: what was done (samples read and kept, resampling, grade,
    high-pass).
    """

    distance: np.ndarray
    elevation: np.ndarray
    dx: float
    source: str
    info: dict

    @property
    def range_m(self) -> float:
        """Elevation range (peak to peak) of the processed profile, m."""
        return float(np.ptp(self.elevation))


def process_profile(profile: Profile, dx: float | None = None, highpass_m: float | None = None) -> ProcessedProfile:
    """Process a profile for its ISO 8608 analysis.

    Uniform spacing (resampled if need be), de-averaged, detrended, optionally high-passed
    (see the module docstring).
    """
    x, z, source = profile.distance, profile.elevation, profile.source
    if dx is not None and not (math.isfinite(dx) and dx > 0):
        raise ValueError(f'the spacing must be > 0 m, got {dx!r}')
    step = np.diff(x)
    median = float(np.median(step))
    uniform = np.max(np.abs(step - median)) <= SPACING_TOLERANCE * median
    info = {'samples_read': int(x.size), 'units': dict(profile.units)}
    if uniform and (dx is None or abs(dx - median) <= SPACING_TOLERANCE * median):
        spacing = median
        xu, zu = x[0] + np.arange(x.size) * spacing, z
        info['resampled'] = None
    else:
        spacing = float(dx) if dx is not None else median
        count = math.floor((x[-1] - x[0]) / spacing + 1e-9) + 1
        if count > MAX_ROAD_SAMPLES:
            raise ValueError(f'{source}: {x[-1] - x[0]:g} m at a spacing of {spacing:g} m is {count:,} samples, '
                             f'more than the {MAX_ROAD_SAMPLES:,} one road may have (a coarser spacing)')
        if count < 2:
            raise ValueError(f'{source}: {x[-1] - x[0]:g} m of road holds no two samples at {spacing:g} m')
        xu = x[0] + np.arange(count) * spacing
        zu = np.interp(xu, x, z)
        info['resampled'] = {'from_samples': int(x.size), 'to_samples': int(count), 'spacing_m': spacing,
                             'smallest_step_m': float(step.min()), 'largest_step_m': float(step.max()),
                             'end_not_covered_m': float(x[-1] - xu[-1]),
                             'method': 'linear interpolation onto a uniform grid'}
    # the line through (distance, elevation): its value is the mean level, its slope the grade
    s = xu - xu.mean()
    slope = float(s @ (zu - zu.mean()) / (s @ s))
    mean = float(zu.mean())
    zd = zu - mean - slope * s
    info.update({'samples': int(xu.size), 'spacing_m': spacing, 'mean_elevation_m': mean,
                 'grade_percent': 100.0 * slope, 'highpass_m': highpass_m})
    if highpass_m is not None:
        if not (math.isfinite(highpass_m) and highpass_m > 2 * spacing):
            raise ValueError(f'the high-pass wavelength must be > 2 x the spacing ({2 * spacing:g} m), '
                             f'got {highpass_m!r}')
        import scipy.signal  # here: reading and writing profiles need none of its import time
        sos = scipy.signal.butter(2, 1.0 / highpass_m, 'highpass', fs=1.0 / spacing, output='sos')
        if zd.size <= 3 * (2 * len(sos) + 1):
            raise ValueError(f'{source}: {zd.size} samples are too few to high-pass')
        zd = scipy.signal.sosfiltfilt(sos, zd)
    info['range_m'] = float(np.ptp(zd))
    return ProcessedProfile(distance=xu, elevation=zd, dx=spacing, source=source, info=info)


def load_measured_road(path=None, elevation_unit: str | None = None, dx: float | None = None,
                       highpass_m: float | None = None) -> ProcessedProfile:
    """Read and process a profile file (default: :func:`default_measured_road`)."""
    return process_profile(read_profile(default_measured_road() if path is None else path, elevation_unit),
                           dx=dx, highpass_m=highpass_m)


def implausibility(road: ProcessedProfile, gd_n0_w2: float | None) -> str | None:
    """Why ``road`` is not plausibly a road profile in metres (a file in mm read as m), or None.

    ``gd_n0_w2``: its fitted w = 2 level (m^3), None if it could not be fitted.
    """
    if road.range_m <= MAX_PLAUSIBLE_RANGE_M:
        return None
    if gd_n0_w2 is not None and gd_n0_w2 < MAX_PLAUSIBLE_GD_N0:
        return None
    level = f' and G_d(n0) = {gd_n0_w2:.3g} m^3 (above class H)' if gd_n0_w2 is not None else ''
    return (f'{road.source}: a detrended elevation range of {road.range_m:.4g} m{level} is implausible '
            f'for a road: is the elevation in mm? (name the column elevation_mm, or give the unit)')


def write_profile(path, distance, elevation):
    """Write a profile as CSV ``distance_m,elevation_m`` (um and 10 significant digits)."""
    rows = '\n'.join(map('{:.6f},{:.9e}'.format, np.asarray(distance, float).tolist(),
                         np.asarray(elevation, float).tolist()))
    Path(path).write_text('distance_m,elevation_m\n' + rows + '\n', encoding='utf-8')
