"""The node parameter tables (:mod:`ridecomfort_ros.parameters`) on real rclpy nodes.

One rclpy context for the module and a fresh node per case (no DDS traffic is needed: a node's
declarations, overrides, descriptors and set-parameters callbacks are all in-process). The
overrides are given as a user gives them, ``--ros-args -p name:=value``, so rcl's YAML reading
of the value is part of what is tested.
"""

from __future__ import annotations

import itertools
import math

import pytest
import rclpy
from rclpy.context import Context
from rclpy.node import Node
from rclpy.parameter import Parameter

from ride_common.parameter_spec import ParameterSpec
from ridecomfort_ros.parameters import (
    check_changes,
    check_startup,
    declare_parameters,
    first_problem,
    string_list,
    value,
    values,
)

_names = itertools.count()


def even_count(v):
    return None if len(v) % 2 == 0 else f'needs an even number of entries, got {len(v)}'


TABLE = (
    ParameterSpec('gain', 1.5, 'controller gain', 'N/m', minimum=0.0, strict_minimum=True, maximum=10.0),
    ParameterSpec('offset', 0.0, 'offset without bounds', 'm'),
    ParameterSpec('count', 3, 'how many', minimum=1, maximum=8),
    ParameterSpec('mode', 'fast', 'how to run', choices=('fast', 'exact')),
    ParameterSpec('enabled', True, 'switch', minimum=0.0, maximum=1.0),
    ParameterSpec('pairs', [1.0, 2.0], 'breakpoints', 'm', minimum=0.0, check=even_count),
    ParameterSpec('topics', (), 'extra topics', kind='string_array'),
    ParameterSpec('frame', 'base_link', 'frame id', read_only=True),
)
ROWS = {spec.name: spec for spec in TABLE}


@pytest.fixture(scope='module')
def context():
    context = Context()
    rclpy.init(context=context)
    yield context
    context.try_shutdown()


@pytest.fixture
def make_node(context):
    """A fresh node of the module's context started with ``--ros-args`` + the given arguments."""
    nodes = []

    def make(*ros_args: str) -> Node:
        cli = ['--ros-args', *ros_args] if ros_args else []
        node = Node(f'parameters_test_{next(_names)}', context=context, cli_args=cli)
        nodes.append(node)
        return node
    yield make
    for node in nodes:
        node.destroy_node()


# ---------------------------------------------------------------- descriptors

def test_a_bounded_double_has_its_range_unit_and_description(make_node):
    node = make_node()
    declare_parameters(node, TABLE)
    d = node.describe_parameter('gain')
    assert d.description == 'controller gain [N/m]'
    assert len(d.floating_point_range) == 1 and not d.integer_range
    r = d.floating_point_range[0]
    assert (r.from_value, r.to_value, r.step) == (0.0, 10.0, 0.0)
    assert not d.read_only


def test_an_integer_gets_an_integer_range_and_a_one_sided_bound_the_largest_finite_other_side(make_node):
    node = make_node()
    declare_parameters(node, (ParameterSpec('count', 3, 'how many', minimum=1, maximum=8),
                              ParameterSpec('depth', 10, 'queue depth', minimum=1),
                              ParameterSpec('level', 0.5, 'level', minimum=0.0)))
    (r,) = node.describe_parameter('count').integer_range
    assert (r.from_value, r.to_value, r.step) == (1, 8, 1)
    assert not node.describe_parameter('count').floating_point_range
    (r,) = node.describe_parameter('depth').integer_range
    assert r.from_value == 1 and r.to_value == 2 ** 62          # a range must be finite
    (r,) = node.describe_parameter('level').floating_point_range
    assert r.from_value == 0.0 and math.isfinite(r.to_value) and r.to_value >= 1e300


def test_no_range_for_infinite_bounds_nor_for_a_bool(make_node):
    node = make_node()
    declare_parameters(node, TABLE + (ParameterSpec('free', 1.0, 'unbounded', minimum=-math.inf,
                                                    maximum=math.inf),))
    for name in ('offset', 'free', 'enabled', 'mode'):
        d = node.describe_parameter(name)
        assert not d.floating_point_range and not d.integer_range, name


