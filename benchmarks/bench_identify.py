"""``identify`` on three 60 s drives (issue 14: under 10 s here), against fits that evaluate the
candidates one at a time, side by side in one run (medians).

The drives: a perturbed vehicle (front stiffness -15 %, rear damping +20 %) over the shipped
measured road at 20, 25 and 30 km/h for 60 s each, seat and body IMUs at 200 Hz with 0.05 m/s^2
noise, written as bags with the project's writer.

- identify (the anchor of the target): reading the three bags, the start search, and the
  batched output-error fit of :func:`ride_analysis.output_error.identify`, end to end;
- scipy, one candidate at a time: :func:`scipy.optimize.least_squares` (trf, 2-point Jacobian)
  on the same residuals, each evaluation one vehicle (what the batched Jacobian does in one call);
- time domain, one candidate at a time: least_squares on time-history residuals from the
  suite's simulation (:func:`halfcar_model.simulate.simulate`) of each candidate over the same
  road input, the fit a user would write first (band-limited by the same W: none; mean removed).

Road-free (issue 24): the same perturbed vehicle over synthetic roads of classes B, C, D at 20,
25 and 30 km/h, 60 s each, the body, seat and hub IMUs at 200 Hz (noise on every channel, +-1 %
gains), written as bags; the road is not given.

- road-free identify: reading the bags and :func:`ride_analysis.roadfree.identify_road_free` end
  to end, per drive;
- least squares of the same output error (scipy least_squares, one candidate per call; what an
  H1 transmissibility fit amounts to): its time, and its bias under the input noise.
"""

from __future__ import annotations

from pathlib import Path
import statistics
import sys
import tempfile
import time

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'src' / 'ridecomfort' / 'test'))

from halfcar_model.vehicle import SUSPENSION_NAMES, default_vehicle  # noqa: E402
from road_profile.measured import default_measured_road  # noqa: E402
from road_profile.roads import parse_road  # noqa: E402

SPEEDS_KMH = (20.0, 25.0, 30.0)
DURATION_S = 60.0
TARGET_S = 10.0


def make_bags(root: Path) -> list[Path]:
    import test_validate_identify as t

    return [
        t.write_bag(
            root / f'drive_{v:g}',
            t.accelerations(t.perturbed(), v, t.NOISE, seed=i, duration=DURATION_S),
            v,
        )
        for i, v in enumerate(SPEEDS_KMH)
    ]


def run_identify(bags):
    from ride_analysis.measured_drive import load_road, read_drive
    from ride_analysis.output_error import identify

    road = load_road(parse_road(str(default_measured_road())))
    drives = [read_drive(b) for b in bags]
    return identify(default_vehicle(), road, drives)


def prepared(bags):
    """The identify problem as identify builds it (start search and DriveFits), for the anchors."""
    from ride_analysis import output_error as ident
    from ride_analysis.drive_start import find_start, simulate_over
    from ride_analysis.measured_drive import load_road, read_drive

    road = load_road(parse_road(str(default_measured_road())))
    v = default_vehicle()
    drives = [read_drive(b) for b in bags]
    fits = []
    for d in drives:
        start = find_start(d, simulate_over(v, road, d).ride.outputs, v)
        fits.append(ident.DriveFit(d, road, start.front_start_m, ident.FIT_BAND, d.channels, v))
    return road, drives, fits, ident._OutputError(v, SUSPENSION_NAMES, fits)


def batched_fit(problem):
    """identify's first round: Levenberg-Marquardt, a Jacobian one batched evaluation per drive."""
    from ride_analysis import least_squares as ident

    x0 = np.zeros(len(SUSPENSION_NAMES) + len(problem.fits))
    bounds = (np.full(x0.size, -3.0), np.full(x0.size, 3.0))
    return ident.levenberg_marquardt(problem.residuals, problem.jacobian, x0, bounds)[0]


