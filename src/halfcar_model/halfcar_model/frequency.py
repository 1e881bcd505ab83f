"""Frequency-domain analysis of the half-car: transfer functions, response PSD and RMS.

The complex amplitudes solve ``(K - w^2 M + j w C) q = (K_u + j w C_u) u`` for the matrices of
:mod:`halfcar_model.matrices`. Because the seat and each unsprung mass connect only to the
body (and the road), they condense exactly onto the two body coordinates (dynamic
condensation, ``docs/derivation.md``): a closed-form 2x2 solve per frequency that vectorises
over frequency lines and over candidate designs at once. Tests check it against a direct solve
of M, C, K. The optimiser, which evaluates tens of thousands of designs, repeats this closed
form fused with its integrals in compiled real arithmetic (``suspension_optimizer.
_fused_metrics``), tested against the same direct solve.

Inputs are per unit road displacement at the front wheel; with a speed v the rear wheel gets
the same road delayed by L/v, ``q_2 = q_1 exp(-j w L / v)`` (the paper's cross-spectral input).
"""

from __future__ import annotations

import numpy as np

from road_profile.iso8608 import RoadSpectrum

from .matrices import OUTPUTS
from .vehicle import Vehicle

#: Default analysis band, Hz.
DEFAULT_BAND = (0.1, 80.0)
#: Default number of frequency lines (log-spaced) for PSD integration.
DEFAULT_LINES = 256


def frequency_grid(band=DEFAULT_BAND, lines: int = DEFAULT_LINES) -> np.ndarray:
    """Log-spaced frequency lines over ``band`` (Hz), the grid response RMS values integrate on."""
    lo, hi = float(band[0]), float(band[1])
    if not (0 < lo < hi and np.isfinite(hi)):
        raise ValueError(f'frequency band must satisfy 0 < low < high, got {band!r}')
    if int(lines) < 8:
        raise ValueError(f'need at least 8 frequency lines, got {lines!r}')
    return np.geomspace(lo, hi, int(lines))


def corner(k, c, kt, ct, mu, omega):
    """Dynamic condensation of one suspension corner onto its body attachment point.

    Returns ``(S, P, 1/D)``: the corner's dynamic stiffness seen by the body with the road held
    (N/m), the force it puts on a held body per unit road displacement (N/m), and the inverse
    of ``D = kappa + kappa_t - w^2 m_u`` (kappa = k + j w c, kappa_t = k_t + j w c_t), with
    which the unsprung displacement is ``z_u = (kappa y + kappa_t q) / D``.
    """
    kappa = k + 1j * omega * c
    kappa_t = kt + 1j * omega * ct
    hop = kappa_t - omega ** 2 * mu          # tyre minus unsprung inertia
    D_inv = 1.0 / (kappa + hop)
    kappa_D = kappa * D_inv
    return kappa_D * hop, kappa_D * kappa_t, D_inv


def seat_condensation(v: Vehicle, omega):
    """Return the seat condensed onto its body point.

    ``(T, S)``, its transmissibility z_s / body point and the dynamic stiffness it adds there (N/m).
    """
    kappa_s = v.seat_stiffness + 1j * omega * v.seat_damping
    transmissibility = kappa_s / (kappa_s - omega ** 2 * v.seat_mass)
    return transmissibility, kappa_s * (1.0 - transmissibility)


#: What a wheel channel of :func:`body_response` measures: ``'imu'`` the unsprung mass's
#: acceleration (a hub accelerometer, m/s^2), ``'travel'`` the suspension deflection (a damper
#: potentiometer, body point - unsprung, m).
WHEEL_SENSORS = ('imu', 'travel')
#: The body outputs of :func:`body_response`.
BODY_OUTPUTS = ('seat_accel', 'front_body_accel', 'rear_body_accel')


