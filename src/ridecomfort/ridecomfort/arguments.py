"""Every argparse type and shared option of the ``ridecomfort`` verbs, written once.

Numbers: every float option refuses NaN and infinity and has an admissible range, so nonsense
(``--speed-kmh 1e9``, ``--fs 0``, ``--gd nan``) is one line naming the option, not a silently
wrong or endless run; sizes (samples of a ride or a road) are checked by the library before
anything is allocated.

Shared options: ``--vehicle FILE`` (a ROS 2 parameter file, repeatable as ``--params-file`` is:
later files win, read for the node ``--node NAME``, default ``halfcar_model``, exactly as rcl
reads it), ``--road iso:CLASS|FILE`` (one spelling everywhere; ``--class`` and ``--road-class``
still work, with a one-line deprecation notice), the profile processing options, ``--json``.
"""

from __future__ import annotations

import argparse
import math
import re
import sys
from typing import TYPE_CHECKING

from ride_common.constants import MAX_RIDE_FS, MIN_RIDE_FS

if TYPE_CHECKING:                        # imported where used: `ridecomfort --help` needs no numpy
    from road_profile.iso8608 import RoadSpectrum
    from road_profile.roads import RoadSource

EXIT_USAGE = 2
#: Fastest driving speed the CLI accepts, km/h.
MAX_SPEED_KMH = 400.0


class OneLineParser(argparse.ArgumentParser):
    """An argparse parser whose usage errors are one line (with a pointer to --help).

    It records the flag of each destination (``duration_s`` -> ``--duration-s``, in groups too)
    in the parsed namespace as ``argument_flags``: the flags of the parser that parsed the
    command (the verb's), with which the CLI names the library arguments an error names.
    """

    def __init__(self, *args, **kwargs):
        self.argument_flags: dict[str, str] = {}
        super().__init__(*args, **kwargs)
        self.set_defaults(argument_flags=self.argument_flags)

    def _recorded(self, add):
        def add_argument(*args, **kwargs):
            action = add(*args, **kwargs)
            if action.option_strings:
                self.argument_flags.setdefault(action.dest, action.option_strings[0])
            return action
        return add_argument

    def add_argument(self, *args, **kwargs):
        """Add an argument as argparse does, recording its flag in ``argument_flags``."""
        return self._recorded(super().add_argument)(*args, **kwargs)

    # argparse has no hook for the actions a group adds: the group's own add_argument is wrapped

    def add_argument_group(self, *args, **kwargs):
        """Add an argument group whose arguments' flags are recorded too."""
        group = super().add_argument_group(*args, **kwargs)
        group.add_argument = self._recorded(group.add_argument)  # type: ignore[method-assign]
        return group

    def add_mutually_exclusive_group(self, **kwargs):
        """Add a mutually exclusive group whose arguments' flags are recorded too."""
        group = super().add_mutually_exclusive_group(**kwargs)
        group.add_argument = self._recorded(group.add_argument)  # type: ignore[method-assign]
        return group

    def error(self, message):
        """Exit with status 2 and the one line ``PROG: error: MESSAGE (see PROG --help)``."""
        self.exit(EXIT_USAGE, f'{self.prog}: error: {message} (see {self.prog} --help)\n')

    #: A value that begins with a minus sign: a negative axis (``--vertical -z``) or a list that
    #: starts with a negative number (``--mounting-rpy -1,1``). argparse takes either for an
    #: unknown option and says "expected one argument"; no option of this CLI is spelled so.
    _SIGNED_VALUE = re.compile(r'-(?:[xyz]|\d|\.\d)')

    def _parse_optional(self, arg_string):
        if self._SIGNED_VALUE.match(arg_string):
            return None
        return super()._parse_optional(arg_string)

    def _get_values(self, action, arg_strings):
        if action.nargs is None and arg_strings == ['--']:
            # argparse drops a value '--' and stores [] unconverted (--fs=--): convert it instead
            return self._get_value(action, '--')
        return super()._get_values(action, arg_strings)


