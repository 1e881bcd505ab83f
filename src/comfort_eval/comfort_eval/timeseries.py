"""Acceleration records from CSV: header ``time_s,<columns>``, checked time stamps.

The evaluation needs a uniform sample rate. Time stamps must increase; a step longer than
:data:`GAP_FACTOR` sample intervals is a gap (refused: interpolating across it would invent
data). Stamps within :data:`REGULAR_TOLERANCE` of a uniform grid (printing rounds them) are
taken as uniform; up to :data:`RESAMPLE_LIMIT` the record is resampled onto the uniform grid
by cubic interpolation and the record says so; beyond that it is refused. NaN or unreadable
values are refused with their line.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
import warnings

import numpy as np
import scipy.interpolate

#: Deviation from a uniform grid, as a fraction of the sample interval, taken as uniform.
REGULAR_TOLERANCE = 0.01
#: Up to this deviation (fraction of the interval) the record is resampled; beyond, refused.
RESAMPLE_LIMIT = 0.25
#: A time step longer than this many median intervals is a gap (one missing sample makes 2).
GAP_FACTOR = 1.9
TIME_COLUMN = 'time_s'
#: Also taken as the time column: ``t_s``, the time column of ``ridecomfort simulate --out``'s CSV.
TIME_ALIASES = ('t_s',)


@dataclasses.dataclass
class AccelerationRecord:
    """Uniformly sampled columns (m/s^2) at ``fs`` Hz starting at ``t0`` s, with notes on what
    was done to the time stamps (e.g. resampling)."""

    source: str
    fs: float
    t0: float
    columns: dict[str, np.ndarray]
    notes: list[str]

    @property
    def samples(self) -> int:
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


def _header(path: str) -> tuple[int, list[str]]:
    """(index of the header line, its column names): the first line that is neither blank nor a
    ``#`` comment, read without reading the rest of the file."""
    _check_size(path)
    try:
        with open(path, encoding='utf-8') as fh:
            for i, line in enumerate(iter(lambda: fh.readline(MAX_HEADER_CHARS + 1), '')):
                if len(line) > MAX_HEADER_CHARS:
                    raise ValueError(f'{path}:{i + 1}: a line of more than {MAX_HEADER_CHARS:,} characters '
                                     'before the data (expected a header such as "time_s,accel_m_s2")')
                if line.strip() and not line.startswith('#'):
                    return i, [n.strip() for n in line.split(',')]
    except UnicodeDecodeError as exc:
        raise ValueError(f'{path}: not a text file ({exc.reason} at byte {exc.start})') from None
    raise ValueError(f'{path}: no header line (expected e.g. "time_s,accel_m_s2")')


def header_columns(path) -> list[str]:
    """The column names of an acceleration CSV's header line."""
    return _header(str(path))[1]


