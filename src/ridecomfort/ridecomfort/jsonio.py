"""Printing and writing results: ``--json`` or a short human table with units.

One JSON helper serves every verb.
"""

from __future__ import annotations

import sys

from ride_common.argument_error import spelled
from ride_common.jsonable import dumps, to_jsonable, write_json  # noqa: F401 (the verbs write with it)


def print_result(result, as_json: bool, render=None, flags=None) -> int:
    """Print a handler's result as JSON or through ``render`` (the verb's table); 0.

    Its warnings and notes name the library's arguments (:class:`~ride_common.argument_error.ArgumentNote`):
    they are printed with the verb's ``flags`` (argument -> flag) for them.
    """
    plain = spelled(to_jsonable(result), flags or {})
    text = dumps(plain, indent=2) if as_json else (render or render_plain)(plain)
    try:
        print(text)
    except BrokenPipeError:          # e.g. piped into head
        sys.stderr.close()
    return 0


def fmt(value, spec: str = '.6g') -> str:
    """Format a value for a table (None, the JSON of a non-finite number, as n/a)."""
    if value is None:
        return 'n/a'
    if isinstance(value, bool):
        return str(value)
    if isinstance(value, (int, float)):
        return format(value, spec)
    return str(value)


def table(headers, rows, align: str | None = None) -> str:
    """Render a plain text table of ``headers`` and ``rows`` of cells (already formatted or numbers).

    Columns are padded to their widest cell; ``align`` per column 'l' or 'r' (default: the first
    left, the others right).
    """
    cells = [[fmt(c) for c in headers]] + [[fmt(c) for c in row] for row in rows]
    widths = [max(len(r[i]) for r in cells) for i in range(len(headers))]
    align = align or 'l' + 'r' * (len(headers) - 1)
    lines = []
    for k, row in enumerate(cells):
        lines.append('  '.join(c.ljust(w) if a == 'l' else c.rjust(w) for c, w, a in zip(row, widths, align)).rstrip())
        if k == 0:
            lines.append('  '.join('-' * w for w in widths))
    return '\n'.join(lines)


def render_plain(result, indent: int = 0) -> str:
    """Render a (nested) result as a readable key: value listing, numbers to 6 significant digits."""
    pad = '  ' * indent
    lines = []
    items = result.items() if isinstance(result, dict) else enumerate(result)
    for key, value in items:
        if isinstance(value, dict) or (isinstance(value, list) and value and isinstance(value[0], dict)):
            lines.append(f'{pad}{key}:')
            lines.append(render_plain(value, indent + 1))
        elif isinstance(value, list):
            lines.append(f'{pad}{key}: ' + ', '.join(fmt(v) for v in value))
        else:
            lines.append(f'{pad}{key}: {fmt(value)}')
    return '\n'.join(lines)

