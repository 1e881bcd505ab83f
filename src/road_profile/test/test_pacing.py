"""Who holds the road (road_profile.pacing), on a made-up clock: members at the start of a ride,
joiners, leavers, the killed, and the latest report rather than the highest."""

import math

from road_profile.pacing import PaceMembers
from ridecomfort_ros.contract import progress_frame

REC, VEH = 'bag_recorder/progress', 'halfcar_model/progress'


def members(report_timeout_s=30.0, liveliness_timeout_s=3.0):
    said = []
    m = PaceMembers(report_timeout_s, liveliness_timeout_s, info=said.append,
                    warn=lambda text: said.append('W ' + text))
    return m, said


def test_the_consumers_there_at_the_start_hold_it_until_they_report_and_a_late_one_only_once_it_reports():
    m, said = members()
    m.report(VEH, progress_frame('/halfcar_model#1'), 50.0, -math.inf, now=0.0)   # a value of the ride before
    m.start_ride(1.0, {VEH: 1, REC: 1})          # the recorder's publisher is there, not heard yet
    assert m.reached(1.0, {VEH: 1, REC: 1}) == -math.inf
    m.report(VEH, progress_frame('/halfcar_model#1'), 0.5, 2.25, now=1.1)
    assert m.reached(1.1, {VEH: 1, REC: 1}) == -math.inf          # the recorder's slot still holds it
    m.report(REC, progress_frame('/bag_recorder#a'), 0.2, 2.25, now=1.2)
    assert m.reached(1.2, {VEH: 1, REC: 1}) == 0.2
    # a second recorder joins: nothing changes until it reports inside this ride, then it paces
    assert m.reached(1.3, {VEH: 1, REC: 2}) == 0.2
    m.report(REC, progress_frame('/bag_recorder#b'), 9.0, 2.25, now=1.4)          # another ride's: ignored
    assert set(m.members) == {'/halfcar_model#1', '/bag_recorder#a'}
    m.report(REC, progress_frame('/bag_recorder#b'), 0.1, 2.25, now=1.5)
    assert m.reached(1.5, {VEH: 1, REC: 2}) == 0.1
    assert ('joined', '/bag_recorder#b (on bag_recorder/progress)') in m.history
    # its latest report counts, not its highest (a further stream started delivering to it)
    m.report(REC, progress_frame('/bag_recorder#a'), 2.0, 2.25, now=1.6)
    m.report(REC, progress_frame('/bag_recorder#b'), 2.0, 2.25, now=1.6)
    m.report(REC, progress_frame('/bag_recorder#b'), 1.0, 2.25, now=1.7)
    assert m.reached(1.7, {VEH: 1, REC: 2}) == 0.5
    m.report(VEH, progress_frame('/halfcar_model#1'), 2.25, 2.25, now=1.8)
    assert m.reached(1.8, {VEH: 1, REC: 2}) == 1.0


def test_a_clean_leave_releases_at_once_a_killed_one_after_the_liveliness_timeout():
    m, said = members(liveliness_timeout_s=3.0)
    m.start_ride(0.0, {REC: 2, VEH: 1})
    for now in (0.1, 1.0, 2.0):
        m.report(VEH, progress_frame('/halfcar_model#1'), 5.0, 6.0, now)
        m.report(REC, progress_frame('/bag_recorder#a'), 1.0, 6.0, now)
        m.report(REC, progress_frame('/bag_recorder#b'), 2.0, 6.0, now)
    assert m.reached(2.0, {REC: 2, VEH: 1}) == 1.0
    m.report(REC, progress_frame('/bag_recorder#a', left=True), 1.0, 6.0, 2.1)    # stopped (SIGINT)
    assert m.reached(2.1, {REC: 2, VEH: 1}) == 2.0                      # at once; its publisher lingers
    # b is killed: no more heartbeats, DDS keeps its publisher; the vehicle goes on reporting
    for now in (3.0, 4.0, 5.0):
        m.report(VEH, progress_frame('/halfcar_model#1'), 5.0, 6.0, now)
    assert m.reached(5.0, {REC: 1, VEH: 1}) == 2.0                      # 3.0 s after its last: still
    assert m.reached(5.1, {REC: 1, VEH: 1}) == 5.0                      # then released, with a warning
    assert [e for e, _ in m.history] == ['left', 'lost']
    assert any(text.startswith('W nothing from /bag_recorder#b') and 'last at t = 2.000 s' in text for text in said)
    # back again (it was only stuck): it holds from its next report
    m.report(REC, progress_frame('/bag_recorder#b'), 2.5, 6.0, 6.0)
    assert m.reached(6.0, {REC: 1, VEH: 1}) == 2.5


def test_silent_ones_stop_holding_after_report_timeout_and_reports_without_identity_keep_holding():
    m, said = members(report_timeout_s=10.0, liveliness_timeout_s=3.0)
    m.report(VEH, '', 0.0, -math.inf, 0.0)             # a tool without identity, heard before the ride
    m.start_ride(0.0, {VEH: 1, REC: 1})
    m.report(VEH, '', 1.0, 3.0, 0.5)
    assert m.reached(9.9, {VEH: 1, REC: 1}) == -math.inf          # the recorder's slot: within the timeout
    assert m.reached(10.0, {VEH: 1, REC: 1}) == 1.0                # no heartbeat needed without identity
    assert ('silent', REC) in m.history
    assert m.reached(50.0, {VEH: 0, REC: 1}) is None               # its publisher gone: nobody holds it
    # a new ride: the same reporters, their values of the ride before ignored
    m.restart()
    m.report(VEH, '', 1.0, -math.inf, 51.0)
    m.start_ride(51.0, {VEH: 1})
    assert m.reached(51.0, {VEH: 1}) == -math.inf
