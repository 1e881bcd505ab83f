"""``ridecomfort``: one command line for the whole suite.

The verbs are modules of :mod:`ridecomfort.commands`, one per verb, each a ``register(subparsers)``
that adds its parser with defaults ``func`` (the handler, returning a result) and ``render`` (the
human table). Another package adds a verb the same way through the ``ridecomfort.commands``
entry-point group (name = verb, value = its ``register``). The handlers are thin: the work is library calls
(:mod:`halfcar_model.ride`, :mod:`comfort_eval.assess`, :mod:`suspension_optimizer.optimize`, ...).

A command imports only its own verb: the built-in verbs are listed with their one-line help in
:data:`ridecomfort.commands.VERBS`, and the installed packages' entry points are read only for
a verb that is not built in, or for the list of all verbs (``--help``).

Errors in the user's input (``ValueError``, ``OSError``) print one line and exit with status 2;
where a library error names its own arguments (an ``arguments`` attribute, e.g.
:class:`ride_common.argument_error.ArgumentError`, or a message that marks them), the line names the
verb's flags for them instead;
the warnings and notes of a result are printed with the verb's flags the same way
(:class:`ride_common.argument_error.ArgumentNote`); set ``RIDECOMFORT_DEBUG=1`` to see the traceback
instead of the error line. Warnings of the numerical libraries
never reach the terminal beside such a line (they are turned into the one-line error or dropped).
"""

from __future__ import annotations

from importlib import import_module
import os
import sys
import warnings

from ride_common.argument_error import ArgumentNote, spelled

from .arguments import EXIT_USAGE, OneLineParser
from .commands import VERBS

#: The entry-point group through which other packages add verbs.
ENTRY_POINT_GROUP = 'ridecomfort.commands'


def _plugin_registers() -> dict:
    """Return other packages' verbs (name -> register entry point), built-in names excepted.

    Reading the installed distributions' entry points takes a while: only a verb that is not
    built in, or the whole parser, pays for it.
    """
    from importlib.metadata import entry_points
    return {ep.name: ep for ep in entry_points(group=ENTRY_POINT_GROUP) if ep.name not in VERBS}


def build_parser(only: str | None = None) -> OneLineParser:
    """Return the parser of every verb, or of the one a command line needs.

    With ``only`` a built-in verb: that verb's full parser and a one-line entry for each other
    one (a command imports its own verb's module only); with ``only=''``: one-line entries for
    all built-in verbs beside the other packages' verbs.
    """
    parser = OneLineParser(
        prog='ridecomfort',
        description='Ride comfort of a 5-DOF half-car with seat: model, roads, ISO 2631 evaluation, '
                    'optimisation, bags and reports.')
    sub = parser.add_subparsers(dest='command', metavar='COMMAND', required=True, parser_class=OneLineParser)
    plugins = {} if only in VERBS else _plugin_registers()
    for name in sorted({*VERBS, *plugins}):
        if name in plugins:
            plugins[name].load()(sub)
        elif only is None or name == only:
            import_module(f'{__package__}.commands.{name}').register(sub)
        else:
            sub.add_parser(name, help=VERBS[name], add_help=False)
    return parser


def _verb(argv) -> str | None:
    """Return the verb of a command line if it names a built-in one, else None.

    The top level has no options but --help.
    """
    first = next((arg for arg in argv if not arg.startswith('-')), None)
    return first if first in VERBS else None


def with_flags(message: str, arguments, flags: dict) -> str:
    """Return ``message`` with each of the library ``arguments`` it names as the verb's flag for it.

    ``flags`` maps destination -> flag; an argument the verb has no flag for stays as it is.
    """
    import re
    for name in arguments:
        if name in flags:      # the word itself, not part of a path, a file name or a flag
            message = re.sub(rf'(?<![\w/.-]){re.escape(name)}(?![\w/-]|\.\w)', flags[name], message)
    return message


def main(argv=None) -> int:
    """Run one ``ridecomfort`` command line and return its exit status.

    Bad input is one line on stderr and status 2 (``RIDECOMFORT_DEBUG=1``: the traceback).
    """
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = build_parser(only=_verb(argv) or '')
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
        flags = getattr(args, 'argument_flags', {})
        text = spelled(exc.args[0], flags) if exc.args and isinstance(exc.args[0], ArgumentNote) else str(exc)
        message = text.strip().splitlines()[0] if text.strip() else exc.__class__.__name__
        message = with_flags(message, getattr(exc, 'arguments', ()), flags)
        if isinstance(exc, MemoryError):
            message = 'not enough memory for this input (make it smaller)'
        print(f'ridecomfort {args.command}: error: {message}', file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        return 130
    if result is None:
        return 0
    from .jsonio import print_result  # numpy: not for --help
    return print_result(result, getattr(args, 'json', False), getattr(args, 'render', None),
                        getattr(args, 'argument_flags', {}))


if __name__ == '__main__':
    sys.exit(main())
