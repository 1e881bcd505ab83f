"""ISO 2631-1 Annex C comfort reactions: the package's table against the reference copy of the
standard's table, and the overlapping bands at and between their bounds."""

import csv
from pathlib import Path

import pytest

from comfort_eval.comfort import COMFORT_BANDS, comfort_reactions

REFERENCE = Path(__file__).resolve().parent / 'reference'


def test_package_table_is_the_standards_table():
    with open(REFERENCE / 'iso2631_1_comfort_reactions.csv') as fh:
        rows = list(csv.DictReader(line for line in fh if not line.startswith('#')))
    assert [(b.low, b.high, b.reaction) for b in COMFORT_BANDS] == [
        (float(r['aw_low_m_s2']), float(r['aw_high_m_s2']) if r['aw_high_m_s2'] else None, r['reaction'])
        for r in rows]


@pytest.mark.parametrize('aw, expected', [
    (0.0, ['not uncomfortable']),
    (0.2, ['not uncomfortable']),
    (0.315, ['a little uncomfortable']),                       # "less than 0.315" / "0.315 to 0.63"
    (0.4, ['a little uncomfortable']),
    (0.55, ['a little uncomfortable', 'fairly uncomfortable']),
    (0.63, ['a little uncomfortable', 'fairly uncomfortable']),
    (0.7, ['fairly uncomfortable']),
    (0.9, ['fairly uncomfortable', 'uncomfortable']),
    (1.0, ['fairly uncomfortable', 'uncomfortable']),
    (1.3, ['uncomfortable', 'very uncomfortable']),
    (1.8, ['very uncomfortable']),
    (2.0, ['very uncomfortable']),                             # "greater than 2"
    (2.2, ['very uncomfortable', 'extremely uncomfortable']),
    (3.0, ['extremely uncomfortable']),
])
def test_reactions(aw, expected):
    assert comfort_reactions(aw) == expected


@pytest.mark.parametrize('bad', [-0.1, float('nan'), float('inf')])
def test_invalid_value(bad):
    with pytest.raises(ValueError, match='finite number >= 0'):
        comfort_reactions(bad)
