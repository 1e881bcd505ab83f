"""The deprecated aliases are one table (``ride_common.deprecations``): every deprecated flag of
the CLI and parameter of a node is in it, every row is still accepted where it says, and the
warning names the replacement and the removal release."""

from __future__ import annotations

import argparse

import pytest

from ride_common.deprecations import ALIASES, alias


def _cli_deprecated_flags() -> set[str]:
    """The flags of every verb (and sub-verb) whose help says they are deprecated."""
    from ridecomfort.cli import build_parser
    found, parsers = set(), [build_parser()]
    while parsers:
        parser = parsers.pop()
        for action in parser._actions:
            if isinstance(action, argparse._SubParsersAction):
                parsers.extend(action.choices.values())
            elif (action.help or '').startswith('deprecated'):
                found.update(action.option_strings)
    return found


def test_the_table_is_every_deprecated_flag_and_parameter():
    from comfort_eval.comfort_eval_node import PARAMETERS
    assert _cli_deprecated_flags() == {a.name for a in ALIASES if a.where == 'ridecomfort'}
    assert {p.name for p in PARAMETERS if p.description.startswith('deprecated')} == \
        {a.name for a in ALIASES if a.where == 'comfort_eval_node'}


@pytest.mark.parametrize('argv', [['road', 'generate', '--out', 'road.csv', '--class', 'D'],
                                  ['optimize', '--road-class', 'D']])
def test_a_deprecated_flag_still_works_and_says_when_it_goes(argv, capsys):
    from ridecomfort.cli import build_parser
    args = build_parser(only=argv[0]).parse_args(argv)
    assert (args.road.kind, args.road.what) == ('iso', 'D')
    flag = argv[-2]
    assert capsys.readouterr().err.strip().endswith(
        f'warning: {flag} D is deprecated and goes in {alias(flag, "ridecomfort").removal}; use --road iso:D')


def test_the_warning_of_a_row():
    row = alias('axis', 'comfort_eval_node')
    assert row.warning() == 'axis is deprecated and goes in 0.3.0: use axes'
    with pytest.raises(KeyError):
        alias('axis', 'ridecomfort')
