"""Whom the road paces on: the consumers of a ride, as they come and go.

Fast mode keeps the road at most a lead ahead of the slowest consumer (road_profile.road_profile_node).
Which consumers count is decided here, from the messages on their ``~/progress`` (std_msgs/Header:
``header.stamp`` = ride time processed, ``header.frame_id`` = the reporter's identity and state,
:func:`ride_common.names.parse_progress_frame`):

* **at the start of a ride** (its first block), every consumer then ready holds the road: those
  that said they are ready (their input subscriptions are matched, so they will hear the ride
  from its start), those still repeating a report of the ride before, and one slot per progress
  publisher not heard from yet (a tool without identity). Each holds the road at the lead from
  the ride's start until it reports progress in this ride (a vehicle still loading its kernel
  sends nothing meanwhile), for at most ``report_timeout_s`` (wall time) after the first block.
  One that says it is still *waiting* for its inputs does not: it would miss the ride's start;
* **a consumer that appears later** (a recorder started by hand, a second comfort monitor, or
  a waiting one whose subscriptions matched after the start) does not hold the road until it
  declares itself by reporting a progress inside this ride; from then on it does. Its
  subscriptions take everything from the moment they match, paced or not;
* the latest report counts, not the highest: a reporter's progress goes down when a further
  stream starts delivering to it (a late recorder hears the road first, the vehicle a moment
  later). A report beyond what this ride has published is from an earlier ride (a latched
  value) and does not count;
* **leaving**: a reporter that says goodbye stops holding at once; one that has reported and
  then falls silent (no report, no heartbeat) for ``liveliness_timeout_s`` stops holding with a
  warning (killed: DDS would keep its publisher matched for its whole lease, some 20 s). That
  silence is counted in the road's own running time (at most ``MAX_STEP_S`` per look), so a
  road that was itself held up (a busy executor, a starved process) does not take everyone for
  lost before it has taken what they sent meanwhile. A progress topic without publisher
  releases all of its reporters. Any of them holds again from
  its next report. Reports without identity (other tools) hold while their topic has a
  publisher, as they send no heartbeats.
"""

from __future__ import annotations

import collections
import dataclasses
import math
from typing import Callable

from ride_common.names import PROGRESS_HEARTBEAT_S, PROGRESS_LEFT, PROGRESS_WAITING, parse_progress_frame

#: Most of the road's running time (s) one look at the reporters counts for liveliness.
MAX_STEP_S = PROGRESS_HEARTBEAT_S


@dataclasses.dataclass
class Reporter:
    """A consumer the road knows of."""

    key: str                    # its identity, or its topic (a report without identity)
    topic: str
    identified: bool
    heard: float                # the road's running time (s, PaceMembers.awake) of its last message
    state: str = ''             # of its last message: '' (a report), waiting, ready
    holds: bool = False         # holds the road in this ride
    reached: float = -math.inf  # its latest progress in this ride, s (-inf: none yet)

    @property
    def node(self) -> str | None:
        """The fully qualified name of its node (None without identity)."""
        return self.key.partition('#')[0] if self.identified else None

    @property
    def label(self) -> str:
        """How logs name the reporter: its identity and topic, or the topic alone."""
        return f'{self.key} (on {self.topic})' if self.identified else self.topic


