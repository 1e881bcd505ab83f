"""How the report writes a number: in its tables and in the command lines that reproduce them.

In the tables :func:`fmt` (a dash for a missing value), in the command lines :func:`num` (a
float that parses back to itself).

Every section and the computation use these, so they sit below both.
"""

from __future__ import annotations

import math

#: What a table shows for a missing or undefined value.
DASH = '–'


def fmt(value, spec: str = '.4f') -> str:
    """Format a number as a table shows it: None/NaN as a dash, a bool as yes/no."""
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return DASH
    if isinstance(value, bool):
        return 'yes' if value else 'no'
    return format(value, spec)


def yes_no(value) -> str:
    """Format a truth value as yes/no, None as a dash."""
    return DASH if value is None else ('yes' if value else 'no')


def within(x, band) -> str:
    """Say yes/no whether ``x`` lies in ``band`` (low, high), its edges included to 1e-9."""
    return yes_no(band[0] - 1e-9 <= x <= band[1] + 1e-9)


def pct_change(new, old) -> str:
    """Format the change from ``old`` to ``new`` in %, signed, one decimal."""
    return f'{100.0 * (new / old - 1.0):+.1f} %'


def num(x) -> str:
    """Format a float for a command line so that it parses back to the same float."""
    x = float(x)
    return f'{x:.0f}' if x.is_integer() and abs(x) < 1e15 else repr(x)
