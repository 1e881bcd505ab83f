"""ride_common.units and ride_common.jsonable against values written out by hand."""

import json
import math

import numpy as np
import pytest

from ride_common.jsonable import dumps, to_jsonable
from ride_common.units import MS_PER_KMH, from_kmh, to_kmh


def test_speed_units():
    assert from_kmh(36.0) == pytest.approx(10.0, rel=1e-15)             # 36 km/h = 10 m/s
    assert to_kmh(10.0) == pytest.approx(36.0, rel=1e-15)
    assert MS_PER_KMH == pytest.approx(1000.0 / 3600.0, rel=1e-15)
    np.testing.assert_allclose(from_kmh(np.array([0.0, 18.0, 72.0])), [0.0, 5.0, 20.0], rtol=1e-15)
    np.testing.assert_allclose(to_kmh(from_kmh(np.array([5.0, 40.0]))), [5.0, 40.0], rtol=1e-15)


class Typed:
    def as_dict(self):
        return {'aw': np.float64(0.25), 'axes': ('x', 'z')}


def test_results_as_json():
    value = {'n': np.int64(3), 'x': np.array([1.0, math.nan]), 'inf': math.inf, 'typed': Typed(), 7: 'key'}
    assert to_jsonable(value) == {'n': 3, 'x': [1.0, None], 'inf': None, 'typed': {'aw': 0.25, 'axes': ['x', 'z']},
                                  '7': 'key'}
    assert type(to_jsonable(np.int64(3))) is int
    assert json.loads(dumps(value)) == to_jsonable(value)
    assert dumps({'a': 1}, indent=2) == '{\n  "a": 1\n}'
    assert to_jsonable(Typed) is Typed                     # a class is not a result
