"""The model side of an identification.

The sampled half-car's frequency response over a batch of candidate vehicles, the parameters that
can be fitted, scaled vehicles, and the check of the identified one.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from halfcar_model.frequency import frequency_response
from halfcar_model.vehicle import PARAMETER_NAMES, SPECS, check_damped, check_value

#: FOH images summed on each side of a line (3: the fit of a simulated drive is exact to 1e-4).
IMAGES = 3
#: A parameter may move by at most this factor from its initial value.
MAX_FACTOR = 20.0
#: Units of the parameters that can be identified.
IDENTIFIABLE_UNITS = ('kg', 'kg m^2', 'N/m', 'N s/m')


def sampled_frequency_response(
    vehicle, freq_hz, speed: float, fs: float, outputs, images: int = IMAGES, orders=None
) -> dict:
    """Return the frequency response of the outputs of a ride sampled at ``fs`` (Hz).

    Per metre of front-wheel road *samples*, as the suite's simulation computes it: the road
    piecewise linear between samples (first-order hold: the continuous response H(f + m fs) weighted
    by sinc^2((f + m fs) / fs), summed over the images m = -``images`` ... ``images``, or over
    ``orders``) and the rear wheel's input the front's delayed by D = L fs / v samples, interpolated
    linearly between them. ``vehicle`` may hold arrays (a batch of candidates, broadcasting against
    ``freq_hz``).
    """
    from road_profile.wheel_inputs import delay_samples

    f = np.asarray(freq_hz, dtype=float)
    D = delay_samples(float(vehicle.wheelbase), speed, fs)
    whole, frac = int(math.floor(D)), D - math.floor(D)
    z = np.exp(-2j * np.pi * f / fs)
    rear = z**whole * ((1.0 - frac) + frac * z)
    # all images in one broadcast call: an image axis before the lines, on the vehicle's arrays too
    orders = np.arange(-images, images + 1) if orders is None else np.asarray(orders, dtype=float)
    fm = f[..., None, :] + fs * orders[:, None]
    batch = vehicle.replace(
        **{
            name: np.asarray(value)[..., None]
            for name, value in dataclasses.asdict(vehicle).items()
            if np.ndim(value)
        }
    )
    H = frequency_response(batch, fm, inputs=(1.0, rear[..., None, :]), outputs=outputs)
    hold = np.sinc(fm / fs) ** 2
    return {name: np.sum(H[name] * hold, axis=-2) for name in outputs}


def check_parameters(vehicle, names) -> tuple[str, ...]:
    """Return the parameters to identify, checked.

    They must be in the vehicle table, of an identifiable unit, and with a positive initial value
    (they are fitted in logarithms).
    """
    names = tuple(dict.fromkeys(n.strip() for n in names if n.strip()))
    if not names:
        raise ValueError('no parameter to identify')
    unknown = [n for n in names if n not in SPECS]
    if unknown:
        raise ValueError(
            f'{", ".join(unknown)}: not in the vehicle table (parameters: '
            f'{", ".join(PARAMETER_NAMES)})'
        )
    for name in names:
        spec = SPECS[name]
        if spec.unit not in IDENTIFIABLE_UNITS:
            raise ValueError(
                f'{name} ({spec.unit}) is geometry, which identify does not fit; choose masses, '
                'inertia, stiffnesses or dampings'
            )
        if not float(getattr(vehicle, name)) > 0:
            raise ValueError(
                f'{name} is {float(getattr(vehicle, name)):g} in the vehicle file: identify needs '
                'a positive initial value (it fits logarithms)'
            )
    return names


def scaled_vehicle(vehicle, names, factors):
    """``vehicle`` with ``names`` multiplied by ``factors`` (p,): scalar parameters."""
    return vehicle.replace(
        **{name: float(getattr(vehicle, name)) * float(f) for name, f in zip(names, factors)}
    )


def vehicle_batch(vehicle, names, factors):
    """``vehicle`` with ``names`` multiplied by ``factors`` (B, p): a vehicle of (B, 1) arrays."""
    factors = np.atleast_2d(factors)
    return vehicle.replace(
        **{
            name: (float(getattr(vehicle, name)) * factors[:, i])[:, None]
            for i, name in enumerate(names)
        }
    )


def moving_mean(x, width: int) -> np.ndarray:
    """Return the centred moving mean over ``width`` (odd) samples along the last axis.

    The ends are padded with the end values.
    """
    half = width // 2
    padded = np.concatenate(
        (np.repeat(x[..., :1], half, axis=-1), x, np.repeat(x[..., -1:], half, axis=-1)), axis=-1
    )
    c = np.cumsum(padded, axis=-1)
    c = np.concatenate((np.zeros(c.shape[:-1] + (1,)), c), axis=-1)
    return (c[..., width:] - c[..., :-width]) / width


def aw_wk(x, fs) -> float:
    """Return the ISO 2631-1 W_k-weighted RMS a_w (m/s^2) of ``x`` sampled at ``fs`` (Hz)."""
    from comfort_eval.evaluator import evaluate

    return float(evaluate(x, fs, 'Wk').aw)


def checked_vehicle(vehicle, names, factors):
    """Return ``vehicle`` with ``names`` scaled by ``factors``, checked admissible (ValueError else)."""
    values = {n: float(getattr(vehicle, n)) * float(f) for n, f in zip(names, factors)}
    for n, value in values.items():
        why = check_value(n, value)
        if why:
            raise ValueError(
                f'the fit left {n} out of range ({why}): the drives do not determine it'
            )
    out = vehicle.replace(**values)
    why = check_damped(out)
    if why:
        raise ValueError(f'the identified vehicle is not admissible: {why}')
    return out