def shown(text: str, limit: int = 40) -> str:
    """``repr(text)``, cut to about ``limit`` characters: an echoed value must not flood the line."""
    return repr(text) if len(text) <= limit else repr(text[:limit]) + f'... ({len(text)} characters)'


def number(what: str, unit: str = '', *, minimum: float | None = None, maximum: float | None = None,
           strict: bool = False, integer: bool = False):
    """Return an argparse type that parses a finite number of ``unit`` within [minimum, maximum].

    An integer with ``integer``; ``strict``: > minimum. The error names ``what``.
    """
    of = f' of {unit}' if unit else ''
    units = f' {unit}' if unit else ''

    def parse(text: str):
        try:
            value = int(text) if integer else float(text)
        except ValueError:          # also int()'s limit of 4300 digits
            raise argparse.ArgumentTypeError(f'{what} must be {"a whole number" if integer else "a number"}'
                                             f'{of}, got {shown(text)}') from None
        if not integer and not math.isfinite(value):
            raise argparse.ArgumentTypeError(f'{what} must be a finite number{of}, got {shown(text)}')
        if minimum is not None and (value <= minimum if strict else value < minimum):
            raise argparse.ArgumentTypeError(f'{what} must be {">" if strict else ">="} {minimum:g}{units}, '
                                             f'got {shown(text)}')
        if maximum is not None and value > maximum:
            raise argparse.ArgumentTypeError(f'{what} must be <= {maximum:g}{units}, got {shown(text)}')
        return value
    return parse


def positive(what: str, unit: str, maximum: float | None = None):
    """Return an argparse type that parses a finite number > 0 of ``unit`` (at most ``maximum``)."""
    return number(what, unit, minimum=0.0, strict=True, maximum=maximum)


speed_kmh = number('the speed', 'km/h', minimum=0.0, strict=True, maximum=MAX_SPEED_KMH)
ride_rate = number('the sample rate', 'Hz', minimum=MIN_RIDE_FS, maximum=MAX_RIDE_FS)
seed = number('the seed', minimum=0, maximum=2 ** 63 - 1, integer=True)


def float_list(text: str) -> list[float]:
    """``'1,2,5'``: finite numbers, comma-separated (argparse type)."""
    try:
        values = [float(x) for x in text.split(',') if x.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f'expected comma-separated numbers, got {shown(text)}') from None
    if not values:
        raise argparse.ArgumentTypeError('expected at least one number')
    if not all(math.isfinite(v) for v in values):
        raise argparse.ArgumentTypeError(f'expected finite numbers, got {shown(text)}')
    return values


def pair(what: str, unit: str = '', minimum: float = -math.inf, maximum: float = math.inf):
    """Return an argparse type that parses ``'low,high'`` with minimum <= low < high <= maximum."""
    def parse(text: str) -> tuple[float, float]:
        values = float_list(text)
        if len(values) != 2 or not minimum <= values[0] < values[1] <= maximum:
            limits = f' within {minimum:g}..{maximum:g}{" " + unit if unit else ""}' if \
                math.isfinite(minimum) or math.isfinite(maximum) else ''
            raise argparse.ArgumentTypeError(f'{what} is "low,high" with low < high{limits}, got {shown(text)}')
        return values[0], values[1]
    return parse


#: A frequency band, Hz.
band = pair('a band', 'Hz', minimum=1e-3, maximum=1e5)


def frequencies(text: str) -> list[float]:
    """``'1,2,5'``: frequencies in Hz, each > 0 and at most 100 kHz (argparse type)."""
    values = float_list(text)
    if not all(0 < f <= 1e5 for f in values):
        raise argparse.ArgumentTypeError(f'frequencies must be > 0 and <= 100000 Hz, got {shown(text)}')
    if len(values) > 100_000:
        raise argparse.ArgumentTypeError('at most 100000 frequencies')
    return values


#: Spatial frequencies a band may span, cycles/m.
SPATIAL_BAND = (1e-6, 1e6)


