"""Driving a vehicle over a road.

The time-domain pipeline the CLI, the report, the speed sweep and the studies share.

:func:`drive` takes the road as the user names it (a synthetic ISO 8608 class, synthesised as
long as the ride needs at spacing v / fs, one road sample per time step, or a processed profile
:class:`~road_profile.roads.Road`), reads it under the front wheel, lets the rear wheel see it
one wheelbase later and simulates the ride (:func:`halfcar_model.simulate.simulate`); the
ride starts at rest in static equilibrium on the road with both wheels on it (t = 0 is the
first front-road sample that has a rear partner).

With nonlinear elements (``elements``, :mod:`halfcar_model.elements`) the ride is the nonlinear
model's (:func:`halfcar_model.nonlinear.simulate_nonlinear`: tyres that lift off, stops, damper
and spring tables; the ride then also has the event signals), optionally with the linear
model's ride over the same road beside it (``linear=True``: the estimate a linear study makes).
Without elements, or with none present, it is the linear model's, bit for bit.
"""

from __future__ import annotations

import dataclasses
import math
from typing import TYPE_CHECKING, Any

from ride_common.argument_error import ArgumentError
from ride_common.units import to_kmh
from road_profile.roads import DEFAULT_SEED, Road, RoadSource, synthetic_road
from road_profile.wheel_inputs import TransportDelay, delay_samples, front_wheel_input

from .vehicle import Vehicle

if TYPE_CHECKING:                  # the simulation (scipy.signal) is imported when a ride is driven
    import numpy as np

    from .simulate import Ride

#: Ride length on a synthetic road when none is given, s.
DEFAULT_ISO_DURATION_S = 60.0
#: Most samples of one ride: each sample holds every output, the inputs and the time (about
#: 120 bytes), so this bounds a ride at a few GB before anything is allocated.
MAX_RIDE_SAMPLES = 20_000_000


@dataclasses.dataclass(frozen=True)
class Drive:
    """A ride and the road it drove (for a synthetic road: the road as generated)."""

    ride: Ride
    road: Road
    speed: float                    # m/s
    #: the linear model's ride over the same road, when asked for (``drive(..., linear=True)``);
    #: the ride itself when the model is linear
    linear_ride: Ride | None = None

    @property
    def nonlinear(self) -> bool:
        """Whether the ride is the nonlinear model's (it has ``events``)."""
        return hasattr(self.ride, 'events')


class RideArgumentError(ArgumentError):
    """A ride its arguments cannot make.

    ``arguments``: the names of the arguments the message names (``duration_s``); a command line shows
    its own flags for them instead.
    """


def ride_samples(duration_s: float, fs: float) -> int:
    """Return the samples of a ride of ``duration_s`` at ``fs``; at least 2, at most MAX_RIDE_SAMPLES."""
    if not (math.isfinite(duration_s) and duration_s > 0):
        raise ValueError(f'the ride duration must be > 0 s, got {duration_s!r}')
    n = int(round(duration_s * fs))
    if n < 2:
        raise ValueError(f'a ride of {duration_s:g} s at {fs:g} Hz has {n} samples: it needs at least 2')
    _check_size(n, fs)
    return n


def _check_size(n: int, fs: float, hint: str = '', arguments=()) -> None:
    if n > MAX_RIDE_SAMPLES:
        raise RideArgumentError(f'a ride of {n:,} samples ({n / fs:.4g} s at {fs:g} Hz) is more than the '
                                f'{MAX_RIDE_SAMPLES:,} one run holds; ride a shorter time or at a lower '
                                f'rate{hint}', arguments)


def first_ride_index(vehicle: Vehicle, speed: float, fs: float) -> int:
    """Index of the first front-road sample with a rear partner (the road before it only feeds the rear wheel)."""
    return TransportDelay(delay_samples(vehicle.wheelbase, speed, fs)).first_index


def drive(vehicle: Vehicle, road: Road | RoadSource | str, speed: float, fs: float,
          duration_s: float | None = None, *, seed: int = DEFAULT_SEED, method: str = 'spectral',
          envelope_m: float | None = None, elements=None, linear: bool = False) -> Drive:
    """Ride ``vehicle`` at ``speed`` (m/s) over ``road``, sampled at ``fs`` (Hz).

    ``road``: a :class:`~road_profile.roads.Road` (a processed profile: the whole road minus the
    wheelbase unless ``duration_s`` asks for less), or an ISO 8608 class (``'C'``, or a
    :class:`~road_profile.roads.RoadSource` of kind 'iso'): synthesised from ``seed`` with
    ``method`` (and tyre enveloping over ``envelope_m``), as long as the ride (default
    :data:`DEFAULT_ISO_DURATION_S`) plus the wheelbase.

    ``elements``: the vehicle's :class:`~halfcar_model.elements.NonlinearElements`; when one is
    present the ride is the nonlinear model's (a :class:`~halfcar_model.nonlinear.NonlinearRide`).
    ``linear``: also ride the linear model over the same road (``Drive.linear_ride``).
    """
    road, q_front = front_road_input(vehicle, road, speed, fs, duration_s, seed=seed,
                                     method=method, envelope_m=envelope_m)
    from .simulate import simulate
    if elements is None or elements.is_linear:
        ride = simulate(vehicle, q_front, fs, speed)
        return Drive(ride, road, float(speed), ride if linear else None)
    from .nonlinear import simulate_nonlinear
    return Drive(simulate_nonlinear(vehicle, elements, q_front, fs, speed), road, float(speed),
                 simulate(vehicle, q_front, fs, speed) if linear else None)


