"""The on-disk cache of the weighting designs: a cached design is the one designing gives, and
an entry that is stale, corrupt or not sound is designed again, never used."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from comfort_eval import design_cache
from comfort_eval.weighting import design_weighting


@pytest.fixture()
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv(design_cache.CACHE_ENV, str(tmp_path))
    design_weighting.cache_clear()
    yield tmp_path / 'weighting-designs'
    design_weighting.cache_clear()


def fresh(name: str, fs: float):
    design_weighting.cache_clear()
    return design_weighting(name, fs)


def entry(cache, name, fs):
    (path,) = cache.glob(f'{name}-{fs!r}-*.json')
    return path


def test_a_cached_design_is_the_designed_one(cache):
    designed = fresh('Wk', 200.0)
    path = entry(cache, 'Wk', 200.0)
    loaded = fresh('Wk', 200.0)
    assert np.array_equal(loaded.sos, designed.sos)         # JSON floats round-trip exactly
    for field in ('name', 'fs', 'band_hz', 'max_error', 'delay_samples', 'phase_error_deg', 'error_to_nyquist'):
        assert getattr(loaded, field) == getattr(designed, field), field
    assert not loaded.sos.flags.writeable
    assert path.exists()


def test_an_unknown_rate_is_designed_and_kept(cache):
    d = fresh('Wd', 317.0)
    assert d.fs == 317.0 and d.full_band
    assert design_cache.load('Wd', 317.0) is not None


def corrupt_truncated(path):
    path.write_text(path.read_text()[:40])


def corrupt_value(path):
    data = json.loads(path.read_text())
    data['payload']['sos'][0][0] *= 1.5                     # the checksum no longer matches
    path.write_text(json.dumps(data))


def corrupt_consistently(path):
    """A wrong design with a valid checksum: an unstable section."""
    data = json.loads(path.read_text())
    data['payload']['sos'][1][5] = 1.5
    data['checksum'] = design_cache._checksum(data['payload'])
    path.write_text(json.dumps(data))


def stale(path):
    """An entry of other design code, under this code's name."""
    data = json.loads(path.read_text())
    data['payload']['digest'] = '0' * 20
    data['payload']['sos'][0][0] *= 1.5
    data['checksum'] = design_cache._checksum(data['payload'])
    path.write_text(json.dumps(data))


def other_rate(path):
    data = json.loads(path.read_text())
    data['payload']['fs'] = 400.0
    data['checksum'] = design_cache._checksum(data['payload'])
    path.write_text(json.dumps(data))


@pytest.mark.parametrize('spoil', [corrupt_truncated, corrupt_value, corrupt_consistently, stale, other_rate,
                                   lambda p: p.write_bytes(b'\xff\x00')])
def test_a_spoiled_entry_is_designed_again(cache, spoil):
    designed = fresh('Wk', 200.0)
    path = entry(cache, 'Wk', 200.0)
    spoil(path)
    assert design_cache.load('Wk', 200.0) is None
    again = fresh('Wk', 200.0)
    assert np.array_equal(again.sos, designed.sos)
    assert design_cache.load('Wk', 200.0) is not None       # rewritten


def test_an_unwritable_cache_only_costs_the_design(tmp_path, monkeypatch):
    blocker = tmp_path / 'file'
    blocker.write_text('')
    monkeypatch.setenv(design_cache.CACHE_ENV, str(blocker))    # a file where the directory would be
    design_weighting.cache_clear()
    try:
        assert fresh('We', 200.0).full_band
    finally:
        design_weighting.cache_clear()


def test_the_setup_step_fills_the_common_rates_and_a_reader_needs_no_scipy(tmp_path):
    env = {**os.environ, design_cache.CACHE_ENV: str(tmp_path)}
    fill = 'from comfort_eval.weighting import fill_design_cache; fill_design_cache()'
    subprocess.run([sys.executable, '-c', fill], env=env, check=True, timeout=300)
    names = {p.name.split('-')[0] + '@' + p.name.split('-')[1] for p in (tmp_path / 'weighting-designs').glob('*.json')}
    for fs in design_cache.COMMON_RATES_HZ:
        assert {f'Wk@{fs!r}', f'Wd@{fs!r}', f'We@{fs!r}'} <= names
    code = ('import sys\nfrom comfort_eval.weighting import design_weighting\n'
            'for fs in (100.0, 200.0, 400.0, 500.0, 1000.0):\n    design_weighting("Wk", fs)\n'
            'print(sorted(m for m in sys.modules if m.split(".")[0] == "scipy"))')
    done = subprocess.run([sys.executable, '-c', code], env=env, capture_output=True, text=True, check=True,
                          timeout=300)
    assert done.stdout.strip() == '[]'
