"""ISO 2631-1 Annex C: likely comfort reactions to the vibration total value in public transport.

The table is ``data/iso2631_1_comfort_reactions.csv``. The bands overlap (the standard gives
them so), so a value maps to every reaction whose band holds it. Bounds are inclusive except
the two open ends of the scale: "less than 0.315 m/s^2" and "greater than 2 m/s^2".
"""

from __future__ import annotations

import csv
import dataclasses
from importlib import resources
import math


@dataclasses.dataclass(frozen=True)
class ComfortBand:
    """One Annex C row: a_w from ``low`` to ``high`` m/s^2 (high None: no upper bound)."""

    low: float
    high: float | None
    reaction: str

    def holds(self, aw: float) -> bool:
        """Whether the band holds ``aw`` (m/s^2), with ISO 2631-1 Annex C's "less than" and "greater than"."""
        if self.high is None:
            return aw > self.low                      # "greater than"
        if self.low == 0.0:
            return aw < self.high                     # "less than"
        return self.low <= aw <= self.high


def _load_bands() -> tuple[ComfortBand, ...]:
    text = resources.files(__package__).joinpath('data/iso2631_1_comfort_reactions.csv').read_text()
    rows = csv.DictReader(line for line in text.splitlines() if not line.startswith('#'))
    return tuple(ComfortBand(float(r['aw_low_m_s2']), float(r['aw_high_m_s2']) if r['aw_high_m_s2'] else None,
                             r['reaction']) for r in rows)


#: The Annex C bands, in the standard's order (increasing).
COMFORT_BANDS: tuple[ComfortBand, ...] = _load_bands()


def comfort_reactions(aw: float) -> list[str]:
    """Every Annex C reaction whose band holds a_w (m/s^2), mildest first."""
    value = float(aw)
    if not (math.isfinite(value) and value >= 0):
        raise ValueError(f'a weighted acceleration must be a finite number >= 0 m/s^2, got {aw!r}')
    return [band.reaction for band in COMFORT_BANDS if band.holds(value)]
