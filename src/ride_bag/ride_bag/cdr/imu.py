"""Vectorised decoding of sensor_msgs/msg/Imu CDR messages straight from chunk bytes.

A one-hour 1 kHz IMU bag holds 3.6 M messages; one Python object per message
(``deserialize_message``) costs tens of seconds. The Imu CDR layout is fixed apart from the
``header.frame_id`` string, so each message decodes with a few numpy gathers:

====================  ===========================================================
offset (from data)    content (CDR little endian, XCDR1, after a 4-byte header)
====================  ===========================================================
0                     encapsulation ``00 01 00 00``
4                     header.stamp.sec (int32), 8: header.stamp.nanosec (uint32)
12                    frame_id length *n* (uint32, includes the NUL), 16: bytes
4 + a                 a = align8(12 + n): 37 float64 - orientation x y z w,
                      orientation_covariance[9], angular_velocity x y z,
                      angular_velocity_covariance[9], linear_acceleration x y z,
                      linear_acceleration_covariance[9]
====================  ===========================================================

so the message length is ``4 + a + 296``. Big-endian CDR (encapsulation ``00 00``) has the same
offsets, and trailing bytes after the doubles (alignment padding some writers count) are
ignored; both are counted in ``slow``. A message that fits neither (another encapsulation, a
shorter length) is left out and counted in ``failed``.
A ROS 1 bag's Imu (ROS 1 serialisation) has ``header.seq`` where CDR has the encapsulation, the
stamp at the same offsets, the frame_id without its NUL and the doubles right after it
(:func:`decode_ros1`).
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from ride_common.timestamps import join_nanoseconds

from ..columns import field, rows
from .encapsulation import byte_orders

IMU_TYPE = 'sensor_msgs/msg/Imu'
_N_DOUBLES = 37
_FIELDS = {             # name -> (first double, count)
    'orientation': (0, 4),
    'orientation_covariance': (4, 9),
    'angular_velocity': (13, 3),
    'angular_velocity_covariance': (16, 9),
    'linear_acceleration': (25, 3),
    'linear_acceleration_covariance': (28, 9),
}
COVARIANCES = ('orientation_covariance', 'angular_velocity_covariance',
               'linear_acceleration_covariance')


@dataclasses.dataclass
class ImuSeries:
    """The messages of one Imu topic as arrays, in log-time order.

    ``stamp_ns`` is the header stamp (sec * 1e9 + nanosec); ``log_time_ns`` the receive time
    recorded in the bag, ``publish_time_ns`` the source time. Quaternions are x, y, z, w.
    Covariances are None unless requested.
    """

    topic: str
    log_time_ns: np.ndarray
    publish_time_ns: np.ndarray
    stamp_ns: np.ndarray
    orientation: np.ndarray
    angular_velocity: np.ndarray
    linear_acceleration: np.ndarray
    orientation_covariance: np.ndarray | None = None
    angular_velocity_covariance: np.ndarray | None = None
    linear_acceleration_covariance: np.ndarray | None = None
    frame_ids: list[str] = dataclasses.field(default_factory=list)
    slow_path_count: int = 0     # messages off the usual layout (big endian, trailing bytes)

    def __len__(self) -> int:
        return int(self.log_time_ns.size)

    @classmethod
    def empty(cls, topic: str, covariances: bool = False) -> 'ImuSeries':
        """Return a series of no messages (with empty covariances if ``covariances``)."""
        z = np.zeros(0, dtype=np.int64)
        cov = np.zeros((0, 9)) if covariances else None
        return cls(topic, z, z.copy(), z.copy(), np.zeros((0, 4)), np.zeros((0, 3)),
                   np.zeros((0, 3)), cov, None if cov is None else cov.copy(),
                   None if cov is None else cov.copy())


def decode_messages(messages, covariances: bool = False) -> dict:
    """Decode a list of Imu CDR byte strings (e.g. what a raw subscription takes).

    The arrays of :func:`decode_cdr` (``kept`` indexes the messages that decoded).
    """
    lengths = np.fromiter((len(m) for m in messages), dtype=np.int64, count=len(messages))
    starts = np.concatenate(([0], np.cumsum(lengths)[:-1])) if lengths.size else lengths
    return decode_cdr(np.frombuffer(b''.join(messages), dtype=np.uint8), starts, lengths, covariances)


def decode_cdr(arr: np.ndarray, data: np.ndarray, data_len: np.ndarray, covariances: bool = False) -> dict:
    """Decode the Imu CDR messages at byte offsets ``data`` (lengths ``data_len``) in ``arr``.

    ``stamp_ns``, ``orientation``, ``angular_velocity``, ``linear_acceleration`` (and the covariances),
    ``frame_ids`` (set), ``slow``, ``failed`` and ``kept`` (the indexes of the messages decoded, in order).
    """
    return _decode(arr, data, data_len, covariances, ros1=False)


def decode_ros1(arr: np.ndarray, data: np.ndarray, data_len: np.ndarray, covariances: bool = False) -> dict:
    """Decode ROS 1 serialised Imu messages (a ROS 1 bag) as :func:`decode_cdr` does.

    ``header.seq`` (uint32), the stamp (uint32 sec, nsec), ``frame_id`` (uint32 length without a NUL, then its
    bytes), and the 37 float64 packed right after it, without alignment. The layout has no variants, so a
    message that does not fit it is not an Imu (counted in ``failed``).
    """
    return _decode(arr, data, data_len, covariances, ros1=True)


def _decode(arr, data, data_len, covariances: bool, ros1: bool) -> dict:
    data = np.asarray(data, dtype=np.int64)
    data_len = np.asarray(data_len, dtype=np.int64)
    n = data.size
    # the fixed start, in one gather: CDR encapsulation (ROS 1 seq) 0, stamp.sec 4,
    # stamp.nanosec 8, frame_id length 12, chars 16
    head_len = 16
    if n and data.max() + head_len > arr.size:        # a tiny last message: pad for the gather
        arr = np.concatenate((arr, np.zeros(head_len, dtype=np.uint8)))
    head = rows(arr, data, head_len)
    out: dict[str, Any] = {'stamp_ns': np.zeros(n, dtype=np.int64), 'orientation': np.zeros((n, 4)),
           'angular_velocity': np.zeros((n, 3)), 'linear_acceleration': np.zeros((n, 3))}
    if covariances:
        for name in COVARIANCES:
            out[name] = np.zeros((n, 9))
    frame_ids: set[str] = set()
    ok = np.zeros(n, dtype=bool)
    usual = np.zeros(n, dtype=bool)        # little endian, no trailing bytes
    for order, chosen in byte_orders(head, ros1):
        sec = field(head, 4, order + ('u4' if ros1 else 'i4'))
        out['stamp_ns'][chosen] = join_nanoseconds(sec, field(head, 8, order + 'u4'))[chosen]
        slen = field(head, 12, order + 'u4').astype(np.int64)
        if ros1:     # the doubles follow the string; its length has no NUL
            start = 16 + slen
            chars = slen
            fits = chosen & (data_len == start + 8 * _N_DOUBLES)
        else:        # the doubles are aligned to 8 after the 4-byte encapsulation header
            start = 4 + (12 + slen + 7) // 8 * 8
            chars = slen - 1
            fits = chosen & (slen >= 1) & (data_len >= start + 8 * _N_DOUBLES)
        ok |= fits
        usual |= fits & (data_len == start + 8 * _N_DOUBLES) & (order == '<')
        frame_ids |= _gather(arr, data, start, chars, fits, order, covariances, out)
    failed = np.flatnonzero(~ok)
    if failed.size:
        out = {k: v[ok] for k, v in out.items()}
    out['frame_ids'] = frame_ids
    out['slow'] = int(np.count_nonzero(ok & ~usual))
    out['failed'] = int(failed.size)
    out['kept'] = np.flatnonzero(ok)
    return out


def _gather(arr, data, start, chars, fits, order: str, covariances: bool, out: dict) -> set[str]:
    """Fill ``out``'s rows of the messages ``fits`` (their doubles at ``data + start``, byte ``order``).

    Returns their frame ids (each message compared with the first of its group, only the different ones
    decoded).
    """
    wanted = ['orientation', 'angular_velocity', 'linear_acceleration']
    if covariances:
        wanted += list(COVARIANCES)
    span = 8 * (_N_DOUBLES if covariances else 28)   # doubles up to linear_acceleration
    frame_ids: set[str] = set()
    for a in np.unique(start[fits]):
        idx = np.flatnonzero(fits & (start == a))
        block = rows(arr, data[idx] + int(a), span)
        for name in wanted:
            first, count = _FIELDS[name]
            out[name][idx] = field(block, 8 * first, order + 'f8', count)
        length = int(chars[idx[0]])
        text = rows(arr, data[idx] + 16, length) if length > 0 else np.zeros((idx.size, 0), np.uint8)
        ref = text[0]
        frame_ids.add(bytes(ref).decode('utf-8', errors='replace'))
        for i in np.flatnonzero(~(text == ref).all(axis=1)):
            frame_ids.add(bytes(text[i]).decode('utf-8', errors='replace'))
    return frame_ids
