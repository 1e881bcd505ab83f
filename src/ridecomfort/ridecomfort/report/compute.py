"""The report's numbers: the library calls behind the suite's verbs, made once each.

No second implementation: the modes come from :func:`halfcar_model.modal.modes` (``ridecomfort
modes``), the designs, sensitivity maps and speed sweep from one
:func:`suspension_optimizer.optimize.optimize` run (``ridecomfort optimize``) and
:func:`~suspension_optimizer.speed_sweep.speed_sweep`, the road fits from
:func:`road_profile.analysis.analyze_road_file` (``ridecomfort road fit``), the curves from
:func:`halfcar_model.frequency.frequency_response` / :func:`~halfcar_model.frequency.response_psd`
on the optimiser's frequency grid and :func:`ride_analysis.summaries.frf_table` (``ridecomfort frf``),
the time histories from :func:`ride_analysis.summaries.simulate_ride` (``ridecomfort simulate``),
and the bags from :func:`comfort_eval.bag_analysis.analyze_bag` and
:func:`~comfort_eval.bag_analysis.read_ride`.

Each stage records the ``ridecomfort`` command line that makes the same call, so every table
in the report can be reproduced by copy and paste (the tests run those commands and compare).
"""

from __future__ import annotations

import hashlib
from importlib.metadata import PackageNotFoundError, version
import os
from pathlib import Path
import platform
import shlex
import sys
import time

import numpy as np

from halfcar_model.vehicle import load_vehicle_model, vehicle_yaml
from ride_analysis.provenance import SUITE_PACKAGES, git_revision

from .designs import DESIGN_FILES, DESIGN_LABELS, DESIGNS, FRF_TABLE_HZ, TD_DESIGNS, TD_PLOTTED
from .formatting import num


def command_line(argv) -> str:
    """Return the shell command line ``ridecomfort ARGV...``, each argument quoted as needed."""
    return 'ridecomfort ' + ' '.join(shlex.quote(str(a)) for a in argv)


class Progress:
    """Stage messages on stderr when it is a terminal."""

    def __init__(self):
        self.on = sys.stderr.isatty()
        self.t0 = time.perf_counter()
        self.stages = {}
        self._last = None

    def __call__(self, name: str):
        """Start stage ``name``, keeping the time the last one took, s ('' ends the last one)."""
        now = time.perf_counter()
        if self._last:
            self.stages[self._last[0]] = now - self._last[1]
        self._last = (name, now) if name else None
        if self.on and name:
            sys.stderr.write(f'[{now - self.t0:6.1f} s] {name}\n')
            sys.stderr.flush()


