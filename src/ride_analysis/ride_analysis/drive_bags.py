"""Simulated drives as an instrumented vehicle records them.

They are for trying road-free ``identify`` and ``fleet health`` without a vehicle, and for the
tests, the benchmarks and the demo.

:func:`simulated_drive` drives a vehicle over a synthetic ISO 8608 road and returns what its
sensors read: the seat and body IMUs, the hub accelerometers, the suspension travel, with sensor
noise and gain errors. The IMUs sample as real ones do: the ride is simulated ``oversample``
times faster and each channel passes the same anti-alias filter down to ``fs``. (Sampled
directly at ``fs``, the hub accelerations would carry the images of the simulation's road,
which is piecewise linear between its samples, a 0.4 % gain at 200 Hz that no sensor sees.)
:func:`write_drive_bag` writes them as the suite's recorder does (rosbag2 MCAP, specific force
on the IMUs, ``vehicle/state`` with the speed; ``vehicle_id`` into metadata.yaml
``custom_data``).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from ride_common import names
from ride_common.constants import AXLES, GRAVITY, NS_PER_S

#: Sensor noise, RMS over the sample rate's band: MEMS IMUs on the body and seat (m/s^2),
#: higher-range hub accelerometers (m/s^2), potentiometer travel sensors (m).
NOISE = {
    'seat': 0.05,
    'front_body': 0.05,
    'rear_body': 0.05,
    'front_wheel': 0.2,
    'rear_wheel': 0.2,
    'front_travel': 1e-4,
    'rear_travel': 1e-4,
}
#: channel -> (model output, topic, frame); the travel channels are vehicle/axles joints.
IMU_CHANNELS = {
    'seat': ('seat_accel', names.SEAT_IMU, names.SEAT_FRAME),
    'front_body': ('front_body_accel', names.BODY_FRONT_IMU, names.FRONT_AXLE_FRAME),
    'rear_body': ('rear_body_accel', names.BODY_REAR_IMU, names.REAR_AXLE_FRAME),
    'front_wheel': ('front_unsprung_accel', names.WHEEL_FRONT_IMU, names.FRONT_WHEEL_FRAME),
    'rear_wheel': ('rear_unsprung_accel', names.WHEEL_REAR_IMU, names.REAR_WHEEL_FRAME),
}
TRAVEL_CHANNELS = {'front_travel': 'front_deflection', 'rear_travel': 'rear_deflection'}
#: The first stamp of a drive unless given (2023-11-14 22:13:20 UTC).
START_NS = 1_700_000_000 * NS_PER_S


@dataclasses.dataclass(frozen=True)
class SimulatedDrive:
    """What the sensors read.

    ``stamps_ns`` (N,), ``channels`` name -> (N,) (accelerations in m/s^2 without gravity, travel in
    m), ``speed`` m/s.
    """

    stamps_ns: np.ndarray
    channels: dict
    speed: float
    fs: float


def simulated_drive(
    vehicle,
    road: str = 'C',
    speed_kmh: float = 30.0,
    fs: float = 200.0,
    duration_s: float = 30.0,
    seed: int = 0,
    noise: dict | None = None,
    gains: dict | None = None,
    oversample: int = 5,
    start_ns: int = START_NS,
    elements=None,
) -> SimulatedDrive:
    """Simulate what the sensors of ``vehicle`` read on a synthetic ISO 8608 road.

    The road is of class ``road`` (from ``seed``), driven at ``speed_kmh``, the sensors sampled at
    ``fs`` for ``duration_s``: each channel through the anti-alias filter of an IMU (zero-phase FIR,
    the same on every channel) from the ride at ``oversample`` fs, times its gain (``gains``,
    default 1), plus white noise of the RMS in ``noise`` (default :data:`NOISE`; 0 for none), from
    ``seed``. ``elements``: the vehicle's nonlinear elements (:mod:`halfcar_model.elements`; None:
    the linear model).
    """
    import scipy.signal

    from halfcar_model.ride import drive

    noise = NOISE if noise is None else {**dict.fromkeys(NOISE, 0.0), **noise}
    gains = gains or {}
    n = int(round(duration_s * fs))
    ride = drive(vehicle, road, speed_kmh / 3.6, fs * oversample, (n + 1) / fs, seed=seed,
                 elements=elements).ride
    outputs = {name: IMU_CHANNELS[name][0] for name in IMU_CHANNELS} | TRAVEL_CHANNELS
    rng = np.random.default_rng(seed + 7919)
    channels = {}
    for name, output in outputs.items():
        x = ride.outputs[output]
        if oversample > 1:
            x = scipy.signal.decimate(x, oversample, ftype='fir', zero_phase=True)
        channels[name] = gains.get(name, 1.0) * x[:n] + noise[name] * rng.standard_normal(n)
    stamps = start_ns + np.rint(np.arange(n) * (1e9 / fs)).astype(np.int64)
    return SimulatedDrive(stamps, channels, speed_kmh / 3.6, fs)


def write_drive_bag(
    path,
    sim: SimulatedDrive,
    channels=tuple(IMU_CHANNELS) + tuple(TRAVEL_CHANNELS),
    vehicle_id: str | None = None,
) -> Path:
    """Write ``sim`` as the suite's recorder stores a drive.

    The IMU ``channels`` as sensor_msgs/Imu (specific force: gravity added), the travel ones as the
    suspension joints of vehicle/axles, vehicle/state with the driving speed at 50 Hz;
    ``vehicle_id`` into metadata.yaml custom_data.
    """
    from ride_bag import BagWriter
    from ride_bag.cdr.encode import imu_messages, joint_state_messages

    ns = sim.stamps_ns
    n = ns.size
    streams = []
    for name in channels:
        if name in IMU_CHANNELS:
            _, topic, frame = IMU_CHANNELS[name]
            force = np.zeros((n, 3))
            force[:, 2] = sim.channels[name] + GRAVITY
            streams.append(('/' + topic, 'sensor_msgs/msg/Imu', imu_messages(ns, force, frame_id=frame), 1))
    travel = [name for name in channels if name in TRAVEL_CHANNELS]
    if travel:
        joints = [names.suspension_joint(name.split('_')[0]) for name in travel]
        position = np.column_stack([sim.channels[name] for name in travel])
        streams.append(('/' + names.AXLES, 'sensor_msgs/msg/JointState',
                        joint_state_messages(ns, joints, position=position,
                                             frame_id=names.BASE_FRAME), 1))
    every = max(1, int(round(sim.fs / 50)))
    state_joints = names.STATE_JOINTS + (names.TRAVEL_JOINT,)
    m = ns[::every].size
    velocity = np.column_stack([np.zeros((m, 5)), np.full(m, sim.speed)])
    state = joint_state_messages(ns[::every], state_joints, position=np.zeros((m, 6)), velocity=velocity)
    streams.append(('/' + names.STATE, 'sensor_msgs/msg/JointState', state, every))
    custom = {'vehicle_id': str(vehicle_id)} if vehicle_id is not None else None
    with BagWriter(path, custom_data=custom) as w:
        for topic, kind, _, _ in streams:
            w.add_topic(topic, kind)
        for i, stamp in enumerate(ns.tolist()):
            for topic, _, messages, step in streams:
                if i % step == 0:
                    w.write(topic, messages[i // step], stamp + 20_000)
    return Path(path)


def as_wheel_drive(sim: SimulatedDrive, sensors: str = 'imu', name: str = 'simulated'):
    """Return ``sim`` as :func:`ride_analysis.wheel_drive.read_wheel_drive` reads its bag.

    Without writing one: the body channels and per axle the hub IMU (``sensors`` 'imu') or the
    travel.
    """
    from .measured_drive import MeasuredDrive
    from .wheel_drive import WheelDrive

    def centred(x):
        return x - x.mean()

    body = {c: centred(sim.channels[c]) for c in ('seat', 'front_body', 'rear_body')}
    t0 = sim.stamps_ns[0] * 1e-9
    drive = MeasuredDrive(name, sim.fs, t0, body, sim.speed, 'given')
    key = '{}_wheel' if sensors == 'imu' else '{}_travel'
    axles = AXLES
    inputs = {a: centred(sim.channels[key.format(a)]) for a in axles}
    return WheelDrive(drive, inputs, dict.fromkeys(axles, sensors), dict.fromkeys(axles, name))
