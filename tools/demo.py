"""The README's main job (`make demo`): the whole suite, as a user would run it.

1. `ridecomfort graph --optimize --record`: the ROS graph as processes (road, vehicle, comfort,
   optimiser nodes and a bag recorder per drive); the default vehicle drives an ISO 8608 class
   C road at 30 km/h, the optimiser service finds and applies the optimum to the running
   vehicle node, the same road is driven again, and the before/after table is printed;
2. `ridecomfort bag analyze` on both recorded bags;
3. `ridecomfort report` on the run, with both bags;
4. `ridecomfort identify` on a drive of a perturbed vehicle (front stiffness -15 %, rear damping
   +20 %) over the shipped measured road, recorded with sensor noise: recovered against true;
5. `ridecomfort identify` without a road (road-free): the same perturbed vehicle over a
   synthetic class D road that nobody tells it, its body, seat and hub IMUs recorded with noise
   and 1 % gain errors: recovered against true.
Everything goes to out/demo-<UTC time>/. Steps 4 and 5 run beside step 3 (they do not use its
output; the report is one process on one core), their output held until the report's is shown.
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
import datetime
import io
import os
from pathlib import Path
import subprocess
import sys

from ridecomfort_ros.transport import configure_transport

BIN = Path(sys.executable).parent
#: The identify step: the perturbed parameters and the drive.
PERTURBATION = {'front_suspension_stiffness': 0.85, 'rear_suspension_damping': 1.20}
IDENTIFY_SPEED_KMH, IDENTIFY_FS, IDENTIFY_NOISE, IDENTIFY_S = 30.0, 200.0, 0.05, 40.0
#: The road-free step: a drive over a synthetic road the identification is not told.
ROAD_FREE_ROAD, ROAD_FREE_SPEED_KMH, ROAD_FREE_S = 'D', 35.0, 40.0
ROAD_FREE_GAINS = {'seat': 1.01, 'front_body': 0.99, 'rear_body': 1.01, 'front_wheel': 0.99,
                   'rear_wheel': 1.01}


def ridecomfort(*args: str) -> None:
    print(f'\n$ ridecomfort {" ".join(args)}', flush=True)
    subprocess.run([str(BIN / 'ridecomfort'), *args], check=True)


def record_perturbed_drive(bag: Path) -> dict:
    """A drive of the perturbed vehicle over the shipped measured road, as the vehicle node and
    bag_recorder_node store it: seat and body IMUs (specific force, sensor noise added) and the
    speed on /vehicle/state. Returns the true parameters."""
    import numpy as np

    from halfcar_model.ride import drive
    from halfcar_model.vehicle import default_vehicle
    from ride_bag import BagWriter
    from ride_bag.cdr.encode import imu_messages, joint_state_messages
    from ride_common import names
    from ride_common.constants import GRAVITY
    from ride_common.timestamps import to_nanoseconds
    from road_profile.roads import profile_road
    v = default_vehicle()
    truth = v.replace(**{name: factor * getattr(v, name) for name, factor in PERTURBATION.items()})
    speed = IDENTIFY_SPEED_KMH / 3.6
    ride = drive(truth, profile_road(), speed, IDENTIFY_FS, IDENTIFY_S).ride
    rng = np.random.default_rng(14)
    ns = 1_700_000_000_000_000_000 + to_nanoseconds(ride.t)
    topics = {names.SEAT_IMU: ('seat_accel', 'seat'),
              names.BODY_FRONT_IMU: ('front_body_accel', 'front_axle'),
              names.BODY_REAR_IMU: ('rear_body_accel', 'rear_axle')}
    with BagWriter(bag) as w:
        streams = []
        for topic, (output, frame) in topics.items():
            force = np.zeros((ns.size, 3))
            noise = IDENTIFY_NOISE * rng.standard_normal(ns.size)
            force[:, 2] = ride.outputs[output] + GRAVITY + noise
            w.add_topic('/' + topic, 'sensor_msgs/msg/Imu')
            streams.append(('/' + topic, imu_messages(ns, force, frame_id=frame)))
        joints = names.STATE_JOINTS + (names.TRAVEL_JOINT,)
        m = ns[::4].size
        velocity = np.column_stack([np.zeros((m, 5)), np.full(m, speed)])
        state = joint_state_messages(ns[::4], joints, position=np.zeros((m, 6)), velocity=velocity)
        w.add_topic('/' + names.STATE, 'sensor_msgs/msg/JointState')
        for i, stamp in enumerate(ns.tolist()):
            for topic, messages in streams:
                w.write(topic, messages[i], stamp)
            if i % 4 == 0:
                w.write('/' + names.STATE, state[i // 4], stamp)
    return {name: float(getattr(truth, name)) for name in PERTURBATION}


def identify_step(out: Path, file) -> None:
    """Record a drive of a perturbed vehicle, identify it with `ridecomfort identify`, print
    recovered against true to ``file``."""
    from road_profile.measured import default_measured_road
    bag = out / 'bag_perturbed'
    truth = record_perturbed_drive(bag)
    args = ['identify', '--bag', str(bag), '--road', str(default_measured_road()),
            '--write-vehicle', str(out / 'vehicle_identified.yaml')]
    print_identified(args, truth, f'a drive of a perturbed vehicle, {IDENTIFY_S:g} s at '
                     f'{IDENTIFY_SPEED_KMH:g} km/h, noise {IDENTIFY_NOISE:g} m/s^2', file)


def road_free_step(out: Path, file) -> None:
    """The perturbed vehicle over a synthetic road it is not told, body, seat and hub IMUs
    recorded with noise and gain errors; `ridecomfort identify` without --road, printed to
    ``file``."""
    from halfcar_model.vehicle import default_vehicle
    from ride_analysis.drive_bags import simulated_drive, write_drive_bag
    v = default_vehicle()
    truth = v.replace(**{name: factor * getattr(v, name) for name, factor in PERTURBATION.items()})
    bag = out / 'bag_any_road'
    write_drive_bag(bag, simulated_drive(truth, ROAD_FREE_ROAD, ROAD_FREE_SPEED_KMH, 200.0,
                                         ROAD_FREE_S, seed=24, gains=ROAD_FREE_GAINS))
    print_identified(['identify', '--bag', str(bag)],
                     {name: float(getattr(truth, name)) for name in PERTURBATION},
                     f'no road given: the perturbed vehicle over a class {ROAD_FREE_ROAD} road, '
                     f'{ROAD_FREE_S:g} s at {ROAD_FREE_SPEED_KMH:g} km/h, noise on every IMU, '
                     'gains +-1 %', file)


def print_identified(args, truth: dict, what: str, file) -> None:
    """Run `ridecomfort ARGS --json`, print the parameters recovered against true to ``file``."""
    import json
    print(f'\n$ ridecomfort {" ".join(args)} --json   # {what}', file=file)
    result = json.loads(subprocess.run([str(BIN / 'ridecomfort'), *args, '--json'], check=True,
                                       capture_output=True, text=True).stdout)
    print(f'{"parameter":<30}{"initial":>10}{"true":>10}{"identified":>12}{"error":>9}'
          '   95 % interval', file=file)
    for name in result['parameters']:
        true = truth.get(name, result['initial'][name])
        lo, hi = result['interval_95'][name]
        found = result['identified'][name]
        print(f'{name:<30}{result["initial"][name]:>10.1f}{true:>10.1f}{found:>12.1f}'
              f'{100 * (found / true - 1):>+8.2f}%   {lo:.1f} .. {hi:.1f}', file=file)
    aw = result['seat_aw']
    written = f'; vehicle file {result["vehicle_file"]}' if result.get('vehicle_file') else ''
    print(f'seat a_w: test {aw["test"]:.4f}, identified {aw["identified"]:.4f}, initial '
          f'{aw["initial"]:.4f} m/s^2; {result["method"]}, identified in '
          f'{result["elapsed_s"]:.2f} s{written}', file=file)


def main() -> int:
    configure_transport()          # DDS on this machine only (loopback sockets)
    # a domain of its own unless the user chose one, so other ROS 2 graphs here do not mix in
    os.environ.setdefault('ROS_DOMAIN_ID', str(1 + os.getpid() % 100))      # 1-100: valid DDS ports
    stamp = datetime.datetime.now(datetime.timezone.utc).strftime('%Y%m%dT%H%M%SZ')
    out = Path('out') / f'demo-{stamp}'
    ridecomfort('graph', '--road', 'iso:C', '--speed-kmh', '30', '--length-m', '500', '--optimize', '--record',
                '--out', str(out))
    for label in ('before', 'after'):
        ridecomfort('bag', 'analyze', str(out / f'bag_{label}'))
    bag = out / 'bag_after'
    print(f'\nThe bags are rosbag2 MCAP (ROS_DOMAIN_ID={os.environ["ROS_DOMAIN_ID"]} was used):\n'
          f'  on a real ROS 2 Jazzy install: ros2 bag info {bag}   and   ros2 bag play {bag}\n'
          f'  Foxglove or PlotJuggler: open {bag / "bag_after_0.mcap"}\n'
          f'  here: bag_player_node --ros-args -p bag:={bag} -p wait_for_subscribers:=1\n'
          f'        (played into comfort_eval_node: the same numbers)',
          flush=True)
    # the report's time histories simulate the demo's own road (seed 1 at 200 Hz): the same ride
    # the bags recorded, so the report also checks simulation against recording
    report_args = ['report', '--road', 'iso:C', '--speed-kmh', '30', '--seed', '1', '--fs', '200',
                   '--out', str(out / 'report'),
                   '--bag', f'before={out / "bag_before"}', '--bag', f'after={bag}']
    identified = io.StringIO()

    def identify_both():
        identify_step(out, identified)
        road_free_step(out, identified)

    with ThreadPoolExecutor(1) as beside:
        identifying = beside.submit(identify_both)
        try:
            ridecomfort(*report_args)
        except subprocess.CalledProcessError:
            print('(the report failed; see above)', flush=True)
            return 1
        print(f'\nreport: {out / "report" / "report.md"}  (and report.html)', flush=True)
        identifying.result()
    print(identified.getvalue(), end='', flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
