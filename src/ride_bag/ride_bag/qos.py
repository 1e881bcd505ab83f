"""Offered QoS profiles as rosbag2 stores them, and rosbag2's QoS adaptation rules.

A bag keeps, per topic, the QoS profiles the publishers *offered* when recording started
(``offered_qos_profiles``): in the MCAP channel metadata as a YAML string, in
``metadata.yaml`` as a YAML list (bag format version 9) or as a YAML string with integer
policies (versions 4 to 8). Here an offer is a plain dict in the version 9 form::

    {'history': 'unknown', 'depth': 0, 'reliability': 'reliable', 'durability': 'volatile',
     'deadline': {'sec': 9223372036, 'nsec': 854775807}, 'lifespan': {...},
     'liveliness': 'automatic', 'liveliness_lease_duration': {...},
     'avoid_ros_namespace_conventions': False}

(the keys and policy strings of rosbag2's ``qos.cpp`` / rmw's ``qos_string_conversions.c``).
rosbag2's adaptation rules give offers too (partial: only the policies the rule fixes, the
rest left to the rmw default); ``ridecomfort_ros.profiles`` turns them into and out of
``rclpy.qos.QoSProfile``. No rclpy here.
"""

from __future__ import annotations

from typing import Iterable, Sequence

import yaml

from ride_common.timestamps import join_nanoseconds, split_nanoseconds

from .yaml_text import safe_load

#: rmw's RMW_DURATION_INFINITE (INT64_MAX ns) as rosbag2 writes it.
INFINITE_NS = 2**63 - 1


def _duration_of_ns(ns: int) -> dict:
    """``ns`` nanoseconds as rosbag2 writes a duration, ``{'sec': s, 'nsec': ns}``."""
    sec, nsec = split_nanoseconds(ns)
    return {'sec': sec, 'nsec': nsec}


INFINITE = _duration_of_ns(INFINITE_NS)

KEYS = ('history', 'depth', 'reliability', 'durability', 'deadline', 'lifespan', 'liveliness',
        'liveliness_lease_duration', 'avoid_ros_namespace_conventions')
DURATION_KEYS = ('deadline', 'lifespan', 'liveliness_lease_duration')

# Integer values of the rmw enums, as bag versions <= 8 store them.
_HISTORY = {0: 'system_default', 1: 'keep_last', 2: 'keep_all', 3: 'unknown'}
_RELIABILITY = {0: 'system_default', 1: 'reliable', 2: 'best_effort', 3: 'unknown',
                4: 'best_available'}
_DURABILITY = {0: 'system_default', 1: 'transient_local', 2: 'volatile', 3: 'unknown',
               4: 'best_available'}
_LIVELINESS = {0: 'system_default', 1: 'automatic', 2: 'manual_by_node', 3: 'manual_by_topic',
               4: 'unknown', 5: 'best_available'}
_ENUMS = {'history': _HISTORY, 'reliability': _RELIABILITY, 'durability': _DURABILITY,
          'liveliness': _LIVELINESS}

# Foxy-era rmw implementations wrote "infinite" as INT32_MAX s + UINT32_MAX ns; rosbag2
# normalises that to RMW_DURATION_INFINITE when reading, and so do we.
_FOXY_INFINITE = (2**31 - 1, 2**32 - 1)


def default_offer(reliability: str = 'reliable', durability: str = 'volatile') -> dict:
    """Return the offer Fast DDS reports for a default publisher (history unknown, infinite times)."""
    return {'history': 'unknown', 'depth': 0, 'reliability': reliability,
            'durability': durability, 'deadline': dict(INFINITE), 'lifespan': dict(INFINITE),
            'liveliness': 'automatic', 'liveliness_lease_duration': dict(INFINITE),
            'avoid_ros_namespace_conventions': False}


def _duration(value) -> dict:
    if isinstance(value, dict):
        sec, nsec = int(value.get('sec', 0)), int(value.get('nsec', 0))
    else:
        sec, nsec = 0, 0
    if (sec, nsec) == _FOXY_INFINITE:
        return dict(INFINITE)
    return {'sec': sec, 'nsec': nsec}


def _policy(key: str, value) -> str:
    table = _ENUMS[key]
    if isinstance(value, bool):
        raise ValueError(f'QoS {key}: unexpected value {value!r}')
    if isinstance(value, int):
        return table.get(value, 'unknown')
    text = str(value).strip().lower()
    if text.isdigit():
        return table.get(int(text), 'unknown')
    return text


