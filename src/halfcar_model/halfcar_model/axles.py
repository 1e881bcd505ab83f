"""Per-axle signals of a simulated ride: what a suspension and a tyre feel.

From the physical states ``[q, qdot]`` of the simulation and the road under each wheel, with the
simulator's conventions (:mod:`halfcar_model.simulate`): the road rate is the backward
difference ``(u[k] - u[k-1]) fs`` and zero at the ride's first sample (which is the initial
state itself), exactly the rate the simulator feeds through the tyre damping.

Per axle (``front``: unsprung DOF z_1, body point x = +a; ``rear``: z_2, x = -b):

* ``deflection`` (m): dynamic suspension deflection, body point - unsprung mass (positive in
  extension), and ``deflection_rate`` (m/s), the same row of the output matrix applied to qdot;
* ``suspension_force`` (N): k y + c ydot, the dynamic force of the spring and damper (positive
  when they pull body and wheel together, i.e. in extension);
* ``tire_compression`` (m): dynamic tyre compression, road - unsprung mass, and its rate (m/s);
* ``tire_load`` (N): total vertical tyre load, static plus the model's dynamic tyre load.

With the nonlinear elements (:mod:`halfcar_model.nonlinear`), the suspension force and the tyre
load are the simulator's actual ones (its event signals: tables, stops, a tyre that cannot
pull), and ``stop_force`` (N, tension convention) is added.
"""

from __future__ import annotations

import numpy as np

from .matrices import DOF_NAMES, OUTPUT_NAMES, output_matrices
from .vehicle import Vehicle

#: axle -> (its unsprung DOF, its road input column)
AXLE_DOFS = {'front': (DOF_NAMES.index('front_unsprung'), 0), 'rear': (DOF_NAMES.index('rear_unsprung'), 1)}


def road_rate(u, fs: float, u_before=None) -> np.ndarray:
    """Backward-difference rate of the road inputs ``u`` (N, 2) m at ``fs`` Hz, m/s.

    The first row uses ``u_before`` (the sample before the block), or is zero at a ride's start.
    """
    u = np.asarray(u, dtype=float)
    before = u[:1] if u_before is None else np.asarray(u_before, dtype=float).reshape(1, -1)
    return np.diff(np.concatenate([before, u]), axis=0) * fs


def axle_signals(vehicle: Vehicle, outputs: dict, states, u, u_rate, events: dict | None = None
                 ) -> dict[str, dict[str, np.ndarray]]:
    """``{axle: {signal: array}}`` (see the module docstring) for the samples of a ride.

    ``outputs`` the model outputs by name, ``states`` the physical states (N, 10), ``u`` the road under
    the wheels (N, 2) m, ``u_rate`` its rate (N, 2) m/s (:func:`road_rate`) and, for the nonlinear
    model, ``events`` its event signals by name.
    """
    x = np.asarray(states, dtype=float)
    n = x.shape[1] // 2
    q, qdot = x[:, :n], x[:, n:]
    Cq = output_matrices(vehicle)[0]
    out = {}
    for axle, (dof, col) in AXLE_DOFS.items():
        row = Cq[OUTPUT_NAMES.index(f'{axle}_deflection')]
        deflection = outputs[f'{axle}_deflection']
        rate = qdot @ row
        k = getattr(vehicle, f'{axle}_suspension_stiffness')
        c = getattr(vehicle, f'{axle}_suspension_damping')
        static = vehicle.front_static_load if axle == 'front' else vehicle.rear_static_load
        out[axle] = {
            'deflection': deflection,
            'deflection_rate': rate,
            'suspension_force': k * deflection + c * rate,
            'tire_compression': u[:, col] - q[:, dof],
            'tire_compression_rate': u_rate[:, col] - qdot[:, dof],
            'tire_load': outputs[f'{axle}_tire_load'] + static,
        }
        if events is not None:
            out[axle].update(suspension_force=events[f'{axle}_suspension_force'],
                             tire_load=events[f'{axle}_tire_force'], stop_force=events[f'{axle}_stop_force'])
    return out
