"""Where a drive starts on its road: the lag found and the front wheel's position say the same
thing (the positions written out from the rear-wheel delay and the sample spacing)."""

import pytest

from halfcar_model.ride import first_ride_index
from halfcar_model.vehicle import default_vehicle
from ride_analysis.drive_start import Start


def test_the_lag_and_the_front_wheel_position_agree():
    vehicle, speed, fs = default_vehicle(), 30.0 / 3.6, 200.0
    step = speed / fs
    start = Start.at(vehicle, speed, fs, 37, 0.25, 0.9)
    # the front wheel is first_ride_index samples ahead of the rear one on the profile
    front = (first_ride_index(vehicle, speed, fs) + 37.25) * step
    assert start.front_start_m == pytest.approx(front, rel=1e-12)
    assert start.start_offset_m == pytest.approx(front - vehicle.wheelbase, rel=1e-12)
    # a fit's realignment by 0.6 samples: the nearest lag and the fraction left over
    moved = start.moved_to(vehicle, speed, fs, front + 0.6 * step)
    assert moved.lag == 38 and moved.fraction == pytest.approx(-0.15, abs=1e-9)
    assert moved.correlation == 0.9 and moved.front_start_m == pytest.approx(front + 0.6 * step)
    assert Start.at(vehicle, speed, fs, moved.lag, moved.fraction, 0.9).front_start_m == pytest.approx(
        moved.front_start_m, rel=1e-12)
