"""``ridecomfort road generate`` and ``road fit``: synthetic ISO 8608 roads, and a profile's fit.

``road generate`` writes a synthetic road as CSV ``distance_m,elevation_m``; ``road fit`` reads a
measured (or generated) profile, processes it as ISO 8608 describes and fits the class (default
file: the shipped measured road), through :func:`road_profile.analysis.analyze_road_file`, the
chain ``ridecomfort simulate`` uses as well. The numerical modules are imported by the handlers
(scipy.signal alone would add half a second to every ``ridecomfort`` call).
"""

from __future__ import annotations

import sys

from road_profile.iso8608 import CLASSIFICATION_BAND, RoadSpectrum

from ..arguments import (
    add_envelope_option,
    add_json_option,
    add_processing_options,
    add_road_option,
    add_spectrum_options,
    iso_road_only,
    positive,
    seed,
    spatial_band,
)
from ..jsonio import fmt, table
from . import VERBS

#: synthesis.METHODS and psd.BANDS_PER_OCTAVE, spelled out so the parser imports neither.
METHODS = ('spectral', 'harmonic')
BANDS = ('third-octave', 'octave')


def warn(command: str, warnings):
    """Print each of a library's ``warnings`` to stderr as ``ridecomfort COMMAND: warning: ...``."""
    for w in warnings:
        print(f'ridecomfort {command}: warning: {w}', file=sys.stderr)


def cmd_generate(args) -> dict:
    """Synthesise the road of ``--road``/``--gd`` (default class C), write it, return its summary."""
    from road_profile.measured import write_profile
    from road_profile.synthesis import generate
    w = 2.0 if args.w is None else args.w
    if args.gd is not None:
        if args.road is not None:
            raise ValueError('give either --road (or --class) or --gd, not both')
        spectrum = RoadSpectrum(args.gd, w)
        name = None
    else:
        name = iso_road_only(args.road, 'road generate') if args.road is not None else 'C'
        spectrum = RoadSpectrum.from_class(name, w)
    road = generate(spectrum, args.length_m, args.dx, method=args.method, band=args.band, seed=args.seed,
                    envelope_m=args.envelope_m)
    write_profile(args.out, road.distance, road.elevation)
    warn('road generate', road.warnings)
    return {'out': args.out, **road.summary(name)}


def render_generate(result) -> str:
    """Render the generated road's spectrum, size and elevation RMS (mm) as a table."""
    what = f'class {result["iso_class"]}' if 'iso_class' in result else f'G_d(n0) = {result["Gd_n0"]:.4g} m^3'
    rows = [('road', f'{what}, w = {result["w"]:g}', ''), ('method', f'{result["method"]} (seed {result["seed"]})', ''),
            ('length', fmt(result['length_m']), 'm'), ('spacing', fmt(result['spacing_m']), 'm'),
            ('samples', result['samples'], ''),
            ('band', f'{result["band"][0]:.4g} - {result["band"][1]:.4g}', 'cycles/m'),
            ('elevation rms', f'{1000 * result["rms_m"]:.3f}', 'mm'), ('written to', result['out'], '')]
    return table(('', 'value', 'unit'), rows, 'lll')


def cmd_fit(args) -> dict:
    """Process the profile as ISO 8608 describes and return its fit (warnings to stderr)."""
    from road_profile.analysis import analyze_road_file
    _, result = analyze_road_file(args.file, args.elevation_unit, args.resample_dx, args.highpass_m,
                                  args.band, args.bands, args.segment_m, args.force)
    warn('road fit', result['warnings'])
    return result


def render_fit(result) -> str:
    """Render the three fits (G_d(n0) in m^3, w, class, R^2) after a line on the profile."""
    raw = result['raw_bins']
    rows = [('band fit (w free)', f'{result["Gd_n0"]:.4g}', f'{result["w"]:.3f}', result['iso_class'],
             f'{result["r2"]:.4f}'),
            ('band fit (w = 2)', f'{result["Gd_n0_w2"]:.4g}', '2', result['iso_class_w2'], f'{result["r2_w2"]:.4f}'),
            ('raw bins (w free)', f'{raw["Gd_n0"]:.4g}', f'{raw["w"]:.3f}', raw['iso_class_w2'] + ' (w = 2)', '')]
    lines = [f'{result["file"]}: {result["samples"]} samples at {result["spacing_m"]:g} m'
             + (' (resampled)' if result['resampled'] else '') + f', grade {result["grade_percent"]:.3f} % removed, '
             f'band {result["n_range"][0]:.4g}-{result["n_range"][1]:.4g} cycles/m',
             table(('ISO 8608 fit', 'G_d(n0) [m^3]', 'w', 'class', 'R^2'), rows, 'lrrll')]
    lines += [f'warning: {w}' for w in result['warnings']]
    return '\n'.join(lines)


def register(sub):
    """Add ``ridecomfort road`` and its ``generate`` and ``fit`` subcommands to ``sub``."""
    road = sub.add_parser('road', help=VERBS['road'])
    rsub = road.add_subparsers(dest='road_command', metavar='ROAD_COMMAND', required=True,
                               parser_class=type(road))

    p = rsub.add_parser('generate', help='write a synthetic ISO 8608 road as CSV distance_m,elevation_m')
    add_road_option(p, None, files=False, deprecated=('--class',))
    add_spectrum_options(p)
    p.add_argument('--length-m', type=positive('the road length', 'm', maximum=1e8), default=500.0,
                   help='road length, m (default 500)')
    p.add_argument('--dx', type=positive('the spacing', 'm', maximum=1000.0), default=0.01,
                   help='spacing, m (default 0.01)')
    p.add_argument('--seed', type=seed, default=0, help='random seed (default 0)')
    p.add_argument('--method', choices=METHODS, default='spectral',
                   help='spectral: filtered white noise, any length, streamable (default); '
                        'harmonic: random-phase harmonic superposition, periodic in the length')
    p.add_argument('--band', type=spatial_band, metavar='LOW,HIGH',
                   help='spatial band, cycles/m (default 0.011 up to 1/(2 dx), what the spacing carries)')
    add_envelope_option(p)
    p.add_argument('--out', required=True, metavar='FILE', help='the CSV to write')
    add_json_option(p)
    p.set_defaults(func=cmd_generate, render=render_generate)

    p = rsub.add_parser('fit', help='ISO 8608 PSD fit and class of a profile file')
    p.add_argument('file', nargs='?', metavar='FILE',
                   help='CSV with header distance_m|distance_mm,elevation_m|elevation_mm, or '
                        'headerless two-column text in m (default: the shipped measured road)')
    add_processing_options(p)
    p.add_argument('--band', type=spatial_band, default=CLASSIFICATION_BAND, metavar='LOW,HIGH',
                   help='fit band, cycles/m (default 0.011,2.83; limited to what the data resolve)')
    p.add_argument('--bands', choices=BANDS, default='third-octave',
                   help='band averaging before the fit (default third-octave)')
    p.add_argument('--segment-m', type=positive('the Welch segment', 'm', maximum=1e7), metavar='M',
                   help='Welch segment length (default: resolves the band\'s low edge at 4 bins)')
    add_json_option(p)
    p.set_defaults(func=cmd_fit, render=render_fit)
