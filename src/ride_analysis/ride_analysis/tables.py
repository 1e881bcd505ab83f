"""Tables of results as files.

Parquet (typed columns) and CSV beside it, as studies and fleets write them.
"""

from __future__ import annotations

from pathlib import Path


def write_table(rows: list[dict], types: dict, out: Path, stem: str) -> dict:
    """Write ``rows`` as ``stem.parquet`` and ``stem.csv`` into ``out``.

    The Parquet file has typed columns, nulls where a value does not apply; the CSV numbers as
    Python's shortest round-trip repr, empty for null. Returns the file names.
    """
    import csv

    import pyarrow as pa  # type: ignore[import-untyped]  # pyarrow ships no type information
    import pyarrow.parquet as pq  # type: ignore[import-untyped]
    arrow = {str: pa.string(), float: pa.float64(), int: pa.int64(), bool: pa.bool_()}
    names = list(types)
    schema = pa.schema([(name, arrow[types[name]]) for name in names])
    table = pa.Table.from_pylist([{n: r.get(n) for n in names} for r in rows], schema=schema)
    pq.write_table(table, out / f'{stem}.parquet')
    with open(out / f'{stem}.csv', 'w', newline='', encoding='utf-8') as f:
        w = csv.writer(f)
        w.writerow(names)
        for r in rows:
            w.writerow(['' if r.get(n) is None else repr(r[n]) if isinstance(r[n], float)
                        else str(r[n]).lower() if isinstance(r[n], bool) else r[n] for n in names])
    return {'parquet': f'{stem}.parquet', 'csv': f'{stem}.csv'}
