"""ride_common.timestamps against written-out references (nanoseconds worked out by hand)."""

import numpy as np
import pytest

from ride_common.constants import AXLES, GRAVITY, NS_PER_S
from ride_common.timestamps import join_nanoseconds, split_nanoseconds, to_nanoseconds


def test_constants():
    assert GRAVITY == 9.80665                  # ISO 80000-3 standard gravity
    assert NS_PER_S == 10**9
    assert AXLES == ('front', 'rear')


@pytest.mark.parametrize('t, ns, pair', [
    (0.0, 0, (0, 0)),
    (1.5, 1_500_000_000, (1, 500_000_000)),
    (2.9999999996, 3_000_000_000, (3, 0)),              # the carry: not (2, 1_000_000_000)
    (2.9999999994, 2_999_999_999, (2, 999_999_999)),
    (1e-9, 1, (0, 1)),
    (0.4e-9, 0, (0, 0)),
    (1_000_000.125, 1_000_000_125_000_000, (1_000_000, 125_000_000)),
])
def test_scalar_seconds_to_stamps(t, ns, pair):
    got = to_nanoseconds(t)
    assert type(got) is int and got == ns
    sec, nanosec = split_nanoseconds(got)
    assert (type(sec), type(nanosec)) == (int, int)
    assert (sec, nanosec) == pair
    assert 0 <= nanosec < 1_000_000_000


def test_arrays_equal_scalars():
    t = np.array([0.0, 1.5, 2.9999999996, 2.9999999994, 1e-9, 0.4e-9, 1_000_000.125, 12.345678901])
    ns = to_nanoseconds(t)
    assert ns.dtype == np.int64
    assert ns.tolist() == [to_nanoseconds(float(x)) for x in t]
    sec, nanosec = split_nanoseconds(ns)
    assert sec.dtype == np.int64 and nanosec.dtype == np.int64
    assert list(zip(sec.tolist(), nanosec.tolist())) == [split_nanoseconds(int(n)) for n in ns]
    assert sec.tolist()[:4] == [0, 1, 3, 2] and nanosec.tolist()[:4] == [0, 500_000_000, 0, 999_999_999]
    assert join_nanoseconds(sec, nanosec).tolist() == ns.tolist()


def test_negatives_are_refused():
    with pytest.raises(ValueError, match='negative'):
        split_nanoseconds(-1)
    with pytest.raises(ValueError, match=r'2 of 3 .*-5 ns at index 1'):
        split_nanoseconds(np.array([3, -5, -1]))
    with pytest.raises(TypeError):
        split_nanoseconds(np.array([1.5e9]))                 # nanoseconds are integers


def test_round_trip_against_the_written_out_product():
    sec = np.array([0, 1, 2, 1_700_000_000, 2**31 - 1], dtype=np.int32)        # a ROS 2 header
    nanosec = np.array([0, 999_999_999, 1, 250_000_000, 999_999_999], dtype=np.uint32)
    expected = [0 * 10**9 + 0, 1 * 10**9 + 999_999_999, 2 * 10**9 + 1,
                1_700_000_000 * 10**9 + 250_000_000, (2**31 - 1) * 10**9 + 999_999_999]
    joined = join_nanoseconds(sec, nanosec)
    assert joined.dtype == np.int64 and joined.tolist() == expected      # no int32 overflow
    assert [join_nanoseconds(int(s), int(n)) for s, n in zip(sec, nanosec)] == expected
    assert join_nanoseconds(np.uint32(4_000_000_000), 7) == 4_000_000_000 * 10**9 + 7   # ROS 1 sec
    back = split_nanoseconds(joined)
    assert back[0].tolist() == sec.tolist() and back[1].tolist() == nanosec.tolist()