class PaceMembers:
    """The consumers that hold the road in this ride (module docstring)."""

    def __init__(self, report_timeout_s: float, liveliness_timeout_s: float,
                 info: Callable[[str], None] = lambda text: None, warn: Callable[[str], None] = lambda text: None):
        self.report_timeout_s, self.liveliness_timeout_s = report_timeout_s, liveliness_timeout_s
        self.info, self.warn = info, warn
        self.reporters: dict[str, Reporter] = {}
        #: progress topic -> publishers there at the ride's start not heard from yet
        self.pending: dict[str, int] = {}
        #: monotonic s of the ride's first block (None: not started)
        self.ride_start: float | None = None
        #: what happened, for the node's tests and status: (event, label) in order
        self.history: list[tuple[str, str]] = []
        #: the road's running time, s: wall time, at most MAX_STEP_S per call
        self.awake = 0.0
        self._last_now: float | None = None

    def _advance(self, now: float) -> float:
        if self._last_now is not None:
            self.awake += min(max(now - self._last_now, 0.0), MAX_STEP_S)
        self._last_now = now
        return self.awake

    def report(self, topic: str, frame_id: str, t: float, published_t: float, now: float) -> None:
        """Count a progress message on ``topic`` (stamp ``t`` s); the ride has published up to ``published_t``."""
        identity, state = parse_progress_frame(frame_id)
        key = identity or topic
        awake = self._advance(now)
        r = self.reporters.get(key)
        if state == PROGRESS_LEFT:
            if r is not None:
                del self.reporters[key]
                if r.holds:
                    self._note('left', r.label, f'{r.label} left: no longer pacing on it')
            return
        if r is None:
            r = self.reporters[key] = Reporter(key, topic, bool(identity), awake)
            if self.ride_start is not None and self.pending.get(topic, 0) > 0:
                self.pending[topic] -= 1             # one of the ride start's, heard only now
                r.holds = not state                  # (a report, of this ride or the one before)
        r.heard, r.state = awake, state
        if not state and t <= published_t + 1e-9:
            if not r.holds and self.ride_start is not None:
                self._note('joined', r.label, f'{r.label} joined the ride at t = {t:.3f} s: pacing on it too')
            r.holds, r.reached = True, t

    def ready(self, now: float) -> list[Reporter]:
        """Return the consumers a ride starting now would hold for: heard, alive, not waiting."""
        awake = self._advance(now)
        return [r for r in self.reporters.values() if r.state != PROGRESS_WAITING
                and (not r.identified or awake - r.heard <= self.liveliness_timeout_s)]

    def start_ride(self, now: float, publishers: dict[str, int]) -> None:
        """Note that the ride's first block goes out now; ``publishers``: progress topic -> publishers."""
        self.ride_start = now
        holding = {r.key for r in self.ready(now)}
        for key, r in list(self.reporters.items()):
            if r.identified and self.awake - r.heard > self.liveliness_timeout_s:
                del self.reporters[key]               # a leftover of the ride before, gone quiet
            else:
                r.holds, r.reached = key in holding, -math.inf
        known = collections.Counter(r.topic for r in self.reporters.values())
        self.pending = {topic: max(0, n - known[topic]) for topic, n in publishers.items()}

    def restart(self) -> None:
        """Start again from the road's start: a new ride, the same reporters."""
        self.ride_start = None
        self.pending = {}
        for r in self.reporters.values():
            r.holds, r.reached = False, -math.inf

    def reached(self, now: float, publishers: dict[str, int]) -> float | None:
        """Ride time (s) the slowest holder has reached.

        -inf if one has not reported in this ride yet (the road stays at the lead from the start), None
        if nobody holds the road. ``publishers``: progress topic -> its publishers.
        """
        waited = now - self.ride_start if self.ride_start is not None else 0.0
        awake = self._advance(now)
        for key, r in list(self.reporters.items()):
            if not publishers.get(r.topic, 0):
                del self.reporters[key]
                if r.holds:
                    self._note('left', r.label, f'{r.label}: no publisher on {r.topic} any more, no longer pacing '
                               'on it')
            elif r.identified and awake - r.heard > self.liveliness_timeout_s and (r.reached > -math.inf
                                                                                     or not r.holds):
                del self.reporters[key]                # gone (a holder that had reported: with a warning)
                if r.holds:
                    self._note('lost', r.label, f'nothing from {r.label} for {awake - r.heard:.1f} s '
                               f'(liveliness_timeout_s {self.liveliness_timeout_s:g} s), last at t = {r.reached:.3f} '
                               's: no longer pacing on it (stopped or killed?)', warning=True)
            elif r.holds and r.reached == -math.inf and waited >= self.report_timeout_s:
                r.holds = False                        # it joins again with its first report
                self._note('silent', r.label, f'no progress from {r.label} within report_timeout_s '
                           f'({self.report_timeout_s:g} s): pacing on the others', warning=True)
        holders = [r.reached for r in self.reporters.values() if r.holds]
        known = collections.Counter(r.topic for r in self.reporters.values())
        for topic, n in self.pending.items():
            n = min(n, max(0, publishers.get(topic, 0) - known[topic]))
            if n and waited >= self.report_timeout_s:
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