def spatial_band(text: str) -> tuple[float, float | None]:
    """``'low,high'`` in cycles/m; ``'low,'`` or ``'low,nyquist'`` runs to the spacing's limit."""
    parts = [p.strip() for p in text.split(',')]
    try:
        if len(parts) != 2:
            raise ValueError
        lo = float(parts[0])
        hi = None if parts[1].lower() in ('', 'nyquist') else float(parts[1])
    except ValueError:
        raise argparse.ArgumentTypeError(f'a band is "low,high" in cycles/m, got {shown(text)}') from None
    if not (math.isfinite(lo) and lo > 0 and (hi is None or (math.isfinite(hi) and hi > lo))):
        raise argparse.ArgumentTypeError(f'a band needs 0 < low < high cycles/m, got {shown(text)}')
    if not (SPATIAL_BAND[0] <= lo and (hi or lo) <= SPATIAL_BAND[1]):
        raise argparse.ArgumentTypeError(f'a band lies within {SPATIAL_BAND[0]:g}..{SPATIAL_BAND[1]:g} cycles/m '
                                         f'(wavelengths of 1 um to 1000 km), got {shown(text)}')
    return lo, hi


# -- shared options ------------------------------------------------------------------------------

def add_json_option(p: argparse.ArgumentParser):
    """Add ``--json``: print the result as JSON instead of the table."""
    p.add_argument('--json', action='store_true', help='print the result as JSON')


def add_vehicle_option(p: argparse.ArgumentParser):
    """Add ``--vehicle FILE`` (repeatable, later files win) and ``--node NAME``, read as rcl reads them."""
    p.add_argument('--vehicle', metavar='FILE', action='append',
                   help='vehicle parameter file (a ROS 2 parameter file; repeat it as --params-file: later '
                        'files win); default: the shipped vehicle (config/emorv.yaml)')
    p.add_argument('--node', metavar='NAME', default='halfcar_model',
                   help='the node whose view of the files to take, e.g. /car1/halfcar_model '
                        '(default halfcar_model)')


def vehicle_from_args(args):
    """Return the validated vehicle parameters of ``--vehicle``/``--node``."""
    from halfcar_model.vehicle import load_vehicle
    return load_vehicle(args.vehicle, args.node)


#: ``--model`` choices (simulate): the vehicle file's model key decides by default.
MODELS = ('linear', 'nonlinear')


def vehicle_model_from_args(args, model: str | None = None):
    """Return the :class:`~halfcar_model.vehicle.VehicleModel` of ``--vehicle``/``--node``.

    It is the files' model, or ``model`` ('linear' | 'nonlinear') if given. Asked for the
    nonlinear model of files that give no element, it is the model with tyres that cannot pull
    (:data:`halfcar_model.elements.TIRE_LIFT_OFF_ONLY`).
    """
    import dataclasses

    from halfcar_model.elements import nonlinear_model_elements
    from halfcar_model.vehicle import load_vehicle_model
    m = load_vehicle_model(args.vehicle, args.node, model)
    if model == 'nonlinear':
        m = dataclasses.replace(m, elements=nonlinear_model_elements(m.elements))
    return m


def vehicle_label(args) -> str:
    """Name the vehicle files of ``--vehicle`` (the shipped file without it)."""
    return ' + '.join(args.vehicle) if args.vehicle else 'config/emorv.yaml'


def _parse_road(text: str) -> RoadSource:
    from road_profile.roads import parse_road
    return parse_road(text)


class _Road(argparse.Action):
    """``--road iso:CLASS|FILE``."""

    def __call__(self, parser, namespace, values, option_string=None):
        try:
            setattr(namespace, 'road', _parse_road(values))
        except ValueError as exc:
            parser.error(f'argument {option_string}: {exc}')


