"""Library messages that name the arguments of the function that made them.

A library names its own arguments in its messages (``duration_s``, ``imu_topic``, ``units g``);
a front end shows its own spelling for them instead: the CLI its flags (``ridecomfort.cli``), a
node its parameters (which mostly have the arguments' names). An error says which arguments it
names (:class:`ArgumentError`); a warning or note in a result marks where it names them
(:class:`ArgumentNote`), since its text may use the same word plainly too ("the sensor's z is
taken as vertical (give vertical AXIS ...)").
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping


class ArgumentError(ValueError):
    """An input its arguments cannot make; ``arguments``: the argument names the message uses.

    A message that is an :class:`ArgumentNote` marks them instead (its ``arguments`` are empty):
    the front end spells it as it spells a note.
    """

    def __init__(self, message: str, arguments: Iterable[str] = ()):
        super().__init__(message)
        self.arguments = tuple(arguments)


class ArgumentNote(str):
    """A warning or note (plain text, and so as JSON) that names arguments at marked places.

    Made of alternating parts, text and argument: ``ArgumentNote('give ', 'units', ' g')`` reads
    "give units g" and names ``units`` at offset 5. ``mentions``: (offset, argument) of each.
    """

    mentions: tuple[tuple[int, str], ...]

    def __new__(cls, *parts: str) -> ArgumentNote:
        """Make the note of ``parts``: text, argument, text, argument, ... (the text parts may be '')."""
        note = super().__new__(cls, ''.join(parts))
        mentions, at = [], 0
        for i, part in enumerate(parts):
            if i % 2:
                mentions.append((at, part))
            at += len(part)
        note.mentions = tuple(mentions)
        return note

    @property
    def parts(self) -> tuple[str, ...]:
        """The parts it was made of: text, argument, text, ... (its ``ArgumentNote(*parts)``)."""
        parts, end = [], 0
        for at, name in self.mentions:
            parts += [self[end:at], name]
            end = at + len(name)
        return (*parts, self[end:])

    def spelled(self, spelling: Mapping[str, str]) -> str:
        """Return the text with each argument named as ``spelling`` names it.

        ``spelling``: argument -> the front end's name (a flag, a parameter); an argument it does
        not name (a ``KeyError``) stays as it is.
        """
        parts = list(self.parts)
        for i in range(1, len(parts), 2):
            try:
                parts[i] = spelling[parts[i]]
            except KeyError:
                pass
        return ''.join(parts)


def prefixed(prefix: str, text: str) -> str:
    """Return ``prefix + text``, a note still if ``text`` is one (an f-string or ``+`` makes plain text)."""
    if isinstance(text, ArgumentNote):
        first, *rest = text.parts
        return ArgumentNote(prefix + first, *rest)
    return prefix + text


def spelled(value, spelling: Mapping[str, str]):
    """Return ``value`` with every :class:`ArgumentNote` in it spelled by ``spelling``, as plain text.

    ``value``: a JSON-able result (dicts, lists, tuples, strings ...); see :meth:`ArgumentNote.spelled`.
    """
    if isinstance(value, ArgumentNote):
        return value.spelled(spelling)
    if isinstance(value, dict):
        return {k: spelled(v, spelling) for k, v in value.items()}
    if isinstance(value, list):
        return [spelled(v, spelling) for v in value]
    if isinstance(value, tuple):
        return tuple(spelled(v, spelling) for v in value)
    return value