def normalize_offer(entry: dict) -> dict:
    """One offer (v9 strings or v8 integers, possibly incomplete) in the v9 dict form."""
    if not isinstance(entry, dict):
        raise ValueError(f'a QoS profile must be a mapping, got {type(entry).__name__}')
    out = default_offer()
    for key in ('history', 'reliability', 'durability', 'liveliness'):
        if key in entry:
            out[key] = _policy(key, entry[key])
    out['depth'] = int(entry.get('depth', 0) or 0)
    for key in DURATION_KEYS:
        if key in entry:
            out[key] = _duration(entry[key])
    out['avoid_ros_namespace_conventions'] = bool(entry.get('avoid_ros_namespace_conventions',
                                                            False))
    return out


def parse_offers(value) -> list[dict]:
    """Offers from channel metadata or metadata.yaml: a YAML string (any version) or a list.

    Raises ValueError if the text is not a YAML list of QoS mappings. An empty string or
    None means no offers.
    """
    if value is None:
        return []
    if isinstance(value, str):
        if not value.strip():
            return []
        try:
            value = safe_load(value)
        except yaml.YAMLError as e:
            raise ValueError(f'offered_qos_profiles is not valid YAML: {e}'.splitlines()[0]) from None
        if value is None:
            return []
    if not isinstance(value, list):
        raise ValueError('offered_qos_profiles must be a list of QoS profiles')
    return [normalize_offer(e) for e in value]


def offers_to_yaml_list(offers: Iterable[dict]) -> list[dict]:
    """Offers as the YAML sequence written into a version 9 metadata.yaml."""
    return [{k: (dict(o[k]) if k in DURATION_KEYS else o[k]) for k in KEYS}
            for o in (normalize_offer(x) for x in offers)]


def dump_offers(offers: Iterable[dict]) -> str:
    """Return the channel-metadata string: a version 9 YAML block sequence without trailing newline."""
    items = offers_to_yaml_list(offers)
    if not items:
        return '[]'
    return yaml.safe_dump(items, sort_keys=False, default_flow_style=False).rstrip('\n')


# -- rosbag2's adaptation rules ---------------------------------------------------------------

def _duration_ns(d: dict) -> int:
    return join_nanoseconds(int(d['sec']), int(d['nsec']))


def adapted_request(offers: Sequence[dict], depth: int) -> dict:
    """rosbag2's subscription profile for a set of offers (``adapt_request_to_offers``).

    Reliable only if every publisher offers reliable, transient local only if every publisher
    offers it; otherwise best effort / volatile. History and depth do not affect matching:
    keep-last with ``depth``. Deadline, lifespan and liveliness are left unspecified (not in
    the partial offer returned).
    """
    offers = [normalize_offer(o) for o in offers]
    reliable = bool(offers) and all(o['reliability'] == 'reliable' for o in offers)
    latched = bool(offers) and all(o['durability'] == 'transient_local' for o in offers)
    if not offers:   # rosbag2's default request: reliable, volatile
        reliable = True
    return {'history': 'keep_last', 'depth': depth,
            'reliability': 'reliable' if reliable else 'best_effort',
            'durability': 'transient_local' if latched else 'volatile'}


def adapted_offer(offers: Sequence[dict], depth: int) -> dict:
    """Return the publisher profile for playing a topic back (rosbag2's ``adapt_offer_to_recorded_offers``).

    If all recorded offers agree on reliability and durability those are used, else rosbag2's
    default (reliable, volatile). Finite deadline/lifespan/liveliness lease are kept when all
    offers agree. History is keep-last with ``depth`` (offers seen through the graph report
    history "unknown", depth 0). A partial offer: what is not in it stays the rmw default.
    """
    offers = [normalize_offer(o) for o in offers]
    profile = {'history': 'keep_last', 'depth': depth, 'reliability': 'reliable', 'durability': 'volatile'}
    if not offers:
        return profile
    if len({o['reliability'] for o in offers}) == 1 and len({o['durability'] for o in offers}) == 1:
        rel, dur = offers[0]['reliability'], offers[0]['durability']
        if rel in ('reliable', 'best_effort'):
            profile['reliability'] = rel
        if dur in ('transient_local', 'volatile'):
            profile['durability'] = dur
    for key in DURATION_KEYS:
        values = {_duration_ns(o[key]) for o in offers}
        if len(values) == 1:
            ns = values.pop()
            if 0 < ns < INFINITE_NS:
                profile[key] = _duration_of_ns(ns)
    if len({o['liveliness'] for o in offers}) == 1 and offers[0]['liveliness'] == 'manual_by_topic':
        profile['liveliness'] = 'manual_by_topic'
    return profile
