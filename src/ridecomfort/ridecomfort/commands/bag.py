"""``ridecomfort bag``: ISO 2631 results from a recorded seat IMU, and what a bag holds.

``bag analyze`` evaluates one bag, ``bag info`` lists it, ``bag repair`` rewrites an unfinished
one as a complete bag, ``bag analyze-many`` runs a fleet of bags on a Dask cluster
(:mod:`ride_analysis.fleet`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from comfort_eval.safety import ALLOWABLE_TRAVEL
from ride_common.constants import AXLES, NS_PER_S

from ..arguments import (
    add_cluster_options,
    add_fleet_options,
    add_json_option,
    add_seat_options,
    positive,
    seat_options_from_args,
)
from . import VERBS

if TYPE_CHECKING:
    from comfort_eval.bag_analysis import BagAnalysis


def stop_law_of(args):
    """Return the stop force law (axle, deflection in m) -> N of the ``--vehicle`` files' stops.

    A vehicle without stops gives 0 N; without ``--vehicle`` it is None (the bag does not record
    the stops).
    """
    if not args.vehicle:
        return None
    from halfcar_model.elements import stop_law
    from halfcar_model.vehicle import load_vehicle_model
    return stop_law(load_vehicle_model(args.vehicle, args.node).elements)


def seat_options(args):
    """Return the :class:`comfort_eval.bag_analysis.SeatOptions` of the analysis options."""
    from comfort_eval.bag_analysis import SeatOptions
    seat = seat_options_from_args(args)
    return SeatOptions(vertical=seat['vertical'], mounting_rpy=seat['mounting_rpy'],
                       units=seat['units'] or 'm/s2', timing=args.timing)


def cmd_bag_analyze(args) -> BagAnalysis:
    """Return the ISO 2631-1 analysis of the bag's seat IMU, with ride safety where recorded."""
    from comfort_eval.bag_analysis import analyze_bag
    return analyze_bag(args.path, args.imu_topic, args.axis, args.weighting, args.travel,
                       stop_force=stop_law_of(args), options=seat_options(args))


def render_bag_analysis(r: dict) -> str:
    """Render the analysis as a ride engineer reads it: topics, seat results, ride safety."""
    b = r['bag']
    lines = [f'bag {b["path"]} ({b["kind"]}{"" if b["complete"] else ", unfinished"}), '
             f'{b["message_count"]} messages over {b["duration_s"]:.2f} s, ros_distro {b["ros_distro"] or "?"}',
             f'{"topic":<34}{"type":<38}{"count":>8}{"span [s]":>10}']
    lines += [f'{t["name"]:<34}{t["type"]:<38}{t["count"]:>8}{t["span_s"]:>10.2f}' for t in r['topics']]
    st, v = r['stamps'], r['vertical']
    lines += ['', f'seat {r["imu_topic"]} ({r["axis"]}, {r["weighting"]}, {r["timing"]} stamps): '
                  f'{r["samples"]} samples '
                  f'at {r["fs_hz"]:g} Hz, {r["duration_s"]:.2f} s; duplicates {st["duplicates"]}, out of order '
                  f'{st["out_of_order"]}, gaps {st["gaps"]} ({st["gap_time_s"]:.3f} s), ride {st["ride"]} of '
                  f'{st["rides"]}',
              f'  vertical: {v["method"]}, the sensor\'s {v["axis"]} (tilt {v["tilt_deg"]:.2f} deg), gravity '
              f'{v["gravity_m_s2"]:.4g} m/s^2',
              f'  a_w {r["aw"]:.4f} m/s^2 ({" / ".join(r["comfort"])}), MTVV {r["mtvv"]:.4f} m/s^2, '
              f'VDV {r["vdv"]:.4f} m/s^1.75, crest factor {r["crest_factor"]:.2f}',
              '  ' + ', '.join(f'{a}: a_w {e["aw"]:.4f} ({e["weighting"]}, k {e["k"]:g})' for a, e in r['axes'].items())
              + f'; total value {r["total_value"]:.4f} m/s^2']
    for axle in AXLES:
        if axle in r.get('rdl', {}):
            q = r['rdl'][axle]
            lines.append(f'  {axle} RDL rms {q["rms"]:.4f}, max |RDL| {q["max_abs"]:.4f}, wheel off the ground '
                         f'{100 * q["lift_off_fraction"]:.2f}% of the time')
        if axle in r.get('deflection', {}):
            d = r['deflection'][axle]
            lines.append(f'  {axle} deflection rms {d["rms"]:.5f} m, max {d["max_abs"]:.5f} m, 3 sigma '
                         f'{d["three_sigma"]:.5f} m of {d["allowable_travel"]:g} m')
    for axle in AXLES:
        e = r.get('safety', {}).get(axle)
        if e:
            stops = ('' if e['max_stop_force_N'] is None else
                     f', bump stop {100 * e["bump_stop_fraction"]:.2f}% of the time, max stop '
                     f'force {e["max_stop_force_N"]:.1f} N')
            lines.append(f'  {axle} lift-off {100 * e["lift_off_fraction"]:.2f}% of the time in '
                         f'{e["lift_off_events"]} events, min tyre load '
                         f'{e["min_tire_load_N"]:.1f} N{stops}')
    for key in ('warnings', 'problems'):
        lines += [f'{key[:-1]}: {w}' for w in r.get(key, [])]
    if r.get('unknown_types'):
        lines.append('unknown types (not analysed): ' + ', '.join(f'{k} on {", ".join(v)}'
                                                                for k, v in r['unknown_types'].items()))
    return '\n'.join(lines)


