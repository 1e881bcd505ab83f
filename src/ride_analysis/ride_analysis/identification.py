"""Identifying vehicle parameters from measured drives.

What each method finds (the typed results) and how the methods work: over the measured road
(:mod:`.output_error`), from the road's class only (:mod:`.class_fit`), and road-free
(:mod:`.roadfree`).

**Over the measured road** (the profile the drive went over is known): the road is a known
input. For each drive, where it starts on the profile is found by cross-correlation
(:mod:`.drive_start`); the road under the front wheel is then read from
the profile at the drive's samples. The fit is an output-error fit of the time histories, done
in the frequency domain:

* the model is the *sampled* half-car, :func:`~.model_response.sampled_frequency_response`: the batched
  frequency response of :func:`halfcar_model.frequency.frequency_response` (the closed form
  the optimiser evaluates, here over a batch of candidate vehicles at once) with the rear
  wheel's input delayed by L/v, as the suite's simulation samples it (road held piecewise
  linear between samples: each line sums the FOH images, sinc^2 weighted; the rear delay
  interpolated linearly between samples);
* measured and modelled channels are windowed alike (one Hann window over the whole drive; the
  model's windowed spectrum in closed form, :class:`~.output_error.DriveFit`) and compared line by line over
  the fit band (default 0.5-30 Hz). Windowing both the same way leaves no leakage bias (a
  Welch H1 estimate with 8 s segments is biased by several per cent at the body modes: the
  rear wheel's delay and the impulse response's length are not short against the segment);
  a drive of the suite's simulation is reproduced to 1e-4;
* each line is weighted by its noise: in the first round the noise the H1 estimate leaves
  unexplained (the Welch coherence gamma^2 of the road input with each channel gives the noise
  PSD S_yy (1 - gamma^2)), so lines where the road does not explain the measurement (sensor
  noise, road content the profile does not resolve) count less; from the second round the
  residual's own power spectrum, averaged over 0.5 Hz (a two-step weighted fit: the Welch
  coherence of short segments has a bias floor that makes the strongest lines look noisier
  than they are). The H1 estimates (cross-spectrum / input auto-spectrum) and their coherence
  are part of the result;
* Levenberg-Marquardt in the logarithms of the parameters, with a time shift per drive
  (sub-sample alignment of the drive on the profile; the drive's input is re-read at the
  refined start when the shift exceeds 2 % of a sample). The Jacobian is by forward
  differences, all candidates of one step in one batched evaluation;
* the approximate 95 % interval of each parameter is from the Jacobian at the optimum: the
  covariance ``s^2 A^-1 B A^-1`` (A = J'J; B accounts for the correlation of adjacent
  Hann-windowed lines, -2/3 and 1/6; s^2 = chi^2 / (lines - parameters)). It is statistical
  only: a sensor's gain error, a speed error or a nonlinearity bias the estimate beyond it.

**Only the road's class is known** (``--road iso:C``): the response PSDs (Welch, sixth-octave
band means over the fit band) are fitted in log magnitude to the model's |H|^2 G_q with one
free road-level factor shared by the drives. The road's true spectrum (its shape and its
random deviations from the class) is not known, so this is less accurate; the result says so.

Every parameter of the vehicle table with a mass, inertia, stiffness or damping unit can be
identified (default: the four suspension values); geometry cannot.
"""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from halfcar_model.vehicle import Vehicle

#: Default fit band, Hz: the body, seat and wheel modes with margin; above it a real vehicle
#: has structural modes and the road profile no content.
FIT_BAND = (0.5, 30.0)


