"""What the verbs compute, as library calls the CLI and the report share.

The report prints the commands that reproduce its tables, so both must run exactly this code.
"""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING, Any

import numpy as np

from halfcar_model import frequency
from halfcar_model.quarter_car import QuarterCar
from ride_common.constants import AXLES
from ride_common.units import from_kmh
from road_profile.roads import DEFAULT_SEED

if TYPE_CHECKING:
    from comfort_eval.metrics import SeatEvaluation
    from comfort_eval.safety import DeflectionSummary, RdlSummary

#: Outputs of ``ridecomfort frf`` and their units per metre of front-wheel road.
FRF_OUTPUTS = {'seat_accel': '(m/s^2)/m', 'front_deflection': 'm/m', 'rear_deflection': 'm/m',
               'front_rdl': '1/m', 'rear_rdl': '1/m'}
#: Outputs reported as RMS and as max |x| in the ``simulate`` result.
RMS_OUTPUTS = ('seat_accel', 'front_deflection', 'rear_deflection', 'front_rdl', 'rear_rdl',
               'body_accel', 'pitch_accel', 'front_tire_load', 'rear_tire_load', 'front_body_accel',
               'rear_body_accel')
MAX_OUTPUTS = ('seat_accel', 'front_deflection', 'rear_deflection', 'front_rdl', 'rear_rdl')


def frf_table(vehicle, freq_hz, speed_kmh: float) -> dict:
    """Return |H| of the FRF outputs at ``freq_hz`` (Hz) per metre of front-wheel road.

    At ``speed_kmh``, the rear wheel one wheelbase later: the ``ridecomfort frf`` result.
    """
    f = np.asarray(freq_hz, dtype=float)
    H = frequency.frequency_response(vehicle, f, speed=from_kmh(speed_kmh), outputs=tuple(FRF_OUTPUTS))
    result = {'freq_hz': f.tolist()}
    result.update({name: np.abs(H[name]).tolist() for name in FRF_OUTPUTS})
    result['units'] = dict(FRF_OUTPUTS)
    return result


def response_summary(vehicle, model: str, speed_kmh: float, road, road_info: dict, band, lines: int,
                     weighting: str) -> dict:
    """Return the frequency-domain response RMS on an ISO 8608 spectrum ``road``.

    With the seat's or sprung mass's a_w; the ``ridecomfort response`` result. ``model`` 'halfcar',
    'quarter-front' or 'quarter-rear'; ``weighting`` 'exact' (W_k) or 'paper'.
    """
    from comfort_eval.metrics import aw_from_psd
    speed = from_kmh(speed_kmh)
    f = frequency.frequency_grid(band, lines)
    result: dict[str, Any] = {'band_hz': list(band)}
    if model == 'halfcar':
        psd = frequency.response_psd(vehicle, speed, road, f)
        result.update({f'{name}_rms': float(np.sqrt(frequency.integrate_psd(f, g))) for name, g in psd.items()})
        result['seat_aw'] = float(aw_from_psd(f, psd['seat_accel'], method=weighting))
    else:
        axle = model.split('-')[1]
        qc = QuarterCar.of_axle(vehicle, axle)
        Gq = road.temporal(f, speed)
        psd = {name: frequency.power(h) * Gq for name, h in qc.frequency_response(f).items()}
        result['axle'] = axle
        result.update({f'{name}_rms': float(np.sqrt(frequency.integrate_psd(f, g))) for name, g in psd.items()})
        result['body_aw'] = float(aw_from_psd(f, psd['body_accel'], method=weighting))
    result['weighting'] = {'exact': 'Wk', 'paper': 'paper basic method'}[weighting]
    result['aw_band_hz'] = [0.5, 80.0]
    result.update({'lines': lines, 'speed_kmh': speed_kmh, 'road': road_info})
    return result


def ride_safety(drive, vehicle, elements=None) -> dict:
    """Return the ``safety`` block of the ``simulate`` result.

    It holds the model, the elements present per axle and, per axle,
    :func:`comfort_eval.events.axle_safety` of the ride -- lift-off fraction and events, minimum
    tyre load, stop contact and peak stop force, and the RDL next to the linear model's on the same
    road (``Drive.linear_ride``).

    A linear ride counts its own tyre load G + dynamic load, which may pull (min_tire_load_N < 0;
    lift-off = load <= 0, i.e. RDL <= -1) and has no stops.
    """
    from comfort_eval.events import axle_safety, event_statistics
    ride = drive.ride
    if drive.nonlinear:
        signals = {**ride.outputs, **ride.events}
    else:
        signals = dict(ride.outputs)
        for axle in AXLES:
            signals[f'{axle}_tire_force'] = (float(getattr(vehicle, f'{axle}_static_load'))
                                             + ride.outputs[f'{axle}_tire_load'])
    linear = drive.linear_ride or (None if drive.nonlinear else ride)
    linear = None if linear is None else linear.outputs
    stats = event_statistics(signals, ride.fs, linear)
    result: dict[str, Any] = {'model': 'nonlinear' if drive.nonlinear else 'linear'}
    result['elements'] = {axle: list(elements.axle(axle).present) if drive.nonlinear else []
                          for axle in stats}
    result.update({axle: axle_safety(s) for axle, s in stats.items()})
    return result


