"""Vectorised CDR encoding of the suite's sample streams: many messages of one layout at once.

A node that publishes one sensor_msgs/Imu or JointState per sample spends most of its time
building Python message objects and having rclpy convert them. The streams repeat one layout
(the same frame_id, joint names and array lengths; only the stamp and the float64 values
change), so their CDR bytes are a fixed template with the values written in at fixed offsets,
which numpy does for a whole block at once. rclpy publishes ``bytes`` as a serialised message
(``Publisher.publish(bytes)``), the same bytes a message object would have become.

``path_message`` writes a whole nav_msgs/Path (the road's blocks) the same way.

The layout is XCDR1 little endian as rmw_fastrtps writes it (see :mod:`ride_bag.cdr`): a 4-byte
encapsulation header ``00 01 00 00``, then every field aligned to its size (up to 8) relative
to the end of that header; strings as uint32 length (with the NUL) and the bytes; sequences as
uint32 count and the elements (no padding before an empty sequence of primitives). The
decoders of the same layouts are :mod:`ride_bag.cdr.imu` and :mod:`ride_bag.cdr.joint_state`; the
tests check both directions against ``rclpy.serialization``.
"""

from __future__ import annotations

import numpy as np

from ride_common.timestamps import split_nanoseconds

ENCAPSULATION = b'\x00\x01\x00\x00'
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
    """Return the template of a std_msgs/Header (stamp left 0) and the offset after it (relative)."""
    text, offset = _string(8, frame_id)
    return bytearray(8) + text, offset


def _rows(template: bytes, n: int) -> np.ndarray:
    return np.tile(np.frombuffer(bytes(template), dtype=np.uint8), (n, 1))


def _set_stamps(block: np.ndarray, stamp_ns) -> None:
    sec, nanosec = split_nanoseconds(np.asarray(stamp_ns, dtype=np.int64).reshape(-1))
    block[:, 4:8] = sec.astype('<i4').view(np.uint8).reshape(-1, 4)
    block[:, 8:12] = nanosec.astype('<u4').view(np.uint8).reshape(-1, 4)


def _set_doubles(block: np.ndarray, offset: int, values) -> None:
    v = np.ascontiguousarray(values, dtype='<f8')
    block[:, offset:offset + 8 * v.shape[1]] = v.view(np.uint8).reshape(v.shape[0], -1)


def _split(block: np.ndarray) -> list[bytes]:
    data, length = block.tobytes(), block.shape[1]
    return [data[i:i + length] for i in range(0, len(data), length)]


def imu_messages(stamp_ns, linear_acceleration, angular_velocity=None, orientation=None,
                 frame_id: str = '', orientation_unknown: bool = True) -> list[bytes]:
    """Return the CDR bytes of one sensor_msgs/Imu per row.

    Stamps (N,) in ns, linear acceleration (N, 3) m/s^2, angular velocity (N, 3) rad/s (default 0), orientation
    (N, 4) x y z w (default the identity). ``orientation_unknown`` sets orientation_covariance[0] = -1 (REP 145:
    no orientation estimate); every other covariance is 0 (unknown).
    """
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
    """Return the CDR bytes of one sensor_msgs/JointState per row.

    Stamps (N,) ns, the joint ``names`` and (N, len(names)) arrays of position, velocity and effort (None: an
    empty sequence).
    """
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
    """Return the CDR bytes of one std_msgs/Header per stamp (ns)."""
    head, offset = _header(frame_id)
    block = _rows(ENCAPSULATION + bytes(head), np.asarray(stamp_ns).size)
    _set_stamps(block, stamp_ns)
    return _split(block)


def path_message(stamp_ns, position, frame_id: str = '') -> bytes:
    """Return the CDR bytes of one nav_msgs/Path.

    One PoseStamped per row, stamps (N,) ns, positions (N, 3) m, identity orientations, every pose and the Path
    in ``frame_id``; the Path's own stamp is its first pose's (0 for an empty path).

    A PoseStamped starts 4-aligned and ends with its doubles, 8-aligned; so every pose after
    the first starts 8-aligned and they all share one layout (one numpy template), while the
    first may have its doubles padded differently.
    """
    p = np.asarray(position, dtype=float).reshape(-1, 3)
    ns = np.asarray(stamp_ns, dtype=np.int64).reshape(-1)
    n = p.shape[0]
    head, offset = _header(frame_id)
    block = _rows(ENCAPSULATION + bytes(head), 1)
    _set_stamps(block, ns[:1] if n else np.zeros(1, dtype=np.int64))
    count_at = _align(offset, 4)
    out = [block.tobytes(), bytes(count_at - offset), n.to_bytes(4, 'little')]
    offset = count_at + 4
    for rows in (slice(0, 1), slice(1, n)):
        if len(p[rows]):
            data, offset = _poses(ns[rows], p[rows], frame_id, offset)
            out.append(data)
    return b''.join(out)


def _poses(ns, p, frame_id: str, start: int) -> tuple[bytes, int]:
    """Return the PoseStamped elements from the 4-aligned ``start`` (relative to the encapsulation).

    One element, or several from an 8-aligned start (then each has the same layout). Returns their bytes and the
    offset after them.
    """
    text, after = _string(start + 8, frame_id)
    doubles_at = _align(after, 8)
    template = bytes(8) + text + bytes(doubles_at - after) + bytes(56)
    size = len(template)
    if len(p) > 1 and (start % 8 or size % 8):
        raise ValueError('several PoseStamped of one layout must start 8-aligned')
    block = _rows(template, len(p))
    stamps = np.zeros((len(p), 12), dtype=np.uint8)
    _set_stamps(stamps, ns)                                      # stamp bytes at 4:12 of a row
    block[:, 0:8] = stamps[:, 4:12]
    doubles = np.zeros((len(p), 7))
    doubles[:, :3] = p
    doubles[:, 6] = 1.0                                          # identity orientation
    _set_doubles(block, doubles_at - start, doubles)
    return block.tobytes(), start + size * len(p)


def tf_messages(stamp_ns, frames, translation, rotation) -> list[bytes]:
    """Return the CDR bytes of one tf2_msgs/TFMessage per row.

    Stamps (N,) ns; ``frames`` the K (parent, child) pairs of its transforms (the same in every message);
    translations (N, K, 3) m and rotations (N, K, 4) x y z w. The layout is fixed by the frames, so one template
    serves every message.
    """
    frames = list(frames)
    k = len(frames)
    tr = np.asarray(translation, dtype=float).reshape(-1, k, 3)
    rot = np.asarray(rotation, dtype=float).reshape(-1, k, 4)
    n = tr.shape[0]
    parts, offset = [k.to_bytes(4, 'little')], 4
    stamp_at, doubles_at = [], []
    for parent, child in frames:
        start = _align(offset, 4)
        parts.append(bytes(start - offset) + bytes(8))
        stamp_at.append(4 + start)
        text, offset = _string(start + 8, parent)
        parts.append(text)
        text, offset = _string(offset, child)
        parts.append(text)
        first = _align(offset, 8)
        parts.append(bytes(first - offset) + bytes(56))
        doubles_at.append(4 + first)
        offset = first + 56
    block = _rows(ENCAPSULATION + b''.join(parts), n)
    stamps = np.zeros((n, 12), dtype=np.uint8)
    _set_stamps(stamps, stamp_ns)
    for j in range(k):
        block[:, stamp_at[j]:stamp_at[j] + 8] = stamps[:, 4:12]
        _set_doubles(block, doubles_at[j], np.concatenate([tr[:, j], rot[:, j]], axis=1))
    return _split(block)