def test_choices_in_the_text_and_read_only_in_the_descriptor(make_node):
    node = make_node()
    declare_parameters(node, TABLE)
    assert node.describe_parameter('mode').description == 'how to run (one of: fast, exact)'
    assert node.describe_parameter('frame').read_only
    result = node.set_parameters([Parameter('frame', value='odom')])[0]
    assert not result.successful and node.get_parameter('frame').value == 'base_link'


def test_rclpy_refuses_a_change_outside_the_declared_range(make_node):
    node = make_node()
    declare_parameters(node, TABLE)
    result = node.set_parameters([Parameter('count', value=9)])[0]
    assert not result.successful and node.get_parameter('count').value == 3


# ---------------------------------------------------------------- why_invalid

@pytest.mark.parametrize('name, given, reason', [
    ('gain', math.nan, 'gain must be finite, got nan'),
    ('gain', math.inf, 'gain must be finite, got inf'),
    ('offset', -math.inf, 'offset must be finite, got -inf'),
    ('pairs', [1.0, math.nan], 'pairs must be finite, got [1.0, nan]'),
    ('gain', 0.0, 'gain must be > 0 N/m, got 0.0'),                 # strict minimum: the bound itself
    ('gain', 10.5, 'gain must be <= 10 N/m, got 10.5'),
    ('count', 0, 'count must be >= 1, got 0'),
    ('pairs', [1.0, -2.0], 'pairs must be >= 0 m, got [1.0, -2.0]'),
    ('mode', 'slow', 'mode must be one of fast, exact, got \'slow\''),
    ('pairs', [1.0, 2.0, 3.0], 'pairs: needs an even number of entries, got 3'),
])
def test_why_invalid_names_the_parameter_the_rule_and_the_value(name, given, reason):
    assert ROWS[name].why_invalid(given) == reason


@pytest.mark.parametrize('name, given', [
    ('gain', 1e-12), ('gain', 10.0), ('count', 1), ('count', 8), ('offset', -1e300), ('mode', 'exact'),
    ('pairs', []), ('pairs', [0.0, 0.0]),
    ('enabled', False),          # a bool is not the number 0, whatever the bounds say
])
def test_why_invalid_accepts_what_the_rules_allow(name, given):
    assert ROWS[name].why_invalid(given) is None


def test_a_bool_is_not_taken_as_a_number():
    # not as 1 (which the bound refuses with its own reason): refused as no number at all (rclpy's
    # type check keeps a bool off an integer parameter before the table is asked)
    row = ParameterSpec('level', 5, 'level', minimum=2)
    assert row.why_invalid(True) == 'level must be a number, got True'
    assert row.why_invalid(1) == 'level must be >= 2, got 1'


def test_first_problem_is_the_first_broken_row_of_the_table():
    assert first_problem(TABLE, {'mode': 'slow', 'count': 0, 'gain': 1.0}) == 'count must be >= 1, got 0'
    assert first_problem(TABLE, {'gain': 1.0, 'unknown': math.nan}) is None


# ---------------------------------------------------------------- start-up overrides

@pytest.mark.parametrize('given, reason', [
    ('gain:=4', 'gain: 4 is an integer; write 4.0 (a double parameter)'),
    ('gain:=fast', "gain: expected a double value, got 'fast'"),
    ('count:=2.0', 'count: expected an integer value, got 2.0'),
    ('mode:=true', 'mode: expected a string value, got True'),
])
def test_a_wrong_typed_override_is_refused_in_one_line(make_node, given, reason):
    node = make_node('-p', given)
    with pytest.raises(ValueError) as refused:
        declare_parameters(node, TABLE)
    assert str(refused.value) == reason


def test_a_wrong_typed_override_under_a_prefix_names_the_full_parameter(make_node):
    node = make_node('-p', 'vehicle.gain:=40')
    with pytest.raises(ValueError, match=r'^vehicle\.gain: 40 is an integer; write 40\.0 \(a double parameter\)$'):
        declare_parameters(node, TABLE, 'vehicle.')


