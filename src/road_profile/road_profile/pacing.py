"""Whom the road paces on: the consumers of a ride, as they come and go.

Fast mode keeps the road at most a lead ahead of the slowest consumer (road_profile.road_node).
Which consumers count is decided here, from their progress reports (std_msgs/Header on their
``~/progress``: ``header.stamp`` = ride time processed, ``header.frame_id`` = the reporter's
identity, :func:`ridecomfort_ros.contract.parse_progress_frame`) and the publisher counts of
the progress topics:

* **at the start of a ride** (its first block), every consumer then known holds the road: the
  reporters heard so far, and one slot per progress publisher not heard from yet (a vehicle
  still loading its kernel, a recorder that has not written anything). Each holds the road at
  the lead from the ride's start until it reports progress in this ride, for at most
  ``report_timeout_s`` (wall time) after the first block;
* **a consumer that appears later** (a recorder started by hand, a second comfort monitor) does
  not hold the road until it declares itself by reporting a progress inside this ride; from
  then on it does. Its subscriptions take everything from the moment they match, paced or not;
* the latest report counts, not the highest: a reporter's progress goes down when a further
  stream starts delivering to it (a late recorder hears the road first, the vehicle a moment
  later). A report beyond what this ride has published is from an earlier ride (a latched
  value) and does not count;
* **leaving**: a reporter that says goodbye stops holding at once; one that has reported and
  then falls silent (no report, no heartbeat) for ``liveliness_timeout_s`` stops holding with a
  warning (killed: DDS would keep its publisher matched for its whole lease, some 20 s); a
  progress topic without publisher releases all of its reporters. Any of them holds again from
  its next report. Reports without identity (other tools) hold while their topic has a
  publisher, as they do not send heartbeats.
"""

from __future__ import annotations

import collections
import dataclasses
import math
from typing import Callable

from ridecomfort_ros.contract import parse_progress_frame


@dataclasses.dataclass
class Reporter:
    """A consumer the road knows of."""

    key: str                    # its identity, or its topic (a report without identity)
    topic: str
    identified: bool
    heard: float                # monotonic s of its last message
    reached: float = -math.inf  # its latest progress in this ride, s (-inf: none yet)

    @property
    def label(self) -> str:
        return f'{self.key} (on {self.topic})' if self.identified else self.topic


class PaceMembers:
    """The consumers that hold the road in this ride (module docstring)."""

    def __init__(self, report_timeout_s: float, liveliness_timeout_s: float,
                 info: Callable[[str], None] = lambda text: None, warn: Callable[[str], None] = lambda text: None):
        self.report_timeout_s, self.liveliness_timeout_s = report_timeout_s, liveliness_timeout_s
        self.info, self.warn = info, warn
        self.members: dict[str, Reporter] = {}
        #: progress topic -> publishers there at the ride's start that have not reported yet
        self.pending: dict[str, int] = {}
        #: monotonic s of the ride's first block (None: not started)
        self.ride_start: float | None = None
        #: what happened, for the node's tests and status: (event, label) in order
        self.history: list[tuple[str, str]] = []

    def report(self, topic: str, frame_id: str, t: float, published_t: float, now: float) -> None:
        """A message on ``topic`` (stamp ``t`` s); the ride has published up to ``published_t``."""
        identity, left = parse_progress_frame(frame_id)
        key = identity or topic
        if left:
            gone = self.members.pop(key, None)
            if gone is not None:
                self._note('left', gone.label, f'{gone.label} left: no longer pacing on it')
            return
        in_ride = t <= published_t + 1e-9
        member = self.members.get(key)
        if member is None:
            member = Reporter(key, topic, bool(identity), now)
            if self.ride_start is None:
                pass                                 # known before the ride: holds from its start
            elif self.pending.get(topic, 0) > 0:
                self.pending[topic] -= 1             # one of the ride start's consumers
            elif in_ride:
                self._note('joined', member.label, f'{member.label} joined the ride at t = {t:.3f} s: pacing on '
                           'it too')
            else:
                return                               # a value of another ride from a non-member
            self.members[key] = member
        member.heard = now
        if in_ride:
            member.reached = t

    def start_ride(self, now: float, publishers: dict[str, int]) -> None:
        """The ride's first block goes out now; ``publishers``: progress topic -> publishers."""
        self.ride_start = now
        for key, member in list(self.members.items()):
            member.reached = -math.inf
            if member.identified and now - member.heard > self.liveliness_timeout_s:
                del self.members[key]                 # a leftover of the ride before, gone quiet
        known = collections.Counter(m.topic for m in self.members.values())
        self.pending = {topic: max(0, n - known[topic]) for topic, n in publishers.items()}

    def restart(self) -> None:
        """The road drives again from its start: a new ride, the same reporters."""
        self.ride_start = None
        self.pending = {}
        for member in self.members.values():
            member.reached = -math.inf

    def reached(self, now: float, publishers: dict[str, int]) -> float | None:
        """Ride time (s) the slowest holder has reached: -inf if one has not reported in this ride
        yet (the road stays at the lead from the start), None if nobody holds the road."""
        started = self.ride_start is not None
        waited = now - self.ride_start if started else 0.0
        for key, m in list(self.members.items()):
            if not publishers.get(m.topic, 0):
                del self.members[key]
                self._note('left', m.label, f'{m.label}: no publisher on {m.topic} any more, no longer pacing on it')
            elif m.reached == -math.inf:
                if started and waited >= self.report_timeout_s:
                    del self.members[key]
                    self._note('silent', m.label, f'no progress from {m.label} within report_timeout_s '
                               f'({self.report_timeout_s:g} s): pacing on the others', warning=True)
            elif m.identified and now - m.heard > self.liveliness_timeout_s:
                del self.members[key]
                self._note('lost', m.label, f'nothing from {m.label} for {now - m.heard:.1f} s (liveliness_timeout_s '
                           f'{self.liveliness_timeout_s:g} s), last at t = {m.reached:.3f} s: no longer pacing on '
                           'it (stopped or killed?)', warning=True)
        holders = [m.reached for m in self.members.values()]
        known = collections.Counter(m.topic for m in self.members.values())
        for topic, n in self.pending.items():
            n = min(n, max(0, publishers.get(topic, 0) - known[topic]))
            if n and started and waited >= self.report_timeout_s:
                self._note('silent', topic, f'no progress from {n} publisher(s) of {topic} within report_timeout_s '
                           f'({self.report_timeout_s:g} s): pacing on the others', warning=True)
                n = 0
            self.pending[topic] = n
            if n:
                holders.append(-math.inf)
        return min(holders) if holders else None

    def _note(self, event: str, label: str, text: str, warning: bool = False) -> None:
        self.history.append((event, label))
        (self.warn if warning else self.info)(text)
