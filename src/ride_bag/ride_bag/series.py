"""The typed fast paths of :class:`ride_bag.reader.BagReader`: whole topics as numpy arrays.

``read_imu``, ``read_joint_state`` and ``read_odometry`` decode every message of a topic
straight from its CDR (little or big endian) or ROS 1 bytes with :mod:`ride_bag.cdr`, batch by
batch as the storages give them; ``read_speed`` is a drive's speed from either. Messages that
are not of the type are left out and counted in the reader's ``decode_errors``.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator
from typing import TYPE_CHECKING

import numpy as np

from .cdr import imu as imu_mod
from .cdr import joint_state as js_mod
from .cdr import odometry as odom_mod
from .errors import BagError
from .storage import first_line

if TYPE_CHECKING:
    from .reader import TopicInfo
    from .storage import RawBatch


class SeriesReader:
    """The typed reads of a BagReader.

    A mixin: the reader gives ``topics``, ``decode_errors``, ``_topic``, ``_problem`` and
    ``_native_batches``.
    """

    # given by the reader (declared for the type checker; the reader's definitions are the ones used)
    topics: dict[str, TopicInfo]
    decode_errors: dict[str, str]
    _topic: Callable[[str], TopicInfo]
    _problem: Callable[[str], None]
    _native_batches: Callable[[Iterable[str] | str | None], Iterator[tuple[str, RawBatch]]]

    def _typed(self, topic: str, type_name: str) -> 'TopicInfo':
        info = self._topic(topic)
        if info.type != type_name:
            raise BagError(f'topic {topic} is {info.type or "untyped"}, not {type_name}')
        return info

    def read_imu(self, topic: str, *, covariances: bool = False) -> imu_mod.ImuSeries:
        """All messages of a sensor_msgs/msg/Imu topic as arrays, sorted by log time.

        Vectorised over the CDR (little or big endian) or ROS 1 bytes, see
        :mod:`ride_bag.cdr.imu`; messages that are no Imu are left out and counted in
        ``decode_errors``.
        """
        self._typed(topic, imu_mod.IMU_TYPE)
        parts = []
        frame_ids: set[str] = set()
        slow = failed = 0
        for wire, b in self._native_batches(topic):
            decode = imu_mod.decode_ros1 if wire == 'ros1' else imu_mod.decode_cdr
            try:
                d = decode(np.frombuffer(b.buf, dtype=np.uint8), b.data_offset, b.data_length, covariances)
            except ValueError as e:
                self._problem(f'{topic}: a chunk could not be decoded ({e}); its messages are skipped')
                continue
            kept = d.pop('kept')
            d['log_time_ns'] = b.log_time_ns[kept]
            d['publish_time_ns'] = b.publish_time_ns[kept]
            frame_ids |= d.pop('frame_ids')
            slow += d.pop('slow')
            failed += d.pop('failed')
            parts.append(d)
        if failed:
            self.decode_errors.setdefault(
                topic, f'{failed} messages are not valid {imu_mod.IMU_TYPE}; left out')
        if not parts:
            return imu_mod.ImuSeries.empty(topic, covariances)
        cat = _sorted({k: np.concatenate([p[k] for p in parts]) for k in parts[0]})
        return imu_mod.ImuSeries(topic=topic, frame_ids=sorted(frame_ids), slow_path_count=slow, **cat)

    def read_joint_state(self, topic: str) -> js_mod.JointStateSeries:
        """All messages of a sensor_msgs/msg/JointState topic as arrays, sorted by log time.

        Columns follow the joint names; see :mod:`ride_bag.cdr.joint_state` (vectorised, one
        layout at a time); messages that are no JointState are left out and counted in
        :attr:`decode_errors`.
        """
        self._typed(topic, js_mod.JOINT_STATE_TYPE)
        groups: list[tuple] = []
        failed = 0
        for wire, b in self._native_batches(topic):
            try:
                found = js_mod.decode_cdr(np.frombuffer(b.buf, dtype=np.uint8), b.data_offset,
                                          b.data_length, ros1=wire == 'ros1')
            except ValueError as e:   # from the bytes
                self._problem(f'{topic}: a chunk could not be decoded ({first_line(e)}); '
                              f'its messages are skipped')
                continue
            failed += found.failed
            groups.extend((g[0], b.log_time_ns[g[0]], b.publish_time_ns[g[0]], *g[1:]) for g in found)
        if failed:
            self.decode_errors.setdefault(
                topic, f'{failed} messages are not valid {js_mod.JOINT_STATE_TYPE}; left out')
        return js_mod.assemble(topic, groups)

    def read_odometry(self, topic: str) -> odom_mod.OdometrySeries:
        """Read all messages of a nav_msgs/msg/Odometry topic as arrays, sorted by log time.

        The decoding is vectorised, see :mod:`ride_bag.cdr.odometry`.
        """
        self._typed(topic, odom_mod.ODOMETRY_TYPE)
        parts = []
        frames: set[str] = set()
        children: set[str] = set()
        slow = failed = 0
        for wire, b in self._native_batches(topic):
            d = odom_mod.decode(np.frombuffer(b.buf, dtype=np.uint8), b.data_offset, b.data_length,
                                ros1=wire == 'ros1')
            kept = d.pop('kept')
            d['log_time_ns'] = b.log_time_ns[kept]
            d['publish_time_ns'] = b.publish_time_ns[kept]
            frames |= d.pop('frame_ids')
            children |= d.pop('child_frame_ids')
            slow += d.pop('slow')
            failed += d.pop('failed')
            parts.append(d)
        if failed:
            self.decode_errors.setdefault(topic, f'{failed} messages are not valid '
                                                 f'{odom_mod.ODOMETRY_TYPE}; left out')
        if not parts:
            z = np.zeros(0, dtype=np.int64)
            return odom_mod.OdometrySeries(topic, z, z.copy(), z.copy(), np.zeros((0, 3)),
                                           np.zeros((0, 4)), np.zeros((0, 3)), np.zeros((0, 3)))
        cat = _sorted({k: np.concatenate([p[k] for p in parts]) for k in parts[0]})
        return odom_mod.OdometrySeries(topic=topic, frame_ids=sorted(frames),
                                       child_frame_ids=sorted(children), slow_path_count=slow, **cat)

    def speed_topics(self) -> list[str]:
        """Topics a drive's speed can come from.

        The suite's vehicle state (its road_travel joint velocity) first, then every nav_msgs/msg/Odometry
        topic, most messages first.
        """
        from ride_common import names
        state = names.qualified(names.STATE)
        out = [state] if self.topics.get(state) and self.topics[state].type == js_mod.JOINT_STATE_TYPE \
            and self.topics[state].message_count else []
        odom = [t for t in self.topics.values() if t.type == odom_mod.ODOMETRY_TYPE and t.message_count]
        return out + [t.name for t in sorted(odom, key=lambda t: (-t.message_count, t.name))]

    def read_speed(self, topic: str | None = None) -> odom_mod.SpeedSeries | None:
        """Return the drive's speed over time, m/s.

        ``twist.twist.linear.x`` of an Odometry topic (the forward speed in the body frame), or the
        ``road_travel`` joint velocity of the suite's /vehicle/state. ``topic`` None: the first of
        :meth:`speed_topics`; None if there is none (or the state has no road_travel joint).
        """
        from ride_common import names
        if topic is None:
            found = self.speed_topics()
            if not found:
                return None
            topic = found[0]
        info = self._topic(topic)
        if info.type == odom_mod.ODOMETRY_TYPE:
            o = self.read_odometry(topic)
            t = o.stamp_ns if np.any(o.stamp_ns) else o.log_time_ns
            return odom_mod.SpeedSeries(topic, f'{odom_mod.ODOMETRY_TYPE} twist.twist.linear.x', t,
                                        o.linear[:, 0].copy())
        if info.type == js_mod.JOINT_STATE_TYPE:
            js = self.read_joint_state(topic)
            if names.TRAVEL_JOINT not in js.names:
                return None
            t = js.stamp_ns if np.any(js.stamp_ns) else js.log_time_ns
            return odom_mod.SpeedSeries(topic, f'{js_mod.JOINT_STATE_TYPE} {names.TRAVEL_JOINT} velocity',
                                        t, js.column('velocity', names.TRAVEL_JOINT).copy())
        raise BagError(f'topic {topic} is {info.type or "untyped"}: no speed in it '
                       f'(nav_msgs/msg/Odometry or the vehicle state are)')


def _sorted(cat: dict) -> dict:
    """Return the arrays of ``cat`` in ``log_time_ns`` order (stable), untouched when already sorted."""
    order = np.argsort(cat['log_time_ns'], kind='stable')
    if order.size and not np.all(order[1:] > order[:-1]):
        cat = {k: v[order] for k, v in cat.items()}
    return cat
