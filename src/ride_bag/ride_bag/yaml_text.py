"""YAML text as rosbag2 writes it (``metadata.yaml``, the offered QoS profiles), parsed by libyaml.

A bag's metadata holds one YAML document per topic's QoS offers beside the file's own; PyYAML's
pure-Python loader takes about seven times as long as its libyaml binding for the same result,
and it overflows Python's stack on deeply nested (damaged) text where libyaml stops at its depth
limit with a YAMLError.
"""

from __future__ import annotations

from typing import Any

import yaml

#: The safe loader in C where PyYAML was built with libyaml (its wheels are), else in Python.
SAFE_LOADER: Any = getattr(yaml, 'CSafeLoader', yaml.SafeLoader)


def safe_load(text: str) -> Any:
    """Return the YAML document ``text`` as plain Python values (yaml.YAMLError if it is not YAML)."""
    return yaml.load(text, Loader=SAFE_LOADER)
