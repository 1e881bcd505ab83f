"""Where a measured drive starts on the road profile it went over.

This is the one implementation that validation and the identification over the measured road share
(simulate the whole road, cross-correlate, warn when the match is poor; a fit's refined start in the
same terms).
"""

from __future__ import annotations

import dataclasses
import math
from typing import TYPE_CHECKING

import numpy as np

from .measured_drive import CHANNELS, MeasuredDrive

if TYPE_CHECKING:
    from halfcar_model.ride import Drive

#: Below this mean normalised cross-correlation the drive hardly matches the road: reported.
LOW_CORRELATION = 0.5


@dataclasses.dataclass(frozen=True)
class Start:
    """Where a drive starts on the profile.

    The simulation over the whole road matches the drive best ``lag`` samples (+ ``fraction``,
    parabolic refinement) after its own start. ``front_start_m``: the front wheel's distance from
    the profile's first point at the drive's first sample; ``start_offset_m``: the rear wheel's (0:
    the rear wheel on the profile's first point, as the suite's drives start). ``correlation``: the
    mean normalised cross-correlation of the channels at the lag (1 = identical shape).
    """

    lag: int
    fraction: float
    correlation: float
    front_start_m: float
    start_offset_m: float

    @classmethod
    def at(cls, vehicle, speed: float, fs: float, lag: int, fraction: float, correlation: float) -> Start:
        """Return the start ``lag + fraction`` samples after the drive's own (``speed`` m/s, ``fs`` Hz)."""
        from halfcar_model.ride import first_ride_index

        front = (first_ride_index(vehicle, speed, fs) + lag + fraction) * (speed / fs)
        return cls(lag, fraction, float(correlation), float(front), float(front - vehicle.wheelbase))

    def moved_to(self, vehicle, speed: float, fs: float, front_start_m: float) -> Start:
        """Return the start moved to the front wheel at ``front_start_m`` (m).

        This is a fit's sub-sample realignment: lag and fraction of a sample from there, the
        correlation as found.
        """
        from halfcar_model.ride import first_ride_index

        exact = front_start_m / (speed / fs) - first_ride_index(vehicle, speed, fs)
        lag = int(round(exact))
        return dataclasses.replace(self, lag=lag, fraction=float(exact - lag), front_start_m=front_start_m,
                                   start_offset_m=front_start_m - float(vehicle.wheelbase))

    def as_dict(self) -> dict:
        """Return the start's fields as a dict."""
        return dataclasses.asdict(self)


def simulate_over(vehicle, road, drive: MeasuredDrive) -> Drive:
    """Return the ride of ``vehicle`` over the whole ``road`` at the drive's speed and rate.

    ``road`` is a processed profile; raises ValueError (one line) when the road is shorter than the
    drive.
    """
    from halfcar_model.ride import drive as drive_over

    sim = drive_over(vehicle, road, drive.speed, drive.fs)
    if sim.ride.t.size < drive.samples:
        raise ValueError(
            f'{road.info.get("source", "the road")}: the road ({road.length_m:g} m, '
            f'{sim.ride.t.size / drive.fs:.4g} s at {drive.speed_kmh:.4g} km/h after the '
            f'wheelbase) is shorter than the drive {drive.path} ({drive.duration_s:.4g} s, '
            f'{drive.duration_s * drive.speed:.4g} m)'
        )
    return sim


def find_start(drive: MeasuredDrive, simulated: dict, vehicle) -> Start:
    """Return the offset of the drive on the profile.

    It is the lag that maximises the mean over the channels of the normalised cross-correlation
    between the measured accelerations and the simulated ones (``simulated``: model output name ->
    the ride over the whole road, see :func:`simulate_over`).
    """
    import scipy.signal

    n = drive.samples
    score = 0.0
    for name in drive.channels:
        a = drive.accel[name]
        b = np.asarray(simulated[CHANNELS[name][0]], dtype=float)
        b = b - b.mean()
        cross = scipy.signal.correlate(b, a, mode='valid', method='fft')
        energy = np.concatenate(([0.0], np.cumsum(b * b)))
        local = np.sqrt(np.maximum(energy[n:] - energy[:-n], 1e-300))
        score = score + cross / (local * max(np.linalg.norm(a), 1e-300))
    score = np.asarray(score) / len(drive.channels)
    lag = int(np.argmax(score))
    fraction = 0.0
    if 0 < lag < score.size - 1:
        s0, s1, s2 = score[lag - 1], score[lag], score[lag + 1]
        curvature = s0 - 2 * s1 + s2
        if curvature < 0:
            fraction = float(np.clip(0.5 * (s0 - s2) / curvature, -0.5, 0.5))
    return Start.at(vehicle, drive.speed, drive.fs, lag, fraction, float(score[lag]))


def front_input(road, speed: float, fs: float, front_start_m: float, samples: int, history: int):
    """Return the road under the front wheel for a drive starting at ``front_start_m``.

    ``front_start_m`` is the front wheel's distance (m) from the profile's first point; the result
    is ``(q, K)``, ``q`` holding up to ``history`` samples before the drive (as many as the road
    has, K) and the drive's ``samples`` (m, :func:`road_profile.wheel_inputs.front_wheel_input`).
    """
    from road_profile.wheel_inputs import front_wheel_input

    step = speed / fs
    length = road.length_m
    on_road = int(math.floor((length - front_start_m) / step + 1e-9)) + 1
    if on_road < samples - 2:
        raise ValueError(
            f'{road.info.get("source", "the road")}: the drive runs '
            f'{front_start_m + (samples - 1) * step - length:.3g} m past the end of the road'
        )
    back = max(0, min(int(history), int(math.floor(front_start_m / step + 1e-9))))
    x0 = float(road.distance[0])
    inside = min(samples, on_road)
    q = front_wheel_input(
        road.distance,
        road.elevation,
        speed,
        fs,
        n_samples=back + inside,
        start_m=x0 + front_start_m - back * step,
    )
    if inside < samples:  # a sample or two past the end (a refined start): held
        q = np.concatenate((q, np.full(samples - inside, q[-1])))
    return q, back


def locate(drive: MeasuredDrive, vehicle, road) -> tuple[Drive, Start, list[str]]:
    """Simulate ``vehicle`` over the whole ``road`` and find where the drive starts on it.

    The ride is at the drive's speed; the result is (the simulated drive, the start, a warning when
    the drive matches the road poorly: the wrong road, or a wrong speed).
    """
    sim = simulate_over(vehicle, road, drive)
    start = find_start(drive, sim.ride.outputs, vehicle)
    warnings = []
    if start.correlation < LOW_CORRELATION:
        warnings.append(
            f'{drive.path}: the drive matches the road poorly (correlation '
            f'{start.correlation:.2f}): is it the road driven, and the speed right?'
        )
    return sim, start, warnings
