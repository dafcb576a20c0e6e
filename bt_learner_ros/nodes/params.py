"""One typed way to declare a node's parameters: a config dataclass whose fields carry their ROS description.

A node's parameters are the fields of a frozen dataclass, each made with :func:`parameter` (default,
description, optional range, read-only). :func:`declare` declares every field once on the node, with a
``ParameterDescriptor`` (description and ``floating_point_range`` / ``integer_range``), and returns the
config filled with the values given on the command line or in a parameter file::

    @dataclass(frozen=True)
    class ExecutorConfig:
        tick_rate_hz: float = parameter(20.0, "timer tick rate, Hz", low=0.1, high=10000.0)

    self.config = declare(self, ExecutorConfig)

A field whose default is ``None`` is *optional*: it is declared with its type only (``ros_type``) and
stays ``None`` -- "not set", the same convention as :meth:`~bt_learner_ros.learning.config.LearnConfig.from_options`
-- unless a value is given. A value outside the range, or of the wrong type, is refused by rclpy when
the node starts (``InvalidParameterValueException`` names the parameter).
"""

from __future__ import annotations

import dataclasses
from typing import Any, Callable, TypeVar

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.node import Node
from rclpy.parameter import Parameter

T = TypeVar("T")

_META = "ros_parameter"
_ROS_TYPES = {
    bool: Parameter.Type.BOOL, int: Parameter.Type.INTEGER, float: Parameter.Type.DOUBLE,
    str: Parameter.Type.STRING, list: Parameter.Type.STRING_ARRAY,
}


@dataclasses.dataclass(frozen=True)
class _Spec:
    description: str
    low: float | None
    high: float | None
    read_only: bool
    ros_type: type | None


def parameter(default: Any, description: str, *, low: float | None = None, high: float | None = None,
              read_only: bool = False, ros_type: type | None = None,
              default_factory: Callable[[], Any] | None = None) -> Any:
    """A config field that is a ROS parameter.

    Args:
        default: the value when none is given; ``None`` = optional ("not set"; give ``ros_type``).
        description: one line, with the unit (shown by ``ros2 param describe``).
        low, high: the allowed range (inclusive), for numbers; both or neither.
        read_only: the parameter cannot be changed after start-up.
        ros_type: ``bool``, ``int``, ``float``, ``str`` or ``list`` (string array) -- needed when the
            default does not tell (``None``, an empty list).
        default_factory: computes the default when the config is declared (instead of ``default``).
    """
    spec = _Spec(description, low, high, read_only, ros_type)
    if default_factory is not None:
        return dataclasses.field(default_factory=default_factory, metadata={_META: spec})
    if isinstance(default, list):
        return dataclasses.field(default_factory=lambda: list(default), metadata={_META: spec})
    return dataclasses.field(default=default, metadata={_META: spec})


def _descriptor(spec: _Spec, kind: type) -> ParameterDescriptor:
    """The ``ParameterDescriptor`` of a field: description, read-only, and the range of its type."""
    result = ParameterDescriptor(description=spec.description, read_only=spec.read_only)
    if spec.low is not None and spec.high is not None:
        if kind is int:
            result.integer_range = [IntegerRange(from_value=int(spec.low), to_value=int(spec.high), step=1)]
        else:
            result.floating_point_range = [FloatingPointRange(from_value=float(spec.low), to_value=float(spec.high))]
    return result


def declare(node: Node, config_type: type[T]) -> T:
    """Declare every field of ``config_type`` as a parameter of ``node``; returns the config of their values.

    Values are converted to the field's type; a string array drops empty entries (``[""]`` is an empty
    list), and an optional parameter that is not given is ``None`` (an empty list for a string array).
    """
    values: dict[str, Any] = {}
    for field in dataclasses.fields(config_type):  # type: ignore[arg-type]
        spec: _Spec | None = field.metadata.get(_META)
        if spec is None:
            continue
        default = field.default_factory() if field.default_factory is not dataclasses.MISSING else field.default
        kind = spec.ros_type or type(default)
        desc = _descriptor(spec, kind)
        if default is None or (isinstance(default, list) and not default):
            value = node.declare_parameter(field.name, _ROS_TYPES[kind], desc).value
        else:
            value = node.declare_parameter(field.name, default, desc).value
        if value is None:
            values[field.name] = [] if kind is list else None
        elif kind is list:
            values[field.name] = [str(v) for v in value if str(v)]
        else:
            values[field.name] = kind(value)
    return config_type(**values)