@dataclasses.dataclass(frozen=True, kw_only=True)
class Identification:
    """What every identification method finds.

    :meth:`as_dict` is the ``ridecomfort identify --json`` document (before the verb's own keys),
    keys in the order of the fields, the method's fields after these.

    Attributes
    ----------
    method : str
        ``'road'`` (over the measured road or its class) or ``'road-free'``.
    method_description : str
        The method in a sentence.
    less_accurate : bool
        True when only the road class was known.
    parameters : list of str
        The vehicle parameters identified (:data:`halfcar_model.vehicle.PARAMETER_NAMES`).
    identified, initial : dict
        Parameter name -> identified / initial value (SI: N/m, N s/m, kg, kg m^2).
    interval_95 : dict
        Parameter name -> [low, high], the 95 % interval (SI).
    change_percent : dict
        Parameter name -> identified / initial - 1, %.
    log_sd : dict
        Parameter name -> standard deviation of the natural logarithm of the estimate.
    identified_vehicle : Vehicle
        The initial vehicle with the identified values (not in :meth:`as_dict`).
    """

    method: str
    method_description: str
    less_accurate: bool
    parameters: list[str]
    identified: dict[str, float]
    interval_95: dict[str, list[float]]
    initial: dict[str, float]
    change_percent: dict[str, float]
    log_sd: dict[str, float]
    identified_vehicle: Vehicle = dataclasses.field(repr=False, metadata={'json': False})

    def as_dict(self) -> dict:
        """Return the ``--json`` document: the fields in order, without those marked ``json: False``."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self) if f.metadata.get('json', True)}


@dataclasses.dataclass(frozen=True, kw_only=True)
class RoadIdentification(Identification):
    """The output-error fit over the measured road (:func:`~.output_error.identify`).

    Attributes
    ----------
    residual : dict
        Channel -> relative RMS spectral residual (|test - model| / |test|), over all drives.
    seat_aw : dict
        ``test``, ``identified``, ``initial``: seat a_w, m/s^2 (a list per drive if several).
    drives : list of dict
        Per drive: the drive, its start on the road, time shift s, fit lines, residual, seat
        a_w, and the H1 estimates (``freq_hz``; per channel ``abs``, ``coherence``, ``model_abs``).
    band_hz : list of float
        The fit band, Hz.
    chi2_per_line : float
        Weighted residual sum of squares per degree of freedom.
    weights : dict
        The first drive's line weights.
    iterations, rounds, evaluations : int
        Levenberg-Marquardt iterations, weighting rounds, model evaluations.
    elapsed_s : float
        Wall time, s.
    timing_s : dict
        ``start_and_input_s``, ``fit_s``: wall time of the parts, s.
    warnings : list of str
        What the user should know about the inputs and the fit.
    """

    residual: dict[str, float]
    seat_aw: dict
    drives: list[dict]
    band_hz: list[float]
    chi2_per_line: float
    weights: dict
    iterations: int
    rounds: int
    evaluations: int
    elapsed_s: float
    timing_s: dict[str, float]
    warnings: list[str]


@dataclasses.dataclass(frozen=True, kw_only=True)
class ClassIdentification(Identification):
    """The fit of response PSDs with one free road level when only the road class is known.

    See :func:`~.class_fit.identify_class_only`.

    Attributes
    ----------
    residual : dict
        Channel -> RMS of the band-mean PSD error, dB (``residual_unit``).
    residual_unit : str
        The unit of ``residual``.
    road_level_factor : float
        The fitted road level over the class's nominal one.
    noise_floor_psd : dict
        Channel -> fitted white noise floor, (m/s^2)^2/Hz.
    road : dict
        ``iso_class``, the ``nominal`` and the ``fitted`` spectrum.
    seat_aw : dict
        ``test``, ``identified``, ``initial`` seat a_w, m/s^2 (a list per drive if several).
    seat_aw_note : str
        How ``identified`` and ``initial`` are computed.
    drives : list of dict
        Per drive: the drive, ``residual_db``, ``seat_aw``.
    band_hz : list of float
        The fit band, Hz.
    chi2_per_band : float
        Residual sum of squares per degree of freedom, dB^2.
    iterations : int
        Levenberg-Marquardt iterations.
    elapsed_s : float
        Wall time, s.
    warnings : list of str
        What the user should know about the inputs and the fit.
    """

    residual: dict[str, float]
    residual_unit: str
    road_level_factor: float
    noise_floor_psd: dict[str, float]
    road: dict
    seat_aw: dict
    seat_aw_note: str
    drives: list[dict]
    band_hz: list[float]
    chi2_per_band: float
    iterations: int
    elapsed_s: float
    warnings: list[str]


def result_head(vehicle, names, factors, estimate, interval, log_sd) -> dict:
    """Return the fields every method's :class:`Identification` has.

    They come from the fit's log factors' exponentials ``factors`` of the ``vehicle``'s initial
    values.
    """
    return {
        'parameters': list(names),
        'identified': estimate,
        'interval_95': interval,
        'initial': {n: float(getattr(vehicle, n)) for n in names},
        'change_percent': {n: 100.0 * (float(f) - 1.0) for n, f in zip(names, factors)},
        'log_sd': log_sd,
    }


def seat_aw_summary(per_drive: list[dict]) -> dict:
    """Return the seat a_w of ``test``, ``identified`` and ``initial`` from the drives' reports.

    They are the values of one drive, else a list per key.
    """
    one = len(per_drive) == 1
    return {
        key: (per_drive[0]['seat_aw'][key] if one else [d['seat_aw'][key] for d in per_drive])
        for key in ('test', 'identified', 'initial')
    }


@dataclasses.dataclass(frozen=True, kw_only=True)
class RoadFreeIdentification(Identification):
    """The road-free fit (:func:`~ride_analysis.roadfree.identify_road_free`).

    Attributes
    ----------
    interval_95_statistical, log_sd_statistical : dict
        The 95 % interval and log standard deviation from the sensor noise alone (without the
        calibration of the gains not fitted).
    gain_tolerance : float
        The calibration (95 %, relative) of the sensor gains not fitted.
    gain_sensitivity : dict
        Parameter -> sensor -> d log(parameter) / d log(sensor gain).
    wheel_sensors : dict
        Axle -> the wheel sensors of the drives (``imu``, ``travel``).
    sensor_gain : dict
        Sensor -> fitted gain against the body IMUs (``value``, ``interval_95``).
    residual : dict
        Channel -> relative RMS spectral residual over all drives.
    fit_statistic : float
        Weighted residual sum of squares per degree of freedom (1: within the sensor noise).
    seat_aw : dict
        ``test``, ``identified``, ``initial`` seat a_w, m/s^2 (a list per drive if several).
    seat_aw_note : str
        How ``identified`` and ``initial`` are computed.
    drives : list of dict
        Per drive: the drive and its wheel sensors, fit lines, bands, fit statistic, residual,
        seat a_w.
    band_hz : list of float
        The fit band, Hz.
    band_width_hz : float
        The width of one averaging band, Hz.
    iterations, evaluations : int
        Levenberg-Marquardt iterations (start and estimate), model evaluations.
    elapsed_s : float
        Wall time, s.
    timing_s : dict
        Wall time of the parts, s.
    warnings : list of str
        What the user should know about the inputs and the fit.
    """

    interval_95_statistical: dict[str, list[float]]
    log_sd_statistical: dict[str, float]
    gain_tolerance: float
    gain_sensitivity: dict[str, dict[str, float]]
    wheel_sensors: dict[str, list[str]]
    sensor_gain: dict[str, dict]
    residual: dict[str, float]
    fit_statistic: float
    seat_aw: dict
    seat_aw_note: str
    drives: list[dict]
    band_hz: list[float]
    band_width_hz: float
    iterations: int
    evaluations: int
    elapsed_s: float
    timing_s: dict[str, float]
    warnings: list[str]
