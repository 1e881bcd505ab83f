"""The CLI's verb table: every module of ``ridecomfort.commands`` is listed with the help its
parser shows, a command builds its own verb only, and other packages' verbs still come in
through the ``ridecomfort.commands`` entry points."""

from __future__ import annotations

import argparse
import contextlib
import importlib.metadata
import io
import pkgutil

import pytest

from ridecomfort import cli, commands


def verb_help(parser: argparse.ArgumentParser) -> dict[str, str]:
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return {choice.dest: choice.help for choice in sub._choices_actions}


def test_the_table_lists_every_verb_module_with_its_parsers_help():
    modules = {name for _, name, _ in pkgutil.iter_modules(commands.__path__) if not name.startswith('_')}
    assert set(commands.VERBS) == modules
    assert verb_help(cli.build_parser()) == commands.VERBS


def test_a_command_builds_its_own_verb_and_one_line_entries_for_the_others():
    parser = cli.build_parser(only='params')
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    assert set(sub.choices) == set(commands.VERBS)
    assert sub.choices['params']._actions[1:], 'the verb has its options'
    assert [a.dest for a in sub.choices['modes']._actions] == [], 'another verb is a one-line entry'
    assert verb_help(parser) == commands.VERBS


class _EntryPoint:
    def __init__(self, name, register):
        self.name, self._register = name, register

    def load(self):
        return self._register


def _hello(sub):
    p = sub.add_parser('hello', help='a verb of another package')
    p.add_argument('--name', default='world')
    p.set_defaults(func=lambda args: {'hello': args.name})


def test_other_packages_verbs_come_through_entry_points(monkeypatch, capsys):
    def entry_points(group):
        assert group == 'ridecomfort.commands'
        return [_EntryPoint('hello', _hello), _EntryPoint('params', lambda sub: pytest.fail('built-ins win'))]
    monkeypatch.setattr(importlib.metadata, 'entry_points', entry_points)
    assert cli.main(['hello', '--name', 'rider']) == 0
    assert capsys.readouterr().out.strip() == 'hello: rider'        # the plain rendering of the result
    with contextlib.redirect_stdout(io.StringIO()) as out, pytest.raises(SystemExit):
        cli.main(['--help'])
    assert 'a verb of another package' in out.getvalue() and 'params' in out.getvalue()


def test_a_built_in_verb_reads_no_entry_points(monkeypatch, capsys):
    monkeypatch.setattr(importlib.metadata, 'entry_points', lambda group: pytest.fail('entry points read'))
    assert cli.main(['params', '--json']) == 0
    assert '"front_suspension_stiffness"' in capsys.readouterr().out


def test_an_unknown_verb_is_one_line_naming_the_verbs(monkeypatch, capsys):
    monkeypatch.setattr(importlib.metadata, 'entry_points', lambda group: [])
    with pytest.raises(SystemExit) as exit_info:
        cli.main(['nonsense'])
    assert exit_info.value.code == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "invalid choice: 'nonsense'" in err and 'optimize' in err
