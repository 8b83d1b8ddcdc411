"""vaa_common.codes holds every vaa_msgs constant with its value (the cores use it, not ROS)."""

from __future__ import annotations

import inspect

import pytest

import vaa_msgs.msg
from vaa_common import codes


def constants(cls) -> dict[str, int]:
    """The upper-case integer constants of a class (rosidl puts them on the metaclass)."""
    out = {}
    for name in dir(cls):
        if name.isupper() and not name.startswith('_'):
            value = getattr(cls, name)
            if isinstance(value, int) and not isinstance(value, bool):
                out[name] = value
    return out


@pytest.mark.parametrize('name', ['TrajectorySetpoint', 'ControllerStatus', 'EstimatorState',
                                  'VehicleCommand', 'VelocityMeasurement', 'SimStatus',
                                  'PhoneCommand'])
def test_each_code_class_equals_its_message_constants(name):
    message = constants(getattr(vaa_msgs.msg, name))
    assert message, f'vaa_msgs/{name} has no constants'
    assert constants(getattr(codes, name)) == message


def test_every_message_with_constants_has_a_code_class():
    with_constants = [name for name, cls in inspect.getmembers(vaa_msgs.msg, inspect.isclass)
                      if constants(cls)]
    assert sorted(with_constants) == sorted(
        name for name, cls in inspect.getmembers(codes, inspect.isclass)
        if cls.__module__ == codes.__name__)
