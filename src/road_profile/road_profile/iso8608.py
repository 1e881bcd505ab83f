"""ISO 8608 road roughness: the classes A-H and the displacement PSD model.

    G_d(n) = G_d(n0) (n / n0)^(-w)              spatial PSD, m^3 (n in cycles/m, n0 = 0.1)
    G_q(f) = G_d(n0) n0^w v^(w-1) f^(-w)        temporal PSD at speed v, m^2/Hz (f = n v)

The class table is ``data/iso8608_road_classes.csv`` (G_d(n0) for w = 2, unit 1e-6 m^3).
"""

from __future__ import annotations

import csv
import dataclasses
import math
from pathlib import Path

import numpy as np

#: Reference spatial frequency n0, cycles/m.
N0 = 0.1
#: Spatial frequency band of the ISO 8608 classification, cycles/m.
CLASSIFICATION_BAND = (0.011, 2.83)


@dataclasses.dataclass(frozen=True)
class RoadClass:
    """An ISO 8608 class: G_d(n0) limits and geometric mean in m^3 (w = 2)."""

    name: str
    lower: float          # 0 for class A
    geometric_mean: float
    upper: float          # inf for class H


def _load_classes() -> dict[str, RoadClass]:
    # beside the module (package data), read without importlib.resources: its import (zipfile
    # and more) cost every command that touches a road class more than the read
    text = (Path(__file__).parent / 'data' / 'iso8608_road_classes.csv').read_text()
    rows = csv.DictReader(line for line in text.splitlines() if not line.startswith('#'))
    classes = {}
    for row in rows:
        def value(key, empty):
            return float(row[key]) * 1e-6 if row[key] else empty
        classes[row['class']] = RoadClass(row['class'], value('lower_limit', 0.0),
                                          value('geometric_mean', None), value('upper_limit', math.inf))
    return classes


ROAD_CLASSES: dict[str, RoadClass] = _load_classes()


def road_class(name: str) -> RoadClass:
    """Return the ISO 8608 class ``name`` (A-H, case-insensitive)."""
    key = str(name).strip().upper()
    if key not in ROAD_CLASSES:
        raise ValueError(f'unknown ISO 8608 road class {name!r} (use one of {", ".join(ROAD_CLASSES)})')
    return ROAD_CLASSES[key]


def classify(gd_n0: float) -> str:
    """Return the ISO 8608 class whose [lower, upper) range holds G_d(n0) (m^3, from a w = 2 fit)."""
    for cls in ROAD_CLASSES.values():
        if cls.lower <= gd_n0 < cls.upper:
            return cls.name
    raise ValueError(f'G_d(n0) = {gd_n0!r} m^3 is not a valid PSD level')


@dataclasses.dataclass(frozen=True)
class RoadSpectrum:
    """The ISO 8608 displacement PSD model: level G_d(n0) in m^3 and waviness w."""

    gd_n0: float
    w: float = 2.0
    n0: float = N0

    @classmethod
    def from_class(cls, name: str, w: float = 2.0) -> 'RoadSpectrum':
        """Return a class's geometric-mean level, e.g. class C: G_d(n0) = 256e-6 m^3."""
        return cls(road_class(name).geometric_mean, w)

    def __post_init__(self):
        if not (math.isfinite(self.gd_n0) and self.gd_n0 > 0):
            raise ValueError(f'G_d(n0) must be a positive number of m^3, got {self.gd_n0!r}')
        if not (math.isfinite(self.w) and self.w > 0):
            raise ValueError(f'the waviness w must be positive, got {self.w!r}')

    def spatial(self, n) -> np.ndarray:
        """G_d(n), m^3, for spatial frequencies n in cycles/m."""
        return self.gd_n0 * (np.asarray(n, dtype=float) / self.n0) ** (-self.w)

    def temporal(self, f, speed: float) -> np.ndarray:
        """G_q(f), m^2/Hz, the one-sided PSD of road elevation seen at speed (m/s)."""
        if not speed > 0:
            raise ValueError(f'speed must be > 0 m/s, got {speed!r}')
        f = np.asarray(f, dtype=float)
        return self.gd_n0 * self.n0 ** self.w * speed ** (self.w - 1.0) * f ** (-self.w)

    def describe(self) -> dict:
        """Return the spectrum as its JSON keys (``Gd_n0``, ``w``, ``n0``)."""
        return {'Gd_n0': self.gd_n0, 'w': self.w, 'n0': self.n0}
