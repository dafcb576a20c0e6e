"""learning/config.py: the one selector registry and the one way to build a LearnConfig."""

from __future__ import annotations

import pytest

from bt_learner_ros.data.task import TaskSpec
from bt_learner_ros.errors import ConfigError, LearningError
from bt_learner_ros.evaluation.methods import Method
from bt_learner_ros.learning.config import (
    DEFAULT_THRESHOLDS,
    PRESELECTORS,
    SELECTOR_REGISTRY,
    SELECTORS,
    LearnConfig,
    thresholds_help,
)
from bt_learner_ros.learning.selection import make_selector


def test_the_registry_names_labels_and_default_thresholds_of_every_selector() -> None:
    assert SELECTORS == ("vad", "ssd", "vca", "baseline") and PRESELECTORS == ("none", "dt", "corr", "task")
    assert [SELECTOR_REGISTRY[s].label for s in SELECTORS] == ["VAD", "SSD", "VCA", "ILBERT"]
    assert DEFAULT_THRESHOLDS == {"vad": 1e-3, "ssd": 1e-4, "vca": -1e-3}
    assert thresholds_help() == "vad 0.001, ssd 0.0001, vca -0.001"
    for name in SELECTORS:  # every registered selector can be made, and its table label comes from the registry
        assert make_selector(name).name == name
        assert Method(name, None, "dt").label.startswith(SELECTOR_REGISTRY[name].label)
    with pytest.raises(LearningError, match="unknown selector 'xyz'; expected one of vad, ssd, vca, baseline"):
        make_selector("xyz")


def test_as_in_paper_switches_off_only_our_additions() -> None:
    ours = LearnConfig(selector="ssd", threshold=1e-4, preselect="dt", margin=0.004)
    paper = ours.as_in_paper()
    steps = (paper.relative_margin, paper.tolerance_interval, paper.actor, paper.invariant_share)
    assert steps == (0.0, False, "", None) and paper.recovery_budget == 1.0
    assert (paper.selector, paper.threshold, paper.preselect, paper.margin) == ("ssd", 1e-4, "dt", 0.004)
    assert (ours.relative_margin, ours.tolerance_interval, ours.actor) == (0.5, True, "hand")
    assert (ours.discriminate, ours.check_effects, ours.rest_goal, ours.centred_goal) == (True, True, True, True)
    assert not any((paper.discriminate, paper.check_effects, paper.rest_goal, paper.centred_goal))
    assert (ours.drop_incidental_preconditions and ours.model_side_effects and ours.guard_goal_conditions
            and ours.model_margin)
    assert not (paper.drop_incidental_preconditions or paper.model_side_effects or paper.guard_goal_conditions
                or paper.model_margin)


def test_from_options_keeps_the_default_of_every_option_not_set() -> None:
    assert LearnConfig.from_options() == LearnConfig()
    config = LearnConfig.from_options(selector="ssd", threshold=None, n_p=None, window=7, seed=3)
    assert (config.selector, config.threshold, config.n_p, config.window, config.seed) == ("ssd", None, 5, 7, 3)
    assert LearnConfig().threshold is None and LearnConfig().preselect == "task"  # automatic threshold, ours
    with pytest.raises(LearningError, match="unknown learning option"):
        LearnConfig.from_options(treshold=1e-3)


def test_from_options_takes_the_baseline_list_from_task_yaml_unless_given() -> None:
    task = TaskSpec(extra={"baseline_features": ["d_a_b", "dz_a_b"]}, source="ds/task.yaml")
    assert LearnConfig.from_options(task=task).baseline_features == ["d_a_b", "dz_a_b"]
    assert LearnConfig.from_options(task=task, baseline_features=["d_x_y"]).baseline_features == ["d_x_y"]
    assert LearnConfig.from_options(task=task, baseline_features=[]).baseline_features == ["d_a_b", "dz_a_b"]
    assert LearnConfig.from_options(task=TaskSpec()).baseline_features is None
    bad = TaskSpec(extra={"baseline_features": [1, 2]}, source="ds/task.yaml")
    with pytest.raises(ConfigError, match=r"ds/task\.yaml: baseline_features must be a list of feature names"):
        LearnConfig.from_options(task=bad)


@pytest.mark.parametrize(("options", "message"), [
    ({"selector": "nope"}, "unknown selector 'nope'"),
    ({"preselect": "pca"}, "unknown pre-selection 'pca'"),
    ({"n_p": 0}, "n_p must be >= 1 sample, got 0"),
    ({"window": 0}, "window must be >= 1 sample, got 0"),
    ({"threshold": float("nan")}, "threshold must be a finite number, got nan"),
    ({"margin": float("nan")}, "range margin must be a finite number >= 0 metres, got nan"),
    ({"margin": -0.01}, "range margin must be a finite number >= 0 metres, got -0.01"),
])
def test_validate_names_the_bad_option(options, message) -> None:
    with pytest.raises(LearningError, match=message):
        LearnConfig.from_options(**options).validate()