def cmd_bag_analyze_many(args) -> dict:
    """Analyse every bag as one Dask task, write the fleet table and return its summary."""
    import sys

    from ride_analysis.fleet import analyze_many
    return analyze_many(args.paths, args.glob, args.out, args.scheduler, args.workers,
                        args.imu_topic, args.axis, args.weighting, args.travel,
                        progress=sys.stderr.isatty(), options=seat_options(args), spelling=args.argument_flags)


def render_fleet(r: dict) -> str:
    """Render the fleet's seat a_w range (m/s^2), comfort counts, failures and files."""
    lines = [f'{r["bags"]} bags on {r["executor"]} in {r["elapsed_s"]:.1f} s: {r["ok"]} analysed, '
             f'{r["failed"]} failed']
    if 'seat_aw' in r:
        a = r['seat_aw']
        lines.append(f'seat a_w {a["min"]:.4f} / {a["median"]:.4f} / {a["max"]:.4f} m/s^2 '
                     f'(min / median / max) over {r["drive_hours"]:.2f} h of driving; worst: '
                     f'{a["worst"][0]["bag"]}')
        lines += [f'  {n} drives: {c}' for c, n in sorted(r['comfort'].items(), key=lambda kv: -kv[1])]
        if r['beyond_travel']:
            lines.append(f'{len(r["beyond_travel"])} drives with 3 sigma deflection beyond the '
                         'travel')
    lines += [f'FAILED {f["bag"]}: {f["error"]}' for f in r['failures']]
    f = r['files']
    lines.append(f'written to {r["out"]}: {f["parquet"]}, {f["csv"]}, {f["json"]}')
    return '\n'.join(lines)


def _add_analysis_options(p):
    p.add_argument('--imu-topic', metavar='T',
                   help='sensor_msgs/Imu topic (default /vehicle/seat/imu or the only one)')
    p.add_argument('--axis', choices=('x', 'y', 'z'), default='z',
                   help='the seat axis of the top-level results (default z: the vertical, see --vertical; all '
                        'three are under axes)')
    p.add_argument('--weighting', metavar='NAME', help='weighting (default Wk for z, Wd for x/y)')
    add_seat_options(p)
    p.add_argument('--travel', type=positive('the allowable travel', 'm', maximum=1.0),
                   default=ALLOWABLE_TRAVEL,
                   help=f'allowable suspension travel, m (default {ALLOWABLE_TRAVEL:g})')


def cmd_bag_info(args) -> dict:
    """Return what the bag holds, damage inside its chunks included (the bag then not complete)."""
    from ride_bag import BagReader
    with BagReader(args.path) as bag:
        bag.verify()                  # damage inside a chunk: listed, and the bag not complete
        return bag.info()


def storage_text(info: dict) -> str:
    """Return the storage line, e.g. ``sqlite3 (rosbag2 sqlite3, schema 4 ...), zstd per message``."""
    c = info.get('compression') or {}
    how = {'file': 'zstd per file', 'message': 'zstd per message',
           'chunk': f'{c.get("format", "")} chunks'}.get(c.get('mode', ''), 'uncompressed')
    return f"{info.get('storage', '?')} ({info.get('format', '')}), {how}"


