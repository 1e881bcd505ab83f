"""Vectorised decoding of nav_msgs/msg/Odometry (CDR or ROS 1), and the speed of a drive.

A wheeled robot's bag carries its odometry; ``twist.twist.linear.x`` is the forward speed in
the body frame (``child_frame_id``, REP 105), which is what validation needs to drive the
model over the measured road. The layout has two strings (``header.frame_id``,
``child_frame_id``), then 85 float64: pose.pose (position x y z, orientation x y z w), the
pose covariance (36), twist.twist (linear x y z, angular x y z), the twist covariance (36).

==========  =========================================================================
wire        layout
==========  =========================================================================
CDR         encapsulation (4), stamp (8), frame_id (uint32 length with NUL, bytes),
            child_frame_id aligned to 4, the doubles aligned to 8 (from byte 4)
ROS 1       header.seq (4), stamp (8), frame_id (uint32 length without NUL, bytes),
            child_frame_id right after, the doubles right after (no alignment)
==========  =========================================================================

Big-endian CDR has the same offsets, and trailing bytes after the doubles are ignored (both
counted in ``slow``); a message that is no Odometry at all is left out and counted.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from ride_common.timestamps import join_nanoseconds

from ..columns import field, rows
from .encapsulation import byte_orders

ODOMETRY_TYPE = 'nav_msgs/msg/Odometry'
_N_DOUBLES = 85
_FIELDS = {'position': (0, 3), 'orientation': (3, 4), 'linear': (43, 3), 'angular': (46, 3)}


@dataclasses.dataclass
class OdometrySeries:
    """The messages of one Odometry topic as arrays, in log-time order.

    SI units; the twist in the child frame, quaternions x, y, z, w.
    """

    topic: str
    log_time_ns: np.ndarray
    publish_time_ns: np.ndarray
    stamp_ns: np.ndarray
    position: np.ndarray
    orientation: np.ndarray
    linear: np.ndarray
    angular: np.ndarray
    frame_ids: list[str] = dataclasses.field(default_factory=list)
    child_frame_ids: list[str] = dataclasses.field(default_factory=list)
    slow_path_count: int = 0

    def __len__(self) -> int:
        return int(self.log_time_ns.size)


@dataclasses.dataclass
class SpeedSeries:
    """A drive's speed over time.

    ``speed`` m/s at ``t_ns`` (header stamps, else log times), and where it came from (``source``: e.g.
    ``nav_msgs/msg/Odometry twist.twist.linear.x``).
    """

    topic: str
    source: str
    t_ns: np.ndarray
    speed: np.ndarray

    def __len__(self) -> int:
        return int(self.t_ns.size)


def _strings(arr: np.ndarray, starts: np.ndarray, lengths: np.ndarray) -> set[str]:
    """Return the distinct strings at ``starts`` (byte ``lengths``).

    Rows compared with the first of each length, only the differing ones decoded.
    """
    out: set[str] = set()
    for n in np.unique(lengths):
        idx = np.flatnonzero(lengths == n)
        if n <= 0:
            out.add('')
            continue
        text = rows(arr, starts[idx], int(n))
        out.add(bytes(text[0]).decode('utf-8', errors='replace'))
        for i in np.flatnonzero(~(text == text[0]).all(axis=1)):
            out.add(bytes(text[i]).decode('utf-8', errors='replace'))
    return out


def decode(arr: np.ndarray, data: np.ndarray, data_len: np.ndarray, ros1: bool = False) -> dict:
    """Decode Odometry messages at byte offsets ``data`` (lengths ``data_len``) in ``arr``.

    ``stamp_ns``, ``position``, ``orientation``, ``linear``, ``angular``, ``frame_ids``, ``child_frame_ids``
    (sets), ``slow`` (big endian or trailing bytes), ``failed`` and ``kept`` (indexes decoded).
    """
    data = np.asarray(data, dtype=np.int64)
    data_len = np.asarray(data_len, dtype=np.int64)
    n = data.size
    pad = np.zeros(16, dtype=np.uint8)
    arr = np.concatenate((arr, pad))            # room for the fixed gathers of a short message
    out: dict[str, Any] = {'stamp_ns': np.zeros(n, dtype=np.int64), 'position': np.zeros((n, 3)),
           'orientation': np.zeros((n, 4)), 'linear': np.zeros((n, 3)), 'angular': np.zeros((n, 3))}
    inside = (data >= 0) & (data + 16 <= arr.size - pad.size) & (data_len >= 20)
    head = rows(arr, np.where(inside, data, 0), 16)
    nul = 0 if ros1 else 1
    ok = np.zeros(n, dtype=bool)
    usual = np.zeros(n, dtype=bool)           # little endian, no trailing bytes
    frames: set[str] = set()
    children: set[str] = set()
    for order, chosen in byte_orders(head, ros1):
        chosen = chosen & inside
        sec = field(head, 4, order + ('u4' if ros1 else 'i4'))
        out['stamp_ns'][chosen] = join_nanoseconds(sec, field(head, 8, order + 'u4'))[chosen]
        flen = field(head, 12, order + 'u4').astype(np.int64)
        child_at = 16 + flen if ros1 else 4 + (12 + flen + 3) // 4 * 4
        chosen &= (flen >= nul) & (child_at + 4 <= data_len)
        clen = field(rows(arr, np.where(chosen, data + child_at, 0), 4), 0, order + 'u4').astype(np.int64)
        doubles = child_at + 4 + clen if ros1 else 4 + (child_at - 4 + 4 + clen + 7) // 8 * 8
        end = doubles + 8 * _N_DOUBLES
        fits = chosen & (clen >= nul) & ((data_len == end) if ros1 else (data_len >= end))
        ok |= fits
        usual |= fits & (data_len == end) & (order == '<')
        for a in np.unique(doubles[fits]):
            idx = np.flatnonzero(fits & (doubles == a))
            block = rows(arr, data[idx] + int(a), 8 * 49)
            for name, (first, count) in _FIELDS.items():
                out[name][idx] = field(block, 8 * first, order + 'f8', count)
        good = np.flatnonzero(fits)
        frames |= _strings(arr, data[good] + 16, flen[good] - nul)
        children |= _strings(arr, data[good] + child_at[good] + 4, clen[good] - nul)
    failed = int(np.count_nonzero(~ok))
    if failed:
        out = {k: v[ok] for k, v in out.items()}
    out.update(frame_ids=frames, child_frame_ids=children, slow=int(np.count_nonzero(ok & ~usual)),
               failed=failed, kept=np.flatnonzero(ok))
    return out
