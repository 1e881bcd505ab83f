"""Who holds the road (road_profile.pacing), on a made-up clock: the consumers ready at the start
of a ride, joiners, leavers, the killed, and the latest report rather than the highest."""

import math

from ride_common.names import PROGRESS_LEFT, PROGRESS_READY, PROGRESS_WAITING, progress_frame
from road_profile.pacing import PaceMembers

REC, VEH, COMFORT = 'bag_recorder/progress', 'halfcar_model/progress', 'comfort_eval/progress'
VEHICLE, A, B = '/halfcar_model#1', '/bag_recorder#a', '/bag_recorder#b'
ALL = {REC: 2, VEH: 1, COMFORT: 1}


def members(report_timeout_s=30.0, liveliness_timeout_s=3.0):
    said = []
    m = PaceMembers(report_timeout_s, liveliness_timeout_s, info=said.append,
                    warn=lambda text: said.append('W ' + text))
    return m, said


def test_the_consumers_ready_at_the_start_hold_it_until_they_report_later_ones_once_they_report():
    m, said = members()
    m.report(VEH, progress_frame(VEHICLE, PROGRESS_READY), 0.0, -math.inf, now=0.0)
    m.report(REC, progress_frame(A), 50.0, -math.inf, now=0.1)      # still repeating the ride before
    m.report(COMFORT, progress_frame('/comfort_eval#c', PROGRESS_WAITING), 0.0, -math.inf, now=0.2)
    assert [r.node for r in m.ready(0.5)] == ['/halfcar_model', '/bag_recorder']
    m.start_ride(1.0, ALL)                       # and B's publisher, not heard yet: a slot of the start
    assert m.reached(1.0, ALL) == -math.inf
    m.report(VEH, progress_frame(VEHICLE), 0.5, 2.25, now=1.1)
    m.report(REC, progress_frame(A), 50.0, 2.25, now=1.1)           # its heartbeat: not of this ride
    m.report(REC, progress_frame(A), 0.2, 2.25, now=1.2)
    assert m.reached(1.2, ALL) == -math.inf                         # B's slot holds it still
    m.report(REC, progress_frame(B), 9.0, 2.25, now=1.3)            # B: of the start, not reported yet
    assert m.reached(1.3, ALL) == -math.inf
    m.report(REC, progress_frame(B), 0.1, 2.25, now=1.4)
    assert m.reached(1.4, ALL) == 0.1
    # the comfort monitor was waiting (it would have missed the start), a second one appears:
    # nothing changes until they report inside this ride, then they pace too
    m.report(COMFORT, progress_frame('/comfort_eval#c', PROGRESS_READY), 0.0, 2.25, now=1.5)
    m.report(COMFORT, progress_frame('/comfort_eval#d'), 9.0, 2.25, now=1.5)          # another ride's
    assert m.reached(1.5, {**ALL, COMFORT: 2}) == 0.1
    m.report(COMFORT, progress_frame('/comfort_eval#c'), 0.05, 2.25, now=1.6)
    assert m.reached(1.6, {**ALL, COMFORT: 2}) == 0.05
    assert [e for e, _ in m.history] == ['joined']
    # the latest report counts, not the highest (a further stream started delivering to it)
    for key, t in ((A, 2.0), (B, 2.0), ('/comfort_eval#c', 2.25), (B, 1.0)):
        m.report(COMFORT if 'comfort' in key else REC, progress_frame(key), t, 2.25, now=1.7)
    assert m.reached(1.7, {**ALL, COMFORT: 2}) == 0.5
    m.report(VEH, progress_frame(VEHICLE), 2.25, 2.25, now=1.8)
    assert m.reached(1.8, {**ALL, COMFORT: 2}) == 1.0


def look(m, start, end, publishers=ALL, step=0.05):
    """The road looking at its consumers every ``step`` s from ``start`` to ``end``: the last
    answer. (Silence counts in the road's running time, so it has to look.)"""
    for now in [start + step * i for i in range(round((end - start) / step) + 1)]:
        reached = m.reached(now, publishers)
    return reached


def test_a_clean_leave_releases_at_once_a_killed_one_after_the_liveliness_timeout():
    m, said = members(liveliness_timeout_s=3.0)
    m.start_ride(0.0, {})
    for now in (0.1, 1.0, 2.0):
        m.report(VEH, progress_frame(VEHICLE), 5.0, 6.0, now)
        m.report(REC, progress_frame(A), 1.0, 6.0, now)
        m.report(REC, progress_frame(B), 2.0, 6.0, now)
        assert look(m, now, now + 0.9) == 1.0
    m.report(REC, progress_frame(A, PROGRESS_LEFT), 1.0, 6.0, 2.95)         # stopped (SIGINT)
    assert m.reached(2.95, ALL) == 2.0                                     # at once; its publisher lingers
    # b is killed: no more heartbeats, DDS keeps its publisher; the vehicle goes on reporting
    for now in (3.0, 4.0):
        m.report(VEH, progress_frame(VEHICLE), 5.0, 6.0, now)
        assert look(m, now, now + 0.95) == 2.0                             # up to 3.0 s after its last
    assert look(m, 5.0, 5.2) == 5.0                                        # then released, with a warning
    assert [e for e, _ in m.history] == ['joined'] * 3 + ['left', 'lost']
    assert any(text.startswith(f'W nothing from {B}') and 'last at t = 2.000 s' in text for text in said)
    # back again (it was only stuck): it holds from its next report
    m.report(REC, progress_frame(B), 2.5, 6.0, 6.0)
    assert m.reached(6.0, ALL) == 2.5
    # the road itself held up for 5 s (a starved process): nobody is taken for lost before it has
    # looked for a while and taken what they sent meanwhile
    assert m.reached(11.0, ALL) == 2.5
    m.report(REC, progress_frame(B), 2.5, 6.0, 11.1)
    m.report(VEH, progress_frame(VEHICLE), 5.0, 6.0, 11.1)
    assert look(m, 11.1, 13.0) == 2.5 and len(m.history) == 6


def test_silent_ones_stop_holding_after_report_timeout_and_reports_without_identity_keep_holding():
    m, said = members(report_timeout_s=10.0, liveliness_timeout_s=3.0)
    m.report(VEH, '', 0.0, -math.inf, 0.0)              # a tool without identity, heard before the ride
    m.report(REC, progress_frame(A, PROGRESS_READY), 0.0, -math.inf, 0.0)
    m.start_ride(0.0, {VEH: 1, REC: 1})
    m.report(VEH, '', 1.0, 3.0, 0.5)
    assert m.reached(9.9, ALL) == -math.inf             # the recorder: ready, nothing yet, within the timeout
    assert m.reached(10.0, ALL) == 1.0                  # no heartbeat needed without identity
    assert ('silent', f'{A} (on {REC})') in m.history
    assert m.reached(50.0, {VEH: 0, REC: 1}) is None    # its publisher gone: nobody holds it
    # a new ride: the same reporters, their values of the ride before ignored
    m.restart()
    m.report(VEH, '', 1.0, -math.inf, 51.0)
    m.start_ride(51.0, {VEH: 1})
    assert m.reached(51.0, {VEH: 1}) == -math.inf
