"""Time stamps of messages: ``builtin_interfaces/Time`` to and from float seconds.

The conversions themselves (rounding to the nearest nanosecond, the carry, refusing negative
times) are :mod:`ride_common.timestamps`; this module applies them to message fields.
"""

from __future__ import annotations

from ride_common.timestamps import split_nanoseconds, to_nanoseconds


def set_stamp(msg_stamp, t: float) -> None:
    """Set a builtin_interfaces/Time (``header.stamp``, ``clock``) to ``t`` seconds."""
    msg_stamp.sec, msg_stamp.nanosec = split_nanoseconds(to_nanoseconds(t))


def seconds(msg_stamp) -> float:
    """Return a builtin_interfaces/Time as float seconds."""
    return msg_stamp.sec + msg_stamp.nanosec * 1e-9
