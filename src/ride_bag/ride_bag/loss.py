"""What a recording lost, per topic: the counters, and how they are stored in a bag.

The recorder counts, per recorded topic (see ``docs/bag_format.md``, "Loss you can see"):

* ``received`` - messages it took from DDS;
* ``written`` - messages it wrote to the bag (received minus dropped, once closed);
* ``lost`` - messages DDS reported lost to its subscription (the rmw message-lost event,
  ``QoSMessageLostInfo.total_count``): with rmw_fastrtps_cpp (Jazzy) these are the samples a
  best-effort subscription never got or had to refuse because its history was full;
* ``gaps`` - messages missing from the publishers' sequence numbers (each publisher's messages
  are numbered 1, 2, ...; from the first one received, a number skipped is a message this
  subscription never took, lost or overwritten in a full KEEP_LAST queue, which DDS does not
  report): counted by the compiled take loop only, which sees each message's publisher; absent
  (None) where not counted;
* ``dropped`` - messages it received but did not write: before the first /clock (sim time,
  ``log_time: clock``; rosbag2 drops these too), beyond the untimed-message limit (``log_time:
  header``), or refused by the file system (a write error).

They go into ``metadata.yaml`` ``custom_data`` (and the final ``rosbag2`` record) as one key per
counter and topic, ``ride_bag.<counter>:<topic>``, plus the totals ``ride_bag.<counter>``; values
are decimal strings (custom_data maps strings to strings). While recording they are also written
as an MCAP Metadata record named ``ride_bag.statistics`` (same keys) each time a loss counter
changes, so that a killed recording keeps them up to its last flush. Pure Python (no rclpy).
"""

from __future__ import annotations

import dataclasses

PREFIX = 'ride_bag.'
#: the counters, in the order they are shown
COUNTERS = ('received', 'written', 'lost', 'gaps', 'dropped')
#: the counters that are a loss
LOSSES = ('lost', 'gaps', 'dropped')
#: name of the MCAP Metadata record holding the counters while recording
RECORD_NAME = 'ride_bag.statistics'
#: custom_data key saying where the counters come from: ``final`` (the recorder closed the
#: bag), ``recording`` (in the initial rosbag2 record: a recording by ride_bag, not closed yet),
#: ``record`` (a ride_bag.statistics record), or what ``bag repair`` recovered them from
SOURCE_KEY = PREFIX + 'statistics'
FINAL = 'final'
RECORDING = 'recording'
LAST_RECORD = 'the last ride_bag.statistics record before the end of the file'
NO_RECORD = ('the recording did not close and recorded no loss before the end of the file; '
             'losses of its last flush period are not known')


@dataclasses.dataclass
class TopicLoss:
    """The counters of one topic (``gaps`` None: not counted)."""

    received: int = 0
    written: int = 0
    lost: int = 0
    gaps: int | None = None
    dropped: int = 0

    @property
    def total_loss(self) -> int:
        """Messages lost, missed in sequence gaps (unknown counts 0) and dropped, together."""
        return self.lost + (self.gaps or 0) + self.dropped


def to_custom_data(topics: dict[str, TopicLoss], source: str = FINAL) -> dict[str, str]:
    """Return the custom_data keys of the counters (see the module docstring)."""
    out = {SOURCE_KEY: source}
    for counter in COUNTERS:
        values = [getattr(t, counter) for t in topics.values()]
        if counter == 'gaps' and all(v is None for v in values):
            continue
        out[PREFIX + counter] = str(sum(v or 0 for v in values))
        for name, t in topics.items():
            value = getattr(t, counter)
            if value is not None:
                out[f'{PREFIX}{counter}:{name}'] = str(value)
    return out


def from_custom_data(data: dict | None) -> dict | None:
    """Return the counters found in a bag's custom_data; None if the bag has none.

    The counters come as ``{'source', 'total': {counter: n}, 'topics': {topic: {counter: n}}}``; a
    bag has none when it was not recorded by ride_bag.
    """
    if not data or SOURCE_KEY not in data:
        return None
    total: dict[str, int] = {}
    topics: dict[str, dict[str, int]] = {}
    for key, value in data.items():
        if not key.startswith(PREFIX):
            continue
        name, _, topic = key[len(PREFIX):].partition(':')
        if name not in COUNTERS:
            continue
        try:
            n = int(value)
        except (TypeError, ValueError):
            continue
        if topic:
            topics.setdefault(topic, {})[name] = n
        else:
            total[name] = n
    return {'source': str(data[SOURCE_KEY]), 'total': total, 'topics': topics}


def strip(data: dict | None) -> dict:
    """custom_data without the counters' keys (what a user or another tool put there)."""
    return {k: v for k, v in (data or {}).items()
            if not (k == SOURCE_KEY or (k.startswith(PREFIX) and
                                        k[len(PREFIX):].partition(':')[0] in COUNTERS))}
