"""Validating the model against a measured drive: the test half of the study (its Figure 15 b).

A drive is a bag recorded on the vehicle (``bag_recorder_node``, or ``ros2 bag record``): the
seat's ``sensor_msgs/Imu`` on ``/vehicle/seat/imu`` and, when present, the body's above the
front and rear axle on ``/vehicle/body/front/imu`` and ``/vehicle/body/rear/imu``
(``linear_acceleration.z``: specific force, gravity included), and the driving speed as the
``road_travel`` velocity of ``/vehicle/state`` (or given). :func:`read_drive` puts the channels
on one uniform time grid (the seat's rate), gravity and sensor offsets removed.

:func:`validate_drive` simulates the same vehicle at that speed over the measured road (MR, the
profile the drive went over; :func:`halfcar_model.ride.drive`) and over a synthetic road of its
ISO 8608 class (SR), and compares per channel: a_w (W_k, ISO 2631-1) and RMS of test, MR and SR
with their relative errors, the Welch PSDs over 0.5-80 Hz, the coherence of MR with the test,
and the third-octave bands where the model over- or under-predicts. Where the drive starts on
the profile is found by cross-correlating the simulated and the measured accelerations over
every offset (:func:`find_start`); the MR channels are the simulation over the whole road,
read at that offset. :func:`validate` runs several drives and tabulates a_w against speed (the
paper's Figure 15 b: speed x test / MR / SR).

No rclpy here: the bag is read with :mod:`ride_bag`'s vectorised decoders.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np

from ride_common.timestamps import to_nanoseconds
from ridecomfort_ros import contract

#: Measured channels: name -> (model output, Imu topic). The seat is required, the body optional.
CHANNELS = {
    'seat': ('seat_accel', contract.qualified(contract.SEAT_IMU)),
    'front_body': ('front_body_accel', contract.qualified(contract.BODY_FRONT_IMU)),
    'rear_body': ('rear_body_accel', contract.qualified(contract.BODY_REAR_IMU)),
}
STATE_TOPIC = contract.qualified(contract.STATE)
#: The PSD band of the comparison (the W_k band of ISO 2631-1), Hz.
VALIDATION_BAND = (0.5, 80.0)
#: Bands where the model is off by more than this are reported as over/under-predicted, dB.
TOLERANCE_DB = 1.0
#: Welch segments span this many periods of the lowest frequency of the band (4 at 0.5 Hz: 8 s,
#: 0.125 Hz lines) ...
SEGMENT_PERIODS = 4.0
#: ... and a drive must hold at least this many half-overlapping segments.
MIN_SEGMENTS = 3
#: A speed in the bag that varies more than this (relative standard deviation) is reported.
SPEED_SPREAD_WARN = 0.02
#: Bands where the test's coherence with MR is below this are not judged (noise, unmodelled).
COHERENT = 0.5
#: Below this mean normalised cross-correlation the drive hardly matches the road: reported.
LOW_CORRELATION = 0.5


@dataclasses.dataclass(frozen=True)
class MeasuredDrive:
    """One recorded drive on a uniform time grid: ``accel`` channel -> vertical acceleration
    (m/s^2, mean removed: gravity and the sensor offset), sampled at ``fs`` (Hz) from ``t0``
    (s, the stamps' time base); ``speed`` in m/s and where it came from (``'bag'``: the
    ``road_travel`` velocity of /vehicle/state, ``'given'``)."""

    path: str
    fs: float
    t0: float
    accel: dict
    speed: float
    speed_source: str
    warnings: tuple = ()

    @property
    def samples(self) -> int:
        return int(self.accel['seat'].size)

    @property
    def duration_s(self) -> float:
        return self.samples / self.fs

    @property
    def channels(self) -> tuple[str, ...]:
        return tuple(name for name in CHANNELS if name in self.accel)

    @property
    def speed_kmh(self) -> float:
        return self.speed * 3.6

    def describe(self) -> dict:
        return {
            'bag': self.path,
            'speed_kmh': self.speed_kmh,
            'speed_source': self.speed_source,
            'fs_hz': self.fs,
            'duration_s': self.duration_s,
            'samples': self.samples,
            'channels': list(self.channels),
        }


def _speed_from_state(bag, origin_ns: int, span) -> tuple[float | None, float]:
    """Median driving speed (m/s) of /vehicle/state's road_travel velocity within the span (s
    after ``origin_ns``) of the seat stamps, and its relative spread; None when the bag does
    not have it."""
    if STATE_TOPIC not in bag.topics or not bag.topics[STATE_TOPIC].message_count:
        return None, 0.0
    js = bag.read_joint_state(STATE_TOPIC)
    if contract.TRAVEL_JOINT not in js.names:
        return None, 0.0
    v = js.column('velocity', contract.TRAVEL_JOINT)
    t = (
        (js.stamp_ns if np.any(js.stamp_ns) else js.log_time_ns).astype(np.int64) - origin_ns
    ) * 1e-9
    inside = (t >= span[0] - 1e-6) & (t <= span[1] + 1e-6) & np.isfinite(v)
    v = v[inside] if np.any(inside) else v[np.isfinite(v)]
    if v.size == 0 or not np.median(v) > 0:
        return None, 0.0
    median = float(np.median(v))
    return median, float(np.std(v) / median)


def vertical_series(bag, topic: str, what: str) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """Stamps (ns) and vertical specific force (m/s^2) of an Imu topic read as every recording
    is (:func:`comfort_eval.bag_analysis.seat_record`: the vertical from the record's gravity,
    the stamps' grid, gaps read across, the longest ride), with its warnings."""
    from comfort_eval.bag_analysis import SeatOptions, seat_record
    record, vertical, _, origin, _, notes = seat_record(bag, topic, SeatOptions(gaps='bridged'), what)
    ride = record.ride
    ns = origin + to_nanoseconds(ride.times)
    return ns, ride.values[:, 2], notes + list(record.warnings) + list(ride.warnings) + list(vertical.warnings)


def read_drive(path, speed_kmh: float | None = None, need_speed: bool = True) -> MeasuredDrive:
    """The drive recorded in the bag at ``path`` (see the module docstring).

    Each channel is read as every recording is (:func:`comfort_eval.bag_analysis.seat_record`:
    header stamps, else log times; the vertical from the record's gravity, so that a y-up or
    tilted IMU gives its vertical; rides split where the stamps start over, the longest seat
    ride taken and the others named with the seconds left out; samples in stamp order; the
    rate of the stamps' grid), each body channel's ride the one recorded with the seat's. The
    seat's rate sets the grid ``t0 + k / fs``; every channel is read there by linear
    interpolation of its own samples, across gaps too (the drive's time runs on: the road
    position needs it; each gap is a warning). Times stay in integer nanoseconds until they are
    made relative to the first sample (epoch seconds as floats resolve only 0.2 us).
    ``speed_kmh`` overrides the bag's speed. Raises ValueError (one line) for a bag without a
    seat IMU and, with ``need_speed``, for a speed that cannot be found (without it such a
    drive's speed is NaN, source ``'none'``: road-free identification does not use it).
    """
    from comfort_eval.bag_analysis import SeatOptions, seat_record
    from comfort_eval.recording import matching_ride
    from ride_bag import BagReader

    path = str(path)
    warnings: list[str] = []
    options = SeatOptions(gaps='bridged')
    seat_topic = CHANNELS['seat'][1]
    with BagReader(path) as bag:
        if seat_topic not in bag.topics or not bag.topics[seat_topic].message_count:
            raise ValueError(
                f'{path}: no seat IMU ({seat_topic}, sensor_msgs/msg/Imu) in the bag: '
                'a drive needs one'
            )
        if bag.topics[seat_topic].message_count < 2:
            raise ValueError(f'{path}: the seat IMU has {bag.topics[seat_topic].message_count} message(s): '
                             'not a drive')
        record, vertical, _, origin, log_ns, notes = seat_record(bag, seat_topic, options, f'{path}: {seat_topic}')
        ride = record.ride
        warnings += notes + list(record.warnings) + list(ride.warnings) + list(vertical.warnings)
        lo_ns, hi_ns = int(log_ns[ride.source].min()), int(log_ns[ride.source].max())
        series = {'seat': (ride.times, ride.values[:, 2])}
        for name in ('front_body', 'rear_body'):
            topic = CHANNELS[name][1]
            if topic in bag.topics and bag.topics[topic].message_count > 1:
                body, body_vertical, _, body_origin, body_log, body_notes = seat_record(
                    bag, topic, options, f'{path}: {topic}')
                match = matching_ride(body, body_log, lo_ns, hi_ns)
                if match is None:
                    warnings.append(f'{path}: {topic} has no samples over the seat ride; left out')
                    continue
                warnings += body_notes + list(match.warnings) + list(body_vertical.warnings)
                series[name] = (match.times + (body_origin - origin) * 1e-9, match.values[:, 2])
        span = (float(series['seat'][0][0]), float(series['seat'][0][-1]))
        found, spread = _speed_from_state(bag, origin, span)
    fs = ride.fs
    if speed_kmh is not None:
        speed, source = float(speed_kmh) / 3.6, 'given'
        if found is not None and abs(found / speed - 1) > 0.01:
            warnings.append(
                f'{path}: the bag says {3.6 * found:.4g} km/h, {speed_kmh:g} km/h given is used'
            )
    elif found is not None:
        speed, source = found, 'bag'
        if need_speed and spread > SPEED_SPREAD_WARN:
            warnings.append(
                f'{path}: the speed varies by {100 * spread:.1f} % (standard deviation); '
                'the model drives at its median, constant'
            )
    elif not need_speed:
        speed, source = math.nan, 'none'
    else:
        raise ValueError(
            f'{path}: the speed cannot be found (no {contract.TRAVEL_JOINT} velocity on '
            f'{STATE_TOPIC}): give it with --speed-kmh (--speeds-kmh for several bags)'
        )
    # the common span of the channels (a body channel covering less than 90 % is left out)
    lo, hi = span
    for name in list(series):
        tb = series[name][0]
        if name != 'seat' and (tb.size < 2 or min(hi, tb[-1]) - max(lo, tb[0]) < 0.9 * (hi - lo)):
            warnings.append(
                f'{path}: {CHANNELS[name][1]} covers too little of the drive; left out'
            )
            del series[name]
    for name, (tb, _) in series.items():
        lo, hi = max(lo, float(tb[0])), min(hi, float(tb[-1]))
    n = int(math.floor((hi - lo) * fs + 1e-6)) + 1
    if n < 2:
        raise ValueError(f'{path}: the drive has fewer than 2 samples')
    grid = lo + np.arange(n) / fs
    accel = {}
    for name, (tb, a) in series.items():
        if not np.all(np.isfinite(a)):
            raise ValueError(f'{path}: {CHANNELS[name][1]} has non-finite accelerations')
        x = np.interp(grid, tb, a)
        accel[name] = x - x.mean()
    return MeasuredDrive(path, fs, origin * 1e-9 + lo, accel, speed, source, tuple(warnings))


def welch_segment(drive: MeasuredDrive, band) -> int:
    """Samples per Welch segment for ``band`` (Hz): :data:`SEGMENT_PERIODS` periods of its low
    end. Raises ValueError (one line) for a drive too short for :data:`MIN_SEGMENTS` of them."""
    lo = float(band[0])
    segment = int(round(SEGMENT_PERIODS / lo * drive.fs))
    needed = (MIN_SEGMENTS + 1) * segment // 2
    if drive.samples < needed:
        raise ValueError(
            f'{drive.path}: the drive lasts {drive.duration_s:.3g} s; the band from {lo:g} Hz '
            f'needs at least {needed / drive.fs:.3g} s ({MIN_SEGMENTS} Welch segments of '
            f'{segment / drive.fs:.3g} s, half overlapping)'
        )
    return segment


def checked_band(
    drive: MeasuredDrive, band, what: str = 'band'
) -> tuple[tuple[float, float], list[str]]:
    """``band`` (Hz) limited to 0.45 fs, with a warning when it had to be."""
    lo, hi = float(band[0]), float(band[1])
    top = 0.45 * drive.fs
    if lo >= top:
        raise ValueError(
            f'{drive.path}: the {what} starts at {lo:g} Hz, above what {drive.fs:g} Hz '
            'sampling carries'
        )
    if hi > top:
        return (lo, top), [
            f'{drive.path}: the {what} ends at {top:.4g} Hz, 0.45 of the {drive.fs:g} Hz '
            f'sample rate, not {hi:g} Hz'
        ]
    return (lo, hi), []


# -- where the drive starts on the profile --------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class Start:
    """Where a drive starts on the profile: the simulation over the whole road matches the drive
    best ``lag`` samples (+ ``fraction``, parabolic refinement) after its own start.
    ``front_start_m``: the front wheel's distance from the profile's first point at the drive's
    first sample; ``start_offset_m``: the rear wheel's (0: the rear wheel on the profile's first
    point, as the suite's drives start). ``correlation``: the mean normalised cross-correlation
    of the channels at the lag (1 = identical shape)."""

    lag: int
    fraction: float
    correlation: float
    front_start_m: float
    start_offset_m: float

    def as_dict(self) -> dict:
        return dataclasses.asdict(self)


def simulate_over(vehicle, road, drive: MeasuredDrive):
    """The ride of ``vehicle`` over the whole ``road`` (a processed profile) at the drive's speed
    and rate; raises ValueError (one line) when the road is shorter than the drive."""
    from halfcar_model.ride import drive as drive_over

    sim = drive_over(vehicle, road, drive.speed, drive.fs)
    if sim.ride.t.size < drive.samples:
        raise ValueError(
            f'{road.info.get("source", "the road")}: the road ({road.length_m:g} m, '
            f'{sim.ride.t.size / drive.fs:.4g} s at {drive.speed_kmh:.4g} km/h after the '
            f'wheelbase) is shorter than the drive {drive.path} ({drive.duration_s:.4g} s, '
            f'{drive.duration_s * drive.speed:.4g} m)'
        )
    return sim


def find_start(drive: MeasuredDrive, simulated: dict, vehicle) -> Start:
    """The offset of the drive on the profile: the lag that maximises the mean over the channels
    of the normalised cross-correlation between the measured accelerations and the simulated
    ones (``simulated``: model output name -> the ride over the whole road, see
    :func:`simulate_over`)."""
    import scipy.signal
    from halfcar_model.ride import first_ride_index

    n = drive.samples
    score = 0.0
    for name in drive.channels:
        a = drive.accel[name]
        b = np.asarray(simulated[CHANNELS[name][0]], dtype=float)
        b = b - b.mean()
        cross = scipy.signal.correlate(b, a, mode='valid', method='fft')
        energy = np.concatenate(([0.0], np.cumsum(b * b)))
        local = np.sqrt(np.maximum(energy[n:] - energy[:-n], 1e-300))
        score = score + cross / (local * max(np.linalg.norm(a), 1e-300))
    score = np.asarray(score) / len(drive.channels)
    lag = int(np.argmax(score))
    fraction = 0.0
    if 0 < lag < score.size - 1:
        s0, s1, s2 = score[lag - 1], score[lag], score[lag + 1]
        curvature = s0 - 2 * s1 + s2
        if curvature < 0:
            fraction = float(np.clip(0.5 * (s0 - s2) / curvature, -0.5, 0.5))
    step = drive.speed / drive.fs
    front = (first_ride_index(vehicle, drive.speed, drive.fs) + lag + fraction) * step
    return Start(lag, fraction, float(score[lag]), float(front), float(front - vehicle.wheelbase))


def front_input(road, speed: float, fs: float, front_start_m: float, samples: int, history: int):
    """The road under the front wheel for a drive starting with the front wheel at
    ``front_start_m`` (m from the profile's first point): ``(q, K)``, ``q`` holding up to
    ``history`` samples before the drive (as many as the road has, K) and the drive's
    ``samples`` (m, :func:`road_profile.wheel_inputs.front_wheel_input`)."""
    from road_profile.wheel_inputs import front_wheel_input

    step = speed / fs
    length = road.length_m
    on_road = int(math.floor((length - front_start_m) / step + 1e-9)) + 1
    if on_road < samples - 2:
        raise ValueError(
            f'{road.info.get("source", "the road")}: the drive runs '
            f'{front_start_m + (samples - 1) * step - length:.3g} m past the end of the road'
        )
    back = max(0, min(int(history), int(math.floor(front_start_m / step + 1e-9))))
    x0 = float(road.distance[0])
    inside = min(samples, on_road)
    q = front_wheel_input(
        road.distance,
        road.elevation,
        speed,
        fs,
        n_samples=back + inside,
        start_m=x0 + front_start_m - back * step,
    )
    if inside < samples:  # a sample or two past the end (a refined start): held
        q = np.concatenate((q, np.full(samples - inside, q[-1])))
    return q, back


# -- spectra and bands ----------------------------------------------------------------------------


def third_octave_bands(band) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(centre, low, high) of the base-10 third-octave bands (IEC 61260: 10^(k/10) Hz) whose
    centres lie within ``band`` (Hz)."""
    k = np.arange(
        math.ceil(10 * math.log10(band[0]) - 1e-9), math.floor(10 * math.log10(band[1]) + 1e-9) + 1
    )
    center = 10.0 ** (k / 10)
    return center, center * 10**-0.05, center * 10**0.05


def band_means(f, psd, low, high) -> np.ndarray:
    """Mean PSD over the lines of each band [low, high) (NaN where a band has no line)."""
    out = np.full(low.size, np.nan)
    for i, (lo, hi) in enumerate(zip(low, high)):
        inside = (f >= lo) & (f < hi)
        if np.any(inside):
            out[i] = float(np.mean(psd[inside]))
    return out


def deviating_bands(ratio_db, low, high, tolerance_db: float) -> dict:
    """Runs of adjacent bands where the model is above (``over``) or below (``under``) the test
    by more than ``tolerance_db``: each ``{'lo_hz', 'hi_hz', 'worst_db'}``."""
    out = {'over': [], 'under': []}
    for kind, sign in (('over', 1.0), ('under', -1.0)):
        run = None
        for i, r in enumerate(ratio_db):
            if math.isfinite(r) and sign * r > tolerance_db:
                if run is None:
                    run = {'lo_hz': float(low[i]), 'hi_hz': float(high[i]), 'worst_db': float(r)}
                else:
                    run['hi_hz'] = float(high[i])
                    run['worst_db'] = (
                        float(r) if sign * r > sign * run['worst_db'] else run['worst_db']
                    )
            elif run is not None:
                out[kind].append(run)
                run = None
        if run is not None:
            out[kind].append(run)
    return out


def _metrics(x, fs) -> dict:
    from comfort_eval.evaluator import evaluate

    return {'aw': float(evaluate(x, fs, 'Wk').aw), 'rms': float(np.std(x))}


def _error(model: float, test: float) -> float:
    return model / test - 1.0 if test > 0 else math.nan


def compare_channel(
    test, models: dict, fs: float, band, segment: int, tolerance_db: float
) -> dict:
    """One channel of :func:`validate_drive`: test against each model signal (``models``: 'mr',
    'sr' -> array or None). Over- and under-prediction is looked for in the *coherent* bands
    only: where the test is coherent with MR (band-mean coherence at least :data:`COHERENT`;
    all bands without MR), i.e. where the test is the road's response and not sensor noise or
    what the model leaves out."""
    import scipy.signal

    kw = dict(fs=fs, window='hann', nperseg=segment, detrend='constant')
    f, g_test = scipy.signal.welch(test, **kw)
    inside = (f >= band[0]) & (f <= band[1])
    center, low, high = third_octave_bands(band)
    test_bands = band_means(f, g_test, low, high)
    result = {'test': _metrics(test, fs)}
    psd = {'freq_hz': f[inside], 'test': g_test[inside]}
    bands = {'centre_hz': center, 'lo_hz': low, 'hi_hz': high, 'test': test_bands}
    coherent = np.ones(center.size, dtype=bool)
    if models.get('mr') is not None:
        _, coherence = scipy.signal.coherence(test, models['mr'], **kw)
        psd['coherence_mr'] = coherence[inside]
        bands['coherence_mr'] = band_means(f, coherence, low, high)
        coherent = np.nan_to_num(bands['coherence_mr']) >= COHERENT
    bands['coherent'] = coherent
    over, under = {}, {}
    for key, x in models.items():
        if x is None:
            result[key] = None
            psd[key] = bands[key] = bands[f'{key}_db'] = None
            over[key] = under[key] = None
            continue
        m = _metrics(x, fs)
        m.update(
            aw_error=_error(m['aw'], result['test']['aw']),
            rms_error=_error(m['rms'], result['test']['rms']),
        )
        result[key] = m
        _, g = scipy.signal.welch(x, **kw)
        psd[key] = g[inside]
        bands[key] = band_means(f, g, low, high)
        with np.errstate(divide='ignore', invalid='ignore'):
            bands[f'{key}_db'] = 10 * np.log10(bands[key] / test_bands)
        runs = deviating_bands(
            np.where(coherent, bands[f'{key}_db'], np.nan), low, high, tolerance_db
        )
        over[key], under[key] = runs['over'], runs['under']
    result.update(psd=psd, bands=bands, model_over=over, model_under=under)
    return result


def sr_class(road_source, road) -> str | None:
    """The ISO 8608 class of the synthetic road (SR): the given class, or the class of the
    measured road's fit with w = 2 (None when the profile could not be fitted)."""
    if road_source.kind == 'iso':
        return road_source.what
    return road.info.get('iso_class_w2') or road.info.get('iso_class')


def validate_drive(
    vehicle,
    road_source,
    road,
    drive: MeasuredDrive,
    seed: int = 0,
    band=VALIDATION_BAND,
    tolerance_db: float = TOLERANCE_DB,
) -> dict:
    """Test (the measured drive) against the model over the measured road (MR; ``road`` the
    processed profile, None for an ``iso:`` road) and over a synthetic road of its class (SR,
    from ``seed``), per channel (see the module docstring)."""
    from halfcar_model.ride import drive as drive_over

    band, warnings = checked_band(drive, band)
    segment = welch_segment(drive, band)
    warnings = list(drive.warnings) + warnings
    result = drive.describe()
    mr = None
    if road is not None:
        sim = simulate_over(vehicle, road, drive)
        start = find_start(drive, sim.ride.outputs, vehicle)
        if start.correlation < LOW_CORRELATION:
            warnings.append(
                f'{drive.path}: the drive matches the road poorly (correlation '
                f'{start.correlation:.2f}): is it the road driven, and the speed right?'
            )
        mr = {
            name: sim.ride.outputs[CHANNELS[name][0]][start.lag : start.lag + drive.samples]
            for name in drive.channels
        }
        result['start'] = start.as_dict()
    else:
        result['start'] = None
    cls = sr_class(road_source, road)
    sr = None
    if cls is None:
        warnings.append(
            f'{road_source.text}: the profile has no ISO 8608 fit: no synthetic road (SR)'
        )
    else:
        ride = drive_over(vehicle, cls, drive.speed, drive.fs, drive.duration_s, seed=seed).ride
        sr = {name: ride.outputs[CHANNELS[name][0]][: drive.samples] for name in drive.channels}
    result['sr_road'] = (
        None if cls is None else {'iso_class': cls, 'seed': seed, 'source': f'iso:{cls}'}
    )
    result['channels'] = {
        name: compare_channel(
            drive.accel[name],
            {
                'mr': None if mr is None else mr[name] - mr[name].mean(),
                'sr': None if sr is None else sr[name] - sr[name].mean(),
            },
            drive.fs,
            band,
            segment,
            tolerance_db,
        )
        for name in drive.channels
    }
    result['band_hz'] = list(band)
    result['warnings'] = warnings
    return result


def speed_table(drives: list[dict], channel: str = 'seat') -> dict:
    """a_w of test, MR and SR against speed (the paper's Figure 15 b), drives sorted by speed."""
    rows = sorted((d for d in drives if channel in d['channels']), key=lambda d: d['speed_kmh'])

    def column(key, field='aw'):
        return [
            None if r['channels'][channel][key] is None else r['channels'][channel][key][field]
            for r in rows
        ]

    return {
        'channel': channel,
        'speeds_kmh': [r['speed_kmh'] for r in rows],
        'bags': [r['bag'] for r in rows],
        'test': column('test'),
        'mr': column('mr'),
        'sr': column('sr'),
        'mr_error': column('mr', 'aw_error'),
        'sr_error': column('sr', 'aw_error'),
    }


def load_road(road_source, processing: dict | None = None):
    """The processed profile of a ``--road FILE`` (None for ``iso:``)."""
    if road_source.kind == 'iso':
        return None
    from road_profile.roads import profile_road

    if not Path(road_source.what).is_file():
        raise ValueError(f'--road {road_source.what}: no such file')
    return profile_road(road_source.what, **(processing or {}))


@dataclasses.dataclass(frozen=True, kw_only=True)
class ValidationResult:
    """The result of :func:`validate`; :meth:`as_dict` is the ``ridecomfort validate --json``
    document (before the verb's ``vehicle``), keys in the order of the fields.

    Attributes
    ----------
    road : dict
        ``source`` (the ``--road`` text) and ``mr``: the measured road (``source``, ISO 8608
        ``iso_class``, ``iso_class_w2``, ``Gd_n0`` m^3, ``w``, ``length_m``), None for iso.
    band_hz : list of float
        The comparison band, Hz.
    tolerance_db : float
        The band deviation that counts as a model over or under the test, dB.
    drives : list of dict
        :func:`validate_drive` per drive: test against MR and SR per channel (a_w and RMS
        m/s^2 and their errors, PSDs, third-octave bands), the start on the road, warnings.
    speed_table : dict
        Seat a_w of test, MR and SR against the drives' speeds (km/h).
    warnings : list of str
        The drives' warnings.
    """

    road: dict
    band_hz: list[float]
    tolerance_db: float
    drives: list[dict]
    speed_table: dict
    warnings: list[str]

    def as_dict(self) -> dict:
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}


def validate(
    vehicle,
    road_source,
    drives: list[MeasuredDrive],
    road=None,
    seed: int = 0,
    band=VALIDATION_BAND,
    tolerance_db: float = TOLERANCE_DB,
) -> ValidationResult:
    """:func:`validate_drive` for each drive and the speed table; ``road`` the processed profile
    of a FILE road (read with :func:`load_road` when not given)."""
    if road is None and road_source.kind != 'iso':
        road = load_road(road_source)
    results = [
        validate_drive(vehicle, road_source, road, d, seed, band, tolerance_db) for d in drives
    ]
    return ValidationResult(
        road={
            'source': road_source.text,
            'mr': None
            if road is None
            else {
                **{
                    key: road.info[key]
                    for key in ('source', 'iso_class', 'iso_class_w2', 'Gd_n0', 'w')
                    if key in road.info
                },
                'length_m': road.length_m,
            },
        },
        band_hz=results[0]['band_hz'] if results else list(band),
        tolerance_db=tolerance_db,
        drives=results,
        speed_table=speed_table(results),
        warnings=[w for r in results for w in r['warnings']],
    )
