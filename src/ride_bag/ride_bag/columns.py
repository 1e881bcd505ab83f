"""Gathering fixed-position fields of many messages out of one chunk's bytes with numpy."""

from __future__ import annotations

import numpy as np


def rows(arr: np.ndarray, pos: np.ndarray, nbytes: int) -> np.ndarray:
    """(N, nbytes) uint8 copy of ``arr[pos[i]:pos[i] + nbytes]`` for every i.

    Indexing the rows of a strided window view copies each row as one block, much faster
    than an element-wise fancy index. Every ``pos[i] + nbytes`` must be <= ``arr.size``.
    """
    if arr.size < nbytes:
        if len(pos):
            raise ValueError(f'{nbytes} bytes asked from a {arr.size}-byte buffer')
        return np.zeros((0, nbytes), dtype=np.uint8)
    window = np.lib.stride_tricks.as_strided(arr, shape=(arr.size - nbytes + 1, nbytes),
                                             strides=(1, 1), writeable=False)
    return window[pos]


def field(block: np.ndarray, start: int, dtype: str, count: int = 1) -> np.ndarray:
    """Columns ``start:start + count*size`` of a row block reinterpreted as ``dtype``."""
    size = np.dtype(dtype).itemsize
    out = np.ascontiguousarray(block[:, start:start + count * size]).view(dtype)
    return out[:, 0] if count == 1 else out

