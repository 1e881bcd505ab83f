"""``ridecomfort view``: a Foxglove WebSocket server for a ride, from a bag or from the live graph.

Open Foxglove, "Open connection", Foxglove WebSocket, ``ws://127.0.0.1:8765``, and import the
layout ``config/foxglove/ride_comfort_layout.json`` (:func:`layout_path`).

* :func:`serve_bag` plays a rosbag2/MCAP bag (read with :class:`ride_bag.BagReader`): one
  channel per topic (message encoding ``cdr``, the bag's raw CDR bytes unchanged, schema
  ``pkg/msg/Type`` in ``ros2msg`` or ``ros2idl``: the definition stored in the bag, else the
  installed one from :func:`ride_bag.definitions.message_definition`), messages at their
  recorded log times scaled by ``rate``. The server announces the bag's time range and
  answers Foxglove's playback controls (play, pause, seek, speed), so the app shows the
  bag's own playback bar; it also broadcasts the playback time (``time`` capability).
  Playback starts (see :class:`BagViewServer`) when a client asks to play, when one client
  has subscribed to every channel, or ``settle`` seconds after the last subscription, so a
  client that subscribes channel by channel misses nothing.
* :func:`serve_graph` forwards a running ROS 2 graph: raw subscriptions (the CDR bytes as
  received), QoS adapted to the publishers as ``bag_recorder_node`` does (reliable only if
  every publisher offers it, transient local only if every publisher offers it), topics
  discovered periodically; each message goes out with its rmw receive time, and the wall
  time is broadcast as the server time.

Joining: a client gets, from the moment its subscription to a channel is registered, every
message of that channel from the stream's position on (the bag's playback position, the live
graph's next message), none twice, plus the latched topics' last ``LATCHED_DEPTH`` messages
(``/tf_static`` and every topic whose publishers all offer transient local); the other clients'
streams are not touched by a join.

Both return a running :class:`ViewServer` (background threads) with :meth:`ViewServer.stop`;
:func:`run_until_signal` blocks until SIGINT/SIGTERM and then stops it (the CLI's use).

Bounded everywhere: the SDK keeps at most ``backlog`` outgoing messages per client (the
oldest data message is dropped past that, a slow client is never waited for), the live
subscriptions keep ``queue_depth`` messages each, at most ``MAX_CLIENTS`` clients are served
at once, a handshake must arrive within ``HANDSHAKE_TIMEOUT_S``. The server binds to
127.0.0.1 unless ``host`` says otherwise.

WebSocket subprotocols: ``foxglove.sdk.v1`` (what the Foxglove app and foxglove-sdk clients
offer) and ``foxglove.websocket.v1`` (the same protocol under its older name, the default of
``@foxglove/ws-protocol`` and of older clients). foxglove-sdk 0.30.3 (the newest release)
refuses the older name with HTTP 400 and has no option for it, so the server listens itself
and puts a thin handshake shim in front of the SDK (:class:`ViewServer`): it renames the
offered subprotocol in the upgrade request and the chosen one in the answer, then relays the
bytes unchanged. Such a client is served without the playback control (not offered, no
playback state sent: that message is not in its protocol, ``@foxglove/ws-protocol`` reports
it as an unknown opcode); a bag plays to it as to the others. A client offering neither name
(or none) gets the SDK's HTTP 400.

Foxglove SDK notes: each client is served by an SDK server of its own (loopback, a free
port) over a :class:`foxglove.Context` of its own, the one way with the SDK's Python API to
send a message to one client only (``Client.id`` is not the sink id that ``Channel.log``
takes); a bag's time range given to ``start_server`` turns on the ``playbackControl``
capability, whose requests arrive in ``ServerListener.on_playback_control_request``.
"""

from __future__ import annotations

import bisect
import collections
import faulthandler
import logging
from pathlib import Path
import signal
import socket
import threading
import time
from typing import Iterable, Sequence
from urllib.parse import quote

import foxglove
from foxglove import Channel, Context, Schema
from foxglove.websocket import (Capability, PlaybackCommand, PlaybackState, PlaybackStatus,
                                ServerListener)

from ride_bag.definitions import message_definition, normalize_type_name

log = logging.getLogger('ridecomfort.view')