def scipy_one_at_a_time(problem):
    """The same residuals and start, scipy's trust-region fit: one candidate per evaluation."""
    from scipy.optimize import least_squares

    x0 = np.zeros(len(SUSPENSION_NAMES) + len(problem.fits))
    return least_squares(
        problem.residuals,
        x0,
        method='trf',
        jac='2-point',
        diff_step=1e-6,
        xtol=1e-10,
        ftol=1e-12,
        gtol=1e-12,
    ).x


def time_domain_one_at_a_time(road, drives, fits):
    """Residuals: measured minus simulated time histories (each candidate simulated on its own)."""
    from scipy.optimize import least_squares

    from halfcar_model.simulate import simulate

    v0 = default_vehicle()
    cases = []
    for d, fit in zip(drives, fits):
        from ride_analysis.drive_start import front_input

        back = int(np.floor(fit.front_start_m / (d.speed / d.fs) + 1e-9))
        q, k = front_input(road, d.speed, d.fs, fit.front_start_m, fit.n, back)
        skip = k - int(np.ceil(v0.wheelbase * d.fs / d.speed))
        cases.append((d, q[max(skip, 0) :], k - max(skip, 0), fit.n))

    def residuals(x):
        v = v0.replace(
            **{n: getattr(v0, n) * np.exp(x[i]) for i, n in enumerate(SUSPENSION_NAMES)}
        )
        out = []
        for d, q, k, n in cases:
            ride = simulate(v, q, d.fs, d.speed)
            start = k - (q.size - ride.t.size)
            for c, name in (
                ('seat', 'seat_accel'),
                ('front_body', 'front_body_accel'),
                ('rear_body', 'rear_body_accel'),
            ):
                y = ride.outputs[name][start : start + n]
                out.append(d.accel[c][:n] - (y - y.mean()))
        return np.concatenate(out)

    return least_squares(residuals, np.zeros(4), method='trf', jac='2-point', diff_step=1e-6).x


def errors(values: dict) -> dict:
    import test_validate_identify as t

    truth = t.perturbed()
    return {n: 100 * (values[n] / getattr(truth, n) - 1) for n in SUSPENSION_NAMES}


def make_road_free_bags(root: Path) -> list[Path]:
    import test_roadfree as t
    import test_validate_identify as v

    from ride_analysis.drive_bags import simulated_drive, write_drive_bag

    gains = t.gain_errors(3)
    return [
        write_drive_bag(root / f'free_{road}{kmh:g}',
                        simulated_drive(v.perturbed(), road, kmh, 200.0, DURATION_S, seed=i,
                                        gains=gains))
        for i, (road, kmh) in enumerate(zip('BCD', SPEEDS_KMH))
    ]


def run_road_free(bags):
    from ride_analysis.roadfree import identify_road_free
    from ride_analysis.wheel_drive import read_wheel_drive

    return identify_road_free(default_vehicle(), [read_wheel_drive(b) for b in bags])


def least_squares_road_free(bags):
    """The plain least-squares fit of the same output error, one candidate per evaluation."""
    from scipy.optimize import least_squares

    from ride_analysis.roadfree import RoadFreeFit
    from ride_analysis.wheel_drive import read_wheel_drive

    fits = [RoadFreeFit(read_wheel_drive(b), (0.5, 30.0)) for b in bags]
    v0 = default_vehicle()

    def residual(x):
        v = v0.replace(**{n: getattr(v0, n) * np.exp(a) for n, a in zip(SUSPENSION_NAMES, x)})
        e = np.concatenate([(f.errors(v, {})[0] / np.abs(f.Y).std(axis=1, keepdims=True)).ravel()
                            for f in fits])
        return np.concatenate((e.real, e.imag))

    x = least_squares(residual, np.zeros(4), method='trf', jac='2-point', diff_step=1e-6).x
    return {n: getattr(v0, n) * float(np.exp(a)) for n, a in zip(SUSPENSION_NAMES, x)}


