"""The one ParameterDescriptor helper: text, ranges, read-only and declaration."""

import pytest

from vaa_common.ros_params import declare, descriptor, is_integer


def test_a_float_range_is_a_floating_point_range_and_read_only_by_default():
    d = descriptor('control rate, Hz', 50.0, 1000.0)
    assert d.description == 'control rate, Hz' and d.read_only
    assert (d.floating_point_range[0].from_value, d.floating_point_range[0].to_value) == (50, 1000)
    assert list(d.integer_range) == []


def test_an_integer_range_is_an_integer_range():
    d = descriptor('seed', 0, 2**31 - 1, integer=True, read_only=False)
    assert not d.read_only and d.integer_range[0].to_value == 2**31 - 1
    assert list(d.floating_point_range) == []


def test_a_range_has_no_step_unless_one_is_given():
    assert descriptor('seed', 0, 9, integer=True).integer_range[0].step == 0
    assert descriptor('seed', 0, 9, integer=True, step=1).integer_range[0].step == 1
    assert descriptor('gain', 0.0, 1.0, step=0.25).floating_point_range[0].step == 0.25


def test_no_bounds_give_no_range_and_one_bound_or_an_empty_range_is_an_error():
    assert list(descriptor('name').floating_point_range) == []
    with pytest.raises(ValueError, match='both bounds'):
        descriptor('x', low=1.0)
    with pytest.raises(ValueError, match='empty'):
        descriptor('x', 2.0, 1.0)


def test_bools_are_not_integers():
    assert is_integer(3) and not is_integer(True) and not is_integer(3.0)


def test_declare_on_a_real_node_gives_the_value_and_refuses_one_out_of_range():
    import rclpy
    from rclpy.exceptions import InvalidParameterValueException
    from rclpy.node import Node
    from rclpy.parameter import Parameter

    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        node = Node('params_test', context=context, parameter_overrides=[
            Parameter('count', value=12)])
        assert declare(node, 'gains', (1.0, 2.0), 'gains', 0.0, 5.0) == [1.0, 2.0]
        assert node.describe_parameter('gains').floating_point_range[0].to_value == 5.0
        with pytest.raises(InvalidParameterValueException):
            declare(node, 'count', 4, 'count', 1, 9)         # the override 12 is out of range
        node.destroy_node()
    finally:
        rclpy.shutdown(context=context)