DEFAULT_HOST = '127.0.0.1'
DEFAULT_PORT = 8765
#: The WebSocket subprotocol of foxglove-sdk's server.
SUBPROTOCOL = 'foxglove.sdk.v1'
#: The same protocol's older name, accepted through the handshake shim.
LEGACY_SUBPROTOCOL = 'foxglove.websocket.v1'
#: Outgoing messages the SDK buffers per client (the oldest data message is dropped past it).
DEFAULT_BACKLOG = 1024
#: Bag: playback starts this long after the last subscription (unless it started earlier), s.
DEFAULT_SETTLE_S = 1.0
#: Clients served at once (more get HTTP 503).
MAX_CLIENTS = 64
#: The HTTP upgrade request (and the SDK's answer) must arrive within this, s.
HANDSHAKE_TIMEOUT_S = 10.0
#: Largest HTTP upgrade request or answer head, bytes.
MAX_HANDSHAKE_BYTES = 65536
#: Topics below these are served live besides the recorder's (``ride_bag.bag_recorder_node``).
EXTRA_PREFIXES = ('/tf', '/tf_static', '/diagnostics')
#: Topics treated as latched whatever their QoS says.
LATCHED_TOPICS = ('/tf_static',)
#: Messages kept per latched topic for clients that subscribe later.
LATCHED_DEPTH = 64
#: Largest latched topic of a bag kept in memory for re-sending (more: not treated as latched).
MAX_LATCHED_BAG_MESSAGES = 10_000
#: Server time broadcasts at most this often, s.
TIME_PERIOD_S = 1.0 / 30.0
MIN_RATE = 0.01
_SCHEMA_ENCODINGS = ('ros2msg', 'ros2idl')
_FOXGLOVE_APP = 'https://app.foxglove.dev'

_REPO = Path(__file__).resolve().parents[3]


def layout_path() -> Path:
    """The Foxglove layout of the suite (import it with Foxglove's "Import from file..."):
    ``config/foxglove/ride_comfort_layout.json`` of the source tree, else of the installed
    ``ridecomfort`` package's share directory."""
    rel = Path('config') / 'foxglove' / 'ride_comfort_layout.json'
    path = _REPO / rel
    if not path.is_file():
        try:
            from ament_index_python.packages import get_package_share_directory
            installed = Path(get_package_share_directory('ridecomfort')) / rel
            if installed.is_file():
                return installed
        except Exception:   # PackageNotFoundError, or no ament index at all
            pass
    return path


def default_prefixes() -> list[str]:
    """Live topics served by default: the recorder's prefixes plus TF and diagnostics."""
    from ride_common.names import RECORDED_PREFIXES, qualified
    recorded = [qualified(p) for p in RECORDED_PREFIXES]
    return recorded + [p for p in EXTRA_PREFIXES if p not in recorded]


def ros2_schema(type_name: str, encoding: str = '', text: str = '') -> Schema | None:
    """The Foxglove schema of a ROS 2 type: ``(encoding, text)`` when given (a bag's stored
    definition), else the installed definition; None if there is none (Foxglove cannot
    decode CDR without it)."""
    name = normalize_type_name(type_name)
    if not text or encoding not in _SCHEMA_ENCODINGS:
        encoding, text = message_definition(name)
    if not text or encoding not in _SCHEMA_ENCODINGS:
        return None
    return Schema(name=name, encoding=encoding, data=text.encode('utf-8'))


def _is_loopback(host: str) -> bool:
    import ipaddress
    if host == 'localhost':
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


# ---------------------------------------------------------------------------------------------
# the handshake shim: both subprotocol names in front of the SDK


def _read_head(sock: socket.socket) -> tuple[bytes, bytes]:
    """An HTTP head (through its blank line) read from ``sock``, and the bytes after it."""
    buf = b''
    while b'\r\n\r\n' not in buf:
        if len(buf) > MAX_HANDSHAKE_BYTES:
            raise ValueError(f'HTTP head longer than {MAX_HANDSHAKE_BYTES} bytes')
        chunk = sock.recv(4096)
        if not chunk:
            raise ConnectionError('connection closed during the handshake')
        buf += chunk
    end = buf.index(b'\r\n\r\n') + 4
    return buf[:end], buf[end:]


def _protocol_lines(head: bytes) -> tuple[list[bytes], list[str]]:
    """The head's lines, and the subprotocols offered in its Sec-WebSocket-Protocol headers."""
    lines = head[:-4].split(b'\r\n')
    offered = []
    for line in lines[1:]:
        name, _, value = line.partition(b':')
        if name.strip().lower() == b'sec-websocket-protocol':
            offered += [v.strip() for v in value.decode('latin-1').split(',') if v.strip()]
    return lines, offered