class _DeprecatedRoadClass(argparse.Action):
    """``--class C`` / ``--road-class C``: the old spellings of ``--road iso:C``."""

    def __call__(self, parser, namespace, values, option_string=None):
        try:
            source = _parse_road(f'iso:{values}')
        except ValueError as exc:
            parser.error(f'argument {option_string}: {exc}')
        from ride_common.deprecations import alias
        row = alias(str(option_string), 'ridecomfort')
        print(f'{parser.prog}: warning: {option_string} {values} is deprecated and goes in {row.removal}; use '
              f'--road iso:{source.what}', file=sys.stderr)
        setattr(namespace, 'road', source)


def add_road_option(p: argparse.ArgumentParser, default: str | None = 'iso:C', files: bool = True,
                    deprecated: tuple[str, ...] = ('--road-class',), required: bool = False):
    """Add ``--road iso:CLASS|FILE`` (and its deprecated spellings); ``args.road`` is a RoadSource."""
    what = 'iso:A ... iso:H (synthetic ISO 8608 class)' + (' or a profile FILE' if files else '')
    p.add_argument('--road', action=_Road, metavar='iso:CLASS|FILE' if files else 'iso:CLASS',
                   required=required, help=what + (f' (default {default})' if default else ''))
    for flag in deprecated:
        p.add_argument(flag, action=_DeprecatedRoadClass, dest='road', metavar='CLASS',
                       help='deprecated: --road iso:CLASS')
    p.set_defaults(road=_parse_road(default) if default else None)


def iso_road_only(road: RoadSource, command: str) -> str:
    """Return the class of an ``iso:CLASS`` road; ValueError for a file (``command`` synthesises roads)."""
    if road.kind != 'iso':
        raise ValueError(f'{command} makes a synthetic road: give --road iso:CLASS, not a file')
    return road.what


def add_spectrum_options(p: argparse.ArgumentParser):
    """Add ``--gd``/``--w``: an explicit ISO 8608 spectrum instead of the road's."""
    p.add_argument('--gd', type=number('G_d(n0)', 'm^3', minimum=0.0, strict=True, maximum=1.0), metavar='M3',
                   help='explicit G_d(n0) in m^3 at n0 = 0.1 cycles/m instead of the road\'s')
    p.add_argument('--w', type=number('the waviness w', minimum=0.0, strict=True, maximum=10.0),
                   help='waviness w (default 2)')


def spectrum_from_args(args) -> tuple[RoadSpectrum, dict]:
    """Return the ISO 8608 spectrum of ``--gd``/``--w``, else of ``--road``, and its description.

    For ``--road`` it is a class's nominal spectrum, or the spectrum fitted to a profile FILE
    (free w).
    """
    from road_profile.iso8608 import RoadSpectrum
    w = 2.0 if args.w is None else args.w
    if args.gd is not None:
        spectrum = RoadSpectrum(args.gd, w)
        return spectrum, {'Gd_n0': spectrum.gd_n0, 'w': spectrum.w, 'n0': spectrum.n0}
    road = args.road
    if road.kind == 'iso':
        spectrum = RoadSpectrum.from_class(road.what, w)
        return spectrum, {'iso_class': road.what, 'Gd_n0': spectrum.gd_n0, 'w': spectrum.w, 'n0': spectrum.n0}
    from road_profile.analysis import analyze_road_file
    fit = analyze_road_file(road.what, force=getattr(args, 'force', False))[1]
    spectrum = RoadSpectrum(fit['Gd_n0'], fit['w'] if args.w is None else w)
    return spectrum, {'file': road.what, 'Gd_n0': spectrum.gd_n0, 'w': spectrum.w, 'n0': spectrum.n0,
                      'fit': 'ISO 8608 band fit of the profile (w free)'}


def add_processing_options(p: argparse.ArgumentParser):
    """Add the options of reading and processing a profile file."""
    p.add_argument('--elevation-unit', choices=('m', 'mm'),
                   help='unit of a headerless file\'s elevations (default m; a header names its own)')
    p.add_argument('--resample-dx', type=positive('the spacing', 'm', maximum=1000.0), metavar='M',
                   help='resample the profile to this spacing (default: its own; non-uniform '
                        'profiles are resampled to their median step)')
    p.add_argument('--highpass-m', type=positive('the high-pass wavelength', 'm', maximum=1e6), metavar='M',
                   help='also remove wavelengths longer than this, e.g. 91 (= 1/0.011 cycles/m); '
                        'default: detrend only')
    p.add_argument('--force', action='store_true',
                   help='go on with a profile that looks like mm read as m (a warning instead)')


