"""Acceleration records from CSV, as loggers and phones write them.

A header line names the columns (``#`` lines before it are comments); the separator is ``,``,
``;`` or a tab (``;`` and tab files may use a decimal comma, as phyphox writes them); names may
be quoted. The time column is ``time_s`` or ``t_s`` (the suite's), or found by name
(``seconds_elapsed``, ``Time (s)``, ``time``, ``timestamp``, ``time_ms`` ...) or given; its unit
comes from the name (``_s``, ``(ms)`` ...), else from ``time_unit``, else from the steps (the
largest of s, ms, us, ns that makes a rate of at least 2.5 Hz, said in the notes). A column
that counts samples, or none at all, works with a given ``sample_rate``.

The stamps then go through the one policy of every record (:mod:`comfort_eval.recording`):
rides, order, the rate of their grid, gaps read across, jittered stamps taken at their slots,
irregular ones (a phone's) resampled by cubic interpolation; every decision is a note.
Unreadable or non-finite values are refused with their line.
"""

from __future__ import annotations

import dataclasses
import io
from pathlib import Path
import re
import warnings

import numpy as np

from ride_common.argument_error import ArgumentError, ArgumentNote

from .recording import RESTART_THRESHOLD_S, Record, condition

TIME_COLUMN = 'time_s'
#: Also taken as the time column: ``t_s``, the time column of ``ridecomfort simulate --out``'s CSV.
TIME_ALIASES = ('t_s',)
#: Names (without their unit) of a time column in other writers' CSVs, most specific first.
TIME_NAMES = ('seconds_elapsed', 'elapsed', 'time', 'timestamp', 'elapsed_time', 'time_elapsed')
#: Time units and their length in seconds.
TIME_UNITS = {'s': 1.0, 'ms': 1e-3, 'us': 1e-6, 'ns': 1e-9}
#: Lowest rate the step-based unit guess accepts, Hz: the weightings need more than about 2.2 Hz,
#: so a guess below it would only be refused (1 ms steps written as 1 read as ms, not 1 Hz).
MIN_GUESSED_RATE = 2.5


@dataclasses.dataclass
class AccelerationRecord:
    """A CSV acceleration record on a uniform grid.

    Uniformly sampled columns at ``fs`` Hz starting at ``t0`` s, with notes on what was done
    to the time stamps (e.g. resampling), the ``stamps`` block of the ride taken and every
    ride of the record (:class:`comfort_eval.recording.Record`).
    """

    source: str
    fs: float
    t0: float
    columns: dict[str, np.ndarray]
    notes: list[str]
    stamps: dict = dataclasses.field(default_factory=dict)
    record: Record | None = None
    time_column: str | None = None
    time_unit: str | None = None

    @property
    def samples(self) -> int:
        """Samples per column."""
        return next(iter(self.columns.values())).size if self.columns else 0


#: Largest acceleration record read, bytes (a 10 h, 1 kHz, three-axis CSV is about 1.5 GB).
MAX_FILE_BYTES = 2 << 30
#: Longest header (or comment) line read, characters.
MAX_HEADER_CHARS = 1 << 16


def _check_size(path: str) -> None:
    size = Path(path).stat().st_size
    if size > MAX_FILE_BYTES:
        raise ValueError(f'{path}: {size:,} bytes is more than the {MAX_FILE_BYTES:,} an acceleration '
                         'record may have here (split it)')


def _delimiter(line: str) -> str:
    counts = {d: line.count(d) for d in (',', ';', '\t')}
    best = max(counts, key=lambda d: (counts[d], d == ','))
    return best if counts[best] else ','


def _header(path: str) -> tuple[int, list[str], str]:
    """(index of the header line, its column names, the separator).

    The first line that is neither blank nor a ``#`` comment, read without reading the rest of the file.
    """
    _check_size(path)
    try:
        with open(path, encoding='utf-8-sig') as fh:
            for i, line in enumerate(iter(lambda: fh.readline(MAX_HEADER_CHARS + 1), '')):
                if len(line) > MAX_HEADER_CHARS:
                    raise ValueError(f'{path}:{i + 1}: a line of more than {MAX_HEADER_CHARS:,} characters '
                                     'before the data (expected a header such as "time_s,accel_m_s2")')
                if line.strip() and not line.startswith('#'):
                    sep = _delimiter(line)
                    return i, [n.strip().strip('"').strip("'").strip() for n in line.rstrip('\r\n').split(sep)], sep
    except UnicodeDecodeError as exc:
        raise ValueError(f'{path}: not a text file ({exc.reason} at byte {exc.start})') from None
    raise ValueError(f'{path}: no header line (expected e.g. "time_s,accel_m_s2")')