def _with_protocol(lines: list[bytes], protocol: str) -> bytes:
    """The head with its Sec-WebSocket-Protocol headers replaced by one naming ``protocol``."""
    kept = [line for line in lines[1:]
            if line.partition(b':')[0].strip().lower() != b'sec-websocket-protocol']
    return b'\r\n'.join([lines[0], *kept, b'Sec-WebSocket-Protocol: ' + protocol.encode()]) + \
        b'\r\n\r\n'


def upgrade_request_for_sdk(head: bytes) -> tuple[bytes, bool]:
    """The upgrade request as the SDK accepts it, and whether it offered only the older name
    (then the answer must name that one again: :func:`upgrade_answer_for_client`)."""
    lines, offered = _protocol_lines(head)
    if SUBPROTOCOL in offered or LEGACY_SUBPROTOCOL not in offered:
        return head, False          # unchanged: accepted, or refused by the SDK itself
    return _with_protocol(lines, SUBPROTOCOL), True


def upgrade_answer_for_client(head: bytes) -> bytes:
    """The SDK's answer with the subprotocol it chose renamed to the older name."""
    lines, offered = _protocol_lines(head)
    return _with_protocol(lines, LEGACY_SUBPROTOCOL) if offered == [SUBPROTOCOL] else head


def _relay(src: socket.socket, dst: socket.socket, *, end_both: bool) -> None:
    """Copy bytes from ``src`` to ``dst`` until ``src`` ends; then half-close ``dst`` (the
    client's side: the SDK answers the close), or shut it down (``end_both``: the SDK's side
    has ended the session)."""
    try:
        while True:
            data = src.recv(65536)
            if not data:
                break
            dst.sendall(data)
        dst.shutdown(socket.SHUT_RDWR if end_both else socket.SHUT_WR)
    except OSError:                  # reset, or shut down by stop(): end both directions
        for s in (src, dst):
            try:
                s.shutdown(socket.SHUT_RDWR)
            except OSError:
                pass


class _Session:
    """One client connection: an SDK server of its own over a Context of its own, so that
    what is logged to a session's channels reaches that client only."""

    def __init__(self, number: int):
        self.number = number
        self.context = Context()
        self.channels: dict[str, Channel] = {}
        self.subscribed: set[str] = set()
        self.server = None
        self.legacy = False
        self.closed = False

    def add_channel(self, topic: str, schema: Schema) -> None:
        self.channels[topic] = Channel(topic, schema=schema, message_encoding='cdr',
                                       context=self.context)

    def send(self, topic: str, data: bytes, t_ns: int) -> None:
        self.channels[topic].log(data, log_time=t_ns)


class _Listener(ServerListener):
    """Forwards one session's SDK callbacks (called on the SDK's threads) to the server."""

    def __init__(self, owner: 'ViewServer', session: _Session):
        self._owner = owner
        self._session = session

    def on_subscribe(self, client, channel) -> None:
        try:
            self._owner._subscribe(self._session, channel.topic)
        except Exception:   # never let an error escape into the SDK's thread
            log.exception('on_subscribe failed')

    def on_unsubscribe(self, client, channel) -> None:
        self._owner._unsubscribe(self._session, channel.topic)

    def on_playback_control_request(self, playback_control_request):
        try:
            return self._owner._on_playback_control(playback_control_request, self._session)
        except Exception:
            log.exception('playback control request failed')
            return None


