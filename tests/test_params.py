"""Run-time parameter changes (qt_common.params): one rule, change_problem, for a change asked
through the parameter service and for a scheduled one checked at start; the schedule's
format (parse_parameter_schedule)."""
import pytest
from rclpy.parameter import Parameter

from qt_common.params import change_problem, declare, parse_parameter_schedule


def test_a_schedule_is_sorted_by_time_keeping_the_order_of_equal_times():
    entries = [{'t': 2, 'name': 'b', 'value': 1.5}, {'t': 1.0, 'name': 'a', 'value': True},
               {'t': 2.0, 'name': 'c', 'value': [1.0, 2.0]}]
    assert parse_parameter_schedule(entries) == [(1.0, 'a', True), (2.0, 'b', 1.5),
                                                 (2.0, 'c', [1.0, 2.0])]


@pytest.mark.parametrize('entries, named', [
    ({'t': 1}, 'expected a list'),
    ([{'t': 1, 'name': 'a'}], 'change 0: needs exactly the fields t, name, value'),
    ([{'t': -1, 'name': 'a', 'value': 1}], 'change 0: t = -1 must be a time >= 0'),
    ([{'t': True, 'name': 'a', 'value': 1}], 't = True'),
    ([{'t': 1, 'name': '', 'value': 1}], "name = '' must be a parameter name"),
    ([{'t': 1, 'name': 'a', 'value': float('nan')}], 'value = nan must be a finite number'),
    ([{'t': 1, 'name': 'a', 'value': {'x': 1}}], 'value = '),
    ([{'t': 1, 'name': 'a', 'value': []}], 'a non-empty list'),
])
def test_a_bad_schedule_is_refused_naming_the_change_and_field(entries, named):
    with pytest.raises(ValueError) as error:
        parse_parameter_schedule(entries)
    assert named in str(error.value)


def test_only_a_live_parameter_changes_and_its_own_refusal_is_given(ros_node):
    node, _ = ros_node
    declare(node, 'gain', 1.0, 'a gain', low=0.0, high=2.0, live=True,
            refuse=lambda value: 'not now' if value == 2.0 else None)
    declare(node, 'rate', 500.0, 'a rate', 'Hz', 10.0, 2000.0)
    assert change_problem(node, 'gain', 1.5) is None
    assert 'it accepts a finite value in [0.0, 2.0]' in change_problem(node, 'gain', 3.0)
    assert change_problem(node, 'gain', 2.0) == "test_probe: parameter 'gain' = 2.0: not now"
    assert "'rate' is read at start only" in change_problem(node, 'rate', 250.0)
    assert 'changed at run time: gain' in change_problem(node, 'rate', 250.0)
    assert change_problem(node, 'gian', 1.0) == \
        "test_probe: no parameter 'gian' of its own (did you mean 'gain'?)"
    refused = node.set_parameters([Parameter('gain', value=2.0)])[0]
    assert not refused.successful and refused.reason == change_problem(node, 'gain', 2.0)
    assert node.set_parameters([Parameter('gain', value=1.5)])[0].successful
    assert node.get_parameter('gain').value == 1.5
