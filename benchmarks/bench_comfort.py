"""ISO 2631-1 evaluation: accuracy of the weightings and throughput (medians over repeats).

Accuracy: the Annex A weightings against Table 3, and the digital filters against Annex A over
0.5-80 Hz at 200, 500 and 1000 Hz, ours (matched poles, fitted magnitude) beside a bilinear
design pre-warped at each section's corner (the usual implementation).

Throughput: weighting and evaluating one hour at 1 kHz (3.6 M samples); the streaming
evaluator's cost per block at the start and at the end of a ten-hour ride (no growth);
aw_from_psd for 20,000 candidate designs x 256 lines; the filter design itself.
"""

from __future__ import annotations

import csv
from pathlib import Path
import time

import numpy as np
import scipy.signal
from timing import median_time  # noqa: E402

from comfort_eval import iir, weighting
from comfort_eval.evaluator import StreamingEvaluator, evaluate
from comfort_eval.metrics import aw_from_psd

REFERENCE = (Path(__file__).resolve().parents[1] / 'src' / 'comfort_eval' / 'test' / 'reference'
             / 'iso2631_1_weighting_factors.csv')



def bilinear_sos(name, fs):
    """Each Annex A biquad by the bilinear transform, pre-warped at its pole frequency (not
    possible when that is at or above Nyquist: then plain bilinear)."""
    rows = []
    for b, a in weighting.analog_sections(name):
        wp = np.sqrt(a[2] / a[0])
        k = wp / (2 * fs * np.tan(wp / (2 * fs))) if wp / (2 * np.pi) < 0.49 * fs else 1.0
        powers = k ** np.arange(2, -1, -1)
        bz, az = scipy.signal.bilinear(b * powers, a * powers, fs)
        rows.append(np.r_[np.pad(bz, (3 - len(bz), 0)), az])
    return np.array(rows)


def worst_error(sos, name, fs, f):
    _, h = scipy.signal.sosfreqz(sos, worN=f, fs=fs)
    return float(np.abs(np.abs(h) / np.abs(weighting.frequency_response(name, f)) - 1).max())


def accuracy():
    with open(REFERENCE) as fh:
        rows = list(csv.DictReader(line for line in fh if not line.startswith('#')))
    f = np.array([float(r['frequency_hz']) for r in rows])
    print('Annex A weighting against ISO 2631-1 Table 3, 0.5-80 Hz (23 frequencies):')
    for name, col in (('Wk', 'wk_x1000'), ('Wd', 'wd_x1000')):
        table = np.array([float(r[col]) for r in rows]) / 1000
        err = np.abs(np.abs(weighting.frequency_response(name, f)) / table - 1)
        print(f'  {name}: worst {100 * err.max():.2f} % (at {f[err.argmax()]:g} Hz)')
    grid = np.geomspace(0.5, 80, 2000)
    print('\nDigital filter magnitude against Annex A, worst over 0.5-80 Hz:')
    print(f'  {"":4} {"fs [Hz]":>8} {"ours":>9} {"bilinear":>9}  {"delay":>7}  {"phase resid.":>12}')
    for name in ('Wk', 'Wd', 'We'):
        for fs in (200.0, 500.0, 1000.0):
            d = weighting.design_weighting(name, fs)
            ours = worst_error(d.sos, name, fs, grid)
            bil = worst_error(bilinear_sos(name, fs), name, fs, grid)
            print(f'  {name:4} {fs:8g} {100 * ours:8.3f}% {100 * bil:8.2f}%  {d.delay_samples:+6.2f}  '
                  f'{d.phase_error_deg:9.2f} deg')
    print('  (delay: the constant lead/lag in samples best fitting the phase; phase resid.: what is left)')
    print('\nTrusted band (within 1 % of Annex A) at low sample rates, Wk:')
    for fs in (50.0, 100.0, 160.0, 200.0):
        d = weighting.design_weighting('Wk', fs)
        print(f'  fs = {fs:5g} Hz: {d.band_hz[0]:g}-{d.band_hz[1]:.3g} Hz, worst {100 * d.max_error:.2f} %')


def throughput():
    fs = 1000.0
    x = 9.80665 + np.random.default_rng(0).normal(size=3_600_000)
    evaluate(x[:5000], fs)
    sos = weighting.weighting_sos('Wk', fs)
    t_scipy = median_time(lambda: scipy.signal.sosfilt(sos, x), 5)
    t_filter = median_time(lambda: weighting.WeightingFilter('Wk', fs).process(x), 5)
    t_eval = median_time(lambda: evaluate(x, fs), 5)
    batch_samples = iir.BATCH_SAMPLES
    iir.BATCH_SAMPLES = 1 << 62                          # the numpy filter alone (the live path)
    try:
        t_numpy = median_time(lambda: weighting.WeightingFilter('Wk', fs).process(x), 5)
        t_eval_numpy = median_time(lambda: evaluate(x, fs), 5)
    finally:
        iir.BATCH_SAMPLES = batch_samples
    print('\nOne hour at 1 kHz (3.6 M samples), median of 5 (the batch path: scipy.signal.sosfilt '
          'for a whole record; beside it the numpy filter of the live path):')
    print(f'  weighting only (Wk, 4 SOS)           {t_filter:7.3f} s   numpy filter {t_numpy:7.3f} s '
          f'({t_numpy / t_filter:.1f}x)   bare scipy.signal.sosfilt {t_scipy:7.3f} s')
    print(f'  evaluate (weighting + every metric)  {t_eval:7.3f} s   numpy filter {t_eval_numpy:7.3f} s '
          f'({t_eval_numpy / t_eval:.1f}x)')

    fs, block = 200.0, 200
    rng = np.random.default_rng(1)
    blocks = 9.80665 + rng.normal(size=(64, block))
    ev = StreamingEvaluator(fs)
    n_blocks = 36_000                                       # ten hours of 1 s blocks at 200 Hz
    times = np.empty(n_blocks)
    for i in range(n_blocks):
        t0 = time.perf_counter()
        ev.update(blocks[i % 64])
        times[i] = time.perf_counter() - t0
    print(f'\nStreaming, 1 s blocks at 200 Hz (ten hours = {n_blocks} blocks), median per block:')
    print(f'  first 1000 blocks {1e6 * np.median(times[:1000]):7.1f} us   last 1000 blocks '
          f'{1e6 * np.median(times[-1000:]):7.1f} us')
    for size in (20, 200, 2000, 20000):
        data = 9.80665 + rng.normal(size=size)
        ev = StreamingEvaluator(fs)
        ev.update(data)
        t = median_time(lambda: ev.update(data), 200 if size < 20000 else 30)
        print(f'  block of {size:6d} samples: {1e6 * t:8.1f} us  ({1e9 * t / size:6.1f} ns/sample)')

    f = np.geomspace(0.5, 80, 256)
    psd = rng.uniform(0.5, 2.0, size=(20000, 256)) * 1e-3
    aw_from_psd(f, psd[:1])
    t_psd = median_time(lambda: aw_from_psd(f, psd), 20)
    print(f'\naw_from_psd, 20,000 designs x 256 lines (cached weights): {1e3 * t_psd:.2f} ms')

    t_design = median_time(lambda: (weighting.design_weighting.cache_clear(),
                                    weighting.design_weighting('Wk', 200.0)), 7)
    print(f'filter design (Wk, 200 Hz, least squares, cached afterwards): {1e3 * t_design:.1f} ms')


if __name__ == '__main__':
    accuracy()
    throughput()