def sha256(path) -> str:
    """Return the SHA-256 of a file's bytes, hex (the report's provenance of its inputs)."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


class ReportRun:
    """One report's computations: ``data`` and ``arrays``.

    ``data`` holds the JSON-able numbers shown in the document, ``arrays`` the curves and time
    series the figures draw.
    """

    def __init__(self, args, out: Path):
        self.args, self.out = args, out
        self.kind, self.road_what = args.road.kind, args.road.what
        self.road_text = args.road.text
        self.data: dict = {'commands': {}}
        self.arrays: dict = {}
        self.progress = Progress()
        self.vehicle_paths = list(args.vehicle or [])
        model = load_vehicle_model(args.vehicle, args.node)
        self.vehicle = model.vehicle
        # the paper's sections are the linear model's, whatever the file's vehicle.model (the
        # nonlinear model has its own section, .beyond_linear)
        self.model_argv = [] if model.model == 'linear' else ['--model', 'linear']
        self.vehicle_file = ' + '.join(self.vehicle_paths) if self.vehicle_paths else \
            'the built-in default (config/emorv.yaml)'
        self.designs_vehicles = {'reference': self.vehicle}

    def vehicle_argv(self, design: str) -> list[str]:
        """Return the ``--vehicle`` options that name ``design``'s vehicle on a command line."""
        if design == 'reference':
            argv = [a for path in self.vehicle_paths for a in ('--vehicle', path)]
            return argv + (['--node', self.args.node] if self.args.node != 'halfcar_model' else [])
        return ['--vehicle', str(self.out / DESIGN_FILES[design])]

    def command(self, key: str, argv):
        """Record the ``ridecomfort`` command line that reproduces the ``key`` table."""
        self.data['commands'][key] = command_line(argv)

    # -- the stages ---------------------------------------------------------------------------

    def run(self):
        """Run every stage in order (the bags first: an unreadable one fails early); return self."""
        if self.args.bags:              # first: a bag that cannot be read fails before the long part
            self.progress('bags')
            self.bags()
        if getattr(self.args, 'validate_bags', None):
            self.progress('validation against recorded drives')
            from .drive_validation import compute as validation
            validation(self)
        self.progress('vehicle and modes')
        self.modes()
        self.progress('roads')
        self.roads()
        self.progress('optimisation (sensitivity maps included)')
        self.optimize()
        self.progress('speed sweep')
        self.speed_sweep()
        self.write_designs()
        self.progress('frequency responses')
        self.frequency_domain()
        self.progress('time-domain rides')
        self.time_histories()
        self.progress('')
        self.data['provenance'] = self.provenance()
        self.data['timing_s'] = dict(self.progress.stages)
        return self

    def modes(self):
        """Compute the modes, the axles and the vehicle's parameters with their units and symbols."""
        from halfcar_model.modal import axles, modes
        self.data['modes'] = {'modes': modes(self.vehicle), 'axles': axles(self.vehicle)}
        self.command('modes', ['modes', *self.vehicle_argv('reference'), '--json'])
        self.data['vehicle'] = self.vehicle.as_dict()
        self.command('params', ['params', *self.vehicle_argv('reference'), '--json'])
        from halfcar_model.vehicle import PARAMETERS
        self.data['vehicle_units'] = {spec.name: spec.unit for spec in PARAMETERS}
        self.data['vehicle_symbols'] = {spec.name: spec.symbol for spec in PARAMETERS}

    def roads(self):
        """Fit the measured road and choose the design road.

        The measured road is the file, or the shipped road beside an iso road: the ``road fit``
        result and, for the figures, its processed profile and Welch estimate.
        """
        from road_profile.analysis import analyze_road_file
        from road_profile.fit import fit_profile
        from road_profile.measured import default_measured_road
        path = self.road_what if self.kind == 'file' else None
        road, fit = analyze_road_file(path, force=self.args.force)
        for w in fit['warnings']:
            print(f'ridecomfort report: warning: {w}', file=sys.stderr)
        argv = ['road', 'fit', *([path] if path else []), *(['--force'] if self.args.force else []), '--json']
        self.command('road_fit', argv)
        profile_fit = fit_profile(road.elevation, road.dx)
        self.data['measured_road'] = {
            'role': 'the road of the report' if path else 'the shipped measured road, for comparison',
            'file': str(path or default_measured_road()), 'fit': fit,
            'length_m': float(road.distance[-1] - road.distance[0])}
        self.arrays['measured_road'] = {'distance': road.distance - road.distance[0], 'elevation': road.elevation,
                                        'fit': profile_fit}
        if self.kind == 'file' and not self.args.design_class:
            self.design_road = {'kind': 'fit', 'Gd_n0': fit['Gd_n0'], 'w': fit['w'],
                                'label': f'the spectrum fitted to {Path(self.road_what).name} '
                                         f'(G_d(n0) = {fit["Gd_n0"]:.4g} m³, w = {fit["w"]:.3f})'}
        else:
            name = self.args.design_class or self.road_what
            self.design_road = {'kind': 'class', 'iso_class': name, 'label': f'ISO 8608 class {name}'}

    def optimize(self):
        """Optimise for the design road (sensitivity maps included) and keep the three designs."""
        from suspension_optimizer.optimize import optimize
        from suspension_optimizer.problem import problem_from_settings
        a = self.args
        if self.design_road['kind'] == 'class':
            road, settings = (['--road', f'iso:{self.design_road["iso_class"]}'],
                              {'road_class': self.design_road['iso_class']})
        else:
            road = ['--gd', num(self.design_road['Gd_n0']), '--w', num(self.design_road['w'])]
            settings = {'road_gd_n0': self.design_road['Gd_n0'], 'road_w': self.design_road['w']}
        settings.update(speed_kmh=a.speed_kmh, alpha=a.alpha, grid=a.grid, allowable_travel_m=a.travel)
        argv = ['optimize', *self.vehicle_argv('reference'), '--speed-kmh', num(a.speed_kmh), *road,
                '--alpha', num(a.alpha), '--grid', str(a.grid), '--travel', num(a.travel),
                '--sensitivity', '--speed-sweep', '--json']
        self.command('optimize', argv)
        self.problem = problem_from_settings(self.vehicle, settings)
        # the speed sweep runs below with the report's speeds and road
        result = optimize(self.problem, sensitivity=True)
        # the document reads the designs as the JSON has them
        self.data['optimize'] = result.as_dict()
        self.designs = {name: self.data['optimize'][name]['parameters'] for name in DESIGNS}
        self.designs_vehicles.update({name: self.vehicle.replace(**self.designs[name]) for name in DESIGNS})

    def speed_sweep(self):
        """Compute the designs' seat a_w over the report's speeds, frequency and time domain."""
        from suspension_optimizer.speed_sweep import SPEEDS_KMH, speed_sweep
        road_file = self.road_what if self.kind == 'file' else None
        sweep = speed_sweep(self.problem, self.designs, speeds=self.args.speeds, road_file=road_file)
        sweep['same_as_optimize_cli'] = road_file is None
        sweep['cli_speeds_kmh'] = list(SPEEDS_KMH)
        self.data['optimize']['speed_sweep'] = sweep

    def write_designs(self):
        """Write the quarter-car and optimum designs as vehicle files beside the report."""
        for name, filename in DESIGN_FILES.items():
            result = self.data['optimize'][name]
            header = (f'{DESIGN_LABELS[name]} from ridecomfort report: alpha {self.problem.alpha}, '
                      f'{self.problem.speed_kmh:g} km/h, {self.design_road["label"]}, objective '
                      f'{result["objective"]:.4f} (reference 1).\nBased on {self.vehicle_file}; SI units, axle values.')
            (self.out / filename).write_text(vehicle_yaml(self.designs_vehicles[name], header), encoding='utf-8')
        self.data['design_files'] = {'reference': self.vehicle_file,
                                     **{n: str(self.out / f) for n, f in DESIGN_FILES.items()}}

    def frequency_domain(self):
        """Compute the designs' frequency responses and PSDs, and the |H| table, checked against the optimiser."""
        from comfort_eval.metrics import aw_from_psd
        from halfcar_model.frequency import frequency_grid, frequency_response, integrate_psd, response_psd
        from ride_analysis.summaries import frf_table
        p = self.problem
        f = frequency_grid(p.band_hz, p.lines)
        road_psd = p.road.temporal(f, p.speed)
        curves = {'freq_hz': f, 'road_psd': road_psd, 'road_accel_psd': (2 * np.pi * f) ** 4 * road_psd}
        checks = {}
        for name in DESIGNS:
            v = self.designs_vehicles[name]
            H = frequency_response(v, f, speed=p.speed, outputs=('seat_accel',))['seat_accel']
            psd = response_psd(v, p.speed, p.road, f)
            curves[name] = {'seat_accel_frf_abs': np.abs(H), 'seat_accel_psd': psd['seat_accel'],
                            'front_tire_load_psd': psd['front_tire_load'],
                            'rear_tire_load_psd': psd['rear_tire_load']}
            reported = self.data['optimize'][name]['metrics']
            checks[name] = {
                'seat_aw_from_curve': float(aw_from_psd(f, psd['seat_accel'], method=p.weighting)),
                'seat_aw_optimize': reported['seat_aw'],
                'rear_rdl_rms_from_curve': float(np.sqrt(integrate_psd(f, psd['rear_rdl']))),
                'rear_rdl_rms_optimize': reported['rear_rdl_rms'],
                'front_tire_load_rms_n': float(np.sqrt(integrate_psd(f, psd['front_tire_load']))),
                'rear_tire_load_rms_n': float(np.sqrt(integrate_psd(f, psd['rear_tire_load']))),
                'seat_accel_psd_peak_hz': float(f[np.argmax(psd['seat_accel'])]),
            }
        self.arrays['frequency_domain'] = curves
        frf = {}
        for name in DESIGNS:
            argv = ['frf', *self.vehicle_argv(name), '--speed-kmh', num(self.args.speed_kmh),
                    '--freqs', ','.join(f'{x:g}' for x in FRF_TABLE_HZ), '--json']
            frf[name] = frf_table(self.designs_vehicles[name], FRF_TABLE_HZ, self.args.speed_kmh)
            self.command(f'frf_{name}', argv)
        self.data['frequency_domain'] = {
            'band_hz': list(p.band_hz), 'lines': p.lines, 'speed_kmh': p.speed_kmh, 'road': p.describe_road(),
            'frf_table': frf, 'checks': checks,
            'curves': {'freq_hz': f, 'road_psd_m2_hz': road_psd, 'road_accel_psd': curves['road_accel_psd'],
                       **{n: curves[n] for n in DESIGNS}}}

    def simulate_argv(self, design: str) -> list[str]:
        """Return the ``ridecomfort simulate`` arguments that reproduce ``design``'s ride."""
        a = self.args
        argv = ['simulate', *self.vehicle_argv(design), *self.model_argv, '--road', self.road_text,
                '--speed-kmh', num(a.speed_kmh), '--fs', num(a.fs)]
        if self.kind == 'iso':
            argv += ['--seed', str(a.seed)]
        if a.duration_s is not None:
            argv += ['--duration-s', num(a.duration_s)]
        if self.kind == 'file' and a.force:
            argv.append('--force')
        return argv + ['--json']

    def time_histories(self):
        """Ride every design over the road and keep the seat acceleration (m/s^2) and running RMS."""
        from comfort_eval.metrics import TAU, running_rms
        from comfort_eval.weighting import WeightingFilter
        from ride_analysis.summaries import simulate_ride
        a = self.args
        results, series = {}, {}
        for name in TD_DESIGNS:
            argv = self.simulate_argv(name)
            simulated = simulate_ride(self.designs_vehicles[name], a.road, a.speed_kmh, a.fs, a.duration_s,
                                      a.seed, processing={'force': a.force})
            drive, result = simulated.drive, simulated.as_dict()
            self.command(f'simulate_{name}', argv)
            if name == 'reference' and self.kind == 'iso':
                self.synthetic_road(result['road'], drive.road)
            ride = drive.ride
            aw = WeightingFilter('Wk', ride.fs).process(ride.outputs['seat_accel'])
            rr = running_rms(aw, ride.fs, TAU)
            results[name] = result
            series[name] = {'t': ride.t, 'seat_accel': ride.outputs['seat_accel'], 'running_rms': rr,
                            'rear_rdl': ride.outputs['rear_rdl'], 'rear_deflection': ride.outputs['rear_deflection'],
                            'fs': ride.fs}
            result['check_mtvv_from_running_rms'] = float(np.nanmax(rr))
        self.data['time_domain'] = {'designs': results, 'running_rms_tau_s': TAU, 'plotted': list(TD_PLOTTED),
                                    'allowable_travel_m': self.args.travel}
        self.arrays['time_domain'] = series

    def synthetic_road(self, info: dict, road):
        """Keep the iso road the rides drove, with its Welch estimate for the figures.

        The numbers are ``simulate``'s.
        """
        from road_profile.fit import fit_profile
        gen = info['generator']
        self.data['synthetic_road'] = info
        self.arrays['synthetic_road'] = {'distance': road.distance, 'elevation': road.elevation,
                                         'fit': fit_profile(road.elevation, gen['spacing_m']) if 'Gd_n0' in info
                                         else None}

    def bags(self):
        """Analyse each recorded bag and keep its seat acceleration and running RMS for the figures."""
        from comfort_eval.bag_analysis import analyze_bag, read_ride
        from comfort_eval.metrics import TAU, running_rms
        from comfort_eval.safety import ALLOWABLE_TRAVEL
        from comfort_eval.weighting import WeightingFilter
        from ride_bag import BagReader
        results, series = {}, {}
        for label, path in self.args.bags:
            result = analyze_bag(path, allowable_travel=self.args.travel).as_dict()
            with BagReader(path) as bag:
                ride = read_ride(bag)
            aw = WeightingFilter(result['weighting'], ride.fs).process(ride.accel)
            rr = running_rms(aw, ride.fs, TAU)
            result['check_mtvv_from_running_rms'] = float(np.nanmax(rr))
            t0 = float(ride.t[0])
            s = {'t': ride.t - t0, 'seat_accel': ride.accel - result['mean'], 'running_rms': rr, 'fs': ride.fs}
            if ride.axles_t is not None:
                s['axles_t'] = ride.axles_t - t0
                if ride.rdl and 'rear' in ride.rdl:
                    s['rear_rdl'] = ride.rdl['rear']
                if ride.deflection and 'rear' in ride.deflection:
                    s['rear_deflection'] = ride.deflection['rear']
            results[label] = {'path': path, **result}
            series[label] = s
            travel = [] if self.args.travel == ALLOWABLE_TRAVEL else ['--travel', num(self.args.travel)]
            self.command(f'bag_{label}', ['bag', 'analyze', path, *travel, '--json'])
        self.data['bags'] = results
        self.arrays['bags'] = series

    def provenance(self) -> dict:
        """Return what made the report: command, inputs with their hashes, versions, git revision."""
        import matplotlib
        import scipy
        suite: dict[str, str | None] = {}
        for name in SUITE_PACKAGES:
            try:
                suite[name] = version(name)
            except PackageNotFoundError:
                suite[name] = None
        return {
            'created_utc': time.strftime('%Y-%m-%dT%H:%M:%SZ', time.gmtime()),
            'command': command_line(self.args.argv) if getattr(self.args, 'argv', None) else None,
            'cwd': os.getcwd(),
            'vehicle_file': self.vehicle_file,
            'vehicle_sha256': {path: sha256(path) for path in self.vehicle_paths} or None,
            'measured_road_file': self.data['measured_road']['file'],
            'measured_road_sha256': sha256(self.data['measured_road']['file']),
            'design_road': self.design_road,
            'versions': {'python': platform.python_version(), 'numpy': np.__version__, 'scipy': scipy.__version__,
                         'matplotlib': matplotlib.__version__, **suite},
            'git': git_revision(Path(__file__).resolve().parent),
            'platform': platform.platform(),
        }
