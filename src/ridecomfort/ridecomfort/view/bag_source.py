"""The bag source of ``ridecomfort view``: a rosbag2/MCAP (or ROS 1, sqlite3) recording to Foxglove.

One channel per topic (message encoding ``cdr``, the bag's raw CDR bytes unchanged, schema
``pkg/msg/Type`` in ``ros2msg`` or ``ros2idl``: the definition stored in the bag, else the
installed one), messages at their recorded log times scaled by ``rate``. The server announces
the bag's time range and answers Foxglove's playback controls (play, pause, seek, speed), so
the app shows the bag's own playback bar; it also broadcasts the playback time. The latched
topics (``/tf_static`` and every topic whose offered QoS is all transient local) are sent again
after a seek and to late subscribers.
"""

from __future__ import annotations

import bisect
import logging
import threading
import time
from typing import Iterable

from foxglove.websocket import Capability, PlaybackCommand, PlaybackState, PlaybackStatus

from ride_bag import BagReader
from ride_bag.errors import TopicNotFoundError

from .server import (
    DEFAULT_BACKLOG,
    DEFAULT_HOST,
    DEFAULT_PORT,
    LATCHED_DEPTH,
    LATCHED_TOPICS,
    TIME_PERIOD_S,
    ViewServer,
    _Session,
    ros2_schema,
)

log = logging.getLogger('ridecomfort.view')

#: Bag: playback starts this long after the last subscription (unless it started earlier), s.
DEFAULT_SETTLE_S = 1.0
#: Largest latched topic of a bag kept in memory for re-sending (more: not treated as latched).
MAX_LATCHED_BAG_MESSAGES = 10_000
MIN_RATE = 0.01


