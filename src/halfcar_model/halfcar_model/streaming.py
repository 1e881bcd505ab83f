"""A ride fed block by block: road under the front wheel in, vehicle response out.

What the vehicle node does with each road block, without ROS: the rear wheel gets the same
road one wheelbase later (:class:`road_profile.wheel_inputs.TransportDelay`), the model steps
over the block (:class:`halfcar_model.simulate.HalfCarSimulator`, or the nonlinear simulator
when the vehicle has elements: :func:`halfcar_model.nonlinear.simulator_for`), and a change of
vehicle parameters takes effect on the next block, continuing from the current physical
state. Fed the same road, it gives exactly :func:`halfcar_model.simulate.simulate`. Each block
also carries the per-axle signals (:mod:`halfcar_model.axles`) with the simulator's
conventions, so a node only has to put them into messages.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from road_profile.wheel_inputs import TransportDelay, delay_samples

from .axles import axle_signals, road_rate
from .matrices import OUTPUT_NAMES
from .simulate import HalfCarSimulator
from .vehicle import Vehicle


@dataclasses.dataclass
class RideBlock:
    """Outputs for the front-road samples that have both wheels on the road."""

    t: np.ndarray                  # stamps of those front samples, s
    q_front: np.ndarray            # road under the front wheel, m
    q_rear: np.ndarray             # road under the rear wheel, m
    outputs: dict[str, np.ndarray]
    states: np.ndarray             # physical [q, qdot], (N, 10)
    axles: dict = dataclasses.field(default_factory=dict)   # axle -> signal -> array
    distance: np.ndarray | None = None    # road distance under the front wheel, m

    def __len__(self):
        return self.t.size


def _simulator(vehicle: Vehicle, fs: float, elements):
    if elements is None or elements.is_linear:
        return HalfCarSimulator(vehicle, fs)
    from .nonlinear import NonlinearHalfCarSimulator  # numba: imported when it is needed
    return NonlinearHalfCarSimulator(vehicle, elements, fs)


class StreamingRide:
    """One ride at a fixed sample rate ``fs`` (Hz) and ``speed`` (m/s).

    ``elements``: the vehicle's nonlinear elements (None: the linear model).
    """

    def __init__(self, vehicle: Vehicle, fs: float, speed: float, elements=None):
        self.vehicle, self.fs, self.speed, self.elements = vehicle, float(fs), float(speed), elements
        self._delay = TransportDelay(delay_samples(vehicle.wheelbase, speed, fs))
        self._sim = _simulator(vehicle, fs, elements)
        self._t_history = np.empty(0)
        self._last_state = None
        self._last_input = None          # road under the wheels at the last output sample

    @property
    def samples_in(self) -> int:
        """Front road samples taken in so far (the transport delay counts them)."""
        return self._delay.samples_in

    @property
    def nonlinear(self) -> bool:
        """Whether the ride runs the nonlinear model."""
        return not isinstance(self._sim, HalfCarSimulator)

    def set_vehicle(self, vehicle: Vehicle, elements=None) -> None:
        """Take new parameters (and elements) from the next block on; the physical state carries over.

        The wheelbase is part of the road geometry and cannot change within a ride.
        """
        if abs(vehicle.wheelbase - self.vehicle.wheelbase) > 1e-12:
            raise ValueError('the wheelbase cannot change during a ride (reset the ride)')
        previous = self._sim
        self.vehicle, self.elements = vehicle, elements
        self._sim = _simulator(vehicle, self.fs, elements)
        if previous.started:
            self._sim.resume(previous.last_input, self._last_state)

    def push(self, t, q_front, distance=None) -> RideBlock:
        """Feed front-wheel samples (stamps t in s, elevation in m, optionally the road distance in m).

        Get the outputs for the samples that now have a rear partner.
        """
        t = np.asarray(t, dtype=float).ravel()
        d = t * self.speed if distance is None else np.asarray(distance, dtype=float).ravel()
        q1, q2 = self._delay.push(q_front)
        both = np.column_stack([t, d])
        hist = np.concatenate((self._t_history, both)) if self._t_history.size else both
        n = q1.size
        out = hist[hist.shape[0] - n:] if n else np.empty((0, 2))
        lag = self._delay.first_index
        self._t_history = hist[max(0, hist.shape[0] - lag):] if lag else np.empty(0)
        if n == 0:
            return RideBlock(out[:, 0], q1, q2, {name: np.empty(0) for name in OUTPUT_NAMES},
                             np.empty((0, 10)), distance=out[:, 1])
        u = np.column_stack([q1, q2])
        if self.nonlinear:
            from .nonlinear import EVENT_NAMES
            y, x, ev = self._sim.step(u, return_states=True, return_events=True)
            events = {name: ev[:, i] for i, name in enumerate(EVENT_NAMES)}
        else:
            (y, x), events = self._sim.step(u, return_states=True), None
        outputs = {name: y[:, i] for i, name in enumerate(OUTPUT_NAMES)}
        axles = axle_signals(self.vehicle, outputs, x, u, road_rate(u, self.fs, self._last_input), events)
        self._last_state, self._last_input = x[-1], u[-1]
        return RideBlock(out[:, 0], q1, q2, outputs, x, axles, out[:, 1])
