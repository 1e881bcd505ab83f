"""The one rate estimate and gap policy (comfort_eval.timebase, comfort_eval.recording) against
stamps generated with a known grid: the rate, the missing slots, the jitter and whether the
stamps are a grid at all; rides and order; streaming equal to batch."""

import numpy as np
import pytest

from comfort_eval.recording import condition, split_rides
from comfort_eval.timebase import SlotCounter, StampFilter, estimate_rate, fit_grid

FS = 183.0


def receipt_stamps(n, fs=FS, latency='uniform', scale=0.3, drop=0.0, runs=(), seed=0, t0=100.0):
    """Stamps of a sensor sampling at ``fs`` on its own clock, taken on receipt: slot k at
    (k + latency) / fs, the latency in periods; samples ``drop`` (fraction) at random and the
    slot ranges ``runs`` missing. Returns (stamps in arrival order, their slots)."""
    rng = np.random.default_rng(seed)
    k = np.arange(n)
    keep = rng.random(n) >= drop
    for a, b in runs:
        keep[a:b] = False
    k = k[keep]
    if latency == 'uniform':
        e = rng.uniform(-scale, scale, k.size)
    elif latency == 'exponential':
        e = rng.exponential(scale, k.size)
    elif latency == 'bursts':                    # four at a time, as a USB frame delivers them
        e = (3 - k % 4) + rng.uniform(0, scale, k.size)
    else:
        e = np.zeros(k.size)
    t = t0 + (k + e) / fs
    order = np.argsort(t, kind='stable')
    return t[order], k[order]


CASES = [
    dict(latency='none'), dict(latency='uniform', scale=0.45), dict(latency='exponential', scale=0.6),
    dict(latency='uniform', scale=0.3, drop=0.05),
    dict(latency='exponential', scale=0.3, drop=0.1, runs=[(5000, 5300), (9000, 9001), (12000, 20000)]),
    dict(latency='bursts', scale=0.1),
]


@pytest.mark.parametrize('case', CASES, ids=lambda c: '-'.join(f'{k}={v}' for k, v in c.items()))
def test_grid_rate_slots_and_jitter_of_receipt_stamps(case):
    """Whatever the latency (up to +-0.45 periods, exponential with a mean of 0.6, bursts of
    four) and the dropouts (5 % at random, runs up to 8000 samples): the rate within 1e-5, the
    missing slots exactly, a jittered grid (not irregular)."""
    t, k = receipt_stamps(25000, **case)
    g = fit_grid(t)
    assert g.fs == pytest.approx(FS, rel=1e-5)
    assert int(g.missing.sum()) == int(k.max() - k.min() + 1 - k.size)
    assert g.regular and g.method == 'grid fit'
    assert g.uniform == (case['latency'] == 'none')
    if case['latency'] == 'uniform' and not case.get('drop'):
        assert g.jitter == pytest.approx(2 * case['scale'] / np.sqrt(12), rel=0.05)   # uniform: width / sqrt(12)


def test_clean_stamps_give_the_exact_rate():
    assert estimate_rate(np.arange(1000) / 200.0) == 200.0
    assert estimate_rate(np.arange(1000) / 1000.0 + 12345.0) == 1000.0
    ns = 1_700_000_000 * 10**9 + np.round(np.arange(5000) * 1e9 / 183.0).astype(np.int64)   # integer ns stamps
    assert estimate_rate((ns - ns[0]) * 1e-9) == pytest.approx(183.0, rel=1e-9)


@pytest.mark.parametrize('cv', [0.05, 0.3])
def test_event_driven_stamps_are_not_a_grid(cv):
    """A phone's sensor events: steps drawn independently (a random walk away from any grid)."""
    steps = np.random.default_rng(1).gamma(1 / cv ** 2, cv ** 2 / 100.0, 3000)
    assert not fit_grid(np.cumsum(steps)).regular


def test_slot_counter_in_blocks_equals_one_call():
    t, _ = receipt_stamps(6000, latency='exponential', scale=0.4, drop=0.03, runs=[(3000, 3100)])
    whole = SlotCounter(FS)
    whole.push(t)
    whole.flush()
    blocks = SlotCounter(FS)
    for block in np.array_split(t, 37):
        blocks.push(block)
    blocks.flush()
    assert np.array_equal(whole.slots, blocks.slots)


def test_live_filter_counts_the_gaps_of_the_batch():
    """The live StampFilter counts the gaps (runs of missing slots) the batch grid finds, in any
    blocks, decided up to 28 samples later."""
    t, k = receipt_stamps(8000, latency='uniform', scale=0.35, drop=0.01, runs=[(4000, 4050)])
    live = StampFilter(FS)
    for block in np.array_split(t, 53):
        live.push(block)
    g = fit_grid(t)
    decided = g.missing[:-13]
    assert live.counts.gaps == int(np.count_nonzero(decided))
    assert live.counts.gap_time_s == pytest.approx(decided.sum() / FS)
    assert live.counts.longest_gap_s == pytest.approx(50 / FS)


def test_rides_split_where_the_stamps_start_over():
    """A restart 0.6 s back (below the 1 s threshold: the time was covered) and one 5 s back
    start rides; a late sample filling its slot, and a short overtaken burst, do not."""
    fs = 100.0
    a = np.arange(1200) / fs                       # 12 s
    b = a[-1] - 0.6 + np.arange(300) / fs          # back 0.6 s, 3 s
    c = b[-1] - 5.0 + np.arange(150) / fs          # back 5 s, 1.5 s
    t = np.concatenate([a, b, c])
    t[[500, 501]] = t[[501, 500]]                  # one sample late
    t[[800, 801, 802, 803]] = t[[803, 800, 801, 802]]    # one overtakes three
    rides = split_rides(t)
    assert [r.size for r in rides] == [1200, 300, 150]
    record = condition(t, np.zeros((t.size, 1)), what='imu')
    assert record.ride.number == 1 and record.ride.samples == 1200
    # arrived after a later stamp: the late one, and the three the burst overtook; all put in place
    assert record.ride.stamps['out_of_order'] == 4 and record.ride.stamps['out_of_order_dropped'] == 0
    assert record.ride.stamps['rides'] == 3
    assert record.ride.stamps['left_out_s'] == pytest.approx(4.5)
    note = record.warnings[0]
    assert '3 rides' in note and 'ride 1 is evaluated (12.000 s' in note and '4.500 s left out' in note


def test_duration_and_gaps_make_the_span():
    t, k = receipt_stamps(20000, latency='uniform', scale=0.3, drop=0.02, runs=[(7000, 7400)], seed=3)
    r = condition(t, np.zeros((t.size, 1))).ride
    st = r.stamps
    assert r.duration_s + st['gap_time_s'] == pytest.approx(st['span_s'], abs=1.0 / FS)
    assert st['span_s'] == pytest.approx((k.max() - k.min() + 1) / FS, abs=1.0 / FS)
    assert st['resample_method'] == 'grid' and st['rate_method'] == 'grid fit'