def render_bag_info(info: dict) -> str:
    """Render what a bag holds, as ``ros2 bag info`` shows it."""
    lines = [f"Bag:        {info['path']} ({info['kind']}{'' if info['complete'] else ', incomplete'})",
             f"Storage:    {storage_text(info)}",
             f"Files:      {', '.join(info['files'])}",
             f"Duration:   {info['duration_s']:.3f} s",
             f"Messages:   {info['message_count']}",
             f"ROS distro: {info['ros_distro'] or '-'}",
             'Topics:']
    for t in info['topics']:
        qos = '/'.join(t['reliability'] + t['durability']) or 'no QoS offers'
        lines.append(f"  {t['name']}  {t['type']}  count {t['message_count']}  "
                     f"span {t['duration_s']:.3f} s  ({qos})")
    for type_name, topics in info['unknown_types'].items():
        lines.append(f"Type not installed (not decoded): {type_name} on {', '.join(topics)}")
    lines += [f'Problem: {p}' for p in info['problems']]
    lines += _damage_and_loss_lines(info)
    return '\n'.join(lines)


def _time(ns: int) -> str:
    """Format a log time (ns) as UTC and as seconds since the epoch, to the nanosecond."""
    import datetime
    sec, nsec = divmod(int(ns), NS_PER_S)
    utc = datetime.datetime.fromtimestamp(sec, datetime.timezone.utc)
    return f'{utc:%Y-%m-%d %H:%M:%S}.{nsec:09d} UTC ({sec}.{nsec:09d})'


def _damage_and_loss_lines(info: dict) -> list[str]:
    """Return ``bag info``'s lines on the time range, what a kill cut off, what the recording lost."""
    lines = []
    if info.get('start_ns') is not None:
        lines += [f"Start:      {_time(info['start_ns'])}", f"End:        {_time(info['end_ns'])}"]
    for c in info.get('cut', []):
        lines.append(f"Cut:        {c['file']}: the last {c['bytes']:,} bytes (a {c['record']} "
                     f"record from byte {c['offset']:,}, unfinished) are lost; everything before "
                     f"is above (ridecomfort bag repair writes it as a complete bag)")
    loss = info.get('loss')
    if loss and not loss['total']:
        lines.append(f"Loss:       not counted ({loss['source']})")
    elif loss:
        total = loss['total']
        lines.append(f"Loss:       lost {total.get('lost', 0)}, missing "
                     f"{total.get('gaps', 'not counted')}, dropped {total.get('dropped', 0)} of "
                     f"{total.get('received', 0)} received (recorder's count: {loss['source']})")
        for name, c in loss['topics'].items():
            if c.get('lost') or c.get('gaps') or c.get('dropped'):
                lines.append(f"  {name}  received {c.get('received', 0)}, lost {c.get('lost', 0)}, "
                             f"missing {c.get('gaps', '-')}, dropped {c.get('dropped', 0)}")
    return lines


def cmd_bag_repair(args) -> dict:
    """Rewrite the bag as a complete one (the original kept) and return what was written."""
    from ride_bag.repair import repair_bag
    return repair_bag(args.path, args.out, in_place=args.in_place, force=args.force).as_dict()


def render_bag_repair(r: dict) -> str:
    """Render the repaired bag's messages per topic and what was cut or left out."""
    if not r['repaired']:
        return (f"{r['path']}: complete ({r['message_count']} messages), nothing to repair "
                f"(--force rewrites it anyway)")
    span = '' if r['start_ns'] is None else \
        f", {(r['end_ns'] - r['start_ns']) / 1e9:.3f} s from {_time(r['start_ns'])}"
    lines = [f"repaired: {r['out']} ({r['message_count']} messages on {len(r['topics'])} topics"
             f"{span})", f"original: {r['original']} (unchanged)"]
    lines += [f"  {name}  {n}" for name, n in r['topics'].items()]
    lines += [f"cut: {c['file']}: the last {c['bytes']:,} bytes (a {c['record']} record) were "
              f"unfinished: lost" for c in r['cut']]
    lines += [f'left out: {p}' for p in r['left_out']]
    return '\n'.join(lines)


BAG_PATH_HELP = 'bag directory, metadata.yaml or bag file (.mcap, .db3, .zstd of either, ROS 1 .bag)'


