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

from ride_common.argument_error import ArgumentError
from ride_common.constants import AXLES, GRAVITY

DEFAULT_COLUMN = 'accel_m_s2'
#: Columns of the ride-safety events, per axle: signal name (comfort_eval.events) -> column.
SAFETY_COLUMNS = {axle: {'tire_force': f'{axle}_tire_force_N',
                         'stop_force': f'{axle}_stop_force_N', 'rdl': f'{axle}_rdl'}
                  for axle in AXLES}


def _safety_columns(names: list[str]) -> dict[str, str]:
    """signal (``front_tire_force``, ...) -> column, for the axles with a tyre-force column."""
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
    """The ISO 2631-1 evaluation of the CSV record ``path`` (the ``ridecomfort evaluate --json`` keys).

    ``accel_column``: the column to evaluate (default :data:`DEFAULT_COLUMN`, else x/y/z
    columns found by name); ``columns``: ``[TIME, X, Y, Z]`` or ``[TIME, A]`` by header name or
    1-based number; ``weighting`` of one column (default W_k); ``axis_factors`` of x/y/z
    (default seated); ``vertical``, ``mounting_rpy`` (rad) as :func:`comfort_eval.orientation.find_vertical`;
    ``units`` 'm/s2' or 'g' (default: the header's, else m/s^2); ``time_unit``, ``sample_rate``
    (Hz) as :func:`comfort_eval.timeseries.read_csv`.
    """
    from . import metrics, streaming
    from .orientation import find_vertical
    from .recording import ride_summaries
    from .timeseries import header_columns, read_csv
    from .weighting import weighting_parameters

    names = header_columns(path)
    safety = _safety_columns(names)
    time, axes, unit, column = _chosen_columns(names, accel_column, columns)
    given, units = units, units or unit or 'm/s2'
    read = {'time': time, 'time_unit': time_unit, 'sample_rate': sample_rate}
    notes = []
    if unit == 'g' and not given:
        notes.append(f'{path}: the header says the accelerations are in g: converted with '
                     f'{GRAVITY:g} m/s^2 (--units m/s2 to read them as m/s^2)')
    scale = GRAVITY if units == 'g' else 1.0
    if axes:
        if weighting:
            raise ArgumentError('weighting applies to one column; x/y/z records use Wd, Wd, Wk', ('weighting',))
        record = read_csv(path, list(dict.fromkeys([*axes.values(), *safety.values()])), **read)
        acc = scale * np.column_stack([record.columns[c] for c in axes.values()])
        found = find_vertical(acc, vertical, mounting_rpy, units=units, what=path)
        factors = axis_factors or metrics.SEATED_FACTORS

        def evaluate_ride(ride):
            idx = [list(record.columns).index(c) for c in axes.values()]
            x = scale * ride.values[:, idx] @ found.rotation.T
            return streaming.evaluate_axes({a: x[:, i] for i, a in enumerate('xyz')}, ride.fs, factors).as_dict()

        x = acc @ found.rotation.T
        result = streaming.evaluate_axes({a: x[:, i] for i, a in enumerate('xyz')}, record.fs, factors).as_dict()
        result['columns'] = axes
        result['vertical'] = found.as_dict()
        notes += list(found.warnings)
    else:
        if axis_factors:
            raise ArgumentError('axis_factors applies to x/y/z records (the vibration total value), not to '
                                'one column', ('axis_factors',))
        if vertical != 'auto':
            raise ArgumentError('vertical and mounting_rpy apply to x/y/z records, not to one column',
                                ('vertical', 'mounting_rpy'))
        column = column or DEFAULT_COLUMN
        if column not in names:
            raise ArgumentError(f'{path}: no column {column} (found: {", ".join(names)}); name one with '
                                f'accel_column, or give x/y/z columns', ('accel_column',))
        weighting = weighting_parameters(weighting or 'Wk').name      # refuse a bad name first
        record = read_csv(path, list(dict.fromkeys([column, *safety.values()])), **read)
        signal = scale * record.columns[column]

        def evaluate_ride(ride):
            return streaming.evaluate(scale * ride.values[:, list(record.columns).index(column)], ride.fs,
                                      weighting).as_dict()

        result = streaming.evaluate(signal, record.fs, weighting).as_dict()
        if result['weighting'] == 'Wk':
            result['aw_paper'] = metrics.aw_paper_from_signal(signal, record.fs)
        result['column'] = column
    result['file'] = path
    result['t0_s'] = record.t0
    result['units'] = units
    result['time_column'], result['time_unit'] = record.time_column, record.time_unit
    result['stamps'] = record.stamps
    origin = record.stamps['first_s'] - record.record.ride.stamps['first_s']
    result['rides'] = ride_summaries(record.record, evaluate_ride, result, origin)
    result['warnings'] = record.notes + notes + result['warnings']
    if safety:
        result['safety'] = _safety(record, safety)
    return result
