"""How the report writes a number: in its tables (:func:`fmt`, a dash for a missing value) and
in the command lines that reproduce them (:func:`num`, a float that parses back to itself).

Every section and the computation use these, so they sit below both.
"""

from __future__ import annotations

import math

#: What a table shows for a missing or undefined value.
DASH = '–'


def fmt(value, spec: str = '.4f') -> str:
    """A number as shown in a table; None/NaN as a dash."""
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return DASH
    if isinstance(value, bool):
        return 'yes' if value else 'no'
    return format(value, spec)


def yes_no(value) -> str:
    return DASH if value is None else ('yes' if value else 'no')


def within(x, band) -> str:
    return yes_no(band[0] - 1e-9 <= x <= band[1] + 1e-9)


def pct_change(new, old) -> str:
    return f'{100.0 * (new / old - 1.0):+.1f} %'


def num(x) -> str:
    """A float for a command line that parses back to the same float."""
    x = float(x)
    return f'{x:.0f}' if x.is_integer() and abs(x) < 1e15 else repr(x)
