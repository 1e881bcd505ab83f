"""An on-disk cache of the digital weighting designs, read with numpy alone.

A design (:func:`comfort_eval.weighting.design_weighting`) is a least-squares fit that needs
scipy.optimize and scipy.signal: more than a second of CPU to import and a tenth of a second to
fit, which a node would pay before its first evaluation. A design depends only on the weighting,
the sample rate and the code that makes it, so it is kept here once made: the set-up
(``tools/build_kernels.py``) designs the common rates (:data:`COMMON_RATES_HZ`), any other rate
is kept by its first design.

Each entry is a small JSON file keyed by (weighting, rate, :func:`design_digest`: the design
module's source, numpy's and scipy's versions, :data:`FORMAT`). A file is used only if it holds
exactly that key, the checksum of its content matches, and the sections are finite and stable;
anything else (stale, truncated, edited, another key) is designed again and the entry
rewritten. A cache that cannot be written (a read-only home) only costs the design.

The directory is ``$RIDECOMFORT_CACHE_DIR`` or ``$XDG_CACHE_HOME/ridecomfort`` (by default
``~/.cache/ridecomfort``), in ``weighting-designs/``.
"""

from __future__ import annotations

import functools
import hashlib
from importlib.util import find_spec
import json
import math
import os
from pathlib import Path
import tempfile

import numpy as np

#: Changes when the entries' layout changes (older ones are then ignored).
FORMAT = 1
#: Rates the set-up designs ahead (Hz): the simulation's and the usual IMU rates.
COMMON_RATES_HZ = (100.0, 200.0, 250.0, 400.0, 500.0, 1000.0)
#: Environment variable naming the cache's directory.
CACHE_ENV = 'RIDECOMFORT_CACHE_DIR'
#: The fields of a design besides its sections (:class:`comfort_eval.weighting.DigitalWeighting`).
FIELDS = ('band_hz', 'max_error', 'delay_samples', 'phase_error_deg', 'error_to_nyquist')


def cache_dir() -> Path:
    """Return the directory of the cached designs (the environment variable, else the user cache)."""
    root = os.environ.get(CACHE_ENV)
    if not root:
        base = os.environ.get('XDG_CACHE_HOME') or os.path.join(os.path.expanduser('~'), '.cache')
        root = os.path.join(base, 'ridecomfort')
    return Path(root) / 'weighting-designs'


def _version_file(package: str) -> bytes:
    """Return the bytes of ``package``'s version module, found without importing the package."""
    spec = find_spec(package)
    if spec is None or not spec.origin:
        return b''
    path = Path(spec.origin).with_name('version.py')
    try:
        return path.read_bytes()
    except OSError:
        return b''


@functools.cache
def design_digest() -> str:
    """Return a digest of what a design depends on besides (weighting, rate).

    The source of the module that designs it, numpy's version and scipy's (read from its version file:
    scipy is not imported).
    """
    h = hashlib.sha256(f'{FORMAT}|{np.__version__}|'.encode())
    h.update(Path(__file__).with_name('weighting.py').read_bytes() + b'\0' + _version_file('scipy'))
    return h.hexdigest()[:20]


def _path(name: str, fs: float) -> Path:
    return cache_dir() / f'{name}-{fs!r}-{design_digest()}.json'


def _checksum(payload: dict) -> str:
    return hashlib.sha256(json.dumps(payload, sort_keys=True).encode()).hexdigest()


def _stable(sos: np.ndarray) -> bool:
    """Every section's poles inside the unit circle (the stability triangle of a0 = 1)."""
    a1, a2 = sos[:, 4], sos[:, 5]
    return bool(np.all(sos[:, 3] == 1.0) and np.all(np.abs(a2) < 1.0) and np.all(np.abs(a1) < 1.0 + a2))


def load(name: str, fs: float) -> dict | None:
    """Return the cached design of weighting ``name`` at ``fs`` Hz.

    {'sos': (n, 6) array, and :data:`FIELDS`}; None where there is none made by this code or it is not
    sound.
    """
    try:
        entry = json.loads(_path(name, fs).read_text())
        payload = entry['payload']
        if entry.get('checksum') != _checksum(payload):
            return None
        if (payload['name'], payload['fs'], payload['digest'], payload['format']) != \
                (name, fs, design_digest(), FORMAT):
            return None
        sos = np.array(payload['sos'], dtype=float)
        if sos.ndim != 2 or sos.shape[1] != 6 or not sos.size or not np.all(np.isfinite(sos)) or not _stable(sos):
            return None
        band_hz = (float(payload['band_hz'][0]), float(payload['band_hz'][1]))
        fields = {key: float(payload[key]) for key in FIELDS[1:]}
        if not all(math.isfinite(v) for v in (*band_hz, *fields.values())):
            return None
        return {'sos': sos, 'band_hz': band_hz, **fields}
    except (OSError, ValueError, KeyError, TypeError, IndexError):
        return None


def store(name: str, fs: float, sos: np.ndarray, **fields) -> Path | None:
    """Keep a design (atomically: a reader never sees half a file).

    The path, or None where the cache cannot be written.
    """
    payload = {'format': FORMAT, 'name': name, 'fs': fs, 'digest': design_digest(),
               'sos': np.asarray(sos, dtype=float).tolist(),
               'band_hz': [float(v) for v in fields['band_hz']],
               **{key: float(fields[key]) for key in FIELDS[1:]}}
    path = _path(name, fs)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile('w', dir=path.parent, suffix='.tmp', delete=False) as f:
            json.dump({'checksum': _checksum(payload), 'payload': payload}, f)
        os.replace(f.name, path)
    except OSError:
        return None
    return path

