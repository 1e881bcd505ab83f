"""The suite's QoS profiles, built on first use.

The simulated streams are reliable with deep KEEP_LAST queues (a consumer seconds behind
loses nothing); latched values (static tyre loads, the optimiser's result) are reliable and
transient local on both sides; inputs from real sensors are subscribed best-effort-compatible.
The profiles (``STREAM_QOS`` ...) are built on first use, so that importing this module does not
load rclpy. The topic names are in ``ride_common.names``. Also the conversions between
``rclpy.qos.QoSProfile`` and the offers of ``ride_bag.qos`` (rosbag2's dicts).
"""

from __future__ import annotations

import functools

from ride_common.timestamps import join_nanoseconds, split_nanoseconds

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


# -- rclpy <-> rosbag2 offers ------------------------------------------------------------------
def offer_from_profile(profile) -> dict:
    """Return the offer of an ``rclpy.qos.QoSProfile`` (e.g. ``TopicEndpointInfo.qos_profile``)."""
    def dur(d):           # an rclpy Duration (int64 ns, at most rmw's infinite) as rosbag2 writes it
        sec, nsec = split_nanoseconds(max(int(d.nanoseconds), 0))
        return {'sec': sec, 'nsec': nsec}

    return {
        'history': profile.history.short_key,
        'depth': int(profile.depth),
        'reliability': profile.reliability.short_key,
        'durability': profile.durability.short_key,
        'deadline': dur(profile.deadline),
        'lifespan': dur(profile.lifespan),
        'liveliness': profile.liveliness.short_key,
        'liveliness_lease_duration': dur(profile.liveliness_lease_duration),
        'avoid_ros_namespace_conventions': bool(profile.avoid_ros_namespace_conventions),
    }


def profile_from_offer(offer: dict):
    """Return the ``rclpy.qos.QoSProfile`` of a (partial) offer.

    E.g. ``ride_bag.qos.adapted_request``'s: the policies it names set, the others left at the rmw default.
    """
    from rclpy.duration import Duration
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile, ReliabilityPolicy
    profile = QoSProfile(history=HistoryPolicy[offer['history'].upper()], depth=int(offer['depth']))
    for key, policy in (('reliability', ReliabilityPolicy), ('durability', DurabilityPolicy),
                        ('liveliness', LivelinessPolicy)):
        if key in offer:
            setattr(profile, key, policy[offer[key].upper()])
    for key in ('deadline', 'lifespan', 'liveliness_lease_duration'):
        if key in offer:
            ns = join_nanoseconds(int(offer[key]['sec']), int(offer[key]['nsec']))
            setattr(profile, key, Duration(nanoseconds=ns))
    return profile
