"""``ridecomfort graph``: the ROS graph as processes; drive, optionally optimise and drive again."""

from __future__ import annotations

import argparse
import datetime
import sys

from suspension_optimizer.problem import SETTING_BY_NAME

from ..arguments import (
    add_json_option,
    add_road_option,
    add_vehicle_option,
    number,
    positive,
    seed,
    speed_kmh,
    vehicle_from_args,
    vehicle_label,
)
from ..graph.definition import namespace_of
from . import VERBS

#: Output rates the graph runs at, Hz: the seat's W_k needs 50 Hz or more (see arguments.MIN_RIDE_FS);
#: above 10 kHz one message per sample is more than the nodes are meant for.
GRAPH_FS = (50.0, 10000.0)


def namespace_argument(text: str) -> str:
    """Parse ``--namespace`` into ROS's spelling, ``''`` or ``'/car1'`` (argparse type)."""
    try:
        return namespace_of(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def cmd_graph(args) -> dict:
    """Run the graph as processes, drive the road (and optimise, drive again); return the rides.

    The vehicle is validated before any node starts; progress lines go to stdout, or to stderr
    with ``--json``. The result holds each drive's comfort summary and, with ``--optimize``,
    the optimisation and the before/after table.
    """
    from ..graph.drives import Drives, RoadSpec
    from ..graph.processes import terminate_as_interrupt
    from ..graph.session import ride_table
    vehicle = vehicle_from_args(args)          # validated here: a bad file fails before any node starts
    road = RoadSpec.from_source(args.road, seed=args.seed, speed_kmh=args.speed_kmh, sample_rate_hz=args.fs,
                                length_m=args.length_m, mode=args.mode, rate_factor=args.rate_factor)
    from suspension_optimizer.problem import road_settings
    # the design road: the class, or the measured road's own spectrum
    optimizer = {'speed_kmh': args.speed_kmh, 'grid': args.grid,
                 **road_settings(road.source, road.road_class if road.source == 'iso' else road.file or None)}
    stamp = datetime.datetime.now(datetime.timezone.utc).strftime('%Y%m%dT%H%M%SZ')
    out = args.out or f'out/graph-{stamp}'
    log = (lambda s: print(s, file=sys.stderr, flush=True)) if args.json else (lambda s: print(s, flush=True))
    log(f'ridecomfort graph: {vehicle_label(args)}, {road.describe()}, {args.speed_kmh:g} km/h, '
        f'{args.fs:g} Hz, {args.mode}; output in {out}/')
    result = {'out': out, 'road': road.describe(), 'speed_kmh': args.speed_kmh, 'fs_hz': args.fs,
              'namespace': namespace_of(args.namespace)}
    with terminate_as_interrupt(), \
            Drives(out, args.record, log, optimizer, args.vehicle, args.namespace, args.single_process) as drives:
        first = drives.drive('before' if args.optimize else 'drive', road, vehicle)
        result['drives'] = {first['drive']['label']: first}
        if args.optimize:
            result['optimization'] = drives.optimize()
            result['drives']['after'] = drives.drive('after', road, vehicle)
            result['table'] = ride_table(result['drives']['before'], result['drives']['after'])
    return result


def render_graph(result) -> str:
    """Render the before/after table, or the one drive's a_w, MTVV and VDV with units."""
    if 'table' in result:
        return ('\nRide over the same road, before and after optimisation (comfort_eval_node, time domain):\n'
                + result['table'])
    (label, s), = result['drives'].items()
    return (f'{label}: a_w {s["aw"]:.4f} m/s^2 ({" / ".join(s["comfort"])}), MTVV {s["mtvv"]:.4f} m/s^2, '
            f'VDV {s["vdv"]:.4f} m/s^1.75 over {s["duration_s"]:.1f} s')


def register(sub):
    """Add ``ridecomfort graph`` (the ROS graph as processes) to ``sub``."""
    p = sub.add_parser('graph', help=VERBS['graph'],
                       description='Starts halfcar_model_node, comfort_eval_node, suspension_optimizer_node and a '
                                   'road_profile_node (and bag_recorder_node with --record) as processes with the '
                                   'parameter files of config/, drives the road and prints the comfort node\'s '
                                   'results. --optimize: drive, call /suspension_optimizer/optimize (applied to the '
                                   'running vehicle node), drive again and compare. An endless road (--length-m 0 '
                                   'on iso) runs until Ctrl-C.')
    add_vehicle_option(p)
    add_road_option(p, 'iso:C', deprecated=())
    p.add_argument('--speed-kmh', type=speed_kmh, default=30.0, help='km/h (default 30)')
    p.add_argument('--length-m', type=number('the road length', 'm', minimum=0.0, maximum=1e7), default=500.0,
                   help='road length, m; 0 = endless (iso) or the whole file (default 500)')
    p.add_argument('--fs', type=number('the sample rate', 'Hz', minimum=GRAPH_FS[0], maximum=GRAPH_FS[1]),
                   default=200.0, help='road samples per second = output rate, Hz (default 200)')
    p.add_argument('--seed', type=seed, default=1, help='seed of a synthetic road (default 1)')
    p.add_argument('--mode', choices=('fast', 'realtime'), default='fast',
                   help='fast: as fast as the graph consumes it (default); realtime: ride time = wall time')
    p.add_argument('--rate-factor', type=positive('the rate factor', '', maximum=1000.0), default=1.0,
                   help='realtime mode: ride seconds per wall second')
    grid = SETTING_BY_NAME['grid']
    p.add_argument('--grid', type=number('the grid', minimum=grid.minimum, maximum=grid.maximum, integer=True),
                   default=grid.default, help=f'optimiser grid points per variable (default {grid.default})')
    p.add_argument('--optimize', action='store_true', help='drive, optimise and apply, drive again')
    p.add_argument('--record', action='store_true', help='record a bag of each drive into the output directory')
    p.add_argument('--single-process', action='store_true',
                   help='run the road, vehicle, comfort (and recorder) nodes in this process, one executor '
                        '(separate nodes; no process start per drive); the optimiser stays a process')
    p.add_argument('--namespace', metavar='NS', type=namespace_argument, default='',
                   help='run the whole vehicle in this namespace (e.g. car1: /car1/vehicle/seat/imu ...)')
    p.add_argument('--out', metavar='DIR', help='output directory (default out/graph-<UTC time>)')
    add_json_option(p)
    p.set_defaults(func=cmd_graph, render=render_graph)

