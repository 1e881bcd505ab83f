"""``ridecomfort``: one command line for the whole suite.

The verbs are modules of :mod:`ridecomfort.commands`, one per verb, each a ``register(subparsers)``
that adds its parser with defaults ``func`` (the handler, returning a result) and ``render`` (the
human table). Another package adds a verb the same way through the ``ridecomfort.commands``
entry-point group (name = verb, value = its ``register``). The handlers are thin: the work is library calls
(:mod:`halfcar_model.ride`, :mod:`comfort_eval.assess`, :mod:`suspension_optimizer.optimize`, ...).

Errors in the user's input (``ValueError``, ``OSError``) print one line and exit with status 2;
set ``RIDECOMFORT_DEBUG=1`` to see the traceback instead. Warnings of the numerical libraries
never reach the terminal beside such a line (they are turned into the one-line error or dropped).
"""

from __future__ import annotations

from importlib import import_module
from importlib.metadata import entry_points
import os
import pkgutil
import sys
import warnings

from . import commands
from .arguments import EXIT_USAGE, OneLineParser
from .jsonio import print_result


def build_parser() -> OneLineParser:
    parser = OneLineParser(
        prog='ridecomfort',
        description='Ride comfort of a 5-DOF half-car with seat: model, roads, ISO 2631 evaluation, '
                    'optimisation, bags and reports.')
    sub = parser.add_subparsers(dest='command', metavar='COMMAND', required=True, parser_class=OneLineParser)
    registers = {name: import_module(f'{commands.__name__}.{name}').register
                 for _, name, _ in pkgutil.iter_modules(commands.__path__) if not name.startswith('_')}
    for ep in entry_points(group='ridecomfort.commands'):
        registers.setdefault(ep.name, ep.load())
    for name in sorted(registers):
        registers[name](sub)
    return parser


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    debug = bool(os.environ.get('RIDECOMFORT_DEBUG'))
    try:
        with warnings.catch_warnings():
            if not debug:
                # numpy's overflow/invalid-value RuntimeWarnings beside a one-line error are noise:
                # the checks that matter raise ValueError with a reason
                warnings.simplefilter('ignore', RuntimeWarning)
            result = args.func(args)
    except (ValueError, OSError, MemoryError) as exc:
        if debug:
            raise
        message = str(exc).strip().splitlines()[0] if str(exc).strip() else exc.__class__.__name__
        if isinstance(exc, MemoryError):
            message = 'not enough memory for this input (make it smaller)'
        print(f'ridecomfort {args.command}: error: {message}', file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        return 130
    if result is None:
        return 0
    return print_result(result, getattr(args, 'json', False), getattr(args, 'render', None))


if __name__ == '__main__':
    sys.exit(main())
