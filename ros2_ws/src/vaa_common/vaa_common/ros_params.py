"""The one way a node describes its parameters: a ``ParameterDescriptor`` with text and range.

Every node declares its parameters through :func:`descriptor` (or :func:`declare`),
so ``ros2 param describe`` shows the same kind of text and range everywhere and a
value outside its range is refused by rclpy at start-up (the node exits with code 2,
see :mod:`vaa_common.ros_node`)::

    self.rate_hz = declare(self, 'rate_hz', 200.0, 'control rate, Hz', low=50.0, high=1000.0)

A parameter is read-only unless ``read_only=False`` (the few that ``ros2 param set``
may change while flying). A range is integer when both bounds and the default are
``int`` (not ``bool``), floating point otherwise; ``step`` is the range's step
(0, the message default, for none).
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor


def descriptor(description: str, low: float | None = None, high: float | None = None, *,
               integer: bool = False, read_only: bool = True,
               dynamic_typing: bool = False, step: float = 0) -> ParameterDescriptor:
    """A descriptor with ``description`` and, when both bounds are given, their range."""
    if (low is None) != (high is None):
        raise ValueError(f'{description!r}: give both bounds of a range or neither')
    d = ParameterDescriptor(description=description, read_only=read_only,
                            dynamic_typing=dynamic_typing)
    if low is not None and high is not None:
        if low > high:
            raise ValueError(f'{description!r}: range [{low}, {high}] is empty')
        if integer:
            d.integer_range = [IntegerRange(from_value=int(low), to_value=int(high),
                                            step=int(step))]
        else:
            d.floating_point_range = [FloatingPointRange(from_value=float(low),
                                                         to_value=float(high), step=float(step))]
    return d


def is_integer(value: Any) -> bool:
    """Whether ``value`` is declared as a ROS integer parameter (``bool`` is not)."""
    return isinstance(value, int) and not isinstance(value, bool)


def declare(node: Any, name: str, default: Any, description: str,
            low: float | None = None, high: float | None = None, *,
            read_only: bool = True, step: float = 0) -> Any:
    """Declare one parameter on ``node`` with :func:`descriptor`; return its value."""
    declared = list(default) if isinstance(default, tuple) else default
    return node.declare_parameter(
        name, declared, descriptor(description, low, high, integer=is_integer(default),
                                   read_only=read_only, step=step)).value


#: one parameter of a table: (name, default, description, low, high); no range: None, None
ParameterRow = tuple[str, Any, str, 'float | None', 'float | None']


def declare_table(node: Any, rows: Iterable[ParameterRow], *, read_only: bool = True,
                  integer_step: int = 0) -> dict[str, Any]:
    """Declare every :data:`ParameterRow` of ``rows`` on ``node``; their values by name.

    ``integer_step`` is the step of the integer ranges (floating-point ranges have none).
    """
    return {name: declare(node, name, default, text, low, high, read_only=read_only,
                          step=integer_step if is_integer(default) else 0)
            for name, default, text, low, high in rows}