def add_envelope_option(p: argparse.ArgumentParser):
    """Add ``--envelope-m``: the tyre's enveloping of the road as a moving average over a length, m."""
    p.add_argument('--envelope-m', type=positive('the tyre contact length', 'm', maximum=10.0), metavar='M',
                   help='tyre enveloping: moving average of the road over this length, e.g. 0.25 (default off)')


#: The optimiser settings' options (:data:`suspension_optimizer.problem.SETTINGS`): setting name
#: -> (flag, metavar). ``road_class`` has none: ``--road iso:CLASS`` gives it.
SETTING_OPTIONS = {
    'speed_kmh': ('--speed-kmh', 'V'), 'road_gd_n0': ('--gd', 'M3'), 'road_w': ('--w', 'W'),
    'alpha': ('--alpha', 'A'), 'grid': ('--grid', 'N'), 'frequency_range_hz': ('--frequency-range', 'LO,HI'),
    'damping_ratio_range': ('--damping-ratio-range', 'LO,HI'), 'allowable_travel_m': ('--travel', 'M'),
    'max_rdl_3sigma': ('--rdl-3sigma', 'R'), 'front_stiffness_bounds': ('--kf-bounds', 'LO,HI'),
    'rear_stiffness_bounds': ('--kr-bounds', 'LO,HI'), 'front_damping_bounds': ('--cf-bounds', 'LO,HI'),
    'rear_damping_bounds': ('--cr-bounds', 'LO,HI'), 'band_hz': ('--band', 'LO,HI'), 'lines': ('--lines', 'N'),
    'weighting': ('--weighting', None),
}


def add_setting_options(p: argparse.ArgumentParser, settings, skip=()):
    """Add the CLI options of a settings table (:data:`suspension_optimizer.problem.SETTINGS`).

    One per row with an entry in :data:`SETTING_OPTIONS` (but those in ``skip``), parsed and
    checked by the row itself.
    """
    for s in settings:
        if s.name not in SETTING_OPTIONS or s.name in skip:
            continue
        flag, metavar = SETTING_OPTIONS[s.name]
        unit = f' [{s.unit}]' if s.unit else ''
        default = s.default if s.kind != 'bounds' else None
        shown = ','.join(f'{v:g}' for v in default) if isinstance(default, tuple) else default
        kwargs = dict(dest=s.name, metavar=metavar, default=argparse.SUPPRESS,
                      help=f'{s.description}{unit}' + (f' (default {shown})' if shown is not None else ''))
        if s.kind == 'choice':
            kwargs['choices'] = s.choices
        else:
            kwargs['type'] = _setting_type(s)
        p.add_argument(flag, **kwargs)


def _setting_type(setting):
    def parse(text: str):
        value: list[float] | int | float
        try:
            if setting.kind in ('pair', 'bounds'):
                value = float_list(text)
            elif setting.kind == 'integer':
                value = int(text)
            else:
                value = float(text)
        except (ValueError, argparse.ArgumentTypeError) as exc:
            if isinstance(exc, argparse.ArgumentTypeError):
                raise
            whole = 'a whole number' if setting.kind == 'integer' else 'a number'
            raise argparse.ArgumentTypeError(f'{setting.name} must be {whole}, got {shown(text)}') from None
        try:
            setting.normalize(value)
        except ValueError as exc:
            message = str(exc) or f'invalid value {shown(text)}'
            raise argparse.ArgumentTypeError(message if len(message) < 200 else
                                             f'{setting.name}: invalid value {shown(text)}') from None
        return value
    return parse


def settings_from_args(args, settings) -> dict:
    """Return the settings given on the command line (name -> value)."""
    return {s.name: getattr(args, s.name) for s in settings if hasattr(args, s.name)}