class ViewServer:
    """A running Foxglove WebSocket server (see :func:`serve_bag`, :func:`serve_graph`).

    It listens on ``host:port`` itself; each connection's upgrade request goes through the
    handshake shim (both subprotocol names) to an SDK server of that client's own, and the
    bytes are relayed both ways. The sources deliver with :meth:`_deliver` (every subscribed
    client) under the stream lock, which a subscription also takes: what a client gets is
    exactly the stream from its join on, plus what :meth:`_joined` sends it then.

    ``stop()`` is idempotent; the server is also a context manager. ``error`` holds what
    stopped the worker thread, if anything; ``done`` is true once it has ended.
    """

    mode = ''

    def __init__(self, *, name: str, host: str, port: int, backlog: int):
        if backlog < 1:
            raise ValueError('backlog must be >= 1')
        self.name = name
        self.host = host
        self._requested_port = port
        self._backlog = backlog
        self._session_id = f'ridecomfort-{time.time_ns()}'
        self._sdk_options: dict = {}
        self._schemas: dict[str, Schema] = {}
        self._sessions: dict[int, _Session] = {}
        self._connections: dict[socket.socket, socket.socket | None] = {}   # client: SDK side
        self._session_count = 0
        self._stream_lock = threading.RLock()
        self._listen: socket.socket | None = None
        self._port = 0
        self._stop = threading.Event()
        self._stopped = False
        self._stop_lock = threading.Lock()
        self._thread: threading.Thread | None = None
        self._front: threading.Thread | None = None
        self._last_time_ns = -1
        self._last_time_wall = 0.0
        self.error: BaseException | None = None
        self.sent: dict[str, int] = collections.Counter()
        self.clients_served = 0
        self.legacy_clients = 0

    # -- set-up ------------------------------------------------------------------------------
    def _add_channel(self, topic: str, schema: Schema) -> None:
        """A topic to serve: advertised to the connected clients and to every later one."""
        with self._stream_lock:
            self._schemas[topic] = schema
            self.sent[topic] += 0
            for session in self._sessions.values():
                session.add_channel(topic, schema)

    def _start_server(self, **sdk_options) -> None:
        """Listen on host:port (the SDK servers of the clients get ``sdk_options``)."""
        self._sdk_options = sdk_options
        try:
            info = socket.getaddrinfo(self.host, self._requested_port, type=socket.SOCK_STREAM,
                                      flags=socket.AI_PASSIVE)[0]
            sock = socket.socket(info[0], socket.SOCK_STREAM)
            try:
                sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
                sock.bind(info[4])
                sock.listen(MAX_CLIENTS)
            except BaseException:
                sock.close()
                raise
        except OSError as e:
            raise OSError(f'cannot serve on {self.host}:{self._requested_port}: '
                          f'{e.strerror or e}') from None
        sock.settimeout(0.2)         # accept() wakes up to see stop()
        self._listen = sock
        self._port = sock.getsockname()[1]
        self._front = threading.Thread(target=self._accept, name='ridecomfort-view-front',
                                       daemon=True)
        self._front.start()
        if not _is_loopback(self.host):
            log.warning('serving on %s: every machine that reaches this address can read the '
                        'ride (the default, %s, is this machine only)', self.host, DEFAULT_HOST)

    def _start_thread(self, target, name: str) -> None:
        def run():
            try:
                target()
            except BaseException as e:   # reported through .error / run_until_signal
                self.error = e
                log.exception('%s stopped', name)
        self._thread = threading.Thread(target=run, name=name, daemon=True)
        self._thread.start()

    # -- connections -------------------------------------------------------------------------
    def _accept(self) -> None:
        while not self._stop.is_set():
            try:
                conn, _ = self._listen.accept()
            except TimeoutError:
                continue
            except OSError:
                return               # closed by stop()
            with self._stream_lock:
                full = len(self._connections) >= MAX_CLIENTS or self._stop.is_set()
                if not full:
                    self._connections[conn] = None
            if full:
                with conn:
                    try:
                        conn.sendall(b'HTTP/1.1 503 Service Unavailable\r\n'
                                     b'Content-Length: 0\r\nConnection: close\r\n\r\n')
                    except OSError:
                        pass
                continue
            threading.Thread(target=self._serve_connection, args=(conn,), daemon=True,
                             name='ridecomfort-view-client').start()

    def _serve_connection(self, conn: socket.socket) -> None:
        """One client: the handshake through the shim to a session of its own, then relay."""
        session = upstream = None
        try:
            conn.settimeout(HANDSHAKE_TIMEOUT_S)
            head, rest = _read_head(conn)
            head, legacy = upgrade_request_for_sdk(head)
            session = self._open_session(legacy)
            upstream = socket.create_connection(('127.0.0.1', session.server.port),
                                                timeout=HANDSHAKE_TIMEOUT_S)
            with self._stream_lock:
                if self._stop.is_set():
                    return
                self._connections[conn] = upstream
            upstream.sendall(head + rest)
            answer, rest = _read_head(upstream)
            if legacy:
                answer = upgrade_answer_for_client(answer)
            if answer.startswith(b'HTTP/1.1 101'):
                with self._stream_lock:
                    self.clients_served += 1
                    self.legacy_clients += legacy
            conn.sendall(answer + rest)
            for s in (conn, upstream):
                s.settimeout(None)
                s.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            back = threading.Thread(target=_relay, args=(upstream, conn), daemon=True,
                                    kwargs={'end_both': True}, name='ridecomfort-view-relay')
            back.start()
            _relay(conn, upstream, end_both=False)
            back.join()
        except (OSError, ValueError) as e:
            log.debug('client connection ended: %s', e)
        except Exception:            # the SDK's server could not start: this client only
            log.exception('serving a client failed')
        finally:
            with self._stream_lock:
                self._connections.pop(conn, None)
            for s in (conn, upstream):
                if s is not None:
                    s.close()
            if session is not None:
                self._close_session(session)

    def _open_session(self, legacy: bool = False) -> _Session:
        """A client's own SDK server; for a client of the older subprotocol name without the
        playback control (its protocol has no playback state message)."""
        options = {k: v for k, v in self._sdk_options.items()
                   if not (legacy and k == 'playback_time_range')}
        with self._stream_lock:
            if self._stop.is_set():
                raise ConnectionError('the server is stopping')
            self._session_count += 1
            session = _Session(self._session_count)
            session.legacy = legacy
            for topic, schema in self._schemas.items():
                session.add_channel(topic, schema)
            self._sessions[session.number] = session
        try:
            server = foxglove.start_server(
                name=self.name, host='127.0.0.1', port=0, context=session.context,
                server_listener=_Listener(self, session), session_id=self._session_id,
                message_backlog_size=self._backlog, **options)
        except BaseException:
            self._close_session(session)
            raise
        with self._stream_lock:
            closed = session.closed          # stop() came meanwhile
            if not closed:
                session.server = server
        if closed:
            server.stop()
            raise ConnectionError('the server is stopping')
        return session

    def _close_session(self, session: _Session) -> None:
        with self._stream_lock:
            if session.closed:
                return
            session.closed = True
            self._sessions.pop(session.number, None)
            session.subscribed.clear()
        if session.server is not None:
            session.server.stop()
        for ch in session.channels.values():
            ch.close()
        self._session_closed()

    # -- delivery (the sources call these) -----------------------------------------------------
    def _deliver(self, topic: str, data: bytes, t_ns: int) -> None:
        """One message of the stream to every client subscribed to ``topic``."""
        with self._stream_lock:
            for session in self._sessions.values():
                if topic in session.subscribed:
                    session.send(topic, data, t_ns)
            self.sent[topic] += 1

    def _subscribe(self, session: _Session, topic: str) -> None:
        with self._stream_lock:
            if session.closed or topic not in session.channels or topic in session.subscribed:
                return
            session.subscribed.add(topic)
            self._joined(session, topic)
        self._after_subscribe(session)

    def _unsubscribe(self, session: _Session, topic: str) -> None:
        with self._stream_lock:
            session.subscribed.discard(topic)

    def _connected(self) -> list[_Session]:
        """The sessions now (their ``subscribed`` is only stable under the stream lock)."""
        with self._stream_lock:
            return list(self._sessions.values())

    def _servers(self, skip: _Session | None = None, legacy: bool = True):
        """The SDK servers of the sessions (call them under the stream lock: a session's
        server is stopped only once it is out of ``_sessions``, and pyo3 refuses a call on
        it while its stop() runs)."""
        return [s.server for s in self._sessions.values()
                if s.server is not None and s is not skip and (legacy or not s.legacy)]

    def _broadcast_state(self, state: PlaybackState, skip: _Session | None = None) -> None:
        """A playback state to every client but ``skip`` (and those of the older name)."""
        if self._stopped:
            return
        with self._stream_lock:
            for server in self._servers(skip, legacy=False):
                server.broadcast_playback_state(state)

    def _broadcast_time(self, t_ns: int, force: bool = False) -> None:
        """Broadcast the server time: monotonic between seeks, at most every TIME_PERIOD_S."""
        now = time.monotonic()
        if force or (t_ns > self._last_time_ns and now - self._last_time_wall >= TIME_PERIOD_S):
            with self._stream_lock:
                for server in self._servers():
                    server.broadcast_time(max(int(t_ns), 0))
            self._last_time_ns = t_ns
            self._last_time_wall = now

    # -- public ------------------------------------------------------------------------------
    @property
    def port(self) -> int:
        """The TCP port served (the one chosen when ``port`` was 0), also after stop()."""
        return self._port

    @property
    def url(self) -> str:
        host = f'[{self.host}]' if ':' in self.host else self.host
        return f'ws://{host}:{self.port}'

    def app_url(self) -> str | None:
        """The Foxglove web app's address with this server as data source."""
        return f'{_FOXGLOVE_APP}?ds=foxglove-websocket&ds.url={quote(self.url, safe="")}' \
            if self._listen is not None else None

    @property
    def topics(self) -> list[str]:
        """Topics with a channel (advertised to clients)."""
        with self._stream_lock:
            return list(self._schemas)

    @property
    def clients(self) -> int:
        """Clients connected now."""
        with self._stream_lock:
            return len(self._sessions)

    def subscriber_count(self, topic: str) -> int:
        """Clients subscribed to ``topic`` now."""
        with self._stream_lock:
            return sum(topic in s.subscribed for s in self._sessions.values())

    @property
    def done(self) -> bool:
        return self._thread is not None and not self._thread.is_alive()

    def wait(self, timeout: float | None = None) -> bool:
        """Wait for the worker thread to end (it only ends on stop() or an error)."""
        if self._thread is not None:
            self._thread.join(timeout)
        return self.done

    def stop(self, timeout: float = 10.0) -> None:
        """Stop serving: end the worker, the connections and their SDK servers. Idempotent."""
        with self._stop_lock:
            if self._stopped:
                return
            self._stopped = True
        self._stop.set()
        self._wake()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(timeout)
            if self._thread.is_alive():
                log.warning('%s: worker did not end within %.0f s', self.name, timeout)
        try:
            self._teardown()
        finally:
            self._close_listener(timeout)
            with self._stream_lock:
                connections = [s for pair in self._connections.items() for s in pair if s]
                sessions = list(self._sessions.values())
            for s in connections:
                try:
                    s.shutdown(socket.SHUT_RDWR)
                except OSError:
                    pass
            for session in sessions:
                self._close_session(session)

    def _close_listener(self, timeout: float = 10.0) -> None:
        self._stop.set()
        if self._listen is not None:
            self._listen.close()
        if self._front is not None and self._front is not threading.current_thread():
            self._front.join(timeout)

    def info(self) -> dict:
        """A JSON-friendly summary (the CLI prints it at the end)."""
        return {'mode': self.mode, 'url': self.url if self._listen else None,
                'subprotocols': [SUBPROTOCOL, LEGACY_SUBPROTOCOL],
                'clients_served': self.clients_served, 'legacy_clients': self.legacy_clients,
                'topics': list(self._schemas), 'sent': dict(self.sent),
                'messages_sent': sum(self.sent.values()),
                'error': None if self.error is None else str(self.error)}

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.stop()

    # -- hooks -------------------------------------------------------------------------------
    def _wake(self) -> None:
        pass

    def _teardown(self) -> None:
        pass

    def _joined(self, session: _Session, topic: str) -> None:
        """``session`` subscribed to ``topic`` (called under the stream lock): send it what a
        late joiner is owed (the latched messages)."""

    def _after_subscribe(self, session: _Session) -> None:
        pass

    def _session_closed(self) -> None:
        pass

    def _on_playback_control(self, request, session: _Session):
        return None


