"""The README's main job (`make demo`): the whole suite, as a user would run it.

1. `ridecomfort graph --optimize --record`: the ROS graph as processes (road, vehicle, comfort,
   optimiser nodes and a bag recorder per drive); the default vehicle drives an ISO 8608 class
   C road at 30 km/h, the optimiser service finds and applies the optimum to the running
   vehicle node, the same road is driven again, and the before/after table is printed;
2. `ridecomfort bag analyze` on both recorded bags;
3. `ridecomfort report` on the run, with both bags.
Everything goes to out/demo-<UTC time>/.
"""

from __future__ import annotations

import datetime
import os
import subprocess
import sys
from pathlib import Path

from ridecomfort_ros.transport import configure_transport

BIN = Path(sys.executable).parent


def ridecomfort(*args: str) -> None:
    print(f'\n$ ridecomfort {" ".join(args)}', flush=True)
    subprocess.run([str(BIN / 'ridecomfort'), *args], check=True)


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
          f'  here: bag_player_node --ros-args -p bag:={bag}   (played into comfort_eval_node: the same numbers)',
          flush=True)
    # the report's time histories simulate the demo's own road (seed 1 at 200 Hz): the same ride
    # the bags recorded, so the report also checks simulation against recording
    report_args = ['report', '--road', 'iso:C', '--speed-kmh', '30', '--seed', '1', '--fs', '200',
                   '--out', str(out / 'report'),
                   '--bag', f'before={out / "bag_before"}', '--bag', f'after={bag}']
    try:
        ridecomfort(*report_args)
    except subprocess.CalledProcessError:
        print('(the report failed; see above)', flush=True)
        return 1
    print(f'\nreport: {out / "report" / "report.md"}  (and report.html)', flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
