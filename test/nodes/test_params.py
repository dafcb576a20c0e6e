"""nodes/params.py: a config dataclass declared as parameters of a real rclpy node, with descriptors."""

from __future__ import annotations

from dataclasses import dataclass

import pytest
import rclpy
from rcl_interfaces.msg import ParameterType
from rclpy.context import Context
from rclpy.exceptions import InvalidParameterValueException
from rclpy.parameter import Parameter

from bt_learner_ros.nodes.learner_node import LearnerParameters
from bt_learner_ros.nodes.params import declare, parameter


@dataclass(frozen=True)
class Sample:
    rate_hz: float = parameter(20.0, "tick rate, Hz", low=0.5, high=100.0)
    depth: int = parameter(10, "queue depth, messages", low=1, high=50)
    name: str = parameter("robot", "who", read_only=True)
    enabled: bool = parameter(True, "switch")
    threshold: float | None = parameter(None, "optional threshold, m^2", ros_type=float)
    features: list[str] = parameter([], "feature names", ros_type=list)
    computed: str = parameter(None, "a default computed when declared", default_factory=lambda: "made")


@pytest.fixture()
def make_node():
    context = Context()
    rclpy.init(context=context)
    nodes = []

    def make(overrides: list[Parameter]):
        node = rclpy.create_node("params_test", context=context, parameter_overrides=overrides)
        nodes.append(node)
        return node

    yield make
    for node in nodes:
        node.destroy_node()
    rclpy.shutdown(context=context)


def test_defaults_are_declared_with_their_descriptors(make_node) -> None:
    node = make_node([])
    config = declare(node, Sample)
    assert config == Sample(20.0, 10, "robot", True, None, [], "made")
    rate = node.describe_parameter("rate_hz")
    assert rate.description == "tick rate, Hz"
    assert (rate.floating_point_range[0].from_value, rate.floating_point_range[0].to_value) == (0.5, 100.0)
    depth = node.describe_parameter("depth").integer_range[0]
    assert (depth.from_value, depth.to_value, depth.step) == (1, 50, 1)
    assert node.describe_parameter("name").read_only
    assert node.describe_parameter("enabled").floating_point_range == []
    assert node.describe_parameter("features").type == ParameterType.PARAMETER_STRING_ARRAY


def test_given_values_fill_the_config_and_optional_ones_are_none_until_set(make_node) -> None:
    node = make_node([Parameter("rate_hz", value=50.0), Parameter("threshold", value=1e-4),
                      Parameter("features", value=["d_a_b", "", "d_a_c"]), Parameter("name", value="ada")])
    config = declare(node, Sample)
    assert config.rate_hz == 50.0 and config.threshold == 1e-4 and config.name == "ada"
    assert config.features == ["d_a_b", "d_a_c"]  # empty entries dropped


def test_a_value_out_of_range_is_refused_naming_the_parameter(make_node) -> None:
    node = make_node([Parameter("depth", value=500)])
    with pytest.raises(InvalidParameterValueException, match="depth"):
        declare(node, Sample)


def test_learner_parameters_leave_the_threshold_unset_and_take_the_core_defaults(make_node) -> None:
    node = make_node([Parameter("selector", value="ssd")])
    params = declare(node, LearnerParameters)
    assert params.selector == "ssd" and params.threshold is None
    assert (params.n_p, params.window, params.baseline_features) == (5, 10, [])
    assert params.preselect == "task"  # the learner's default
    assert "chosen from the data" in node.describe_parameter("threshold").description