def header_columns(path) -> list[str]:
    """Return the column names of an acceleration CSV's header line."""
    return _header(str(path))[1]


_UNIT = re.compile(r'^(?P<base>.*?)\s*(?:\((?P<p>[^)]*)\)|\[(?P<b>[^\]]*)\])\s*$')


def split_unit(name: str) -> tuple[str, str | None]:
    """Split a column name into (base name, unit).

    ``'Time (s)'`` -> ('time', 's'), ``'accel_x_m_s2'`` -> ('accel_x', 'm/s2'), ``'time_ms'`` ->
    ('time', 'ms'); lower case, spaces as underscores.
    """
    m = _UNIT.match(name.strip())
    base, unit = (m.group('base'), m.group('p') or m.group('b')) if m else (name, None)
    base = re.sub(r'[\s\-]+', '_', base.strip().lower())
    if unit is None:
        for suffix, u in (('_m_s2', 'm/s2'), ('_m_s_2', 'm/s2'), ('_ms2', 'm/s2'), ('_g', 'g'), ('_ms', 'ms'),
                          ('_us', 'us'), ('_ns', 'ns'), ('_s', 's')):
            if base.endswith(suffix) and len(base) > len(suffix):
                base, unit = base[:-len(suffix)], u
                break
    unit = None if unit is None else unit.strip().lower().replace('µ', 'u').replace('^', '').replace(' ', '')
    return base, unit


def time_column(names: list[str]) -> tuple[str | None, str | None]:
    """Find the time column of a header and its unit (or None).

    ``time_s``/``t_s``, else the first of :data:`TIME_NAMES` by base name, else the one name containing
    'time' or 'elapsed'.
    """
    for n in (TIME_COLUMN,) + TIME_ALIASES:
        if n in names:
            return n, 's'
    parsed = {n: split_unit(n) for n in names}
    for wanted in TIME_NAMES:
        for n, (base, unit) in parsed.items():
            if base == wanted and (unit is None or unit in TIME_UNITS):
                return n, unit
    for n, (base, unit) in parsed.items():
        if base == 't' and unit in TIME_UNITS:
            return n, unit
    loose = [n for n, (base, unit) in parsed.items() if ('time' in base or 'elapsed' in base)
             and (unit is None or unit in TIME_UNITS)]
    if len(loose) == 1:
        return loose[0], parsed[loose[0]][1]
    return None, None


def axis_columns(names: list[str]) -> tuple[dict[str, str], str | None]:
    """({axis: column} of the x, y, z accelerations a header names, their unit if it says).

    ``x``, ``ax``, ``a_x``, ``acc_x``, ``accel_x``, ``accel_x_m_s2``, phyphox's ``Acceleration x
    (m/s^2)`` and ``Linear Acceleration x (m/s^2)``, SensorLog's ``accelerometerAccelerationX(G)``; a
    unit of g says so.
    """
    found, units = {}, set()
    for axis in 'xyz':
        bases = {axis, f'a{axis}', f'a_{axis}', f'acc_{axis}', f'acc{axis}', f'accel_{axis}', f'accel{axis}',
                 f'acceleration_{axis}', f'linear_acceleration_{axis}', f'accelerometeracceleration{axis}',
                 f'accelerometer_{axis}', f'total_acceleration_{axis}'}
        for name in names:
            base, unit = split_unit(name)
            if base in bases and unit in (None, 'm/s2', 'g', 'ms-2'):
                found[axis] = name
                units.add(unit)
                break
    unit = 'g' if units == {'g'} else ('m/s2' if units == {'m/s2'} else None)
    return found, unit


