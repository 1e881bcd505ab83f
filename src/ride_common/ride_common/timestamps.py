"""Time stamps as integer nanoseconds: from float seconds, to and from (sec, nanosec) pairs.

One implementation for scalars and numpy arrays alike, so that a node's message, a bag's
vectorised decoder and the CLI agree to the nanosecond. Seconds are rounded to the nearest
nanosecond (ties to even) and split with the carry, so t = 2.9999999996 s becomes 3 s 0 ns (not
2 s 1000000000 ns, nor 2 s 0 ns). Splitting refuses negative times: ROS stamps are unsigned.
"""

from __future__ import annotations

import numpy as np

from .constants import NS_PER_S

_SCALARS = (int, float, np.number)
_INTEGERS = (int, np.integer)


def to_nanoseconds(t):
    """``t`` seconds (a float or an array of them) as integer nanoseconds (int or int64 array)."""
    if isinstance(t, _SCALARS) or np.ndim(t) == 0:
        return int(round(float(t) * 1e9))
    return np.rint(np.asarray(t, dtype=np.float64) * 1e9).astype(np.int64)


def _integers(ns) -> np.ndarray:
    values = np.asarray(ns)
    if values.dtype.kind not in 'iu':
        raise TypeError(f'time stamps in nanoseconds must be integers, got {values.dtype}')
    return values.astype(np.int64, copy=False)


def _integer(value) -> int:
    return int(value) if isinstance(value, _INTEGERS) else int(_integers(value))


def split_nanoseconds(ns):
    """(sec, nanosec) of ``ns`` >= 0 nanoseconds: two ints, or two int64 arrays for an array."""
    if type(ns) is int and ns >= 0:                      # the common case, once per message
        return divmod(ns, NS_PER_S)
    if isinstance(ns, _INTEGERS) or np.ndim(ns) == 0:
        ns = _integer(ns)
        if ns < 0:
            raise ValueError(f'a ROS time stamp cannot be negative, got {ns} ns')
        return divmod(ns, NS_PER_S)
    values = _integers(ns)
    negative = np.flatnonzero(values < 0)
    if negative.size:
        raise ValueError(f'a ROS time stamp cannot be negative, got {negative.size} of {values.size} '
                         f'(the first {int(values.flat[negative[0]])} ns at index {int(negative[0])})')
    sec, nanosec = np.divmod(values, NS_PER_S)
    return sec, nanosec


def join_nanoseconds(sec, nanosec):
    """``sec`` s + ``nanosec`` ns as integer nanoseconds (an int, or an int64 array for arrays).

    Arrays may be of any integer type (a ROS 2 header's int32 sec, a ROS 1 header's uint32); they
    are widened to int64 before the product, which a 32-bit type would overflow.
    """
    if type(sec) is int and type(nanosec) is int:        # the common case, once per message
        return sec * NS_PER_S + nanosec
    if isinstance(sec, _INTEGERS) and isinstance(nanosec, _INTEGERS):
        return int(sec) * NS_PER_S + int(nanosec)
    if np.ndim(sec) == 0 and np.ndim(nanosec) == 0:
        return _integer(sec) * NS_PER_S + _integer(nanosec)
    return _integers(sec) * NS_PER_S + _integers(nanosec)