def front_road_input(vehicle: Vehicle, road: Road | RoadSource | str, speed: float, fs: float,
                     duration_s: float | None = None, *, seed: int = DEFAULT_SEED,
                     method: str = 'spectral', envelope_m: float | None = None) -> tuple[Road, np.ndarray]:
    """Return (the road driven, the front wheel's input q_front (m) at ``fs``) of :func:`drive` (same arguments).

    The samples from the first that only feeds the rear wheel, so that
    :func:`road_profile.wheel_inputs.wheel_input_pair` gives the ride's wheel inputs.
    """
    if not (math.isfinite(speed) and speed > 0):
        raise ValueError(f'speed must be > 0 m/s, got {speed!r}')
    if not (math.isfinite(fs) and fs > 0):
        raise ValueError(f'the sample rate must be > 0 Hz, got {fs!r}')
    first = first_ride_index(vehicle, speed, fs)
    if isinstance(road, (str, RoadSource)):
        name = road.what if isinstance(road, RoadSource) else road
        if isinstance(road, RoadSource) and road.kind != 'iso':
            raise ValueError(f'{road.text}: read a profile file with road_profile.roads.profile_road first')
        n_ride = ride_samples(DEFAULT_ISO_DURATION_S if duration_s is None else duration_s, fs)
        road = synthetic_road(name, first + n_ride, speed / fs, seed, method, envelope_m)
    else:
        length = road.length_m
        available = int(math.floor(length * fs / speed + 1e-9)) + 1 - first
        if available < 2:
            raise ValueError(f'{road.info.get("source", "the road")}: the road ({length:g} m) is not longer '
                             f'than the wheelbase ({vehicle.wheelbase:g} m): no sample has both wheels on it')
        if duration_s is None:
            _check_size(available, fs, ' (duration_s; are the distances in mm? name the column distance_mm)',
                        ('duration_s',))
            n_ride = available
        else:
            n_ride = ride_samples(duration_s, fs)
            if n_ride > available:
                raise ValueError(f'{road.info.get("source", "the road")}: the road ({length:g} m) lasts '
                                 f'{available / fs:.4g} s at {to_kmh(speed):g} km/h (after the wheelbase), '
                                 f'less than the {duration_s:g} s asked for')
    q_front = front_wheel_input(road.distance, road.elevation, speed, fs, n_samples=first + n_ride)
    return road, q_front


def column_name(name: str, unit: str) -> str:
    """Return a signal's column in a ride file: its name and unit (``seat_accel_m_s2``; relative: bare)."""
    suffix = {'1': ''}.get(unit, '_' + unit.replace('/', '_').replace('^', ''))
    return name + suffix


def write_drive(out, drive: Drive, file_format: str = 'csv') -> None:
    """Write the ride's time series and the road driven into directory ``out``.

    This is the file layout of ``ridecomfort simulate --out``: ``ride.csv`` (or ``ride.npz`` with
    ``file_format`` 'npz'): time ``t_s``, the wheel inputs ``q_front_m``, ``q_rear_m``, every model
    output and a nonlinear ride's event signals, the unit in the column name; ``road.csv``
    (``distance_m,elevation_m``).
    """
    from pathlib import Path

    import numpy as np

    from road_profile.measured import write_profile

    from .matrices import OUTPUTS
    out = Path(out)
    ride = drive.ride
    out.mkdir(parents=True, exist_ok=True)
    columns = {'t_s': ride.t, 'q_front_m': ride.q_front, 'q_rear_m': ride.q_rear}
    columns.update({column_name(name, OUTPUTS[name]): ride.outputs[name] for name in OUTPUTS})
    events: dict[str, np.ndarray] = getattr(ride, 'events', {})     # a nonlinear ride's (Drive.nonlinear)
    if events:
        from .nonlinear import EVENT_SIGNALS
        columns.update({column_name(name, EVENT_SIGNALS[name.split('_', 1)[1]]): signal
                        for name, signal in events.items()})
    if file_format == 'npz':
        arrays: dict[str, Any] = {'fs_hz': ride.fs, **columns}
        np.savez(out / 'ride.npz', **arrays)
    else:
        np.savetxt(out / 'ride.csv', np.column_stack(list(columns.values())), fmt='%.9e', delimiter=',',
                   header=','.join(columns), comments='')
    write_profile(out / 'road.csv', drive.road.distance, drive.road.elevation)
