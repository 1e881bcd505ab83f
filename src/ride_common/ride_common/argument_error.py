"""The error of an input that a function's arguments cannot make, naming those arguments.

A library names its own arguments in the message (``duration_s``, ``imu_topic``); a front end
shows its own spelling for them instead: the CLI its flags (``ridecomfort.cli.with_flags``), a
node its parameters (which mostly have the arguments' names).
"""

from __future__ import annotations

from collections.abc import Iterable


class ArgumentError(ValueError):
    """An input its arguments cannot make; ``arguments``: the argument names the message uses."""

    def __init__(self, message: str, arguments: Iterable[str] = ()):
        super().__init__(message)
        self.arguments = tuple(arguments)