class BagViewServer(ViewServer):
    """Plays a bag to Foxglove clients; see :func:`serve_bag`.

    Playback state: ``status`` (Playing / Paused / Ended), the bag time (:meth:`bag_time`),
    ``rate``; changed by Foxglove's controls or by :meth:`play`, :meth:`pause`,
    :meth:`seek`, :meth:`set_rate`. ``passes`` counts completed passes through the bag.

    When playback starts (unless ``start_paused``): at the first of a client's play request,
    a client having subscribed to every channel, and ``settle`` seconds after the last
    subscription (counted from each new one, so a client subscribing channel by channel with
    pauses shorter than that gets every channel from the bag's first message). A pause or
    seek request before that leaves the start to the client. When the bag has ended and its
    last client has left, the server rewinds and waits for the next client in the same way.
    """

    mode = 'bag'

    def __init__(self, path, *, host: str = DEFAULT_HOST, port: int = DEFAULT_PORT,
                 rate: float = 1.0, loop: bool = False, topics: Iterable[str] | None = None,
                 start_paused: bool = False, wait_for_subscriber: bool = True,
                 settle: float = DEFAULT_SETTLE_S, backlog: int = DEFAULT_BACKLOG,
                 name: str | None = None):
        if not rate > 0:
            raise ValueError(f'rate must be > 0, got {rate}')
        if not settle >= 0:
            raise ValueError(f'settle must be >= 0 s, got {settle}')
        super().__init__(name=name or f'ridecomfort view: {path}', host=host, port=port,
                         backlog=backlog)
        self.reader = BagReader(path)
        try:
            for problem in self.reader.problems:
                log.warning('%s', problem)
            wanted = list(self.reader.topics) if topics is None else list(topics)
            missing = [t for t in wanted if t not in self.reader.topics]
            if missing:
                raise TopicNotFoundError(f'not in the bag: {", ".join(missing)} '
                                         f'(topics: {", ".join(self.reader.topics) or "none"})')
            self.skipped: dict[str, str] = {}
            for topic in wanted:
                info = self.reader.topics[topic]
                if info.serialization_format not in ('cdr', ''):
                    self.skipped[topic] = f'serialization format {info.serialization_format}'
                    continue
                schema = ros2_schema(info.type, info.schema_encoding, info.definition) \
                    if info.type else None
                if schema is None:
                    self.skipped[topic] = f'no message definition of {info.type or "its type"}'
                    continue
                self._add_channel(topic, schema)
            for topic, why in self.skipped.items():
                log.warning('not serving %s: %s', topic, why)
            played = [self.reader.topics[t] for t in self.topics
                      if self.reader.topics[t].message_count]
            if not played:
                raise ValueError(f'{path}: nothing to play (no messages on a topic with a '
                                 f'message definition)')
            self.start_ns = min(t.first_ns for t in played)
            self.end_ns = max(t.last_ns for t in played)
            self._latched = self._read_latched()
        except BaseException:
            self.reader.close()
            raise
        self.rate = max(float(rate), MIN_RATE)
        self.loop = bool(loop)
        self.settle = float(settle)
        self.passes = 0
        self.status = PlaybackStatus.Paused
        self._lock = threading.Lock()
        self._wake_event = threading.Event()
        self._cursor = self.start_ns           # bag time at _anchor (or while not playing)
        self._anchor = 0.0                     # monotonic s when playing started from _cursor
        self._seek_to: int | None = None       # a seek for the playback thread to carry out
        # latched topic -> index of its next message to play (those before it were played or
        # sought past); changed under the stream lock only
        self._latched_next = {topic: 0 for topic in self._latched}
        self._rearm = not start_paused and wait_for_subscriber
        self._autoplay = self._rearm           # waiting for the subscriptions to settle
        self._last_subscribe: float | None = None
        self._start_server(capabilities=[Capability.Time],
                           playback_time_range=(self.start_ns, self.end_ns))
        if not start_paused and not wait_for_subscriber:
            self.play()
        self._start_thread(self._run, 'ridecomfort-view-bag')

    # -- latched topics ----------------------------------------------------------------------
    def _read_latched(self) -> dict[str, tuple[list[int], list[bytes]]]:
        """Return the log times and bytes of the latched topics' messages, per topic.

        They are re-sent after a seek and to late subscribers (a bag holds /tf_static once, at
        its start).
        """
        out = {}
        for topic in self.topics:
            info = self.reader.topics[topic]
            offers = info.offered_qos_profiles
            latched = topic in LATCHED_TOPICS or (
                offers and all(o['durability'] == 'transient_local' for o in offers))
            if not latched or not info.message_count:
                continue
            if info.message_count > MAX_LATCHED_BAG_MESSAGES:
                log.warning('%s: %d messages, too many to re-send as latched', topic,
                            info.message_count)
                continue
            raw = self.reader.read_raw(topic)
            out[topic] = ([int(t) for t in raw.log_time_ns], [raw[i] for i in range(len(raw))])
        return out

    def _send_latched(self, sessions, topics: Iterable[str]) -> None:
        """Send the last LATCHED_DEPTH played messages of latched ``topics`` again to ``sessions``.

        Under the stream lock. All of them, not only the last: /tf_static has one message per
        static broadcaster.
        """
        for topic in topics:
            times, datas = self._latched[topic]
            n = self._latched_next[topic]
            for i in range(max(n - LATCHED_DEPTH, 0), n):
                for session in sessions:
                    if topic in session.subscribed:
                        session.send(topic, datas[i], times[i])

    def _joined(self, session: _Session, topic: str) -> None:
        if topic in self._latched:
            self._send_latched([session], [topic])

    # -- playback state (any thread) -----------------------------------------------------------
    def bag_time(self) -> int:
        """Return the playback position, bag log time in ns."""
        with self._lock:
            return self._bag_time()

    def _bag_time(self) -> int:
        if self.status != PlaybackStatus.Playing:
            return self._cursor
        return min(self._cursor + int((time.monotonic() - self._anchor) * self.rate * 1e9),
                   self.end_ns)

    def _state(self, did_seek: bool = False, request_id: str | None = None) -> PlaybackState:
        return PlaybackState(status=self.status, current_time=self._bag_time(),
                             playback_speed=self.rate, did_seek=did_seek, request_id=request_id)

    def _play(self) -> bool:
        """Play (from the start again after the end); True if that is a seek."""
        self._autoplay = False
        if self.status == PlaybackStatus.Playing:
            return False
        restart = self.status == PlaybackStatus.Ended
        if restart:
            self._cursor = self._seek_to = self.start_ns
        self.status = PlaybackStatus.Playing
        self._anchor = time.monotonic()
        return restart

    def _pause(self) -> None:
        self._autoplay = False
        if self.status == PlaybackStatus.Playing:
            self._cursor = self._bag_time()
            self.status = PlaybackStatus.Paused

    def _seek(self, t_ns: int) -> None:
        self._cursor = self._seek_to = min(max(int(t_ns), self.start_ns), self.end_ns)
        self._anchor = time.monotonic()
        if self.status == PlaybackStatus.Ended:
            self.status = PlaybackStatus.Paused

    def _set_rate(self, rate: float) -> None:
        if not rate > 0:            # 0, negative or NaN: keep the rate
            return
        self._cursor = self._bag_time()
        self._anchor = time.monotonic()
        self.rate = max(float(rate), MIN_RATE)

    def _control(self, action, *args, request_id=None) -> PlaybackState:
        with self._lock:
            did_seek = bool(action(*args))
            state = self._state(did_seek=did_seek, request_id=request_id)
        self._wake()
        return state

    def play(self) -> None:
        """Play from the position (from the start again after the end)."""
        self._broadcast_state(self._control(self._play))

    def pause(self) -> None:
        """Pause at the position."""
        self._broadcast_state(self._control(self._pause))

    def seek(self, t_ns: int) -> None:
        """Jump to bag time ``t_ns`` (clamped to the bag).

        The latched topics' messages before it are sent again.
        """
        def apply() -> bool:
            self._seek(t_ns)
            return True                 # the state says it was a seek
        self._broadcast_state(self._control(apply))

    def set_rate(self, rate: float) -> None:
        """Set the playback speed factor (at least MIN_RATE; not > 0 leaves it as it is)."""
        self._broadcast_state(self._control(self._set_rate, rate))

    def _on_playback_control(self, request, session: _Session):
        """Carry out Foxglove's play/pause/seek/speed request and return the new state.

        The state returned goes to the client that asked (the SDK sends it), the same state to
        the others.
        """
        def apply():
            did_seek = False
            self._autoplay = False          # the client has taken control of the start
            if request.seek_time is not None:
                self._seek(request.seek_time)
                did_seek = True
            if request.playback_speed is not None:
                self._set_rate(float(request.playback_speed))
            if request.playback_command == PlaybackCommand.Play:
                did_seek = self._play() or did_seek
            elif request.playback_command == PlaybackCommand.Pause:
                self._pause()
            return did_seek
        state = self._control(apply, request_id=request.request_id)
        self._broadcast_state(state, skip=session)
        return state

    def _after_subscribe(self, session: _Session) -> None:
        with self._stream_lock:
            everything = session.subscribed >= set(self._schemas)
        with self._lock:
            if not self._autoplay:
                return
            self._last_subscribe = time.monotonic()
        if everything:
            self._autostart()
        else:
            self._wake()            # the playback thread counts the settle from now

    def _autostart(self) -> None:
        """Start playing unless a client has taken control of the start meanwhile."""
        with self._lock:
            if not self._autoplay:
                return
            state = self._state(did_seek=self._play())
        self._wake()
        self._broadcast_state(state)

    def _settle_left(self) -> float | None:
        """Return the seconds until playback starts by itself (0: now).

        None if it is not waiting for the subscriptions to settle or no client is subscribed.
        """
        with self._lock:
            if not self._autoplay or self._last_subscribe is None or self._seek_to is not None:
                return None
            left = self._last_subscribe + self.settle - time.monotonic()
        if not any(self.subscriber_count(t) for t in self.topics):
            return None
        return max(left, 0.0)

    def _session_closed(self) -> None:
        """Rewind a bag that has ended for the next client once the last one has left."""
        if self.clients:
            return
        with self._lock:
            if not self._rearm or self.status != PlaybackStatus.Ended or self._stopped:
                return
            self._seek(self.start_ns)
            self._autoplay = True
            self._last_subscribe = None
        self._wake()

    # -- playback thread ---------------------------------------------------------------------
    def _wake(self) -> None:
        self._wake_event.set()

    def _sleep(self, seconds: float) -> None:
        self._wake_event.wait(max(seconds, 0.0))
        self._wake_event.clear()

    def _end_of_pass(self) -> None:
        with self._lock:
            if self._seek_to is not None:
                return                     # a seek came in meanwhile: carry that out instead
            self.passes += 1
            if self.loop:
                self._seek(self.start_ns)
                state = self._state(did_seek=True)
            else:
                self._cursor = self.end_ns
                self.status = PlaybackStatus.Ended
                state = self._state()
        self._broadcast_state(state)

    def _run(self) -> None:
        topics = self.topics
        messages = None
        pending = None
        while not self._stop.is_set():
            with self._lock:
                seek, self._seek_to = self._seek_to, None
                status = self.status
                now = self._bag_time()
                cursor = self._cursor
                rate = self.rate
            if seek is not None:
                messages = self.reader.messages(topics, decode=False, start_ns=seek)
                pending = None
                with self._stream_lock:
                    for topic, (times, _) in self._latched.items():
                        self._latched_next[topic] = bisect.bisect_left(times, seek)
                    self._send_latched(self._connected(), self._latched)
                self._broadcast_time(seek, force=True)
            if status != PlaybackStatus.Playing:
                left = self._settle_left()
                if left == 0.0:
                    self._autostart()
                    continue
                self._sleep(0.1 if left is None else min(left, 0.1))
                continue
            if messages is None:
                messages = self.reader.messages(topics, decode=False, start_ns=cursor)
            if pending is None:
                pending = next(messages, None)
                if pending is None:
                    messages = None
                    self._end_of_pass()
                    continue
            if pending.log_time_ns > now:
                self._broadcast_time(now)
                self._sleep(min((pending.log_time_ns - now) / rate / 1e9, TIME_PERIOD_S))
                continue
            self._broadcast_time(pending.log_time_ns)
            with self._stream_lock:
                self._deliver(pending.topic, pending.data, pending.log_time_ns)
                if pending.topic in self._latched_next:
                    self._latched_next[pending.topic] += 1
            pending = None

    def _teardown(self) -> None:
        self.reader.close()

    def info(self) -> dict:
        """Return the summary with the bag, its time range (ns), passes and status."""
        return super().info() | {'bag': str(self.reader.path), 'start_ns': self.start_ns,
                                 'end_ns': self.end_ns, 'passes': self.passes,
                                 'status': self.status.name, 'skipped': dict(self.skipped)}


