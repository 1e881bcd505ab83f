"""nav_msgs/Path from its CDR bytes.

The stamps and positions of its poses, without building a Python message per pose (rclpy's deserialisation of a
50-pose Path builds some 300 objects).

The layout is that of :func:`ride_bag.cdr.encode.path_message` (XCDR1 little endian, as
rmw_fastrtps writes it, or big endian): the Path's header, a uint32 count, then per PoseStamped
its stamp, frame_id string, and seven float64 (position x y z, orientation x y z w) aligned to 8 relative to the end of
the 4-byte encapsulation header. Each pose is read with ``struct`` at its own offset, so poses
with different frame_ids are read as well.
"""

from __future__ import annotations

import struct

import numpy as np

from ride_common.timestamps import join_nanoseconds

#: Per byte order: (stamp: sec, nanosec, frame_id length; a uint32; a position x y z).
_STRUCTS = {order: (struct.Struct(order + 'iIi'), struct.Struct(order + 'I'), struct.Struct(order + '3d'))
            for order in '<>'}


def _align(offset: int, size: int) -> int:
    return (offset + size - 1) // size * size


def decode_path(data) -> tuple[np.ndarray, np.ndarray]:
    """(stamps (N,) int64 ns, positions (N, 3) m) of the poses of one serialised nav_msgs/Path.

    Raises ValueError for bytes that are not one (truncated, lengths out of range).
    """
    buf = memoryview(data)
    body = len(buf) - 4
    try:
        if body < 12 or bytes(buf[:2]) not in (b'\x00\x01', b'\x00\x00'):
            raise struct.error('too short' if body < 12 else 'not XCDR1')
        stamp_len, uint32, xyz = _STRUCTS['<' if buf[1] else '>']
        (frame_len,) = uint32.unpack_from(buf, 4 + 8)
        at = _align(8 + 4 + frame_len, 4)
        (n,) = uint32.unpack_from(buf, 4 + at)
        at += 4
        if n > body // 64 + 1:
            raise struct.error(f'{n} poses cannot fit in {body} bytes')
        stamps = np.empty(n, dtype=np.int64)
        position = np.empty((n, 3))
        for i in range(n):
            at = _align(at, 4)
            sec, nanosec, frame_len = stamp_len.unpack_from(buf, 4 + at)
            if frame_len < 0 or frame_len > body:
                raise struct.error('frame_id length out of range')
            stamps[i] = join_nanoseconds(sec, nanosec)
            at = _align(at + 12 + frame_len, 8)
            position[i] = xyz.unpack_from(buf, 4 + at)
            at += 56
        if at > body:
            raise struct.error('truncated')
    except struct.error as exc:
        raise ValueError(f'not a nav_msgs/Path: {exc}') from None
    return stamps, position
