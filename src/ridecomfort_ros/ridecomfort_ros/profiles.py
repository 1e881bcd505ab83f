"""The suite's QoS profiles, built on first use.

The simulated streams are reliable with deep KEEP_LAST queues (a consumer seconds behind
loses nothing); latched values (static tyre loads, the optimiser's result) are reliable and
transient local on both sides; inputs from real sensors are subscribed best-effort-compatible.
The profiles (``STREAM_QOS`` ...) are built on first use, so that importing this module does not
load rclpy. The topic names are in ``ride_common.names``.
"""

from __future__ import annotations

import functools

# -- QoS ------------------------------------------------------------------------------------
#: name -> (depth, reliability, durability) of the suite's profiles:
#:   STREAM_QOS  the vehicle's output streams (one message per sample): reliable, deep enough
#:               that a recorder or evaluator seconds behind loses nothing;
#:   ROAD_QOS    the road blocks (50 samples each by default);
#:   LATCHED_QOS latched values: a late subscriber gets the last one (both sides must use it);
#:   STATUS_QOS  metrics and status, one message per data-second;
#:   SENSOR_QOS  a subscription that a best-effort sensor driver (SensorDataQoS) can feed;
#:   PROGRESS_QOS a consumer's ~/progress: the latest value is what counts (latched);
#:   PROGRESS_WATCH_QOS the road's subscriptions to them: deep enough that the interleaved
#:               reports of several reporters on one topic (two recorders) are all taken.
_PROFILES = {
    'STREAM_QOS': (2000, 'reliable', 'volatile'),
    'ROAD_QOS': (200, 'reliable', 'volatile'),
    'LATCHED_QOS': (1, 'reliable', 'transient_local'),
    'STATUS_QOS': (100, 'reliable', 'volatile'),
    'SENSOR_QOS': (5000, 'best_effort', 'volatile'),
    'PROGRESS_QOS': (1, 'reliable', 'transient_local'),
    'PROGRESS_WATCH_QOS': (100, 'reliable', 'transient_local'),
}


@functools.cache
def _profile(name: str):
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    depth, reliability, durability = _PROFILES[name]
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability={'reliable': ReliabilityPolicy.RELIABLE,
                                   'best_effort': ReliabilityPolicy.BEST_EFFORT}[reliability],
                      durability={'volatile': DurabilityPolicy.VOLATILE,
                                  'transient_local': DurabilityPolicy.TRANSIENT_LOCAL}[durability])


def __getattr__(name: str):
    if name in _PROFILES:
        return _profile(name)
    raise AttributeError(f'module {__name__!r} has no attribute {name!r}')
