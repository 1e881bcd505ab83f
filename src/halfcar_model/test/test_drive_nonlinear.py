"""``ride.drive`` with nonlinear elements: the linear path unchanged, elements that never engage
equal to the linear model, the model override of the vehicle file, and the stop law that
``bag analyze`` applies to a recorded deflection against the simulation's own stop force."""

from pathlib import Path

import numpy as np
import pytest

from halfcar_model.elements import (
    TIRE_LIFT_OFF_ONLY,
    AxleElements,
    NonlinearElements,
    nonlinear_model_elements,
    stop_force,
)
from halfcar_model.errors import VehicleFileError
from halfcar_model.matrices import OUTPUT_NAMES
from halfcar_model.ride import drive, front_road_input
from halfcar_model.simulate import simulate
from halfcar_model.vehicle import load_vehicle, load_vehicle_model
from road_profile.wheel_inputs import wheel_input_pair

ROOT = Path(__file__).resolve().parents[3]
NONLINEAR_FILE = ROOT / 'config' / 'emorv_nonlinear.yaml'
FS, SPEED = 500.0, 30 / 3.6

#: Elements present on both axles that a class C road at 30 km/h never engages: tyres that
#: could lift off (the dynamic load stays far above -G) and stops 0.5 m away.
FAR = AxleElements(tire_lift_off=True, bump_stop_travel=0.5, bump_stop_stiffness=50000.0,
                   rebound_stop_travel=0.5, rebound_stop_stiffness=150000.0)


def test_without_elements_drive_is_the_linear_simulation_bit_for_bit():
    v = load_vehicle()
    plain = drive(v, 'C', SPEED, FS, 10.0)
    for elements in (None, NonlinearElements()):
        d = drive(v, 'C', SPEED, FS, 10.0, elements=elements, linear=True)
        assert not d.nonlinear and d.linear_ride is d.ride
        for name in OUTPUT_NAMES:
            np.testing.assert_array_equal(d.ride.outputs[name], plain.ride.outputs[name])
    # the road part is front_road_input, the ride the linear simulation of it
    road, q_front = front_road_input(v, 'C', SPEED, FS, 10.0)
    np.testing.assert_array_equal(road.elevation, plain.road.elevation)
    ride = simulate(v, q_front, FS, SPEED)
    for name in OUTPUT_NAMES:
        np.testing.assert_array_equal(ride.outputs[name], plain.ride.outputs[name])


def test_elements_that_never_engage_give_the_linear_model_through_drive():
    v = load_vehicle()
    d = drive(v, 'C', SPEED, FS, 20.0, elements=NonlinearElements(FAR, FAR), linear=True)
    assert d.nonlinear and d.linear_ride is not d.ride
    ev = d.ride.events
    for axle in ('front', 'rear'):
        assert (ev[f'{axle}_tire_contact'] == 1).all() and (ev[f'{axle}_stop_force'] == 0).all()
    for name in OUTPUT_NAMES:
        y, ref = d.ride.outputs[name], d.linear_ride.outputs[name]
        assert np.max(np.abs(y - ref)) <= 1e-9 * np.max(np.abs(ref)), name
    q1, q2 = wheel_input_pair(front_road_input(v, 'C', SPEED, FS, 20.0)[1], FS, v.wheelbase, SPEED)
    np.testing.assert_array_equal(d.ride.q_front, q1)
    np.testing.assert_array_equal(d.ride.q_rear, q2)


def test_the_stop_law_on_the_deflection_is_the_simulations_stop_force():
    model = load_vehicle_model(NONLINEAR_FILE)
    d = drive(model.vehicle, 'E', 40 / 3.6, FS, 20.0, elements=model.elements)
    for axle in ('front', 'rear'):
        simulated = d.ride.events[f'{axle}_stop_force']
        assert (simulated < 0).any() and (simulated > 0).any()      # both stops touched
        law = stop_force(model.elements.axle(axle), d.ride.outputs[f'{axle}_deflection'])
        assert np.max(np.abs(law - simulated)) <= 1e-9 * np.max(np.abs(simulated))
        np.testing.assert_array_equal(law != 0, simulated != 0)


def test_the_stop_law_by_hand():
    e = AxleElements(bump_stop_travel=0.06, bump_stop_stiffness=50000.0,
                     bump_stop_progression=1.5e6, rebound_stop_travel=0.07,
                     rebound_stop_stiffness=150000.0)
    # the file's comment: 1.6 kN at 20 mm of bump stop compression, 4.4 kN at 40 mm
    np.testing.assert_allclose(stop_force(e, [-0.08, -0.10, 0.0, 0.065, 0.08]),
                               [-1600.0, -4400.0, 0.0, 0.0, 1500.0], rtol=1e-12)
    np.testing.assert_array_equal(stop_force(AxleElements(), [-1.0, 1.0]), [0.0, 0.0])


def test_the_model_override_of_the_vehicle_file(tmp_path):
    text = NONLINEAR_FILE.read_text(encoding='utf-8').replace('model: nonlinear', 'model: linear')
    linear_file = tmp_path / 'linear.yaml'
    linear_file.write_text(text, encoding='utf-8')
    assert load_vehicle_model(linear_file).elements is None
    forced = load_vehicle_model(linear_file, model='nonlinear')
    assert forced.elements == load_vehicle_model(NONLINEAR_FILE).elements
    assert load_vehicle_model(NONLINEAR_FILE, model='linear').elements is None
    # a file without elements: nothing present; the nonlinear model then has tyres that lift off
    bare = load_vehicle_model(ROOT / 'config' / 'emorv.yaml', model='nonlinear').elements
    assert bare.is_linear and nonlinear_model_elements(bare) == TIRE_LIFT_OFF_ONLY
    assert load_vehicle_model(None, model='nonlinear').elements.is_linear
    # a bad model key in the file is still reported, whatever the override
    bad = tmp_path / 'bad.yaml'
    bad.write_text(text.replace('model: linear', 'model: nonlinaer'), encoding='utf-8')
    with pytest.raises(VehicleFileError, match='vehicle.model'):
        load_vehicle_model(bad, model='nonlinear')
    with pytest.raises(ValueError, match='model'):
        load_vehicle_model(NONLINEAR_FILE, model='quadratic')
