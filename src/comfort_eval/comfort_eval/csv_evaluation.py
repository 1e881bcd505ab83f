"""ISO 2631-1 evaluation of an acceleration CSV (what ``ridecomfort evaluate`` prints).

One column is evaluated with its weighting (default W_k, with the paper's basic-method a_w
beside it); x/y/z columns give the vibration total value, the vertical found from the
record's gravity. A record with tyre-load columns, ``front_tire_force_N`` /
``rear_tire_force_N`` (the total vertical tyre load per axle, N), optionally
``<axle>_stop_force_N`` and ``<axle>_rdl``, also gets the ride-safety events per axle under
``safety`` (:func:`comfort_eval.events.axle_safety`). The numerical modules are imported when a
record is evaluated (scipy.signal alone takes most of a second to import).
"""

from __future__ import annotations

import numpy as np

from ride_common.argument_error import ArgumentError, ArgumentNote
from ride_common.constants import AXLES, GRAVITY

DEFAULT_COLUMN = 'accel_m_s2'
#: Columns of the ride-safety events, per axle: signal name (comfort_eval.events) -> column.
SAFETY_COLUMNS = {axle: {'tire_force': f'{axle}_tire_force_N',
                         'stop_force': f'{axle}_stop_force_N', 'rdl': f'{axle}_rdl'}
                  for axle in AXLES}


def _safety_columns(names: list[str]) -> dict[str, str]:
    """Map each safety signal (``front_tire_force``, ...) to its column, for the axles with a tyre-force column."""
    return {f'{axle}_{signal}': column for axle, cols in SAFETY_COLUMNS.items()
            if cols['tire_force'] in names for signal, column in cols.items() if column in names}


def _safety(record, columns: dict[str, str]) -> dict:
    from .events import axle_safety, event_statistics
    axles = tuple(a for a in SAFETY_COLUMNS if f'{a}_tire_force' in columns)
    signals = {s: record.columns[c] for s, c in columns.items()}
    stats = event_statistics(signals, record.fs, axles=axles)
    return {'columns': dict(columns),
            **{axle: axle_safety(r, f'{axle}_stop_force' in columns) for axle, r in stats.items()}}


def _chosen_columns(names: list[str], accel_column, columns):
    """(time column, x/y/z columns, the header's unit, the one column) of the arguments."""
    time = None
    if columns:
        if accel_column:
            raise ArgumentError('give accel_column or columns, not both', ('accel_column', 'columns'))
        time, chosen = columns[0], columns[1:]
        chosen = [names[int(c) - 1] if c.isdigit() and 1 <= int(c) <= len(names) else c for c in chosen]
        axes, unit = (dict(zip('xyz', chosen)), None) if len(chosen) == 3 else ({}, None)
        column = chosen[0] if len(chosen) == 1 else None
    else:
        from .timeseries import axis_columns
        axes, unit = ({}, None) if accel_column or DEFAULT_COLUMN in names else axis_columns(names)
        column = accel_column
    return time, axes, unit, column


