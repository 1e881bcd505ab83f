"""Results as JSON: the one conversion the CLI's ``--json``, the nodes' JSON services and the report share.

Typed results (anything with ``as_dict()``), numpy scalars and arrays become plain Python;
non-finite floats become ``null`` (JSON has no NaN or infinity).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np


def to_jsonable(value):
    """Plain Python for a (nested) result: dicts, lists, typed results, numpy values."""
    if hasattr(value, 'as_dict') and not isinstance(value, type):
        value = value.as_dict()
    if isinstance(value, dict):
        return {str(k): to_jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [to_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return to_jsonable(value.tolist())
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def dumps(value, indent: int | None = None) -> str:
    """Return the JSON text of a result (see :func:`to_jsonable`)."""
    return json.dumps(to_jsonable(value), indent=indent, allow_nan=False)


def write_json(path, result) -> Path:
    """Write a result as indented JSON (non-finite numbers as null)."""
    path = Path(path)
    path.write_text(dumps(result, indent=2) + '\n', encoding='utf-8')
    return path
