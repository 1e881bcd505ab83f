"""The Foxglove WebSocket server of ``ridecomfort view``: one SDK server per client.

The SDK servers sit behind a listener of its own; the sources (:mod:`.bag_source`,
:mod:`.ros_source`) feed it.

Joining: a client gets, from the moment its subscription to a channel is registered, every
message of that channel from the stream's position on, none twice, plus what the source owes a
late joiner (the latched topics' last ``LATCHED_DEPTH`` messages); the other clients' streams
are not touched by a join.

Bounded everywhere: the SDK keeps at most ``backlog`` outgoing messages per client (the
oldest data message is dropped past that, a slow client is never waited for), at most
``MAX_CLIENTS`` clients are served at once, a handshake must arrive within
``HANDSHAKE_TIMEOUT_S``. The server binds to 127.0.0.1 unless ``host`` says otherwise.

Each connection's upgrade request goes through the handshake shim (:mod:`.handshake`, both
subprotocol names). A client of the older name is served without the playback control (not
offered, no playback state sent: that message is not in its protocol).

Foxglove SDK notes: each client is served by an SDK server of its own (loopback, a free
port) over a :class:`foxglove.Context` of its own, the one way with the SDK's Python API to
send a message to one client only (``Client.id`` is not the sink id that ``Channel.log``
takes); a bag's time range given to ``start_server`` turns on the ``playbackControl``
capability, whose requests arrive in ``ServerListener.on_playback_control_request``.
"""

from __future__ import annotations

import collections
import faulthandler
import logging
from pathlib import Path
import signal
import socket
import threading
import time
from urllib.parse import quote

import foxglove
from foxglove import Channel, Context, Schema
from foxglove.websocket import PlaybackState, ServerListener, WebSocketServer

from ride_bag.definitions import message_definition, normalize_type_name

from .handshake import (
    LEGACY_SUBPROTOCOL,
    SUBPROTOCOL,
    read_head,
    relay,
    upgrade_answer_for_client,
    upgrade_request_for_sdk,
)

log = logging.getLogger('ridecomfort.view')

DEFAULT_HOST = '127.0.0.1'
DEFAULT_PORT = 8765
#: Outgoing messages the SDK buffers per client (the oldest data message is dropped past it).
DEFAULT_BACKLOG = 1024
#: Clients served at once (more get HTTP 503).
MAX_CLIENTS = 64
#: The HTTP upgrade request (and the SDK's answer) must arrive within this, s.
HANDSHAKE_TIMEOUT_S = 10.0
#: Topics treated as latched whatever their QoS says.
LATCHED_TOPICS = ('/tf_static',)
#: Messages kept per latched topic for clients that subscribe later.
LATCHED_DEPTH = 64
#: Server time broadcasts at most this often, s.
TIME_PERIOD_S = 1.0 / 30.0
_SCHEMA_ENCODINGS = ('ros2msg', 'ros2idl')
_FOXGLOVE_APP = 'https://app.foxglove.dev'

_REPO = Path(__file__).resolve().parents[4]


def layout_path() -> Path:
    """Return the path of the suite's Foxglove layout (import it with Foxglove's "Import from file...").

    It is ``config/foxglove/ride_comfort_layout.json`` of the source tree, else of the installed
    ``ridecomfort`` package's share directory.
    """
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


def ros2_schema(type_name: str, encoding: str = '', text: str = '') -> Schema | None:
    """Return the Foxglove schema of a ROS 2 type, None if it has no definition.

    The definition is ``(encoding, text)`` when given (a bag's stored one), else the installed
    one; without one Foxglove cannot decode CDR.
    """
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


class _Session:
    """One client connection: an SDK server of its own over a Context of its own.

    So what is logged to a session's channels reaches that client only.
    """

    def __init__(self, number: int):
        self.number = number
        self.context = Context()
        self.channels: dict[str, Channel] = {}
        self.subscribed: set[str] = set()
        self.server: WebSocketServer | None = None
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
        """Serve a topic: advertise it to the connected clients and to every later one."""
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
        listen = self._listen
        if listen is None:               # started by _start_server, after it is bound
            return
        while not self._stop.is_set():
            try:
                conn, _ = listen.accept()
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
        session: _Session | None = None
        upstream: socket.socket | None = None
        try:
            conn.settimeout(HANDSHAKE_TIMEOUT_S)
            head, rest = read_head(conn)
            head, legacy = upgrade_request_for_sdk(head)
            session, server = self._open_session(legacy)
            upstream = socket.create_connection(('127.0.0.1', server.port),
                                                timeout=HANDSHAKE_TIMEOUT_S)
            with self._stream_lock:
                if self._stop.is_set():
                    return
                self._connections[conn] = upstream
            upstream.sendall(head + rest)
            answer, rest = read_head(upstream)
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
            back = threading.Thread(target=relay, args=(upstream, conn), daemon=True,
                                    kwargs={'end_both': True}, name='ridecomfort-view-relay')
            back.start()
            relay(conn, upstream, end_both=False)
            back.join()
        except (OSError, ValueError) as e:
            log.debug('client connection ended: %s', e)
        except Exception:            # the SDK's server could not start: this client only
            log.exception('serving a client failed')
        finally:
            with self._stream_lock:
                self._connections.pop(conn, None)
            for end in (conn, upstream):
                if end is not None:
                    end.close()
            if session is not None:
                self._close_session(session)

    def _open_session(self, legacy: bool = False) -> tuple[_Session, WebSocketServer]:
        """Open a client's session and start its own SDK server; return both.

        For a client of the older subprotocol name the server has no playback control (its
        protocol has no playback state message).
        """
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
        return session, server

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
        """Send one message of the stream to every client subscribed to ``topic``."""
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
        """Return the sessions now (their ``subscribed`` is only stable under the stream lock)."""
        with self._stream_lock:
            return list(self._sessions.values())

    def _servers(self, skip: _Session | None = None, legacy: bool = True):
        """Return the SDK servers of the sessions, but ``skip``'s (and the older name's unless ``legacy``).

        Call them under the stream lock: a session's server is stopped only once it is out of
        ``_sessions``, and pyo3 refuses a call on it while its stop() runs.
        """
        return [s.server for s in self._sessions.values()
                if s.server is not None and s is not skip and (legacy or not s.legacy)]

    def _broadcast_state(self, state: PlaybackState, skip: _Session | None = None) -> None:
        """Send a playback state to every client but ``skip`` (and those of the older name)."""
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
        """The ``ws://host:port`` address clients connect to."""
        host = f'[{self.host}]' if ':' in self.host else self.host
        return f'ws://{host}:{self.port}'

    def app_url(self) -> str | None:
        """Return the Foxglove web app's address with this server as data source (None: not listening)."""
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
        """Whether the worker thread has ended (on stop() or an error)."""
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
        """Return a JSON-friendly summary of what was served (the CLI prints it at the end)."""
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
        """Send ``session``, just subscribed to ``topic``, what a late joiner is owed (the latched messages).

        Called under the stream lock.
        """

    def _after_subscribe(self, session: _Session) -> None:
        pass

    def _session_closed(self) -> None:
        pass

    def _on_playback_control(self, request, session: _Session):
        return None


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