def road_free_section(tmp: Path) -> None:
    bags = make_road_free_bags(tmp)
    run_road_free(bags)  # warm-up
    times, result = [], None
    for _ in range(3):
        t0 = time.perf_counter()
        result = run_road_free(bags)
        times.append(time.perf_counter() - t0)
    ours = statistics.median(times)
    t0 = time.perf_counter()
    ls = least_squares_road_free(bags)
    t_ls = time.perf_counter() - t0
    fit = result.timing_s['fit_s'] + result.timing_s['intervals_s']
    print(f'road-free identify, {len(bags)} drives x {DURATION_S:g} s at 200 Hz (classes B, C, D '
          f'at 20, 25, 30 km/h; the road not given), end to end: median {ours:.2f} s of '
          f'{len(times)} ({", ".join(f"{t:.2f}" for t in times)}): {ours / len(bags):.2f} s per '
          f'drive ({fit / len(bags):.2f} s fit and intervals, the rest reading the bags); '
          f'{result.iterations} iterations, {result.evaluations} candidate evaluations')
    print(f'  least squares of the same output error, one candidate per call: {t_ls:.2f} s '
          f'({t_ls / ours:.1f}x road-free end to end)')
    print('errors against the true values [%]:')
    for label, values in (('road-free identify', result.identified),
                          ('least squares (biased)', ls)):
        print(f'  {label:<24}' + '  '.join(f'{n} {e:+.2f}' for n, e in errors(values).items()))


def main() -> int:
    with tempfile.TemporaryDirectory() as tmp:
        road_free_section(Path(tmp))
        bags = make_bags(Path(tmp))
        run_identify(bags)  # warm-up: imports, first calls
        times, result = [], None
        for _ in range(3):
            t0 = time.perf_counter()
            result = run_identify(bags)
            times.append(time.perf_counter() - t0)
        ours = statistics.median(times)
        road, drives, fits, problem = prepared(bags)
        t_batched, t_scipy = [], []
        for _ in range(3):
            t0 = time.perf_counter()
            x_batched = batched_fit(problem)
            t_batched.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            x_scipy = scipy_one_at_a_time(problem)
            t_scipy.append(time.perf_counter() - t0)
        t_batched, t_scipy = statistics.median(t_batched), statistics.median(t_scipy)
        t0 = time.perf_counter()
        x_td = time_domain_one_at_a_time(road, drives, fits)
        t_td = time.perf_counter() - t0
    v0 = default_vehicle()

    def as_values(x):
        return {n: getattr(v0, n) * float(np.exp(x[i])) for i, n in enumerate(SUSPENSION_NAMES)}

    print(
        f'identify, 3 drives x {DURATION_S:g} s at 200 Hz (20, 25, 30 km/h), end to end: median '
        f'{ours:.2f} s '
        f'of {len(times)} ({", ".join(f"{t:.2f}" for t in times)}); target < {TARGET_S:g} s: '
        f'{"met" if ours < TARGET_S else "NOT met"}'
    )
    timing = ', '.join(f'{k} {v:.2f} s' for k, v in result.timing_s.items())
    print(
        f'  {result.iterations} iterations in {result.rounds} rounds, '
        f'{result.evaluations} candidate '
        f'evaluations; {timing} (last run)'
    )
    print("one fit on the prepared drives (identify's first round), medians of 3:")
    print(f'  batched Levenberg-Marquardt: {t_batched:.3f} s')
    print(
        f'  scipy least_squares, one candidate per call, same residuals: {t_scipy:.3f} s '
        f'({t_scipy / t_batched:.1f}x the batched fit)'
    )
    print(
        '  time-domain output error, one simulation per candidate (scipy least_squares): '
        f'{t_td:.2f} s '
        f'({t_td / t_batched:.1f}x the batched fit)'
    )
    print('errors against the true values [%]:')
    for label, values in (
        ('identify (all rounds)', result.identified),
        ('batched, first round', as_values(x_batched)),
        ('scipy, same residuals', as_values(x_scipy)),
        ('time domain', as_values(x_td)),
    ):
        print(f'  {label:<24}' + '  '.join(f'{n} {e:+.2f}' for n, e in errors(values).items()))
    return 0


if __name__ == '__main__':
    sys.exit(main())
