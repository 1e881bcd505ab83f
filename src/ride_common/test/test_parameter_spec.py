"""The parameter row type (:mod:`ride_common.parameter_spec`) against cases worked out by hand.

Each expected line is written from the rule it states (the bound, the unit, the value as given),
not taken from an earlier run.
"""

from __future__ import annotations

import math

import pytest

from ride_common.parameter_spec import KINDS, ParameterSpec, bounds_pair, pair_problem

GAIN = ParameterSpec('gain', 1.0, 'a gain', 'N/m', minimum=0.0, strict_minimum=True, maximum=10.0)
LEVEL = ParameterSpec('level', 0.5, 'a level', 'm', minimum=0.0, maximum=2.0)
SPEED = ParameterSpec('speed', 30.0, 'a speed', 'km/h', kind='number', minimum=0.0, strict_minimum=True,
                      maximum=400.0)
COUNT = ParameterSpec('count', 12, 'points', kind='integer', minimum=2, maximum=50)


# ---------------------------------------------------------------- the kind

@pytest.mark.parametrize('default, kind', [
    (1.0, 'double'), (3, 'integer'), (True, 'bool'), ('a', 'string'),
    ([1.0, 2.0], 'double_array'), ([1, 2], 'integer_array'), (['a'], 'string_array'), ([False], 'bool_array'),
])
def test_the_kind_is_the_defaults_type_when_not_given(default, kind):
    assert ParameterSpec('p', default, 'd').kind == kind


def test_a_given_kind_wins_and_an_empty_array_needs_one():
    assert ParameterSpec('p', 2.0, 'd', kind='number').kind == 'number'
    assert ParameterSpec('p', (), 'd', kind='string_array').kind == 'string_array'
    with pytest.raises(ValueError, match='kind must be one of'):
        ParameterSpec('p', (), 'd')
    with pytest.raises(ValueError, match="got 'float'"):
        ParameterSpec('p', 1.0, 'd', kind='float')
    assert set(KINDS) >= {'bool', 'integer', 'double', 'number', 'string', 'choice', 'pair', 'bounds'}


# ---------------------------------------------------------------- NaN and infinity

@pytest.mark.parametrize('row, given, reason', [
    (GAIN, math.nan, 'gain must be finite, got nan'),
    (GAIN, -math.inf, 'gain must be finite, got -inf'),
    (SPEED, math.nan, 'speed must be a finite number, got nan'),
    (SPEED, math.inf, 'speed must be a finite number, got inf'),
    (COUNT, math.nan, 'count must be a whole number, got nan'),
    (ParameterSpec('free', 0.0, 'no bounds'), math.nan, 'free must be finite, got nan'),
    (ParameterSpec('xs', [1.0], 'items', 'm'), [1.0, math.nan], 'xs must be finite, got [1.0, nan]'),
])
def test_nan_and_infinity_are_refused_whatever_the_bounds(row, given, reason):
    # every comparison with NaN is false, so no range alone could refuse it
    assert row.why_invalid(given) == reason


# ---------------------------------------------------------------- bounds at the boundary

def test_a_strict_minimum_refuses_the_bound_itself_and_takes_anything_above():
    assert GAIN.why_invalid(0.0) == 'gain must be > 0 N/m, got 0.0'
    assert GAIN.why_invalid(-0.0) == 'gain must be > 0 N/m, got -0.0'
    assert GAIN.why_invalid(5e-324) is None             # the smallest double above 0
    assert SPEED.why_invalid(0) == 'speed must be > 0 km/h, got 0'


def test_an_inclusive_minimum_takes_the_bound_and_refuses_just_below():
    assert LEVEL.why_invalid(0.0) is None
    assert LEVEL.why_invalid(-5e-324) == 'level must be >= 0 m, got -5e-324'


def test_the_maximum_is_inclusive():
    assert GAIN.why_invalid(10.0) is None
    above = math.nextafter(10.0, math.inf)
    assert GAIN.why_invalid(above) == f'gain must be <= 10 N/m, got {above!r}'
    assert LEVEL.why_invalid(2.5) == 'level must be <= 2 m, got 2.5'


def test_without_a_unit_the_message_has_no_blank_before_the_comma():
    assert COUNT.why_invalid(1) == 'count must be >= 2, got 1'


def test_reason_is_the_message_without_the_name():
    assert GAIN.reason(0.0) == 'must be > 0 N/m, got 0.0'
    assert GAIN.reason(1.0) is None and GAIN.why_invalid(1.0) is None


def test_an_array_is_bounded_item_by_item_and_the_message_shows_it_whole():
    row = ParameterSpec('xs', [1.0, 2.0], 'breakpoints', 'm', minimum=0.0)
    assert row.why_invalid([0.0, 3.0]) is None and row.why_invalid([]) is None
    assert row.why_invalid([1.0, -2.0]) == 'xs must be >= 0 m, got [1.0, -2.0]'