# ---------------------------------------------------------------------------------------------
# bag playback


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
        from ride_bag import BagReader
        from ride_bag.errors import TopicNotFoundError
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
        """Log times and bytes of the latched topics' messages, to re-send after a seek and
        to late subscribers (a bag holds /tf_static once, at its start)."""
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
        """Send the last LATCHED_DEPTH played messages of latched ``topics`` again to
        ``sessions`` (under the stream lock). All of them, not only the last: /tf_static has
        one message per static broadcaster."""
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
        """The playback position, bag log time in ns."""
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
        self._broadcast_state(self._control(self._play))

    def pause(self) -> None:
        self._broadcast_state(self._control(self._pause))

    def seek(self, t_ns: int) -> None:
        """Jump to bag time ``t_ns`` (clamped to the bag); the latched topics' messages before
        it are sent again."""
        self._broadcast_state(self._control(lambda: self._seek(t_ns) or True))

    def set_rate(self, rate: float) -> None:
        self._broadcast_state(self._control(self._set_rate, rate))

    def _on_playback_control(self, request, session: _Session):
        """Foxglove's play/pause/seek/speed request; the state returned goes to the client
        that asked (the SDK sends it), the same state to the others."""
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
        """Seconds until playback starts by itself (0: now), None if it is not waiting for
        the subscriptions to settle or no client is subscribed."""
        with self._lock:
            if not self._autoplay or self._last_subscribe is None or self._seek_to is not None:
                return None
            left = self._last_subscribe + self.settle - time.monotonic()
        if not any(self.subscriber_count(t) for t in self.topics):
            return None
        return max(left, 0.0)

    def _session_closed(self) -> None:
        """The last client left a bag that has ended: rewind for the next one."""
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