def evaluate_csv(path, accel_column: str | None = None, columns=None, weighting: str | None = None,
                 axis_factors: dict[str, float] | None = None, vertical: str = 'auto', mounting_rpy=None,
                 units: str | None = None, time_unit: str = 'auto', sample_rate: float | None = None) -> dict:
    """Evaluate the CSV record ``path`` to ISO 2631-1 (the ``ridecomfort evaluate --json`` keys).

    ``accel_column``: the column to evaluate (default :data:`DEFAULT_COLUMN`, else x/y/z
    columns found by name); ``columns``: ``[TIME, X, Y, Z]`` or ``[TIME, A]`` by header name or
    1-based number; ``weighting`` of one column (default W_k); ``axis_factors`` of x/y/z
    (default seated); ``vertical``, ``mounting_rpy`` (rad) as :func:`comfort_eval.orientation.find_vertical`;
    ``units`` 'm/s2' or 'g' (default: the header's, else m/s^2); ``time_unit``, ``sample_rate``
    (Hz) as :func:`comfort_eval.timeseries.read_csv`.
    """
    from .recording import ride_summaries
    from .timeseries import header_columns

    names = header_columns(path)
    safety = _safety_columns(names)
    time, axes, unit, column = _chosen_columns(names, accel_column, columns)
    given, units = units, units or unit or 'm/s2'
    read = {'time': time, 'time_unit': time_unit, 'sample_rate': sample_rate}
    notes = []
    if unit == 'g' and not given:
        notes.append(ArgumentNote(f'{path}: the header says the accelerations are in g: converted with '
                                  f'{GRAVITY:g} m/s^2 (', 'units', ' m/s2 to read them as m/s^2)'))
    scale = GRAVITY if units == 'g' else 1.0
    if axes:
        if weighting:
            raise ArgumentError('weighting applies to one column; x/y/z records use Wd, Wd, Wk', ('weighting',))
        record, result, evaluate_ride, found_notes = _evaluate_axes(
            path, axes, safety, read, scale, vertical, mounting_rpy, units, axis_factors)
        notes += found_notes
    else:
        if axis_factors:
            raise ArgumentError('axis_factors applies to x/y/z records (the vibration total value), not to '
                                'one column', ('axis_factors',))
        if vertical != 'auto':
            raise ArgumentError('vertical and mounting_rpy apply to x/y/z records, not to one column',
                                ('vertical', 'mounting_rpy'))
        record, result, evaluate_ride = _evaluate_column(path, names, column or DEFAULT_COLUMN, safety, read,
                                                         scale, weighting)
    result['file'] = path
    result['t0_s'] = record.t0
    result['units'] = units
    result['time_column'], result['time_unit'] = record.time_column, record.time_unit
    result['stamps'] = record.stamps
    whole = record.record
    assert whole is not None, 'read_csv keeps the whole record'
    origin = record.stamps['first_s'] - whole.ride.stamps['first_s']
    result['rides'] = ride_summaries(whole, evaluate_ride, result, origin)
    result['warnings'] = record.notes + notes + result['warnings']
    if safety:
        result['safety'] = _safety(record, safety)
    return result


def _evaluate_axes(path, axes: dict, safety: dict, read: dict, scale: float, vertical: str, mounting_rpy,
                   units: str, axis_factors):
    """Evaluate the x/y/z columns ``axes`` turned to the seat's axes (the vibration total value).

    Return the record, the result, the evaluation of one ride (for the record's rides) and the
    notes of finding the vertical.
    """
    from . import evaluator, metrics
    from .orientation import find_vertical
    from .timeseries import read_csv

    if vertical == 'orientation':
        raise ArgumentError('vertical orientation needs an orientation: a CSV record has none', ('vertical',))
    record = read_csv(path, list(dict.fromkeys([*axes.values(), *safety.values()])), **read)
    acc = scale * np.column_stack([record.columns[c] for c in axes.values()])
    found = find_vertical(acc, vertical, mounting_rpy, units=units, what=path, has_orientation=False)
    rotation = found.rotation
    assert rotation is not None, 'only the orientation method leaves the rotation out'
    factors = axis_factors or metrics.SEATED_FACTORS

    def evaluate_ride(ride):
        idx = [list(record.columns).index(c) for c in axes.values()]
        x = scale * ride.values[:, idx] @ rotation.T
        return evaluator.evaluate_axes({a: x[:, i] for i, a in enumerate('xyz')}, ride.fs, factors).as_dict()

    x = acc @ rotation.T
    result = evaluator.evaluate_axes({a: x[:, i] for i, a in enumerate('xyz')}, record.fs, factors).as_dict()
    result['columns'] = axes
    result['vertical'] = found.as_dict()
    return record, result, evaluate_ride, list(found.warnings)


def _evaluate_column(path, names: list[str], column: str, safety: dict, read: dict, scale: float,
                     weighting: str | None):
    """Evaluate one acceleration ``column`` with its frequency ``weighting`` (default W_k).

    Return the record, the result and the evaluation of one ride (for the record's rides).
    """
    from . import evaluator, metrics
    from .timeseries import read_csv
    from .weighting import weighting_parameters

    if column not in names:
        raise ArgumentError(f'{path}: no column {column} (found: {", ".join(names)}); name one with '
                            f'accel_column, or give x/y/z columns', ('accel_column',))
    weighting = weighting_parameters(weighting or 'Wk').name      # refuse a bad name first
    record = read_csv(path, list(dict.fromkeys([column, *safety.values()])), **read)
    signal = scale * record.columns[column]

    def evaluate_ride(ride):
        return evaluator.evaluate(scale * ride.values[:, list(record.columns).index(column)], ride.fs,
                                  weighting).as_dict()

    result = evaluator.evaluate(signal, record.fs, weighting).as_dict()
    if result['weighting'] == 'Wk':
        result['aw_paper'] = metrics.aw_paper_from_signal(signal, record.fs)
    result['column'] = column
    return record, result, evaluate_ride
