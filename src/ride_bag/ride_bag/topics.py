"""Which topics a recording takes: the prefix rule and rcl's hidden-topic rule.

Pure name checks shared by the recorder node and the live view, so both select the same
topics from the same list (``ros2 bag record`` semantics: a name covers itself and the names
below it; hidden topics are left out unless asked for).
"""

from __future__ import annotations


def matches(topic: str, prefixes) -> bool:
    """True if ``topic`` is one of ``prefixes`` or below one (``/a/``, ``/a`` match ``/a/b``)."""
    for p in prefixes:
        if not p:
            continue
        base = p.rstrip('/')
        if topic == base or topic.startswith(base + '/'):
            return True
    return False


def is_hidden(topic: str) -> bool:
    """True for a hidden topic (rcl's rule: a name part starts with ``_``), which
    ``ros2 bag record`` leaves out unless asked."""
    return any(part.startswith('_') for part in topic.split('/'))