# -- recorded drives (validate, identify) --------------------------------------------------------

def speeds_kmh(text: str) -> list[float]:
    """``'20,30,40'``: driving speeds in km/h, each a valid ``--speed-kmh`` (argparse type)."""
    return [speed_kmh(str(v)) for v in float_list(text)]


def add_fleet_options(p: argparse.ArgumentParser, out_help: str):
    """Add the bags of a fleet verb (``PATH ...`` and/or ``--glob``) and its output directory."""
    p.add_argument('paths', metavar='PATH', nargs='*',
                   help='bag directories, metadata.yaml or bag files (.mcap, .db3, ROS 1 .bag)')
    p.add_argument('--glob', metavar='PATTERN',
                   help="bags by pattern, e.g. 'fleet/**/metadata.yaml' (quote it; ** spans "
                        'directories)')
    p.add_argument('--out', metavar='DIR', required=True, help=out_help)


def add_drive_options(p: argparse.ArgumentParser):
    """Add ``--bag PATH`` and/or ``--bags PATH ...`` (recorded drives) with their speeds.

    ``--speed-kmh`` for one drive or ``--speeds-kmh V1,V2,...`` for all of them in order
    (default: each bag's speed, the road_travel velocity of /vehicle/state).
    """
    p.add_argument('--bag', metavar='PATH',
                   help='a recorded drive: bag directory, metadata.yaml or .mcap')
    p.add_argument('--bags', metavar='PATH', nargs='+',
                   help='several drives (at different speeds), after --bag')
    p.add_argument('--speed-kmh', type=speed_kmh, metavar='V',
                   help='the speed of the (one) drive, km/h (default: from the bag\'s '
                        '/vehicle/state)')
    p.add_argument('--speeds-kmh', type=speeds_kmh, metavar='V1,V2,...',
                   help='the speeds of the drives in the order given, km/h (default: from the '
                        'bags)')


def drives_from_args(args) -> list[tuple[str, float | None]]:
    """Return the drives of :func:`add_drive_options`: (path, speed in km/h or None = from the bag)."""
    paths = ([args.bag] if args.bag else []) + list(args.bags or [])
    if not paths:
        raise ValueError('no drive given: --bag PATH or --bags PATH ...')
    if args.speed_kmh is not None and args.speeds_kmh is not None:
        raise ValueError('give --speed-kmh (one drive) or --speeds-kmh (several), not both')
    if args.speed_kmh is not None:
        if len(paths) != 1:
            raise ValueError(f'--speed-kmh is the speed of one drive; for {len(paths)} drives '
                             'give --speeds-kmh V1,V2,... in their order')
        return [(paths[0], args.speed_kmh)]
    if args.speeds_kmh is not None:
        if len(args.speeds_kmh) != len(paths):
            raise ValueError(f'--speeds-kmh has {len(args.speeds_kmh)} speeds for {len(paths)} '
                             'drives')
        return list(zip(paths, args.speeds_kmh))
    return [(path, None) for path in paths]


def processing_from_args(args) -> dict:
    """Return the profile processing options (:func:`add_processing_options`) as keyword arguments.

    They are those of :func:`road_profile.roads.profile_road`.
    """
    return {'elevation_unit': args.elevation_unit, 'resample_dx': args.resample_dx,
            'highpass_m': args.highpass_m, 'force': args.force}


def linear_vehicle_from_args(args, verb: str):
    """Return the vehicle of ``--vehicle`` for a verb that uses the linear model only, and notes.

    The notes hold a warning when the file describes a nonlinear vehicle (its elements are left
    out).
    """
    from halfcar_model.vehicle import load_vehicle_model
    model = load_vehicle_model(args.vehicle, args.node)
    notes = [] if model.elements is None else [
        f'{vehicle_label(args)} is a nonlinear vehicle: {verb} uses its linear parameters only']
    return model.vehicle, notes


