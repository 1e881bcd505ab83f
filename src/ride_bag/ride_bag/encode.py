"""Vectorised CDR encoding of the suite's sample streams: many messages of one layout at once.

A node that publishes one sensor_msgs/Imu or JointState per sample spends most of its time
building Python message objects and having rclpy convert them. The streams repeat one layout
(the same frame_id, joint names and array lengths; only the stamp and the float64 values
change), so their CDR bytes are a fixed template with the values written in at fixed offsets,
which numpy does for a whole block at once. rclpy publishes ``bytes`` as a serialised message
(``Publisher.publish(bytes)``), the same bytes a message object would have become.

The layout is XCDR1 little endian as rmw_fastrtps writes it (see :mod:`ride_bag.cdr`): a 4-byte
encapsulation header ``00 01 00 00``, then every field aligned to its size (up to 8) relative
to the end of that header; strings as uint32 length (with the NUL) and the bytes; sequences as
uint32 count and the elements (no padding before an empty sequence of primitives). The
decoders of the same layouts are :mod:`ride_bag.imu` and :mod:`ride_bag.joint_state`; the
tests check both directions against ``rclpy.serialization``.
"""

from __future__ import annotations

import numpy as np

ENCAPSULATION = b'\x00\x01\x00\x00'
NS_PER_S = 1_000_000_000
#: The Imu's 37 float64 after the header, in order: orientation x y z w, orientation
#: covariance (9), angular velocity x y z, its covariance (9), linear acceleration x y z, its
#: covariance (9).
IMU_DOUBLES = 37


def _align(offset: int, size: int) -> int:
    return (offset + size - 1) // size * size


def _string(offset: int, text: str) -> tuple[bytes, int]:
    """(bytes at ``offset`` including the alignment padding before them, the new offset)."""
    raw = text.encode('utf-8') + b'\x00'
    start = _align(offset, 4)
    out = b'\x00' * (start - offset) + len(raw).to_bytes(4, 'little') + raw
    return out, start + 4 + len(raw)


def _header(frame_id: str) -> tuple[bytearray, int]:
    """The template of a std_msgs/Header (stamp left 0) and the offset after it (relative)."""
    text, offset = _string(8, frame_id)
    return bytearray(8) + text, offset


def _rows(template: bytes, n: int) -> np.ndarray:
    return np.tile(np.frombuffer(bytes(template), dtype=np.uint8), (n, 1))


def _set_stamps(block: np.ndarray, stamp_ns) -> None:
    ns = np.asarray(stamp_ns, dtype=np.int64).reshape(-1)
    if ns.size and ns.min() < 0:
        raise ValueError('a ROS time stamp cannot be negative')
    block[:, 4:8] = (ns // NS_PER_S).astype('<i4').view(np.uint8).reshape(-1, 4)
    block[:, 8:12] = (ns % NS_PER_S).astype('<u4').view(np.uint8).reshape(-1, 4)


def _set_doubles(block: np.ndarray, offset: int, values) -> None:
    v = np.ascontiguousarray(values, dtype='<f8')
    block[:, offset:offset + 8 * v.shape[1]] = v.view(np.uint8).reshape(v.shape[0], -1)


def _split(block: np.ndarray) -> list[bytes]:
    data, length = block.tobytes(), block.shape[1]
    return [data[i:i + length] for i in range(0, len(data), length)]


def imu_messages(stamp_ns, linear_acceleration, angular_velocity=None, orientation=None,
                 frame_id: str = '', orientation_unknown: bool = True) -> list[bytes]:
    """The CDR bytes of one sensor_msgs/Imu per row: stamps (N,) in ns, linear acceleration
    (N, 3) m/s^2, angular velocity (N, 3) rad/s (default 0), orientation (N, 4) x y z w
    (default the identity). ``orientation_unknown`` sets orientation_covariance[0] = -1 (REP
    145: no orientation estimate); every other covariance is 0 (unknown)."""
    acc = np.asarray(linear_acceleration, dtype=float).reshape(-1, 3)
    n = acc.shape[0]
    head, offset = _header(frame_id)
    start = _align(offset, 8)
    template = ENCAPSULATION + bytes(head) + bytes(start - offset) + bytes(8 * IMU_DOUBLES)
    block = _rows(template, n)
    _set_stamps(block, stamp_ns)
    doubles = np.zeros((n, IMU_DOUBLES))
    doubles[:, 3] = 1.0                                         # identity orientation
    if orientation is not None:
        doubles[:, 0:4] = np.asarray(orientation, dtype=float).reshape(-1, 4)
    if orientation_unknown:
        doubles[:, 4] = -1.0
    if angular_velocity is not None:
        doubles[:, 13:16] = np.asarray(angular_velocity, dtype=float).reshape(-1, 3)
    doubles[:, 25:28] = acc
    _set_doubles(block, 4 + start, doubles)
    return _split(block)


def joint_state_messages(stamp_ns, names, position=None, velocity=None, effort=None,
                         frame_id: str = '') -> list[bytes]:
    """The CDR bytes of one sensor_msgs/JointState per row: stamps (N,) ns, the joint ``names``
    and (N, len(names)) arrays of position, velocity and effort (None: an empty sequence)."""
    names = list(names)
    head, offset = _header(frame_id)
    parts = [bytes(head)]
    offset_count = _align(offset, 4)
    parts.append(bytes(offset_count - offset) + len(names).to_bytes(4, 'little'))
    offset = offset_count + 4
    for name in names:
        text, offset = _string(offset, name)
        parts.append(text)
    columns, slots = [], []
    for values in (position, velocity, effort):
        start = _align(offset, 4)
        if values is None:
            parts.append(bytes(start - offset) + (0).to_bytes(4, 'little'))
            offset = start + 4
            continue
        v = np.asarray(values, dtype=float).reshape(-1, len(names))
        first = _align(start + 4, 8)
        parts.append(bytes(start - offset) + len(names).to_bytes(4, 'little') + bytes(first - start - 4)
                     + bytes(8 * len(names)))
        columns.append(v)
        slots.append(4 + first)
        offset = first + 8 * len(names)
    n = np.asarray(stamp_ns).size
    block = _rows(ENCAPSULATION + b''.join(parts), n)
    _set_stamps(block, stamp_ns)
    for v, at in zip(columns, slots):
        _set_doubles(block, at, v)
    return _split(block)


def header_messages(stamp_ns, frame_id: str = '') -> list[bytes]:
    """The CDR bytes of one std_msgs/Header per stamp (ns)."""
    head, offset = _header(frame_id)
    block = _rows(ENCAPSULATION + bytes(head), np.asarray(stamp_ns).size)
    _set_stamps(block, stamp_ns)
    return _split(block)