def _parse(path: str, header_at: int, names: list[str]) -> np.ndarray:
    """Rows of floats after the header, read from the file by numpy (no list of lines: a record
    takes about its numbers' memory); on a bad row, a ValueError naming file, line and column."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter('ignore', UserWarning)         # "input contained no data": said below
            data = np.loadtxt(path, delimiter=',', ndmin=2, dtype=float, skiprows=header_at + 1,
                              encoding='utf-8')
        if data.size == 0:
            return np.empty((0, len(names)))
        if data.shape[1] == len(names):
            return data                           # else every row has other columns than the header
    except UnicodeDecodeError as exc:
        raise ValueError(f'{path}: not a text file ({exc.reason} at byte {exc.start})') from None
    except ValueError:
        pass
    with open(path, encoding='utf-8') as fh:
        for no, line in enumerate(fh, 1):
            if no <= header_at + 1 or not line.split('#', 1)[0].strip():
                continue
            fields = line.split('#', 1)[0].split(',')
            if len(fields) != len(names):
                raise ValueError(f'{path}:{no}: expected {len(names)} comma-separated values '
                                 f'({",".join(names)}), found {len(fields)}')
            for name, field in zip(names, fields):
                try:
                    float(field)
                except ValueError:
                    raise ValueError(f'{path}:{no}: cannot read {field.strip()[:40]!r} in column '
                                     f'{name} as a number') from None
    raise ValueError(f'{path}: cannot read the data rows')          # not reached in practice


def _data_line(path: str, header_at: int, row: int) -> int:
    """File line number (1-based) of data row ``row``."""
    count = -1
    with open(path, encoding='utf-8') as fh:
        for no, line in enumerate(fh, 1):
            if no > header_at + 1 and line.split('#', 1)[0].strip():
                count += 1
                if count == row:
                    return no
    return header_at + 2 + row


def read_csv(path, columns: list[str] | None = None) -> AccelerationRecord:
    """Read ``columns`` (default: every column but time_s) of a CSV acceleration record.

    ``#`` lines before the header are comments. Raises ValueError (file:line: what) for a
    missing column, unreadable or non-finite values, non-increasing or irregular time stamps,
    gaps, and records of fewer than 2 samples; OSError if the file cannot be read.
    """
    path = str(path)
    header_at, names = _header(path)
    time_column = next((n for n in (TIME_COLUMN,) + TIME_ALIASES if n in names), None)
    if time_column is None:
        raise ValueError(f'{path}:{header_at + 1}: the header has no {TIME_COLUMN} column '
                         f'(found: {", ".join(names)})')
    wanted = [n for n in names if n != time_column] if columns is None else list(columns)
    unknown = [c for c in wanted if c not in names]
    if unknown:
        raise ValueError(f'{path}:{header_at + 1}: no column {", ".join(unknown)} '
                         f'(found: {", ".join(names)})')
    data = _parse(path, header_at, names)
    if data.shape[0] < 2:
        raise ValueError(f'{path}: {data.shape[0]} data rows: need at least 2 samples')
    for j, name in enumerate(names):
        if name == time_column or name in wanted:
            bad = np.flatnonzero(~np.isfinite(data[:, j]))
            if bad.size:
                raise ValueError(f'{path}:{_data_line(path, header_at, bad[0])}: {name} is not a finite number '
                                 f'({data[bad[0], j]}); fill or cut the record')
    t = data[:, names.index(time_column)]
    values = {c: np.ascontiguousarray(data[:, names.index(c)]) for c in wanted}
    fs, t0, values, notes = uniform_samples(t, values, path, header_at + 2)
    return AccelerationRecord(path, fs, t0, values, notes)


def uniform_samples(t, values: dict[str, np.ndarray], source: str = 'record', first_line: int = 1):
    """Check time stamps ``t`` (s) and return ``(fs, t0, values on a uniform grid, notes)``.

    ``first_line`` is the file line of sample 0 (for the messages).
    """
    t = np.asarray(t, dtype=float)
    dt = np.diff(t)
    bad = np.flatnonzero(dt <= 0)
    if bad.size:
        i = bad[0]
        raise ValueError(f'{source}:{first_line + i + 1}: time stamps must increase '
                         f'({TIME_COLUMN} = {t[i + 1]:.9g} after {t[i]:.9g})')
    T_med = float(np.median(dt))
    gaps = np.flatnonzero(dt > GAP_FACTOR * T_med)
    if gaps.size:
        i = gaps[0]
        raise ValueError(f'{source}:{first_line + i + 1}: gap of {dt[i]:.6g} s in the time stamps after '
                         f'{TIME_COLUMN} = {t[i]:.9g} (sample interval {T_med:.6g} s): split the record '
                         f'or fill the gap')
    k = np.arange(t.size)
    T, t0 = np.polyfit(k, t - t[0], 1)          # from the first stamp: 1e5 s offsets keep their digits
    t0 += t[0]
    deviation = float(np.max(np.abs(t - (t0 + k * T)))) / T
    # the fit's last digits are noise: 9 significant digits is finer than any clock here
    fs = float(f'{1.0 / T:.9g}')
    T = 1.0 / fs
    notes = []
    if deviation > RESAMPLE_LIMIT:
        raise ValueError(f'{source}: irregular time stamps: they deviate from a uniform {fs:.6g} Hz grid by up '
                         f'to {100 * deviation:.3g} % of the sample interval (limit {100 * RESAMPLE_LIMIT:g} %)'
                         f': resample the record first')
    if deviation > REGULAR_TOLERANCE:
        grid = t0 + k * T
        grid = np.clip(grid, t[0], t[-1])
        values = {c: scipy.interpolate.make_interp_spline(t, v, k=3)(grid) for c, v in values.items()}
        notes.append(f'time stamps jitter by up to {100 * deviation:.3g} % of the sample interval: resampled '
                     f'onto a uniform {fs:.6g} Hz grid (cubic interpolation)')
    else:
        t0 = t[0]
    return fs, float(t0), values, notes
