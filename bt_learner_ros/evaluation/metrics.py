"""Evaluation metrics of the paper (section 3): N_cs, N_sbb, N_nbt.

- N_cs: the fraction of the manually defined necessary conditions (``task.yaml``) that the method
  found; a condition ``(action, kind, feature)`` counts as found when ``feature`` is in that action's
  learned ``pre`` (kind ``pre``) or ``post`` (kind ``post``) set. Averaged over participants.
- N_sbb: the fraction of participants whose Behavior Tree was built.
- N_nbt: the number of nodes of the built tree (controls and leaves), averaged over built trees.

Beside the paper's (not in it):

- N_cs in the tree (:func:`in_tree_score`): the fraction of the necessary conditions that the built
  tree checks -- a learned condition can be left out of the tree (a scene condition) or never be
  reached by backchaining, and then it does not make the robot do anything;
- the distractor share (:func:`distractor_share`): the fraction of the tree's condition leaves that
  involve an object the task does not use (``task.yaml``'s ``distractors``) -- N_cs never penalises
  extra conditions, and these are the ones that stop a robot when the room changes.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Container, Mapping, Sequence

from bt_learner_ros.bt.tree import Condition, iter_nodes
from bt_learner_ros.data.task import TaskSpec
from bt_learner_ros.errors import LearningError

if TYPE_CHECKING:  # pragma: no cover
    from bt_learner_ros.learning.pipeline import LearnResult


LearnedConditions = Mapping[str, Mapping[str, Container[str]]]
"""``{action: {"pre": features, "post": features}}`` -- the shape of ``conditions.json``."""


def _learned(result: "LearnResult") -> LearnedConditions:
    return {action: {"pre": c.pre, "post": c.post} for action, c in result.conditions.items()}


def missing_from(learned: LearnedConditions, task: TaskSpec) -> list[tuple[str, str, str]]:
    """The necessary conditions ``(action, kind, feature)`` that ``learned`` (e.g. a loaded
    ``conditions.json``) does not contain."""
    return [(c.action, c.kind, c.feature) for c in task.necessary_conditions
            if c.feature not in learned.get(c.action, {}).get(c.kind, ())]


def score_from(learned: LearnedConditions, task: TaskSpec) -> float:
    """N_cs of one participant from its learned conditions (e.g. a loaded ``conditions.json``), in [0, 1].

    Raises:
        LearningError: ``task`` defines no necessary conditions.
    """
    needed = task.necessary_conditions
    if not needed:
        raise LearningError("task.yaml defines no necessary_conditions: N_cs needs at least one")
    return (len(needed) - len(missing_from(learned, task))) / len(needed)  # found / all, exactly


def necessary_condition_score(result: "LearnResult", task: TaskSpec) -> float:
    """N_cs of one participant: found necessary conditions / all necessary conditions, in [0, 1].

    Raises:
        LearningError: ``task`` defines no necessary conditions.
    """
    return score_from(_learned(result), task)


def successful_build_rate(results: Sequence["LearnResult"]) -> float:
    """N_sbb: the fraction of results whose tree was built (0 for no results)."""
    return sum(r.built for r in results) / len(results) if results else 0.0


def mean_tree_size(results: Sequence["LearnResult"]) -> float:
    """N_nbt averaged over the built trees (0 when none was built)."""
    sizes = [r.n_nodes for r in results if r.built]
    return sum(sizes) / len(sizes) if sizes else 0.0


def missing_conditions(result: "LearnResult", task: TaskSpec) -> list[tuple[str, str, str]]:
    """The necessary conditions ``(action, kind, feature)`` the method did not find."""
    return missing_from(_learned(result), task)


def in_tree_score(result: "LearnResult", task: TaskSpec) -> float:
    """N_cs counting only the necessary conditions the built tree checks, in [0, 1] (0 when no tree).

    A necessary ``(action, "pre", f)`` counts when the tree checks ``f`` as a pre-condition in the PPA of
    ``action``; ``(action, "post", f)`` when the tree checks a condition on ``f`` that ``action``'s post-condition
    makes hold: one it achieves by running ``action``, or one that, in the model's run of the tree, holds on the
    value ``action`` left ``f`` at (a carry run for the drop's first pre-condition also brings about the second,
    which the tree then checks bare; the goal checked after the action that set it). Until 2026-12 only the
    first kind counted: a post-condition checked bare was missed, and N_cs in the tree read 0.01-0.09 lower
    (docs/results.md).

    Raises:
        LearningError: ``task`` defines no necessary conditions.
    """
    needed = task.necessary_conditions
    if not needed:
        raise LearningError("task.yaml defines no necessary_conditions: N_cs needs at least one")
    if result.tree is None:
        return 0.0
    return sum((c.action, c.kind, c.feature) in result.in_tree for c in needed) / len(needed)


def distractor_share(result: "LearnResult", distractors: Sequence[str]) -> float:
    """The fraction of the tree's ``FeatureInRange`` leaves whose feature involves a distractor (an
    object named in ``distractors``; the objects of ``d_<a>_<b>`` are ``a`` and ``b``). NaN without a
    tree or without conditions."""
    from bt_learner_ros.data.features import feature_objects

    if result.tree is None:
        return float("nan")
    leaves = [n for n in iter_nodes(result.tree) if isinstance(n, Condition)]
    if not leaves:
        return float("nan")
    names = set(distractors)
    return sum(bool(set(feature_objects(c.feature) or ()) & names) for c in leaves) / len(leaves)
