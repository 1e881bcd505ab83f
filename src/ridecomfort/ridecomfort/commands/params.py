"""``ridecomfort params``: the vehicle's parameters as the vehicle node would get them."""

from __future__ import annotations

from halfcar_model.vehicle import PARAMETERS

from ..arguments import add_json_option, add_vehicle_option, vehicle_from_args
from ..jsonio import fmt, table
from . import VERBS


def cmd_params(args) -> dict:
    """Return the vehicle's parameters (name -> SI value) read and validated as the node does."""
    return vehicle_from_args(args).as_dict()


def render_params(result) -> str:
    """Render the parameters as a table with their symbols, units and meanings."""
    rows = [(spec.name, spec.symbol, fmt(result[spec.name]), spec.unit, spec.description) for spec in PARAMETERS]
    return table(('parameter', 'symbol', 'value', 'unit', 'meaning'), rows, 'llrll')


def register(sub):
    """Add ``ridecomfort params`` (the vehicle parameters of the ``--vehicle`` files) to ``sub``."""
    p = sub.add_parser('params', help=VERBS['params'],
                       description='The 18 vehicle parameters that the node --node (default halfcar_model) '
                                   'gets from the --vehicle files, read with rcl\'s rules (/** and node-specific '
                                   'entries, later files win), validated as the node validates them.')
    add_vehicle_option(p)
    add_json_option(p)
    p.set_defaults(func=cmd_params, render=render_params)