def _parse(path: str, header_at: int, names: list[str], sep: str) -> np.ndarray:
    """Read the rows of floats after the header.

    Rows of floats after the header, read from the file by numpy (no list of lines unless
    a decimal comma must be read); on a bad row, a ValueError naming file, line and column.
    """
    decimal_comma = sep != ',' and _first_data_line(path, header_at).count(',') > 0
    source: io.StringIO | str
    try:
        with warnings.catch_warnings():
            warnings.simplefilter('ignore', UserWarning)         # "input contained no data": said below
            if decimal_comma:
                with open(path, encoding='utf-8-sig') as fh:
                    text = fh.read().replace(',', '.')
                source = io.StringIO(text)
            else:
                source = path
            data = np.loadtxt(source, delimiter=sep, ndmin=2, dtype=float, skiprows=header_at + 1,
                              encoding='utf-8-sig')
        if data.size == 0:
            return np.empty((0, len(names)))
        if data.shape[1] == len(names):
            return data                           # else every row has other columns than the header
    except UnicodeDecodeError as exc:
        raise ValueError(f'{path}: not a text file ({exc.reason} at byte {exc.start})') from None
    except ValueError:
        pass
    with open(path, encoding='utf-8-sig') as fh:
        for no, line in enumerate(fh, 1):
            if no <= header_at + 1 or not line.split('#', 1)[0].strip():
                continue
            fields = line.split('#', 1)[0].split(sep)
            if len(fields) != len(names):
                raise ValueError(f'{path}:{no}: expected {len(names)} {_sep_name(sep)}-separated values '
                                 f'({sep.join(names)[:200]}), found {len(fields)}')
            for name, field in zip(names, fields):
                try:
                    float(field.replace(',', '.') if decimal_comma else field)
                except ValueError:
                    raise ValueError(f'{path}:{no}: cannot read {field.strip()[:40]!r} in column '
                                     f'{name} as a number') from None
    raise ValueError(f'{path}: cannot read the data rows')          # not reached in practice


def _sep_name(sep: str) -> str:
    return {',': 'comma', ';': 'semicolon', '\t': 'tab'}[sep]


def _first_data_line(path: str, header_at: int) -> str:
    with open(path, encoding='utf-8-sig') as fh:
        for no, line in enumerate(fh):
            if no > header_at and line.split('#', 1)[0].strip():
                return line
    return ''


def _data_line(path: str, header_at: int, row: int) -> int:
    """File line number (1-based) of data row ``row``."""
    count = -1
    with open(path, encoding='utf-8-sig') as fh:
        for no, line in enumerate(fh, 1):
            if no > header_at + 1 and line.split('#', 1)[0].strip():
                count += 1
                if count == row:
                    return no
    return header_at + 2 + row


def guess_time_unit(t: np.ndarray) -> str:
    """Guess the unit of a time column from its steps.

    The largest of s, ms, us, ns in which the median step of ``t`` makes a rate of at least
    :data:`MIN_GUESSED_RATE` (s if none does).
    """
    steps = np.diff(t)
    steps = steps[steps > 0]
    if not steps.size:
        return 's'
    median = float(np.median(steps))
    for unit, scale in TIME_UNITS.items():
        if 1.0 / (median * scale) >= MIN_GUESSED_RATE:
            return unit
    return 'ns'


def _column_index(spec: str, names: list[str], path: str, line: int) -> str:
    if spec in names:
        return spec
    if spec.isdigit() and 1 <= int(spec) <= len(names):
        return names[int(spec) - 1]
    raise ValueError(f'{path}:{line}: no column {spec} (found: {", ".join(names)})')