def register(sub):
    """Add ``ridecomfort bag`` and its ``analyze``, ``analyze-many``, ``info``, ``repair`` to ``sub``."""
    p = sub.add_parser('bag', help=VERBS['bag'])
    bag = p.add_subparsers(dest='bag_command', metavar='SUBCOMMAND', required=True)
    a = bag.add_parser('analyze', help='ISO 2631-1 evaluation of the seat Imu in a bag, RDL and deflection',
                       description='Reads a rosbag2 directory (MCAP or sqlite3), a bare (even unfinished) .mcap '
                                   'or .db3, or a ROS 1 .bag: per-topic counts '
                                   'and spans, the ridecomfort evaluate results of the chosen sensor_msgs/Imu '
                                   'topic (the vertical found from the record\'s gravity unless --vertical says '
                                   'otherwise; x, y, z and the total value; header stamps for timing, the rate '
                                   'from the whole ride, jitter, gaps, duplicates and several rides reported and '
                                   'handled, every decision a warning: see docs/real_recordings.md), and RDL / '
                                   'deflection statistics when /vehicle/axles and '
                                   '/vehicle/static_tire_load are in the bag, with the lift-off '
                                   'events from the recorded tyre loads; --vehicle FILE (the '
                                   'recorded vehicle\'s) adds the stop contact and force from the '
                                   'recorded deflection through its stops (without it they are '
                                   'unknown, null).')
    a.add_argument('path', metavar='PATH', help=BAG_PATH_HELP)
    _add_analysis_options(a)
    a.add_argument('--vehicle', metavar='FILE', action='append',
                   help='the recorded vehicle\'s parameter file (repeatable, later files win): '
                        'its bump and rebound stops give the stop contact and force from the '
                        'recorded deflection (default: none, stop statistics null)')
    a.add_argument('--node', metavar='NAME', default='halfcar_model',
                   help='the node whose view of the files to take (default halfcar_model)')
    add_json_option(a)
    a.set_defaults(func=cmd_bag_analyze, render=render_bag_analysis)
    m = bag.add_parser('analyze-many', help='bag analyze of a fleet of bags, one Dask task per bag',
                       description='Runs bag analyze on every bag (PATH ... and/or --glob PATTERN) '
                                   'as one Dask task each and writes DIR/fleet.parquet, fleet.csv '
                                   '(one row per drive: ISO 2631-1 results and ride-safety '
                                   'statistics) and fleet.json. The bags are read by the workers: '
                                   'with --scheduler ADDRESS their paths (made absolute here) must '
                                   'name the same files on every worker, and --glob is expanded on '
                                   'a worker. A bag that cannot be analysed is reported as failed, '
                                   'with the reason; the rest go on.')
    add_fleet_options(m, 'directory for the fleet table')
    _add_analysis_options(m)
    add_cluster_options(m)
    add_json_option(m)
    m.set_defaults(func=cmd_bag_analyze_many, render=render_fleet)
    i = bag.add_parser('info', help='what a bag holds (like ros2 bag info): storage and compression, files, '
                                    'duration, topics with counts, spans and QoS, unknown types and damage '
                                    'found; a file that is no bag: one line naming what it is')
    i.add_argument('path', metavar='PATH', help=BAG_PATH_HELP)
    add_json_option(i)
    i.set_defaults(func=cmd_bag_info, render=render_bag_info)
    r = bag.add_parser('repair', help='rewrite an unfinished or damaged bag (a killed recording) as '
                                      'a complete one; the original is kept',
                       description='Reads every message of every readable chunk of the bag (a '
                                   'directory with or without metadata.yaml, or a bare .mcap) and '
                                   'writes them, file by file, as a complete bag: message and '
                                   'chunk indexes, statistics, summary, the rosbag2 metadata '
                                   'records and a v9 metadata.yaml (as ros2 bag reindex and mcap '
                                   'recover together). The record a kill cut short and chunks '
                                   'that fail their CRC are left out and listed. The original is '
                                   'never changed: the repaired bag goes to --out DIR (default '
                                   '<bag>-repaired beside it), or with --in-place takes its '
                                   'place while the original moves to <bag>.orig. A complete bag '
                                   'is left alone unless --force.')
    r.add_argument('path', metavar='PATH', help='bag directory, metadata.yaml or .mcap file')
    where = r.add_mutually_exclusive_group()
    where.add_argument('--out', metavar='DIR', help='the repaired bag (a new directory; default '
                                                    '<bag>-repaired)')
    where.add_argument('--in-place', action='store_true',
                       help='replace the bag with the repaired one; the original is moved to '
                            '<bag>.orig (a bag directory only)')
    r.add_argument('--force', action='store_true', help='rewrite a complete bag too')
    add_json_option(r)
    r.set_defaults(func=cmd_bag_repair, render=render_bag_repair)