# ---------------------------------------------------------------------------------------------
# live graph


class GraphViewServer(ViewServer):
    """Forwards a running ROS 2 graph to Foxglove clients; see :func:`serve_graph`.

    ``received`` counts the messages taken per topic (all of them go to the subscribed
    clients; the SDK drops a client's oldest ones only if that client falls ``backlog``
    behind). A client subscribing to a topic gets every message taken after its subscription
    is registered, and before them the latched topic's last ``LATCHED_DEPTH``.
    """

    mode = 'graph'

    def __init__(self, *, host: str = DEFAULT_HOST, port: int = DEFAULT_PORT,
                 topics: Sequence[str] | None = None, prefixes: Sequence[str] | None = None,
                 discovery_period: float = 0.5, queue_depth: int = 1000,
                 backlog: int = DEFAULT_BACKLOG, name: str | None = None, context=None,
                 node_name: str = 'ridecomfort_view'):
        from ridecomfort_ros.transport import configure_transport
        configure_transport()
        import rclpy
        from rclpy.context import Context as RosContext
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.node import Node
        from rclpy.signals import SignalHandlerOptions
        if not discovery_period > 0:
            raise ValueError('discovery_period must be > 0')
        if queue_depth < 1:
            raise ValueError('queue_depth must be >= 1')
        super().__init__(name=name or 'ridecomfort view: live graph', host=host, port=port,
                         backlog=backlog)
        self._topics_wanted = list(topics) if topics else []
        self._prefixes = list(prefixes) if prefixes else default_prefixes()
        self._depth = int(queue_depth)
        self.received: dict[str, int] = collections.Counter()
        self._subscriptions: dict[str, object] = {}
        self._latched: dict[str, collections.deque] = {}     # under the stream lock
        self._warned: set[str] = set()
        self._start_server(capabilities=[Capability.Time])
        self._own_context = context is None
        self._ros_context = RosContext() if context is None else context
        try:
            if self._own_context:
                # a private context: no rclpy signal handlers, the caller owns SIGINT/SIGTERM
                rclpy.init(context=self._ros_context,
                           signal_handler_options=SignalHandlerOptions.NO)
            self.node = Node(node_name, context=self._ros_context)
            self._executor = SingleThreadedExecutor(context=self._ros_context)
            self._executor.add_node(self.node)
            self.node.create_timer(discovery_period, self._discover)
            self.node.create_timer(TIME_PERIOD_S, self._tick)
        except BaseException:
            self._close_listener()
            if self._own_context:
                self._ros_context.try_shutdown()
            raise
        self._start_thread(self._spin, 'ridecomfort-view-graph')

    def _spin(self) -> None:
        self._discover()
        while not self._stop.is_set() and self._ros_context.ok():
            self._executor.spin_once(timeout_sec=0.1)

    def _tick(self) -> None:
        self._broadcast_time(time.time_ns())

    def _wanted(self, topic: str) -> bool:
        from ride_common.names import matches
        return topic in self._topics_wanted if self._topics_wanted else \
            matches(topic, self._prefixes)

    def _warn_once(self, key: str, text: str) -> None:
        if key not in self._warned:
            self._warned.add(key)
            log.warning('%s', text)

    def _discover(self) -> None:
        from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
        try:
            self._discover_topics()
        except _rclpy.RCLError:
            if self._ros_context.ok() and not self._stop.is_set():
                raise

    def _discover_topics(self) -> None:
        from ride_bag import qos as qos_mod
        from ridecomfort_ros import profiles
        from ridecomfort_ros.messages import message_class
        for topic, types in self.node.get_topic_names_and_types():
            if topic in self._subscriptions or not self._wanted(topic):
                continue
            publishers = self.node.get_publishers_info_by_topic(topic)
            if not publishers:
                continue   # only subscribers so far: wait for a publisher and its QoS
            type_name = types[0]
            if len(types) > 1:
                self._warn_once(topic, f'{topic} has several types {types}; serving {type_name}')
            cls = message_class(type_name)
            schema = ros2_schema(type_name) if cls is not None else None
            if schema is None:
                self._warn_once(topic, f'cannot serve {topic}: type {type_name} is not '
                                       f'installed')
                continue
            offers = [profiles.offer_from_profile(p.qos_profile) for p in publishers
                      if p.topic_type == type_name]
            qos = profiles.profile_from_offer(qos_mod.adapted_request(offers, self._depth))
            latched = topic in LATCHED_TOPICS or qos.durability.short_key == 'transient_local'
            with self._stream_lock:
                if latched:
                    self._latched[topic] = collections.deque(maxlen=LATCHED_DEPTH)
                self.received[topic] += 0
                self._add_channel(topic, schema)
            self._subscriptions[topic] = self.node.create_subscription(
                cls, topic, self._callback_for(topic, latched), qos, raw=True)
            log.info('serving %s (%s, %s, %s)', topic, type_name, qos.reliability.short_key,
                     qos.durability.short_key)

    def _callback_for(self, topic: str, latched: bool):
        from ridecomfort_ros.queued import take_queued

        def forward(data: bytes, info: dict) -> None:
            t = info.get('received_timestamp') or time.time_ns()
            with self._stream_lock:
                if latched:
                    self._latched[topic].append((t, data))
                self._deliver(topic, data, t)
                self.received[topic] += 1

        def callback(data: bytes, info: dict) -> None:
            forward(data, info)
            for d, i in take_queued(self._subscriptions[topic]):
                forward(d, i)
        return callback

    def _joined(self, session: _Session, topic: str) -> None:
        for t, data in self._latched.get(topic, ()):
            session.send(topic, data, t)

    def _teardown(self) -> None:
        self._executor.remove_node(self.node)
        self.node.destroy_node()
        self._executor.shutdown(timeout_sec=1.0)
        if self._own_context:
            self._ros_context.try_shutdown()

    def info(self) -> dict:
        return super().info() | {'received': dict(self.received)}