def serve_bag(path, host: str = DEFAULT_HOST, port: int = DEFAULT_PORT, rate: float = 1.0,
              loop: bool = False, topics: Iterable[str] | None = None, *,
              start_paused: bool = False, wait_for_subscriber: bool = True,
              settle: float = DEFAULT_SETTLE_S, backlog: int = DEFAULT_BACKLOG,
              name: str | None = None) -> BagViewServer:
    """Serve a bag to Foxglove over WebSocket; returns the running server.

    :param path: bag directory, ``metadata.yaml`` or ``.mcap`` file.
    :param host: address to bind (default loopback only); ``port`` 0 = any free port.
    :param rate: playback speed factor (Foxglove's speed control changes it).
    :param loop: start again at the end (Foxglove sees a seek to the start).
    :param topics: topics to serve (default all of the bag with a message definition).
    :param start_paused: wait for Foxglove's play button (or :meth:`BagViewServer.play`).
    :param wait_for_subscriber: start playing once the clients' subscriptions have settled
        (see :class:`BagViewServer`) rather than at once, so a viewer misses nothing.
    :param settle: seconds after the last subscription that playback starts, s.
    :param backlog: outgoing messages buffered per client.
    :raises ValueError: a path that is no bag, unknown topics, nothing to play.
    :raises OSError: the address cannot be bound.
    """
    return BagViewServer(path, host=host, port=port, rate=rate, loop=loop, topics=topics,
                         start_paused=start_paused, wait_for_subscriber=wait_for_subscriber,
                         settle=settle, backlog=backlog, name=name)