def body_response(v: Vehicle, freq_hz, sensors=('imu', 'imu'), outputs=BODY_OUTPUTS
                  ) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Return the body's and the seat's response to the measured motion of the axles.

    The body's and the seat's response to the measured motion of the two axles, the road and
    the tyres left out: ``{output: (H_front, H_rear)}``, per unit of the front and the rear wheel
    channel (m/s^2 per m/s^2 for ``'imu'``, m/s^2 per m for ``'travel'``, see
    :data:`WHEEL_SENSORS`; one kind per axle in ``sensors``).

    The sprung part (seat, body bounce and pitch) is driven at each axle by the suspension
    force kappa_i (y_i - z_i), kappa = k + j w c, y_i the body point above the axle and z_i the
    unsprung mass. With the wheel's motion z_i known (``'imu'``: z_i = -a_i / w^2) the body sees
    the suspension as a spring-damper to a moving ground: it adds kappa_i at the body point and
    the force kappa_i z_i. With the deflection d_i = y_i - z_i known (``'travel'``) the force
    -kappa_i d_i acts on a free body. Seat condensed as in :func:`frequency_response`; body
    equations in (z_b, theta) by Cramer's rule. Broadcasts like :func:`frequency_response`.
    """
    if len(sensors) != 2 or any(s not in WHEEL_SENSORS for s in sensors):
        raise ValueError(f'sensors: one of {WHEEL_SENSORS} per axle, got {sensors!r}')
    omega = 2 * np.pi * np.asarray(freq_hz, dtype=float)
    w2 = omega ** 2
    a, b, ls = v.cg_to_front_axle, v.cg_to_rear_axle, v.seat_position
    transmissibility, S_s = seat_condensation(v, omega)
    kappa = (v.front_suspension_stiffness + 1j * omega * v.front_suspension_damping,
             v.rear_suspension_stiffness + 1j * omega * v.rear_suspension_damping)
    lever = (a, -b)
    Z11 = S_s - w2 * v.body_mass
    Z12 = ls * S_s
    Z22 = ls ** 2 * S_s - w2 * v.pitch_inertia
    for kind, k, x in zip(sensors, kappa, lever):
        if kind == 'imu':                       # the suspension to the moving wheel
            Z11, Z12, Z22 = Z11 + k, Z12 + x * k, Z22 + x * x * k
    det_inv = 1.0 / (Z11 * Z22 - Z12 * Z12)
    columns = []
    for kind, k, x in zip(sensors, kappa, lever):
        # force kappa z_i (per unit wheel displacement) or -kappa d_i, at the body point x
        F = k if kind == 'imu' else -k
        zb = (Z22 - Z12 * x) * F * det_inv
        theta = (Z11 * x - Z12) * F * det_inv
        # per unit wheel acceleration (= -w^2 z_i) the accelerations are the displacements'
        scale = 1.0 if kind == 'imu' else -w2
        columns.append({'seat_accel': scale * transmissibility * (zb + ls * theta),
                        'front_body_accel': scale * (zb + a * theta),
                        'rear_body_accel': scale * (zb - b * theta)})
    shape = np.broadcast_shapes(*(np.shape(c[name]) for c in columns for name in outputs))
    front, rear = columns
    return {name: (np.broadcast_to(front[name], shape), np.broadcast_to(rear[name], shape)) for name in outputs}


def _delay_factor(v: Vehicle, omega, speed):
    if speed is None:
        return None
    if not speed > 0:
        raise ValueError(f'speed must be > 0 m/s, got {speed!r}')
    return np.exp(-1j * omega * (v.wheelbase / speed))


def frequency_response(v: Vehicle, freq_hz, speed: float | None = None, inputs=None,
                       outputs=OUTPUTS) -> dict[str, np.ndarray]:
    """Complex frequency response of the outputs (:data:`~halfcar_model.matrices.OUTPUTS`).

    Per unit front-wheel road displacement with the rear input delayed by L/v when ``speed``
    (m/s) is given; or for explicit complex road amplitudes ``inputs = (q_1, q_2)``. Shapes
    broadcast between the vehicle's (array) parameters and ``freq_hz``; units are those of
    the output per metre of road (accelerations m/s^2/m, deflections m/m, loads N/m).
    """
    omega = 2 * np.pi * np.asarray(freq_hz, dtype=float)
    if inputs is None:
        delay = _delay_factor(v, omega, speed)
        if delay is None:
            raise ValueError('give a speed (for the delayed rear input) or explicit inputs')
        q1, q2 = 1.0, delay
    else:
        q1, q2 = inputs
    w2 = omega ** 2
    a, b, ls = v.cg_to_front_axle, v.cg_to_rear_axle, v.seat_position

    seat_transmissibility, S_s = seat_condensation(v, omega)
    S_f, P_f, Dinv_f = corner(v.front_suspension_stiffness, v.front_suspension_damping,
                              v.front_tire_stiffness, v.front_tire_damping, v.front_unsprung_mass, omega)
    S_r, P_r, Dinv_r = corner(v.rear_suspension_stiffness, v.rear_suspension_damping,
                              v.rear_tire_stiffness, v.rear_tire_damping, v.rear_unsprung_mass, omega)

    # body equations in (z_b, theta): Z [z_b, theta]' = F, solved by Cramer's rule
    Z11 = S_f + S_r + (S_s - w2 * v.body_mass)
    Z12 = a * S_f - b * S_r + ls * S_s
    Z22 = a ** 2 * S_f + b ** 2 * S_r + (ls ** 2 * S_s - w2 * v.pitch_inertia)
    F_f, F_r = P_f * q1, P_r * q2
    F1, F2 = F_f + F_r, a * F_f - b * F_r
    det_inv = 1.0 / (Z11 * Z22 - Z12 * Z12)
    zb = (Z22 * F1 - Z12 * F2) * det_inv
    theta = (Z11 * F2 - Z12 * F1) * det_inv

    want = set(outputs)
    result = {}
    if 'seat_accel' in want:
        result['seat_accel'] = (-w2 * seat_transmissibility) * (zb + ls * theta)
    if 'body_accel' in want:
        result['body_accel'] = -w2 * zb
    if 'pitch_accel' in want:
        result['pitch_accel'] = -w2 * theta
    if 'front_body_accel' in want:
        result['front_body_accel'] = -w2 * (zb + a * theta)
    if 'rear_body_accel' in want:
        result['rear_body_accel'] = -w2 * (zb - b * theta)
    for side, sign, lever, q, Dinv, G in (('front', 1.0, a, q1, Dinv_f, v.front_static_load),
                                          ('rear', -1.0, b, q2, Dinv_r, v.rear_static_load)):
        if not want & {f'{side}_deflection', f'{side}_tire_load', f'{side}_rdl', f'{side}_unsprung_accel'}:
            continue
        kt = getattr(v, f'{side}_tire_stiffness') + 1j * omega * getattr(v, f'{side}_tire_damping')
        hop = kt - w2 * getattr(v, f'{side}_unsprung_mass')
        y = zb + (sign * lever) * theta                      # body point above the axle
        defl = (hop * y - kt * q) * Dinv
        load = kt * (q - y + defl)                           # kappa_t (q - z_u), z_u = y - defl
        result.update({f'{side}_deflection': defl, f'{side}_tire_load': load,
                       f'{side}_rdl': load * (1.0 / G), f'{side}_unsprung_accel': -w2 * (y - defl)})
    shape = np.broadcast(omega, zb).shape
    return {name: np.broadcast_to(result[name], shape) for name in outputs}


def power(h) -> np.ndarray:
    """|h|^2 without the square root that np.abs would take."""
    return h.real ** 2 + h.imag ** 2


def integration_weights(freq_hz) -> np.ndarray:
    """Return the quadrature weights of :func:`integrate_psd` on a log-spaced grid.

    Quadrature weights c (Hz) of :func:`integrate_psd`, ``int G(f) df = G @ c``: the
    trapezoidal rule in ln f (the grid is log-spaced), ``c_i = f_i (ln f_{i+1} - ln f_{i-1}) / 2``
    with one-sided differences at the ends.
    """
    f = np.asarray(freq_hz, dtype=float)
    half_steps = np.diff(np.log(f)) / 2
    trap = np.zeros(f.shape)
    trap[:-1] += half_steps
    trap[1:] += half_steps
    return f * trap


def integrate_psd(freq_hz, psd, axis=-1) -> np.ndarray:
    """Mean square ``int G(f) df`` by the trapezoidal rule in ln f (the grid is log-spaced)."""
    return np.moveaxis(np.asarray(psd), axis, -1) @ integration_weights(freq_hz)


def response_psd(v: Vehicle, speed: float, road: RoadSpectrum, freq_hz,
                 outputs=OUTPUTS) -> dict[str, np.ndarray]:
    """One-sided PSD of each output, ``|H(f)|^2 G_q(f)``, driving at ``speed`` (m/s) on ``road``.

    Units: output unit squared per Hz (e.g. (m/s^2)^2/Hz for accelerations).
    """
    f = np.asarray(freq_hz, dtype=float)
    Gq = road.temporal(f, speed)
    H = frequency_response(v, f, speed=speed, outputs=outputs)
    return {name: power(h) * Gq for name, h in H.items()}


def response_rms(v: Vehicle, speed: float, road: RoadSpectrum, band=DEFAULT_BAND,
                 lines: int = DEFAULT_LINES, outputs=OUTPUTS) -> dict[str, np.ndarray]:
    """RMS of each output over ``band`` (Hz): sqrt of the integrated response PSD."""
    f = frequency_grid(band, lines)
    psd = response_psd(v, speed, road, f, outputs)
    return {name: np.sqrt(integrate_psd(f, g)) for name, g in psd.items()}
