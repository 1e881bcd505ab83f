"""Streaming evaluation: any block split gives the batch numbers, the running values after each
block are those of the signal so far, and the state does not grow with the ride."""

import math

import numpy as np
import pytest

from comfort_eval import metrics
from comfort_eval.evaluator import StreamingAxesEvaluator, StreamingEvaluator, evaluate, evaluate_axes
from comfort_eval.metrics import running_rms
from comfort_eval.weighting import WeightingFilter

G = 9.80665


def ride(fs, seconds, seed=0):
    rng = np.random.default_rng(seed)
    t = np.arange(int(seconds * fs)) / fs
    return G + 0.5 * np.sin(2 * np.pi * 1.3 * t) + 0.3 * rng.normal(size=t.size) + 0.2 * (rng.random(t.size) > 0.999)


def random_cuts(n, rng, largest):
    cuts = [0]
    while cuts[-1] < n:
        cuts.append(min(n, cuts[-1] + int(rng.choice([0, 1, 2, rng.integers(3, largest)]))))
    return cuts


def assert_same_result(a, b, rtol=1e-9):
    assert list(a) == list(b)
    for key in a:
        if isinstance(a[key], float) and math.isnan(a[key]):
            assert math.isnan(b[key]), key
        elif isinstance(a[key], float):
            assert b[key] == pytest.approx(a[key], rel=rtol, abs=1e-300), key
        else:
            assert a[key] == b[key], key


@pytest.mark.parametrize('fs, weighting', [(200.0, 'Wk'), (1000.0, 'Wd'), (100.0, 'Wk'), (50.0, 'Wf')])
def test_any_block_split_equals_batch(fs, weighting):
    x = ride(fs, 40.0)
    batch = evaluate(x, fs, weighting).as_dict()
    rng = np.random.default_rng(1)
    ev = StreamingEvaluator(fs, weighting)
    cuts = random_cuts(x.size, rng, largest=int(3 * fs))
    for lo, hi in zip(cuts[:-1], cuts[1:]):
        ev.update(x[lo:hi])
    assert_same_result(batch, ev.result().as_dict())


def test_blocks_larger_than_the_internal_chunk():
    fs = 1000.0
    x = ride(fs, 300.0, seed=4)
    ev = StreamingEvaluator(fs)
    for lo in range(0, x.size, 150_001):
        ev.update(x[lo:lo + 150_001])
    assert_same_result(evaluate(x, fs).as_dict(), ev.result().as_dict())


def test_running_values_after_each_block_are_those_of_the_signal_so_far():
    fs = 200.0
    x = ride(fs, 12.0, seed=2)
    aw_signal = WeightingFilter('Wk', fs).process(x)
    lin = running_rms(aw_signal, fs)
    expo = running_rms(aw_signal, fs, method='exponential')
    ev = StreamingEvaluator(fs)
    for end in range(137, x.size, 137):
        values = ev.update(x[end - 137:end]).as_dict()
        k = end - 1
        assert values['samples'] == end and values['duration_s'] == pytest.approx(end / fs)
        if end < 200:
            assert math.isnan(values['running_rms']) and math.isnan(values['mtvv'])
            continue
        assert values['running_rms'] == pytest.approx(lin[k], rel=1e-9)
        assert values['running_rms_exponential'] == pytest.approx(expo[k], rel=1e-9)
        prefix = evaluate(x[:end], fs).as_dict()
        for key in ('aw', 'mtvv', 'mtvv_exponential', 'vdv', 'peak', 'crest_factor', 'unweighted_rms', 'mean'):
            assert values[key] == pytest.approx(prefix[key], rel=1e-9), key
        assert set(prefix) <= set(values)


def test_state_is_bounded():
    """The arrays an evaluator holds have the same size after 10 s and after 10 minutes."""
    def held(obj, seen=None):
        seen = set() if seen is None else seen
        if id(obj) in seen:
            return 0
        seen.add(id(obj))
        if isinstance(obj, np.ndarray):
            return obj.nbytes
        if isinstance(obj, dict):
            return sum(held(v, seen) for v in obj.values())
        if isinstance(obj, (list, tuple)):
            return sum(held(v, seen) for v in obj)
        if hasattr(obj, '__dict__'):
            return held(vars(obj), seen)
        return 0

    fs = 200.0
    x = ride(fs, 600.0, seed=3)
    ev = StreamingEvaluator(fs)
    sizes = []
    for lo in range(0, x.size, 500):
        ev.update(x[lo:lo + 500])
        if lo in (2000, x.size - 500):
            sizes.append(held(ev))
    assert sizes[0] == sizes[1]
    assert sizes[1] < 64 * 1024


def test_bad_block_is_refused_without_touching_the_state():
    fs = 200.0
    x = ride(fs, 5.0)
    ev = StreamingEvaluator(fs)
    ev.update(x[:300])
    bad = x[300:400].copy()
    bad[7] = np.inf
    with pytest.raises(ValueError, match='sample 307 '):
        ev.update(bad)
    with pytest.raises(ValueError, match='1-D'):
        ev.update(np.zeros((3, 2)))
    ev.update(x[300:])
    assert_same_result(evaluate(x, fs).as_dict(), ev.result().as_dict())


def test_result_before_one_second_is_refused():
    ev = StreamingEvaluator(200.0)
    with pytest.raises(ValueError, match='no samples'):
        ev.result()
    values = ev.update(np.full(150, G)).as_dict()
    assert math.isnan(values['mtvv']) and values['aw'] == pytest.approx(0.0, abs=1e-9)
    with pytest.raises(ValueError, match='shorter than the 1 s running-RMS window'):
        ev.result()


def test_multi_axis_streaming_equals_batch():
    fs = 200.0
    axes = {'x': ride(fs, 20.0, 5) - G, 'y': ride(fs, 20.0, 6) - G, 'z': ride(fs, 20.0, 7)}
    batch = evaluate_axes(axes, fs).as_dict()
    ev = StreamingAxesEvaluator(fs, ('x', 'y', 'z'))
    cuts = random_cuts(axes['x'].size, np.random.default_rng(8), 600)
    for lo, hi in zip(cuts[:-1], cuts[1:]):
        values = ev.update({a: v[lo:hi] for a, v in axes.items()}).as_dict()
    streamed = ev.result().as_dict()
    for key in ('aw', 'mtvv', 'vdv', 'crest_factor'):
        assert streamed[key] == pytest.approx(batch[key], rel=1e-9)
    assert streamed['comfort'] == batch['comfort']
    for a in 'xyz':
        assert_same_result(batch['axes'][a], streamed['axes'][a])
    assert values['running_total_value'] == pytest.approx(math.sqrt(sum(
        metrics.SEATED_FACTORS[a] ** 2 * values['axes'][a]['running_rms'] ** 2 for a in 'xyz')), rel=1e-12)
    with pytest.raises(ValueError, match='differ in length'):
        ev.update({'x': np.zeros(3), 'y': np.zeros(3), 'z': np.zeros(4)})