def serve_graph(host: str = DEFAULT_HOST, port: int = DEFAULT_PORT,
                topics: Sequence[str] | None = None, prefixes: Sequence[str] | None = None, *,
                discovery_period: float = 0.5, queue_depth: int = 1000,
                backlog: int = DEFAULT_BACKLOG, name: str | None = None,
                context=None) -> GraphViewServer:
    """Serve the topics of a running ROS 2 graph to Foxglove over WebSocket; returns the
    running server (its rclpy node spins in a thread of its own).

    :param topics: exact topic names to serve; empty/None = every topic discovered under
        ``prefixes`` (default :func:`default_prefixes`: /road, /vehicle, /comfort,
        /suspension_optimizer, /clock, /tf, /tf_static, /diagnostics).
    :param discovery_period: how often new topics are looked for, s.
    :param queue_depth: history depth of the subscriptions.
    :param context: an initialised rclpy Context to use (default: a private one, created and
        shut down by the server, with no signal handlers).
    """
    return GraphViewServer(host=host, port=port, topics=topics, prefixes=prefixes,
                           discovery_period=discovery_period, queue_depth=queue_depth,
                           backlog=backlog, name=name, context=context)


# ---------------------------------------------------------------------------------------------
# running until a signal; the CLI verb


def run_until_signal(server: ViewServer, *, teardown_timeout_s: float | None = 10.0,
                     announce=None) -> dict:
    """Block until SIGINT or SIGTERM (or the server's worker fails), then stop the server.

    Signal handlers are installed only in the main thread and restored afterwards; further
    signals are ignored while stopping. A middleware teardown that never returns ends the
    process after ``teardown_timeout_s`` with the Python stacks on stderr (as
    ``ride_bag.node_main`` does for the nodes). Returns :meth:`ViewServer.info`; re-raises
    what stopped the worker.
    """
    stop = threading.Event()
    sigs = (signal.SIGINT, signal.SIGTERM)
    previous = {}
    main = threading.current_thread() is threading.main_thread()
    if main:
        for s in sigs:
            previous[s] = signal.signal(s, lambda signum, frame: stop.set())
    try:
        if announce is not None:
            announce(server)
        while not stop.is_set() and not server.done:
            stop.wait(0.2)
    finally:
        if main:
            for s in sigs:
                signal.signal(s, signal.SIG_IGN)
        if teardown_timeout_s:
            faulthandler.dump_traceback_later(teardown_timeout_s, exit=True)
        try:
            server.stop()
        finally:
            if teardown_timeout_s:
                faulthandler.cancel_dump_traceback_later()
            for s, h in previous.items():
                signal.signal(s, h)
    if server.error is not None:
        raise server.error
    return server.info()
