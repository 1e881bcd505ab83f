"""``ridecomfort view``: a Foxglove WebSocket server for a ride, from a bag or from the live graph.

Open Foxglove, "Open connection", Foxglove WebSocket, ``ws://127.0.0.1:8765``, and import the
layout ``config/foxglove/ride_comfort_layout.json`` (:func:`layout_path`).

* :mod:`.server`: the server (:class:`ViewServer`, one SDK server per client) and
  :func:`run_until_signal`; :mod:`.handshake`: both subprotocol names in front of the SDK.
* :mod:`.bag_source`: :func:`serve_bag` plays a recording with Foxglove's playback controls.
* :mod:`.ros_source`: :func:`serve_graph` forwards a running ROS 2 graph; the one module that
  loads rclpy, imported only when a graph is served (``serve_graph`` and ``GraphViewServer``
  resolve lazily here).
"""

from __future__ import annotations

from .bag_source import DEFAULT_SETTLE_S, BagViewServer, serve_bag
from .handshake import LEGACY_SUBPROTOCOL, SUBPROTOCOL, upgrade_answer_for_client, upgrade_request_for_sdk
from .server import DEFAULT_BACKLOG, DEFAULT_HOST, DEFAULT_PORT, ViewServer, layout_path, ros2_schema, run_until_signal

__all__ = ['DEFAULT_BACKLOG', 'DEFAULT_HOST', 'DEFAULT_PORT', 'DEFAULT_SETTLE_S',
           'LEGACY_SUBPROTOCOL', 'SUBPROTOCOL', 'BagViewServer', 'GraphViewServer', 'ViewServer',
           'layout_path', 'ros2_schema', 'run_until_signal', 'serve_bag', 'serve_graph',
           'upgrade_answer_for_client', 'upgrade_request_for_sdk']

_ROS_SOURCE = ('GraphViewServer', 'serve_graph', 'default_prefixes')


def __getattr__(name: str):
    """``serve_graph``, ``GraphViewServer``, ``default_prefixes``: loaded (with rclpy) on use."""
    if name in _ROS_SOURCE:
        from . import ros_source
        return getattr(ros_source, name)
    raise AttributeError(f'module {__name__!r} has no attribute {name!r}')