def add_cluster_options(p: argparse.ArgumentParser):
    """Add ``--scheduler ADDRESS|none`` and ``--workers N``: where the tasks run.

    See :mod:`ride_analysis.cluster`.
    """
    p.add_argument('--scheduler', metavar='ADDRESS',
                   help='a running Dask scheduler, e.g. tcp://10.0.0.5:8786 (the workers must see '
                        'the same files and run this suite\'s version), or none: serially in this '
                        'process (default: a local cluster of --workers processes)')
    p.add_argument('--workers', metavar='N',
                   type=number('the number of workers', minimum=1, maximum=512, integer=True),
                   help='worker processes of the local cluster (default: one per CPU)')


# -- recorded seat IMUs (bag analyze, analyze-many, evaluate) --------------------------------------

def mounting_rpy(text: str) -> tuple[float, float, float]:
    """``'R,P,Y'``: roll, pitch, yaw of the IMU frame in the seat frame, rad (argparse type)."""
    values = float_list(text)
    if len(values) != 3 or not all(abs(v) <= 2 * math.pi for v in values):
        raise argparse.ArgumentTypeError(f'a mounting is roll,pitch,yaw in rad, each within +-2 pi, got {shown(text)}')
    return values[0], values[1], values[2]


def add_seat_options(p: argparse.ArgumentParser, bags: bool = True):
    """Add which axis of a recorded IMU is vertical, its units and (``bags``) its time base.

    They are the comfort node's ``vertical``, ``mounting_rpy``, ``use_orientation`` as options.
    """
    from comfort_eval.orientation import UNITS, VERTICAL_CHOICES
    choices = VERTICAL_CHOICES if bags else tuple(c for c in VERTICAL_CHOICES if c != 'orientation')
    p.add_argument('--vertical', choices=choices, metavar='|'.join(choices),
                   help='which way is up: auto (default: the record\'s gravity, a tilted sensor levelled), a '
                        'sensor axis (x, y, z, +x ... -z: rotated onto the seat\'s z), '
                        + ('orientation (the IMU\'s own, as --use-orientation), ' if bags else '')
                        + 'mounting (--mounting-rpy)')
    if bags:
        p.add_argument('--use-orientation', action='store_true',
                       help='level each sample by the IMU\'s own orientation (its roll and pitch; the yaw of '
                            '--mounting-rpy still applies): --vertical orientation')
    p.add_argument('--mounting-rpy', type=mounting_rpy, metavar='R,P,Y',
                   help='roll, pitch, yaw of the IMU frame in the seat frame, rad (f_seat = R f_imu): --vertical '
                        'mounting')
    p.add_argument('--units', choices=UNITS, default=None,
                   help='units of the accelerations: m/s2 (default; REP 145) or g (converted with 9.80665)')
    if bags:
        from comfort_eval.recording import TIMINGS
        p.add_argument('--timing', choices=TIMINGS, default='auto',
                       help='time base: header stamps (log times when there are none; default auto), or either')


def seat_options_from_args(args) -> dict:
    """Return ``vertical``, ``mounting_rpy`` and ``units`` of :func:`add_seat_options`, checked.

    --use-orientation is --vertical orientation, --mounting-rpy alone --vertical mounting.
    """
    vertical = args.vertical or 'auto'
    if getattr(args, 'use_orientation', False):
        if vertical not in ('auto', 'orientation'):
            raise ValueError(f'--use-orientation levels by the IMU\'s orientation: not with --vertical {vertical}')
        vertical = 'orientation'
    if args.mounting_rpy is not None and vertical not in ('auto', 'mounting', 'orientation'):
        raise ValueError(f'--mounting-rpy gives the mounting: not with --vertical {vertical}')
    if args.mounting_rpy is not None and vertical == 'auto':
        vertical = 'mounting'
    if vertical == 'mounting' and args.mounting_rpy is None:
        raise ValueError('--vertical mounting needs --mounting-rpy R,P,Y')
    return {'vertical': vertical, 'mounting_rpy': args.mounting_rpy, 'units': args.units}
