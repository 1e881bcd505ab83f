"""When a graph drive ended: the rule of ``ridecomfort.graph.session.drive_end``.

The comfort node's ``~/progress`` is latched and repeated every heartbeat; a subscription that
matches after the report of the last sample hears only the latest repeat, sent later. The rule
times the end only when a message sent before it proves the earlier match, else says unknown.
"""

from ridecomfort.graph.session import drive_end, untimed_reason

LAST = 12.0            # the drive's last stamp, s
START = 100.0          # its first sample's source time, s


def test_the_first_report_of_the_last_stamp_after_an_earlier_message_is_the_end():
    heard = [(99.5, 0.0, False),                 # 'ready', before the drive
             (100.1, 5.0, True), (100.3, 12.0, True),
             (100.55, 12.0, True)]               # the heartbeat's repeat of the last report
    assert drive_end(heard, START, LAST) == (100.3, True)


def test_only_repeats_heard_after_a_late_match_are_not_the_end():
    heard = [(101.9, 12.0, True), (102.15, 12.0, True)]    # the latched value, then a repeat
    assert drive_end(heard, START, LAST) == (101.9, False)


def test_the_latched_end_of_the_drive_before_proves_the_match_but_is_not_this_end():
    heard = [(90.0, 12.0, True),                 # the drive before, on the same road
             (100.2, 12.0, True)]
    assert drive_end(heard, START, LAST) == (100.2, True)
    assert drive_end(heard[:1], START, LAST) == (None, False)


def test_not_a_report_and_short_of_the_last_stamp_are_not_the_end():
    heard = [(99.0, 0.0, False), (100.2, 11.5, True), (100.4, 12.0, False)]   # 'left' at 12 s
    assert drive_end(heard, START, LAST) == (None, False)


def test_a_drive_without_a_wall_time_says_why_with_its_figures():
    late = [(101.9, 12.0, True), (102.15, 12.0, True)]
    assert untimed_reason(late, START, LAST) == (
        "no wall time: the comfort node's report of the last sample (t = 12 s) was heard only as its "
        "latched value, sent 1.90 s after the first sample: this process had not yet matched the node's "
        "~/progress when the report went out, so when the drive ended is unknown")
    assert 'was not heard' in untimed_reason([(100.2, 11.5, True)], START, LAST)
    assert 'endless road' in untimed_reason(late, START, None)
    assert 'first sample was not heard' in untimed_reason(late, None, LAST)
    assert untimed_reason([(99.5, 0.0, False), (100.3, 12.0, True)], START, LAST) is None
