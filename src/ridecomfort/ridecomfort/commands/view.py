"""``ridecomfort view``: a bag, or the running ROS graph, served to Foxglove over WebSocket.

On this machine; the library is :mod:`ridecomfort.view`, its ROS source (which loads rclpy)
imported only when the graph is served.
"""

from __future__ import annotations

import sys

from ..arguments import add_json_option, number, positive
from ..view import (
    DEFAULT_BACKLOG,
    DEFAULT_HOST,
    DEFAULT_PORT,
    DEFAULT_SETTLE_S,
    LEGACY_SUBPROTOCOL,
    SUBPROTOCOL,
    ViewServer,
    layout_path,
    run_until_signal,
    serve_bag,
)
from . import VERBS


def _split_list(text: str) -> list[str]:
    return [t.strip() for t in text.split(',') if t.strip()]


def add_arguments(p) -> None:
    """Add the flags of ``ridecomfort view`` to the argparse parser ``p``."""
    p.add_argument('bag', nargs='?', metavar='BAG',
                   help='bag directory, metadata.yaml or .mcap to play; without it the live '
                        'ROS graph is served')
    p.add_argument('--host', default=DEFAULT_HOST,
                   help=f'address to bind (default {DEFAULT_HOST}: this machine only)')
    p.add_argument('--port', type=number('the port', minimum=0, maximum=65535, integer=True), default=DEFAULT_PORT,
                   help=f'TCP port (default {DEFAULT_PORT}; 0 = any free port)')
    p.add_argument('--topics', type=_split_list, metavar='T1,T2',
                   help='only these topics (default: all of the bag / those under --prefixes)')
    p.add_argument('--prefixes', type=_split_list, metavar='P1,P2',
                   help='live: namespaces served (default '
                        '/road,/vehicle,/comfort,/suspension_optimizer,/clock,/tf,/tf_static,'
                        '/diagnostics)')
    p.add_argument('--rate', type=positive('the rate', '', maximum=1000.0), default=1.0,
                   help='bag: playback speed (default 1)')
    p.add_argument('--loop', action='store_true', help='bag: play again at the end')
    p.add_argument('--start-paused', action='store_true',
                   help="bag: wait for Foxglove's play button")
    p.add_argument('--settle', type=number('the settle time', 's', minimum=0.0, maximum=60.0),
                   default=DEFAULT_SETTLE_S, metavar='S',
                   help='bag: playback starts S seconds after the last subscription '
                        f'(default {DEFAULT_SETTLE_S:g}), or at once when a client has '
                        "subscribed to every channel or presses Foxglove's play")
    p.add_argument('--backlog', type=number('the backlog', minimum=1, maximum=1_000_000, integer=True),
                   default=DEFAULT_BACKLOG,
                   help=f'messages buffered per client (default {DEFAULT_BACKLOG})')
    p.add_argument('--discovery-period', type=number('the discovery period', 's', minimum=0.05, maximum=60.0),
                   default=0.5,
                   help='live: how often new topics are looked for, s (default 0.5)')


def _announce(server: ViewServer) -> None:
    print(f'ridecomfort view: serving {server.url} ({server.mode}; {len(server.topics)} '
          f'topics); Ctrl-C stops', file=sys.stderr, flush=True)
    print(f'ridecomfort view: Foxglove layout: {layout_path()}', file=sys.stderr, flush=True)


def cmd_view(args) -> dict:
    """Serve the bag (or the live graph) until SIGINT/SIGTERM and return the server's summary."""
    server: ViewServer
    if args.bag:
        server = serve_bag(args.bag, host=args.host, port=args.port, rate=args.rate,
                           loop=args.loop, topics=args.topics, start_paused=args.start_paused,
                           settle=args.settle, backlog=args.backlog)
    else:
        from ..view.ros_source import serve_graph
        server = serve_graph(host=args.host, port=args.port, topics=args.topics,
                             prefixes=args.prefixes, discovery_period=args.discovery_period,
                             backlog=args.backlog)
    return run_until_signal(server, announce=_announce)


def register(sub) -> None:
    """Add ``view`` to the ``ridecomfort`` subcommands (the ``ridecomfort.commands`` hook)."""
    p = sub.add_parser(
        'view', help=VERBS['view'],
        description='Serves a bag (with its time range, play/pause/seek/speed from Foxglove) or '
                    'the running ROS graph to Foxglove over WebSocket on this machine. In '
                    'Foxglove: Open connection, Foxglove WebSocket, the printed ws:// address; '
                    'then Import from file config/foxglove/ride_comfort_layout.json. '
                    f'WebSocket subprotocols accepted: {SUBPROTOCOL} (the Foxglove app, '
                    f'foxglove-sdk) and {LEGACY_SUBPROTOCOL} (@foxglove/ws-protocol, older '
                    'clients); a client offering neither gets HTTP 400. A bag starts playing '
                    'when a client has subscribed to every channel, presses play, or --settle '
                    'seconds after its last subscription; a client joining later gets every '
                    'message from where playback is, and the latched topics\' last messages. '
                    'Ctrl-C stops.')
    add_arguments(p)
    add_json_option(p)
    p.set_defaults(func=cmd_view)
