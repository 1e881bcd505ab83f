"""Drives with the running graph: ``ridecomfort graph`` (and the README's main job).

A drive starts a road node (and, when recording, a bag recorder) next to the long-running
vehicle, comfort and optimiser nodes, waits until the comfort node has evaluated every seat
sample of the road, and returns the comfort node's summary. With ``optimize`` the flow is the
paper's: drive, optimise (the service applies the optimum to the running vehicle node),
drive the same road again, compare.
"""

from __future__ import annotations

import dataclasses
import importlib
import math
from pathlib import Path
import time
from typing import TYPE_CHECKING, Callable, cast

from halfcar_model.vehicle import Vehicle
from ride_common.blas import limit_blas_threads
from ride_common.units import from_kmh
from road_profile.roads import RoadSource

from .definition import NODES, RECORDER_PARAMETERS, frame_prefix, handshake, road_parameters
from .processes import GraphError, RideGraph, wait_for
from .session import DriveClock, RideSession, ride_samples, road_samples

if TYPE_CHECKING:
    from rclpy.node import Node

    from comfort_eval.comfort_eval_node import ComfortEvalNode


#: Before the comfort node's progress shows a drive's end, its summary is asked at most this often (s).
SUMMARY_POLL_S = 1.0


@dataclasses.dataclass
class RoadSpec:
    """The road node's settings for a drive."""

    source: str = 'iso'             # 'iso' or 'file'
    road_class: str = 'C'
    file: str = ''                  # '' = the shipped measured road
    seed: int = 1
    speed_kmh: float = 30.0
    sample_rate_hz: float = 200.0
    length_m: float = 500.0         # 0: endless (iso) / the whole file
    mode: str = 'fast'
    rate_factor: float = 1.0

    @classmethod
    def from_source(cls, road: RoadSource, **settings) -> 'RoadSpec':
        """Return the road node's settings for ``--road iso:CLASS|FILE``."""
        if road.kind == 'iso':
            return cls(source='iso', road_class=road.what, **settings)
        return cls(source='file', file=road.what, **settings)

    def parameters(self) -> dict:
        """Return the road node's ROS parameters (name -> value) for this drive."""
        return {'source': self.source, 'road_class': self.road_class, 'file': self.file, 'seed': self.seed,
                'speed_kmh': self.speed_kmh, 'sample_rate_hz': self.sample_rate_hz, 'length_m': self.length_m,
                'mode': self.mode, 'rate_factor': self.rate_factor, **road_parameters(self.mode)}

    def road_length_m(self) -> float | None:
        """Length driven, m (None: endless)."""
        if self.source == 'file':
            from road_profile.measured import load_measured_road
            road = load_measured_road(self.file or None)
            available = float(road.distance[-1] - road.distance[0])
            return min(available, self.length_m) if self.length_m > 0 else available
        return self.length_m if self.length_m > 0 else None

    def describe(self) -> str:
        """Describe the road in a few words: class and seed or file, and its length in m."""
        what = (f'ISO 8608 class {self.road_class} (seed {self.seed})' if self.source == 'iso'
                else f'measured road {self.file or "(shipped)"}')
        length = self.road_length_m()
        return f'{what}, {length:g} m' if length else f'{what}, endless'