def test_a_bool_is_no_number_for_bounds():
    switch = ParameterSpec('on', True, 'a switch', minimum=0.0, maximum=0.5)
    assert switch.why_invalid(True) is None                     # 1 > 0.5, but True is not 1 here
    assert LEVEL.why_invalid(True) == 'level must be a number, got True'
    assert SPEED.why_invalid('fast') == "speed must be a number, got 'fast'"


# ---------------------------------------------------------------- choices

def test_a_string_choice_must_match_exactly():
    mode = ParameterSpec('mode', 'fast', 'how', choices=('fast', 'exact'))
    assert mode.why_invalid('exact') is None
    assert mode.why_invalid('FAST') == "mode must be one of fast, exact, got 'FAST'"
    assert mode.normalize('fast') == 'fast'


def test_a_choice_setting_ignores_case_and_blanks_and_normalizes_to_the_row_spelling():
    road = ParameterSpec('road_class', 'C', 'class', kind='choice', choices=('A', 'B', 'C'))
    assert road.normalize(' b ') == 'B'
    assert road.why_invalid('c') is None
    assert road.why_invalid('D') == "road_class must be one of A, B, C, got 'D'"
    with pytest.raises(ValueError, match=r"^road_class must be one of A, B, C, got 'D'$"):
        road.normalize('D')


# ---------------------------------------------------------------- integer

def test_an_integer_takes_a_whole_float_and_normalizes_it_to_an_int():
    value = COUNT.normalize(12.0)
    assert value == 12 and type(value) is int
    assert COUNT.why_invalid(12.5) == 'count must be a whole number, got 12.5'
    assert COUNT.why_invalid(True) == 'count must be a number, got True'
    assert COUNT.why_invalid(51.0) == 'count must be <= 50, got 51'      # the value as an integer


def test_a_number_normalizes_to_a_float():
    value = SPEED.normalize(30)
    assert value == 30.0 and type(value) is float


# ---------------------------------------------------------------- pair and bounds

BAND = ParameterSpec('band', (1.0, 80.0), 'a band', 'Hz', kind='pair', minimum=0.5, maximum=100.0)
NARROW = ParameterSpec('narrow', None, 'narrow the search', 'N/m', kind='bounds', minimum=0.0, maximum=1e9)


@pytest.mark.parametrize('given, reason', [
    ([2.0, 1.0], 'band: empty or inverted bounds [2, 1] (need low < high)'),
    ([1.0, 1.0], 'band: empty or inverted bounds [1, 1] (need low < high)'),
    ([math.nan, 1.0], 'band: bounds must be finite numbers, got [nan, 1.0]'),
    ([0.25, 1.0], 'band: lower bound 0.25 is below 0.5'),
    ([1.0, 200.0], 'band: upper bound 200 is above 100'),
    (['a', 'b'], "band: expected [low, high], got ['a', 'b']"),
    ([1.0], 'band must be [low, high], got [1.0]'),
    ('1,2', "band must be [low, high], got '1,2'"),
    (None, 'band must be [low, high], got None'),
])
def test_a_pair_is_a_finite_rising_interval_within_the_limits(given, reason):
    assert BAND.why_invalid(given) == reason


def test_a_pair_normalizes_to_a_tuple_of_floats_and_its_limits_are_inclusive():
    assert BAND.normalize([1, 2]) == (1.0, 2.0)
    assert BAND.normalize((0.5, 100.0)) == (0.5, 100.0)


def test_bounds_may_be_none_in_three_spellings():
    for none in (None, [], (), [0, 0], [0.0, 0.0]):
        assert NARROW.normalize(none) is None, none
    assert NARROW.normalize([1e4, 5e4]) == (1e4, 5e4)
    assert NARROW.why_invalid([5.0, 0.0]) == 'narrow: empty or inverted bounds [5, 0] (need low < high)'


def test_pair_problem_and_bounds_pair_outside_a_row():
    assert pair_problem([1.0, 2.0]) is None
    assert pair_problem([-1.0, 2.0]) == 'lower bound -1 is below 0'            # default lower limit 0
    assert bounds_pair('front bounds', (3, 4)) == (3.0, 4.0)
    with pytest.raises(ValueError, match=r'^front bounds: upper bound 5 is above 4$'):
        bounds_pair('front bounds', [1.0, 5.0], 0.0, 4.0)


# ---------------------------------------------------------------- a rule of the row's own

def test_a_check_runs_after_the_built_in_rules_and_is_named_with_a_colon():
    calls = []

    def even(value):
        calls.append(value)
        return None if len(value) % 2 == 0 else f'needs an even count, got {len(value)}'

    row = ParameterSpec('pairs', [1.0, 2.0], 'breakpoints', minimum=0.0, check=even)
    assert row.why_invalid([1.0, 2.0]) is None
    assert row.why_invalid([1.0, 2.0, 3.0]) == 'pairs: needs an even count, got 3'
    assert row.reason([1.0]) == 'needs an even count, got 1'
    calls.clear()
    assert row.why_invalid([-1.0]) == 'pairs must be >= 0, got [-1.0]'     # the bound first ...
    assert calls == []                                                     # ... the rule not asked
    with pytest.raises(ValueError, match=r'^pairs: needs an even count, got 1$'):
        row.normalize([1.0])
