"""The deprecated names users' scripts may still write: one table, with the release that removes each.

A renamed flag or parameter keeps its old name as an alias, so that scripts keep working; each
alias is listed here once, and the CLI's and the nodes' warnings take its replacement and its
removal from this table.
"""

from __future__ import annotations

import dataclasses


@dataclasses.dataclass(frozen=True)
class Alias:
    """One deprecated name: where it is written, what to write instead, and when it goes."""

    #: the old name as a user writes it (a flag with its dashes, a parameter's name)
    name: str
    #: what to write instead
    replacement: str
    #: the front end that takes it: ``ridecomfort`` (the CLI) or a node's executable
    where: str
    #: the release that deprecated it, and the release that removes it
    since: str
    removal: str

    def warning(self) -> str:
        """Return the one-line warning a front end gives when the alias is used."""
        return f'{self.name} is deprecated and goes in {self.removal}: use {self.replacement}'


#: Every deprecated alias, in one table.
ALIASES: tuple[Alias, ...] = (
    Alias('--class', '--road iso:CLASS', 'ridecomfort', since='0.1.0', removal='0.3.0'),
    Alias('--road-class', '--road iso:CLASS', 'ridecomfort', since='0.1.0', removal='0.3.0'),
    Alias('axis', 'axes', 'comfort_eval_node', since='0.1.0', removal='0.3.0'),
    Alias('reliable', 'reliability (false = best_effort)', 'comfort_eval_node', since='0.1.0',
          removal='0.3.0'),
)


def alias(name: str, where: str) -> Alias:
    """Return the table's row of the deprecated ``name`` taken by ``where`` (KeyError if none)."""
    for row in ALIASES:
        if row.name == name and row.where == where:
            return row
    raise KeyError(f'{name} is not a deprecated name of {where}')
