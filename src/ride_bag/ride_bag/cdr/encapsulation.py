"""The XCDR1 encapsulation header: which byte order each message is in."""

from __future__ import annotations

import numpy as np

from ..columns import field


def byte_orders(head: np.ndarray, ros1: bool = False) -> list[tuple[str, np.ndarray]]:
    """Return (numpy byte-order prefix, the rows of ``head`` in it) from each message's first bytes.

    The XCDR1 encapsulation ``00 01`` (little endian) or ``00 00`` (big endian); the rest is in neither. A ROS 1
    message is little endian.
    """
    if ros1:
        return [('<', np.ones(head.shape[0], dtype=bool))]
    kind = field(head, 0, '>u2')
    return [('<', kind == 1), ('>', kind == 0)]
