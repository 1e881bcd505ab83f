"""Nonlinear half-car (lift-off, stops, damper tables): throughput against the linear kernel,
and accuracy against a tight solve_ivp reference.

Throughput: samples/s (median of repeats) of NonlinearHalfCarSimulator and of the linear
HalfCarSimulator on the same wheel inputs, side by side, at 500 Hz: (a) lift-off tyres and
stops on a class C road at 30 km/h (nothing engages: the linear step is kept), (b) the
elements of config/emorv_nonlinear.yaml on the same road (the digressive dampers are engaged
at every sample), (c) the same on class E at 40 km/h (lift-offs and stop contacts).

Accuracy: a 10 cm drop and an 8 cm x 1 m bump at 40 km/h with the file's elements, against
Radau (rtol 1e-10) integrated from kink to kink on Newton's laws written out independently
(src/halfcar_model/test/nonlinear_reference.py): the largest state error relative to each
state's range, the lift-off duration and the peak tyre load; and the convergence with the
sub-step length.
"""

from __future__ import annotations

from pathlib import Path
import sys

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / 'src' / 'halfcar_model' / 'test'))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from nonlinear_reference import HalfCarReference, static_loads, step_road, zero_crossings  # noqa: E402
from timing import median_time  # noqa: E402

from halfcar_model.elements import AxleElements, NonlinearElements  # noqa: E402
from halfcar_model.nonlinear import NonlinearHalfCarSimulator  # noqa: E402
from halfcar_model.simulate import HalfCarSimulator  # noqa: E402
from halfcar_model.vehicle import load_vehicle_model  # noqa: E402
from road_profile.iso8608 import RoadSpectrum  # noqa: E402
from road_profile.synthesis import RoadStream  # noqa: E402
from road_profile.wheel_inputs import wheel_input_pair  # noqa: E402

FILE = ROOT / 'config' / 'emorv_nonlinear.yaml'


def wheel_inputs(v, road_class, speed_kmh, fs, n, seed=0):
    speed = speed_kmh / 3.6
    q = RoadStream(RoadSpectrum.from_class(road_class), speed / fs, seed=seed).next(n + 200)
    q1, q2 = wheel_input_pair(q, fs, v.wheelbase, speed)
    return np.column_stack([q1, q2])[:n]


def throughput(n=1_000_000, fs=500.0, repeats=5):
    v, el = load_vehicle_model(FILE).vehicle, load_vehicle_model(FILE).elements
    stops = AxleElements(tire_lift_off=True, bump_stop_travel=0.06, bump_stop_stiffness=50000.0,
                         rebound_stop_travel=0.07, rebound_stop_stiffness=150000.0)
    cases = [('lift-off + stops, class C 30 km/h (quiet)', NonlinearElements(stops, stops),
              'C', 30.0),
             ('file elements, class C 30 km/h', el, 'C', 30.0),
             ('file elements, class E 40 km/h', el, 'E', 40.0)]
    print(f'Throughput at {fs:g} Hz, {n} samples per run, median of {repeats} '
          '(2 shared cores: rates are noisy, the ratio is the figure):')
    rows = []
    for name, elements, road, speed in cases:
        u = wheel_inputs(v, road, speed, fs, n, seed=1)
        NonlinearHalfCarSimulator(v, elements, fs).step(u[:10])            # compiled, cached
        t_nl = median_time(lambda: NonlinearHalfCarSimulator(v, elements, fs).step(u), repeats)
        t_lin = median_time(lambda: HalfCarSimulator(v, fs).step(u), repeats)
        sim = NonlinearHalfCarSimulator(v, elements, fs)
        _, ev = sim.step(u, return_events=True)
        lift = 1 - ev[:, [3, 9]].mean(axis=0)
        print(f'  {name:<44} nonlinear {n / t_nl / 1e6:5.2f} M samples/s, '
              f'linear {n / t_lin / 1e6:5.2f} M samples/s, nonlinear/linear {t_lin / t_nl:5.2f}')
        print(f'  {"":<44} engaged {sim.active_samples / n:6.1%} of samples, {sim.substeps} '
              f'sub-step(s), {sim.refined_substeps / n * 1e3:.1f} refined / 1000 samples, '
              f'lift-off {lift[0]:.1%} / {lift[1]:.1%}, unconverged {sim.unconverged_steps}')
        rows.append((name, n / t_nl, t_lin / t_nl))
    return rows