def read_csv(path, columns: list[str] | None = None, *, time: str | None = None, time_unit: str = 'auto',
             sample_rate: float | None = None, restart_threshold_s: float = RESTART_THRESHOLD_S
             ) -> AccelerationRecord:
    """Read a CSV acceleration record.

    Read ``columns`` (names or 1-based numbers; default: every column but the time) of a CSV
    acceleration record (module docstring): ``time`` names the time column (default: found by
    name), ``time_unit`` its unit ('auto', or one of :data:`TIME_UNITS`), ``sample_rate`` (Hz)
    makes the time column a sample count, or the row number when there is none.

    Raises ValueError (file:line: what) for a missing column, unreadable or non-finite values
    and records of fewer than 2 samples; OSError if the file cannot be read.
    """
    path = str(path)
    header_at, names, sep = _header(path)
    line = header_at + 1
    tcol: str | None
    if time is not None:
        tcol = _column_index(time, names, path, line)
        unit = split_unit(tcol)[1]
        name_unit = 's' if tcol in (TIME_COLUMN,) + TIME_ALIASES else (unit if unit in TIME_UNITS else None)
    else:
        tcol, name_unit = time_column(names)
    if tcol is None and sample_rate is None:
        raise ArgumentError(ArgumentNote(f'{path}:{line}: the header has no {TIME_COLUMN} column or other time '
                                         f'column (found: {", ".join(names)}); name it with ', 'columns',
                                         ' TIME,... or give ', 'sample_rate'))
    if time_unit not in ('auto',) + tuple(TIME_UNITS):
        raise ValueError(f'time unit must be auto or one of {", ".join(TIME_UNITS)}, got {time_unit!r}')
    wanted = [n for n in names if n != tcol] if columns is None else [_column_index(c, names, path, line)
                                                                       for c in columns]
    if not wanted:
        raise ValueError(f'{path}:{line}: no acceleration column besides the time (found: {", ".join(names)})')
    data = _parse(path, header_at, names, sep)
    if data.shape[0] < 2:
        raise ValueError(f'{path}: {data.shape[0]} data rows: need at least 2 samples')
    for j, name in enumerate(names):
        if name == tcol or name in wanted:
            bad = np.flatnonzero(~np.isfinite(data[:, j]))
            if bad.size:
                raise ValueError(f'{path}:{_data_line(path, header_at, bad[0])}: {name} is not a finite number '
                                 f'({data[bad[0], j]}); fill or cut the record')
    notes = []
    if sample_rate is not None:
        raw = data[:, names.index(tcol)] if tcol is not None else np.arange(data.shape[0], dtype=float)
        t, unit = (raw - raw[0]) / float(sample_rate), 'samples'
        notes.append(f'{path}: {"column " + tcol if tcol else "each row"} counts samples at the given '
                     f'{float(sample_rate):g} Hz')
    else:
        assert tcol is not None, 'a record without a time column has a sample rate (checked above)'
        raw = data[:, names.index(tcol)]
        unit = time_unit if time_unit != 'auto' else name_unit
        if unit is None:
            unit = guess_time_unit(raw)
            steps = np.diff(raw)
            median = float(np.median(steps[steps > 0])) if np.any(steps > 0) else float('nan')
            notes.append(ArgumentNote(f'{path}: the time column {tcol} names no unit; its steps (median {median:.6g}) '
                                      f'make {1.0 / (median * TIME_UNITS[unit]):.4g} Hz in {unit}: read as {unit} (',
                                      'time_unit', ' says)'))
        elif unit not in TIME_UNITS:
            raise ArgumentError(f'{path}:{line}: the time column {tcol} is in {unit!r}, not a time unit '
                                f'({", ".join(TIME_UNITS)}); give time_unit', ('time_unit',))
        t0_raw = raw[0]
        t = (raw - t0_raw) * TIME_UNITS[unit]
    values = np.column_stack([data[:, names.index(c)] for c in wanted])
    origin = float(raw[0] * (1.0 / float(sample_rate) if unit == 'samples' and sample_rate is not None
                             else TIME_UNITS.get(unit, 1.0)))
    record = condition(t, values, fs=float(sample_rate) if sample_rate is not None else None, what=path,
                       restart_threshold_s=restart_threshold_s)
    ride = record.ride
    notes += list(record.warnings) + list(ride.warnings)
    stamps = dict(ride.stamps)
    stamps['first_s'] += origin
    stamps['last_s'] += origin
    cols = {c: np.ascontiguousarray(ride.values[:, i]) for i, c in enumerate(wanted)}
    return AccelerationRecord(path, ride.fs, origin + ride.t0, cols, notes, stamps, record, tcol, unit)
