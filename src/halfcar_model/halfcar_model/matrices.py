"""Equations of motion of the 5-DOF half-car with seat, by the Lagrange method.

Generalised coordinates ``q = [z_s, z_b, theta, z_1, z_2]`` (m, m, rad, m, m), measured from
static equilibrium on a flat road: seat, body bounce at the CG, body pitch (nose up positive,
so the body point x ahead of the CG moves ``z_b + x theta``), front and rear unsprung mass.
Road inputs ``u = [q_1, q_2]`` (m) under the front and rear wheel.

Every spring-damper element i connects a relative coordinate ``e_i . q - r_i . u``; the energies
are

    T = 1/2 qdot' M qdot,   V = 1/2 sum k_i (e_i.q - r_i.u)^2,   D = 1/2 sum c_i (e_i.qdot - r_i.udot)^2

and Lagrange's equations ``d/dt dT/dqdot + dD/dqdot + dV/dq = 0`` give

    M qddot + C qdot + K q = K_u u + C_u udot,
    K = sum k_i e_i e_i',  K_u = sum k_i e_i r_i',  C and C_u alike with c_i.

The derivation is written out in ``docs/derivation.md``. All functions broadcast over array-
valued vehicle parameters (leading batch dimensions).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:            # annotations only: vehicle.py imports the model
    from .vehicle import Vehicle


DOF_NAMES = ('seat', 'body_bounce', 'body_pitch', 'front_unsprung', 'rear_unsprung')

#: Outputs of the model with their units; the order of the rows of the output matrices.
OUTPUTS = {
    'seat_accel': 'm/s^2',         # seat (driver) vertical acceleration
    'body_accel': 'm/s^2',         # body vertical acceleration at the CG
    'pitch_accel': 'rad/s^2',      # body pitch acceleration
    'front_deflection': 'm',       # front suspension dynamic deflection, body point - unsprung
    'rear_deflection': 'm',        # rear suspension dynamic deflection, body point - unsprung
    'front_tire_load': 'N',        # front dynamic tyre load (positive = more compression)
    'rear_tire_load': 'N',         # rear dynamic tyre load
    'front_rdl': '1',              # front relative dynamic load = dynamic / static tyre load
    'rear_rdl': '1',               # rear relative dynamic load
    'front_body_accel': 'm/s^2',   # body vertical acceleration above the front axle (x = +a)
    'rear_body_accel': 'm/s^2',    # body vertical acceleration above the rear axle (x = -b)
    'front_unsprung_accel': 'm/s^2',   # front unsprung mass (wheel hub) vertical acceleration
    'rear_unsprung_accel': 'm/s^2',    # rear unsprung mass vertical acceleration
}
OUTPUT_NAMES = tuple(OUTPUTS)


def _stack(*components):
    """Stack scalar-or-array components on a new last axis, broadcasting them."""
    return np.stack(np.broadcast_arrays(*[np.asarray(c, dtype=float) for c in components]), axis=-1)


def elements(v: Vehicle):
    """Return the spring-damper elements of the half-car.

    The spring-damper elements as ``(k, c, e, r)``: stiffness, damping, the coordinate
    vector e (..., 5) and the road vector r (..., 2) of the element's relative coordinate.
    """
    zero, one = np.zeros_like(np.asarray(v.seat_position, dtype=float)), 1.0
    a, b, ls = v.cg_to_front_axle, v.cg_to_rear_axle, v.seat_position
    return (
        # seat cushion: z_s - (z_b + l_s theta)
        (v.seat_stiffness, v.seat_damping, _stack(one, -one, -ls, zero, zero), _stack(zero, zero)),
        # front suspension: (z_b + a theta) - z_1
        (v.front_suspension_stiffness, v.front_suspension_damping,
         _stack(zero, one, a, -one, zero), _stack(zero, zero)),
        # rear suspension: (z_b - b theta) - z_2
        (v.rear_suspension_stiffness, v.rear_suspension_damping,
         _stack(zero, one, -b, zero, -one), _stack(zero, zero)),
        # front tyre: z_1 - q_1
        (v.front_tire_stiffness, v.front_tire_damping, _stack(zero, zero, zero, one, zero), _stack(one, zero)),
        # rear tyre: z_2 - q_2
        (v.rear_tire_stiffness, v.rear_tire_damping, _stack(zero, zero, zero, zero, one), _stack(zero, one)),
    )


def mass_matrix(v: Vehicle) -> np.ndarray:
    """M (..., 5, 5): the Hessian of the kinetic energy, diag(m_s, m_b, I, m_1, m_2)."""
    d = _stack(v.seat_mass, v.body_mass, v.pitch_inertia, v.front_unsprung_mass, v.rear_unsprung_mass)
    return d[..., :, None] * np.eye(5)


def _assemble(v: Vehicle, which: int):
    """sum_i x_i e_i e_i' and sum_i x_i e_i r_i' for x = k (which=0) or c (which=1)."""
    X = Xu = 0.0
    for element in elements(v):
        x = np.asarray(element[which], dtype=float)[..., None, None]
        e, r = element[2], element[3]
        X = X + x * e[..., :, None] * e[..., None, :]
        Xu = Xu + x * e[..., :, None] * r[..., None, :]
    return X, Xu


def stiffness_matrices(v: Vehicle):
    """Return the stiffness matrix and the road stiffness input matrix.

    (K, K_u): stiffness matrix (..., 5, 5) in N/m (N m/rad on pitch) and road stiffness
    input matrix (..., 5, 2), from the Hessians of the potential energy.
    """
    return _assemble(v, 0)


def damping_matrices(v: Vehicle):
    """Return the damping matrix and the road damping input matrix.

    (C, C_u): damping matrix (..., 5, 5) in N s/m and road damping input matrix (..., 5, 2),
    from the Hessians of Rayleigh's dissipation function.
    """
    return _assemble(v, 1)


def output_matrices(v: Vehicle):
    """Output equation ``y = Cq q + Cv qdot + Ca qddot + Du u + Dv udot`` for :data:`OUTPUTS`.

    Returns (Cq, Cv, Ca) of shape (outputs, 5) and (Du, Dv) of shape (outputs, 2), for a scalar
    vehicle.
    """
    a, b = float(v.cg_to_front_axle), float(v.cg_to_rear_axle)
    kt1, kt2 = float(v.front_tire_stiffness), float(v.rear_tire_stiffness)
    ct1, ct2 = float(v.front_tire_damping), float(v.rear_tire_damping)
    G1, G2 = float(v.front_static_load), float(v.rear_static_load)
    n = len(OUTPUTS)
    Cq, Cv, Ca = np.zeros((n, 5)), np.zeros((n, 5)), np.zeros((n, 5))
    Du, Dv = np.zeros((n, 2)), np.zeros((n, 2))
    row = {name: i for i, name in enumerate(OUTPUTS)}
    Ca[row['seat_accel'], 0] = 1.0
    Ca[row['body_accel'], 1] = 1.0
    Ca[row['pitch_accel'], 2] = 1.0
    Ca[row['front_body_accel']] = [0.0, 1.0, a, 0.0, 0.0]       # body point z_b + x theta, x = +a
    Ca[row['rear_body_accel']] = [0.0, 1.0, -b, 0.0, 0.0]       # x = -b
    Ca[row['front_unsprung_accel'], 3] = 1.0
    Ca[row['rear_unsprung_accel'], 4] = 1.0
    Cq[row['front_deflection']] = [0.0, 1.0, a, -1.0, 0.0]
    Cq[row['rear_deflection']] = [0.0, 1.0, -b, 0.0, -1.0]
    # dynamic tyre load: k_t (q - z) + c_t (qdot - zdot)
    for name, dof, inp, kt, ct, G in (('front', 3, 0, kt1, ct1, G1), ('rear', 4, 1, kt2, ct2, G2)):
        for scale, out in ((1.0, f'{name}_tire_load'), (1.0 / G, f'{name}_rdl')):
            i = row[out]
            Cq[i, dof], Du[i, inp] = -kt * scale, kt * scale
            Cv[i, dof], Dv[i, inp] = -ct * scale, ct * scale
    return Cq, Cv, Ca, Du, Dv


def rigid_placement(v: Vehicle, u) -> np.ndarray:
    """Return the static equilibrium q (..., 5) on road heights u = [q_1, q_2] (..., 2) m.

    With linear elements the vehicle simply follows the two road points as a rigid body: every
    spring is at its static length, so this is the run-in state of a time-domain simulation.
    """
    u = np.asarray(u, dtype=float)
    a, b, ls = v.cg_to_front_axle, v.cg_to_rear_axle, v.seat_position
    q1, q2 = u[..., 0], u[..., 1]
    theta = (q1 - q2) / (a + b)
    zb = q2 + b * theta
    return _stack(zb + ls * theta, zb, theta, q1, q2)