def compare(v, el, t, q1, q2, ref, k0, **options):
    """(state error, worst lift-off duration error, worst peak-load error) against ref."""
    ref_x, ref_loads = ref
    _, xs, ev = NonlinearHalfCarSimulator(v, el, 1 / (t[1] - t[0]), **options).step(
        np.column_stack([q1, q2]), return_states=True, return_events=True)
    xs, ev = xs[k0:], ev[k0:]
    state = (np.abs(xs - ref_x).max(axis=0) / np.abs(ref_x).max(axis=0)).max()
    dur = peak = 0.0
    for a in range(2):
        s0 = static_loads(v)[a] / (v.front_tire_stiffness, v.rear_tire_stiffness)[a]
        q = (q1, q2)[a][k0:]
        ours = zero_crossings(s0 + q - xs[:, 3 + a], t[k0:])
        theirs = zero_crossings(s0 + q - ref_x[:, 3 + a], t[k0:])
        dur = max(dur, abs((ours[1] - ours[0]) / (theirs[1] - theirs[0]) - 1))
        peak = max(peak, abs(ev[:, 6 * a].max() / ref_loads[:, a].max() - 1))
    return state, dur, peak


def accuracy():
    v, el = load_vehicle_model(FILE).vehicle, load_vehicle_model(FILE).elements
    print('\nRelative error against solve_ivp (Radau, rtol 1e-10, kink to kink), 40 km/h, '
          'file elements, defaults:')
    print(f'  {"case":<8} {"fs":>6} {"sub-steps":>9} {"state":>9} {"lift-off duration":>18} '
          f'{"peak load":>10}')
    refs = {}
    for shape in ('drop', 'bump'):
        for fs in (200.0, 500.0, 1000.0):
            t, q1, q2 = step_road(v.wheelbase, shape, fs)
            k0 = int(np.flatnonzero(q1)[0]) - 1
            reference = HalfCarReference(v, el)
            ref_x, _ = reference.ride(t[k0:], q1[k0:], q2[k0:], np.zeros(10))
            ref = (ref_x, reference.loads(t[k0:], ref_x, q1[k0:], q2[k0:]))
            refs[shape, fs] = (t, q1, q2, ref, k0)
            sub = NonlinearHalfCarSimulator(v, el, fs).substeps
            state, dur, peak = compare(v, el, t, q1, q2, ref, k0)
            print(f'  {shape:<8} {fs:6g} {sub:9d} {state:9.1e} {dur:18.1e} {peak:10.1e}')
    print('\nConvergence with the sub-step (10 cm drop, 500 Hz; 8 micro-steps at stiffness '
          'kinks):')
    print(f'  {"sub-step":>9} {"state":>9} {"lift-off duration":>18} {"peak load":>10}')
    t, q1, q2, ref, k0 = refs['drop', 500.0]
    for substep in (2e-3, 1e-3, 0.5e-3, 0.25e-3):
        state, dur, peak = compare(v, el, t, q1, q2, ref, k0, max_substep=substep)
        print(f'  {substep * 1e3:7.2f}ms {state:9.1e} {dur:18.1e} {peak:10.1e}')
    state, dur, peak = compare(v, el, t, q1, q2, ref, k0, micro_steps=1)
    print(f'  without refinement at the kinks (2 ms): {state:9.1e} {dur:18.1e} {peak:10.1e}')


if __name__ == '__main__':
    throughput()
    accuracy()