class Drives:
    """The long-running nodes plus one road (and recorder) per drive."""

    def __init__(self, out: str | Path, record: bool = False, log: Callable[[str], None] = print,
                 optimizer_parameters: dict | None = None, vehicle_files=None, namespace: str = '',
                 single_process: bool = False):
        """Start the optimiser, vehicle and comfort nodes, their logs and bags under ``out``.

        ``single_process``: the road, vehicle, comfort (and recorder) nodes run in this
        process on the session's executor (separate nodes, one process: no process starts
        per drive); the optimiser stays a process of its own (its long service call would
        hold up the nodes of a single-threaded executor).
        """
        self.out, self.record, self.log = Path(out), record, log
        self.started = time.time()          # wall clock: compared with message source stamps
        self.graph = RideGraph(self.out / 'logs', vehicle_files=vehicle_files, namespace=namespace)
        self.namespace = self.graph.namespace
        self.session = RideSession('ridecomfort_graph', self.namespace)
        self.single_process = single_process
        self.local: dict[str, Node] = {}     # label -> Node, in single-process mode
        if single_process:
            limit_blas_threads(1)        # as the streaming nodes' own processes do (ride_common.blas)
        counts = handshake(record)
        self._handshake = counts
        self.graph.start('optimizer', {'apply_optimum': True, **(optimizer_parameters or {})})
        self._start('vehicle', {**counts['vehicle'], 'frame_prefix': frame_prefix(self.namespace)})
        self._start('comfort')

    def _start(self, role: str, parameters: dict | None = None, label: str | None = None):
        label = label or role
        if not self.single_process:
            self.graph.start(role, parameters, label)
            return
        module, _, name = NODES[role].node_class.partition(':')
        node_class = getattr(importlib.import_module(module), name)
        node = node_class(context=self.session.context, cli_args=self.graph.ros_args(role, parameters, label))
        self.session.executor.add_node(node)
        self.local[label] = node

    def _stop(self, label: str):
        if label not in self.local:
            self.graph.stop(label)
            return
        node = self.local.pop(label)
        self.session.executor.remove_node(node)
        node.destroy_node()                 # a recorder closes its bag here

    def _samples(self) -> int:
        """Seat samples the comfort node has evaluated in this drive."""
        if 'comfort' in self.local:
            ev = cast('ComfortEvalNode', self.local['comfort']).monitor.evaluation
            return ev.samples if ev is not None else 0
        return self.session.comfort_samples()

    def _finished(self, clock: DriveClock, expected: int) -> Callable[[], bool]:
        """Return a predicate: whether the comfort node has evaluated ``expected`` seat samples.

        Asked of the comfort node's summary service once its progress has reached the drive's
        last stamp, or at most every ``SUMMARY_POLL_S`` before: the session's spin returns on
        every /clock and progress message, and a summary per message cost the comfort node
        and this process more CPU than the drive's pacing.
        """
        asked = -math.inf

        def finished() -> bool:
            nonlocal asked
            now = time.monotonic()
            if 'comfort' not in self.local and not clock.done and now - asked < SUMMARY_POLL_S:
                return False
            asked = now
            return self._samples() >= expected
        return finished

    def close(self):
        """Stop the in-process nodes, the session and every node process."""
        try:
            for label in list(self.local):
                self._stop(label)
            self.session.close()
        finally:
            self.graph.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def drive(self, label: str, road: RoadSpec, vehicle: Vehicle, timeout: float = 600.0) -> dict:
        """Drive ``road`` once and return the comfort summary with the drive's facts.

        The facts are ``wall_s`` and ``real_time_factor`` from the road's first published sample
        to the comfort node's last evaluated one (source timestamps of the messages that say
        so), ``startup_s`` before that (processes starting, discovery, the handshake), the bag.
        """
        bag = self.out / f'bag_{label}'
        t_start = time.time() if self.session.drives else self.started
        if self.record:
            self._start('recorder', {'output': str(bag), **RECORDER_PARAMETERS}, label=f'recorder_{label}')
        length = road.road_length_m()
        expected = (ride_samples(length, from_kmh(road.speed_kmh), road.sample_rate_hz, vehicle.wheelbase)
                    if length else None)
        # the first drive's road starts at once, beside the other nodes' start-up (its handshake,
        # wait_for_subscribers and wait_for_reporters, and the vehicle's hold wait for them), and
        # a fresh comfort node has nothing to forget
        if self.session.drives:
            self.session.call('comfort_eval/reset', idempotent=True)
            # the vehicle is already riding for a second drive: its hold does not apply again, so
            # wait here until discovery shows the comfort node (and the recorder) on its outputs
            listeners = self._handshake['vehicle']['wait_for_subscribers']
            node = self.session.node
            if not wait_for(lambda: all(node.count_subscribers(node.resolve_topic_name(topic)) >= listeners
                                        for topic in ('vehicle/seat/imu', 'vehicle/axles')),
                            60, self.graph, self.session.spin):
                raise GraphError(f'the graph did not connect within 60 s (logs: {self.graph.log_dir})')
        clock = DriveClock(self.session, last_stamp_s=None if not length else
                           (road_samples(length, from_kmh(road.speed_kmh), road.sample_rate_hz) - 1)
                           / road.sample_rate_hz)
        # the drive is timed from the road's latched ~/started (DriveClock), which reaches the
        # session however late its subscription matches; the road also waits for this session's
        # /clock subscription and the recorder's (which records /clock), so both hear the first
        # stamps
        clock_listeners = 1 + int(bool(self.record))
        self._start('road', {**road.parameters(), **self._handshake['road'],
                             'wait_for_clock_subscribers': clock_listeners}, label=f'road_{label}')
        if expected is None:
            self._follow()
        elif not wait_for(self._finished(clock, expected), timeout, self.graph, self.session.spin,
                          0.01 if self.single_process else 0.2):
            raise GraphError(f'the {label} drive did not finish within {timeout:g} s (logs: {self.graph.log_dir})')
        self.session.drives += 1
        if expected is not None:      # an endless road stopped by Ctrl-C has no last sample to wait for
            wait_for(lambda: clock.done, 10.0, self.graph, self.session.spin, 0.01)
        self._stop(f'road_{label}')
        if self.record:
            recorder = self.session.recorder_reached
            wait_for(lambda: recorder(clock.last_stamp_s), 30.0, self.graph, self.session.spin, 0.01)
            self._stop(f'recorder_{label}')
        clock.close()
        summary = self.session.comfort_summary()
        if summary is None:
            raise GraphError(f'the comfort node has no summary of the {label} drive (logs: {self.graph.log_dir})')
        wall = clock.wall_s
        summary['drive'] = {'label': label, 'road': road.describe(), 'wall_s': wall,
                            'ride_s': summary['duration_s'],
                            'real_time_factor': summary['duration_s'] / wall if wall else None,
                            'startup_s': clock.first_wall - t_start if clock.first_wall else None,
                            'bag': str(bag) if self.record else None,
                            'warnings': [] if wall is not None else [clock.untimed_reason]}
        # no wall time without the road's first and last sample heard (an endless road stopped
        # by Ctrl-C has no last one): said so, not printed as 0.00 s
        timing = (f'in {wall:.2f} s wall ({summary["duration_s"] / wall:.0f}x real time; ' if wall
                  else '(wall time not measured; ')
        startup = summary['drive']['startup_s']
        self.log(f'  {label}: {summary["duration_s"]:.1f} s of ride {timing}'
                 + (f'start-up {startup:.1f} s' if startup is not None else 'start-up not measured')
                 + f'), a_w {summary["aw"]:.3f} m/s^2' + (f'; bag {bag}' if self.record else ''))
        for warning in summary['drive']['warnings']:
            self.log(f'  warning: {warning}')
        return summary

    def _follow(self):
        """Follow an endless road: log the running comfort figures once per second until Ctrl-C."""
        try:
            while True:
                self.graph.check()
                wait_for(lambda: False, 1.0, None, self.session.spin, 0.1)
                s = self.session.comfort_summary()
                if s:
                    self.log(f'  t = {s["duration_s"]:7.1f} s  a_w {s["aw"]:.3f}  running RMS {s["running_rms"]:.3f}  '
                             f'MTVV {s["mtvv"]:.3f}  VDV {s["vdv"]:.3f} m/s^1.75  ({" / ".join(s["comfort"])})')
        except KeyboardInterrupt:
            self.log('  stopped')

    def optimize(self) -> dict:
        """Call the optimiser service (which applies the optimum to the vehicle) and return its result.

        Raises GraphError when the optimum was not applied.
        """
        self.log(f'optimising ({self.namespace}/suspension_optimizer/optimize, applied to '
                 f'{self.namespace}/halfcar_model) ...')
        result = self.session.optimize()
        best, applied = result['optimum'], result.get('applied', {})
        self.log(f'  optimum in {result["elapsed_s"]:.1f} s ({result["evaluations"]:,} evaluations): objective '
                 f'{best["objective"]:.4f} (quarter-car route {result["quarter_car"]["objective"]:.4f}); '
                 + ', '.join(f'{k} {v:.0f}' for k, v in best['parameters'].items())
                 + f'; applied: {applied.get("successful")}')
        if not applied.get('successful'):
            raise GraphError(f'the optimum was not applied: {applied.get("reason", "unknown")}')
        return result

