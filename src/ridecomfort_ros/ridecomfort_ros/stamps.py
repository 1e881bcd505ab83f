"""Time stamps: seconds (float) to and from ``builtin_interfaces/Time``, written once.

A float of seconds is rounded to the nearest nanosecond and split with the carry, so
t = 2.9999999996 s becomes 3 s 0 ns (not 2 s 1000000000 ns, nor 2 s 0 ns). Negative times
(before the epoch of a ride) are refused: ROS stamps are unsigned nanoseconds.
"""

from __future__ import annotations

NS_PER_S = 1_000_000_000


def to_nanoseconds(t: float) -> int:
    """``t`` seconds as integer nanoseconds (rounded to the nearest)."""
    return int(round(float(t) * 1e9))


def split_nanoseconds(ns: int) -> tuple[int, int]:
    """(sec, nanosec) of ``ns`` >= 0 nanoseconds."""
    if ns < 0:
        raise ValueError(f'a ROS time stamp cannot be negative, got {ns} ns')
    return divmod(int(ns), NS_PER_S)


def set_stamp(msg_stamp, t: float) -> None:
    """Set a builtin_interfaces/Time (``header.stamp``, ``clock``) to ``t`` seconds."""
    msg_stamp.sec, msg_stamp.nanosec = split_nanoseconds(to_nanoseconds(t))


def set_stamp_ns(msg_stamp, ns: int) -> None:
    """Set a builtin_interfaces/Time to ``ns`` nanoseconds."""
    msg_stamp.sec, msg_stamp.nanosec = split_nanoseconds(ns)


def seconds(msg_stamp) -> float:
    """A builtin_interfaces/Time as float seconds."""
    return msg_stamp.sec + msg_stamp.nanosec * 1e-9


def nanoseconds(msg_stamp) -> int:
    """A builtin_interfaces/Time as integer nanoseconds."""
    return msg_stamp.sec * NS_PER_S + msg_stamp.nanosec