@dataclasses.dataclass(frozen=True, kw_only=True)
class SimulationResult:
    """A time-domain ride and its evaluation (:func:`simulate_ride`).

    :meth:`as_dict` is the ``ridecomfort simulate --json`` document (and its ``--out``
    ``summary.json``).

    Attributes
    ----------
    fs_hz : float
        Sample rate, Hz.
    duration_s : float
        Length of the ride, s.
    samples : int
        Samples of the ride.
    speed_kmh : float
        Speed, km/h.
    road : dict
        The road driven (:attr:`road_profile.roads.Road.info`, with its ISO 8608 fit).
    rms, max_abs : dict
        Output name -> RMS and max |x| over the whole ride, in the unit of
        :data:`halfcar_model.matrices.OUTPUTS` (JSON: ``<name>_rms``, ``<name>_max``), for
        :data:`RMS_OUTPUTS` and :data:`MAX_OUTPUTS`.
    seat : SeatEvaluation
        The seat's ISO 2631-1 evaluation (W_k; a_w, MTVV m/s^2, VDV m/s^1.75, comfort).
    rdl : dict
        Axle -> :class:`comfort_eval.safety.RdlSummary` (relative dynamic load).
    deflection : dict
        Axle -> :class:`comfort_eval.safety.DeflectionSummary` (suspension deflection, m).
    safety : dict or None
        :func:`ride_safety`: the model, its elements and per axle lift-off and stop statistics.
    drive : Drive or None
        The ride itself (:func:`halfcar_model.ride.drive`; not in :meth:`as_dict`).
    """

    fs_hz: float
    duration_s: float
    samples: int
    speed_kmh: float
    road: dict
    rms: dict[str, float]
    max_abs: dict[str, float]
    seat: SeatEvaluation
    rdl: dict[str, RdlSummary]
    deflection: dict[str, DeflectionSummary]
    safety: dict | None = None
    drive: Any = dataclasses.field(default=None, repr=False, compare=False)

    def as_dict(self) -> dict:
        """Return the ``simulate --json`` document."""
        seat = self.seat
        out = {'fs_hz': self.fs_hz, 'duration_s': self.duration_s, 'samples': self.samples,
               'speed_kmh': self.speed_kmh, 'road': self.road}
        out.update({f'{name}_rms': value for name, value in self.rms.items()})
        out.update({f'{name}_max': value for name, value in self.max_abs.items()})
        out.update({'seat_aw': seat.aw, 'seat_mtvv': seat.mtvv, 'seat_vdv': seat.vdv,
                    'comfort': list(seat.comfort), 'seat': seat.as_dict(),
                    'rdl': {axle: s.as_dict() for axle, s in self.rdl.items()},
                    'deflection': {axle: s.as_dict() for axle, s in self.deflection.items()}})
        if self.safety is not None:
            out['safety'] = self.safety
        return out


def simulation_summary(drive, assessment, speed_kmh: float, safety: dict | None = None) -> SimulationResult:
    """Return the result of a drive and its assessment.

    The drive is :func:`halfcar_model.ride.drive`'s, the assessment
    :func:`comfort_eval.assess.assess_ride`'s: RMS and max |x| of the outputs over the whole ride,
    the seat's ISO 2631-1 evaluation (W_k), the ride-safety statistics (``safety``,
    :func:`ride_safety`), and the road with its ISO 8608 fit.
    """
    ride = drive.ride
    y = ride.outputs
    return SimulationResult(
        fs_hz=ride.fs, duration_s=ride.t.size / ride.fs, samples=int(ride.t.size), speed_kmh=speed_kmh,
        road=drive.road.info,
        rms={name: float(np.sqrt(np.mean(np.square(y[name])))) for name in RMS_OUTPUTS},
        max_abs={name: float(np.max(np.abs(y[name]))) for name in MAX_OUTPUTS},
        seat=assessment.seat, rdl=dict(assessment.rdl), deflection=dict(assessment.deflection),
        safety=safety, drive=drive)


def simulate_ride(vehicle, road, speed_kmh_value: float, fs: float, duration_s=None,
                  seed_value: int = DEFAULT_SEED, method: str = 'spectral', envelope_m=None,
                  processing: dict | None = None, *, elements=None) -> SimulationResult:
    """Simulate the ride over ``road`` (a RoadSource) and evaluate it (the drive is its ``drive``).

    ``elements`` (:class:`halfcar_model.elements.NonlinearElements`): ride the nonlinear model
    when one is present, the linear one over the same road beside it (see :func:`ride_safety`);
    otherwise the linear model, bit for bit.
    """
    from comfort_eval.assess import assess_ride
    from halfcar_model.ride import drive as drive_over
    from road_profile.roads import profile_road
    speed = from_kmh(speed_kmh_value)
    model = {'elements': elements, 'linear': elements is not None and not elements.is_linear}
    if road.kind == 'iso':
        drive = drive_over(vehicle, road, speed, fs, duration_s, seed=seed_value, method=method,
                           envelope_m=envelope_m, **model)
    else:
        profile = profile_road(road.what, envelope_m=envelope_m, **(processing or {}))
        drive = drive_over(vehicle, profile, speed, fs, duration_s, **model)
    return simulation_summary(drive, assess_ride(drive.ride.outputs, fs), speed_kmh_value,
                              ride_safety(drive, vehicle, elements))