def test_an_unset_string_array_is_empty_and_string_list_drops_empty_entries(make_node):
    node = make_node()
    declare_parameters(node, TABLE)
    assert value(node, 'topics') == [] and string_list(node, 'topics') == []
    node = make_node('-p', "topics:=['/a', '', '/b']")
    declare_parameters(node, TABLE)
    assert value(node, 'topics') == ['/a', '', '/b']
    assert string_list(node, 'topics') == ['/a', '/b']
    assert value(node, 'pairs') == [1.0, 2.0] and isinstance(value(node, 'pairs'), list)


def test_values_with_a_prefix_are_the_table_names(make_node):
    node = make_node('-p', 'vehicle.gain:=2.5', '-p', 'vehicle.mode:=exact')
    declare_parameters(node, TABLE, 'vehicle.')
    got = values(node, TABLE, 'vehicle.')
    assert got['gain'] == 2.5 and got['mode'] == 'exact' and got['topics'] == [] and got['count'] == 3
    assert not node.has_parameter('gain') and node.has_parameter('vehicle.gain')
    check_startup(node, TABLE, 'vehicle.')


@pytest.mark.parametrize('given, reason', [
    ('vehicle.offset:=.nan', 'vehicle.offset must be finite, got nan'),
    ('vehicle.mode:=slow', "vehicle.mode must be one of fast, exact, got 'slow'"),
    ('vehicle.pairs:=[1.0, 2.0, 3.0]', 'vehicle.pairs: needs an even number of entries, got 3'),
])
def test_check_startup_refuses_what_rclpy_let_through_naming_the_prefixed_parameter(make_node, given, reason):
    node = make_node('-p', given)
    declare_parameters(node, TABLE, 'vehicle.')        # rclpy takes it: no range says otherwise
    with pytest.raises(ValueError) as refused:
        check_startup(node, TABLE, 'vehicle.')
    assert str(refused.value) == reason


# ---------------------------------------------------------------- changes

def test_check_changes_refuses_a_value_and_the_node_keeps_the_old_one(make_node):
    node = make_node()
    declare_parameters(node, TABLE)
    node.add_on_set_parameters_callback(lambda params: check_changes(TABLE, params))
    result = node.set_parameters([Parameter('mode', value='slow')])[0]
    assert not result.successful and result.reason == "mode must be one of fast, exact, got 'slow'"
    assert node.get_parameter('mode').value == 'fast'
    result = node.set_parameters([Parameter('offset', value=math.inf)])[0]
    assert not result.successful and result.reason == 'offset must be finite, got inf'
    assert node.get_parameter('offset').value == 0.0
    assert node.set_parameters([Parameter('mode', value='exact')])[0].successful
    assert node.get_parameter('mode').value == 'exact'


def test_a_refused_set_keeps_every_old_value_and_the_reason_has_the_prefix(make_node):
    node = make_node()
    declare_parameters(node, TABLE, 'vehicle.')
    node.add_on_set_parameters_callback(lambda params: check_changes(TABLE, params, 'vehicle.'))
    result = node.set_parameters_atomically([Parameter('vehicle.gain', value=3.0),
                                             Parameter('vehicle.count', value=5),
                                             Parameter('vehicle.pairs', value=[1.0])])
    assert not result.successful
    assert result.reason == 'vehicle.pairs: needs an even number of entries, got 1'
    assert values(node, TABLE, 'vehicle.')['gain'] == 1.5
    assert values(node, TABLE, 'vehicle.')['count'] == 3
    assert values(node, TABLE, 'vehicle.')['pairs'] == [1.0, 2.0]
    result = node.set_parameters_atomically([Parameter('vehicle.gain', value=3.0),
                                             Parameter('vehicle.count', value=5)])
    assert result.successful
    assert (node.get_parameter('vehicle.gain').value, node.get_parameter('vehicle.count').value) == (3.0, 5)


def test_check_changes_leaves_parameters_outside_the_table_alone():
    assert check_changes(TABLE, [Parameter('other', value=math.nan)]).successful
    assert check_changes(TABLE, [Parameter('gain', value=math.nan)], 'vehicle.').successful
