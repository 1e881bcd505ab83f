"""The handshake shim: both WebSocket subprotocol names in front of the Foxglove SDK.

``foxglove.sdk.v1`` is what the Foxglove app and foxglove-sdk clients offer;
``foxglove.websocket.v1`` is the same protocol under its older name (the default of
``@foxglove/ws-protocol`` and of older clients). foxglove-sdk refuses the older name with
HTTP 400 and has no option for it, so :class:`ridecomfort.view.server.ViewServer` listens itself
and rewrites the offered subprotocol in the upgrade request and the chosen one in the answer,
then relays the bytes unchanged (:func:`relay`). A client offering neither name (or none) gets
the SDK's HTTP 400.
"""

from __future__ import annotations

import socket

#: The WebSocket subprotocol of foxglove-sdk's server.
SUBPROTOCOL = 'foxglove.sdk.v1'
#: The same protocol's older name, accepted through the handshake shim.
LEGACY_SUBPROTOCOL = 'foxglove.websocket.v1'
#: Largest HTTP upgrade request or answer head, bytes.
MAX_HANDSHAKE_BYTES = 65536


def read_head(sock: socket.socket) -> tuple[bytes, bytes]:
    """Read an HTTP head (through its blank line) from ``sock``; return it and the bytes after it."""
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
    """Return the head's lines and the subprotocols offered in its Sec-WebSocket-Protocol headers."""
    lines = head[:-4].split(b'\r\n')
    offered = []
    for line in lines[1:]:
        name, _, value = line.partition(b':')
        if name.strip().lower() == b'sec-websocket-protocol':
            offered += [v.strip() for v in value.decode('latin-1').split(',') if v.strip()]
    return lines, offered


def _with_protocol(lines: list[bytes], protocol: str) -> bytes:
    """Return the head with its Sec-WebSocket-Protocol headers replaced by one naming ``protocol``."""
    kept = [line for line in lines[1:]
            if line.partition(b':')[0].strip().lower() != b'sec-websocket-protocol']
    return b'\r\n'.join([lines[0], *kept, b'Sec-WebSocket-Protocol: ' + protocol.encode()]) + \
        b'\r\n\r\n'


def upgrade_request_for_sdk(head: bytes) -> tuple[bytes, bool]:
    """Return the upgrade request as the SDK accepts it, and whether it offered only the older name.

    Then the answer must name that one again: :func:`upgrade_answer_for_client`.
    """
    lines, offered = _protocol_lines(head)
    if SUBPROTOCOL in offered or LEGACY_SUBPROTOCOL not in offered:
        return head, False          # unchanged: accepted, or refused by the SDK itself
    return _with_protocol(lines, SUBPROTOCOL), True


def upgrade_answer_for_client(head: bytes) -> bytes:
    """Return the SDK's answer with the subprotocol it chose renamed to the older name."""
    lines, offered = _protocol_lines(head)
    return _with_protocol(lines, LEGACY_SUBPROTOCOL) if offered == [SUBPROTOCOL] else head


def relay(src: socket.socket, dst: socket.socket, *, end_both: bool) -> None:
    """Copy bytes from ``src`` to ``dst`` until ``src`` ends, then end ``dst``.

    ``dst`` is half-closed (the client's side: the SDK answers the close), or shut down with
    ``end_both`` (the SDK's side has ended the session).
    """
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
