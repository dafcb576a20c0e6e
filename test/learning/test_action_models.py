"""learning/action_models.py: what backchaining knows of each action, on hand-made and constructed data."""

from __future__ import annotations

import math

import numpy as np
import pytest
from constructed_demos import constructed

from bt_learner_ros.data.dataset import Demonstration
from bt_learner_ros.bt.tree import Condition
from bt_learner_ros.learning.action_models import action_models, in_range_since
from bt_learner_ros.learning.goal import (exclude_not_yet_at_rest, goal_at_rest, goal_centred, goal_conditions,
                                         where_it_rests)
from bt_learner_ros.learning.strips import GoalCondition
from bt_learner_ros.learning.preprocessing import align_actions
from bt_learner_ros.learning.config import PAPER_STEPS
from bt_learner_ros.learning.ranges import condition_ranges, end_state_ranges

PAPER_RANGES = {k: PAPER_STEPS[k] for k in ("relative_margin", "tolerance_interval")}
"""The paper's ranges (min/max plus the margin), so that the hand-computed ranges below hold."""


def test_in_range_since_is_the_start_of_the_last_in_range_run() -> None:
    series = np.array([[5.0, 0.0], [0.0, 0.0], [0.0, 0.0], [5.0, 0.0], [0.0, 0.0], [0.0, 0.0]])
    low, high = np.array([-1.0, -1.0]), np.array([1.0, 1.0])
    assert in_range_since(series, 5, low, high).tolist() == [4, 0]  # column 0 left the range at sample 3
    assert in_range_since(series, 2, low, high).tolist() == [1, 0]
    assert in_range_since(series, 3, low, high).tolist() == [4, 0]  # out of range at the index itself: index + 1


def test_action_models_tell_stable_from_transient_preconditions_and_record_effects() -> None:
    aligned = align_actions(constructed())
    conditions = condition_ranges(aligned, {"A": ["pre_a"], "B": ["ramp"]}, {"A": ["post_a"], "B": ["ramp"]}, n_p=5,
                                  margin=0.01, **PAPER_RANGES)
    models = {m.action: m for m in action_models(aligned, conditions, n_p=5, invariant_share=None, actor="")}
    assert list(models) == ["A", "B"]
    a = models["A"]
    assert [(p.condition.feature, p.stable) for p in a.pre] == [("pre_a", False)]  # noise after 5 samples
    assert a.pre[0].condition.min == pytest.approx(0.49) and a.pre[0].condition.max == pytest.approx(0.51)
    assert a.post == {"post_a": conditions["A"].post["post_a"]}
    assert a.effects == {"post_a": pytest.approx(0.2)}  # the value A leaves post_a at
    assert a.start["post_a"] != pytest.approx(0.2) and a.end["post_a"] == pytest.approx(0.2)
    b = models["B"]
    assert [(p.condition.feature, p.stable) for p in b.pre] == [("ramp", False)]  # B's own motion moves the ramp
    assert b.effects["ramp"] == pytest.approx(np.mean(0.02 * np.arange(35, 40)))  # offsets +-0.04 cancel


def test_the_goal_is_the_last_actions_post_conditions() -> None:
    aligned = align_actions(constructed())
    conditions = condition_ranges(aligned, {}, {"A": ["post_a"], "B": ["ramp"]}, n_p=5, margin=0.0, **PAPER_RANGES)
    goal = goal_conditions(aligned, conditions, actor="")
    assert [g.condition.feature for g in goal] == ["ramp"]
    assert (goal[0].condition.min, goal[0].condition.max) == conditions["B"].post["ramp"]
    assert 0.0 < goal[0].order < 1.0  # in range only near the end: late in the demonstration
    assert goal_conditions(aligned, condition_ranges(aligned, {}, {}, n_p=5)) == []


def _hand_demos() -> list[Demonstration]:
    """Carry (hand and cube move together from x 0.1 to 0.5, over the box at 0.5), then Release (the hand
    rises 0.3 m, the cube stays on the box). Features: the hand-cube distance, the cube-box offset and the
    hand's height over the box (it wobbles by 5 cm during the carry, staying within its range)."""
    demos = []
    for i, wobble in enumerate((0.04, 0.05, 0.06)):
        s = np.linspace(0, 1, 20)
        cube_x = np.concatenate([0.1 + 0.4 * s, np.full(20, 0.5)])
        hand_cube = np.concatenate([np.full(20, 0.04), 0.04 + 0.3 * s]) + 0.001 * i
        hand_z = np.concatenate([0.1 + wobble * np.sin(np.pi * s), 0.1 + 0.3 * s])
        values = np.stack([hand_cube, 0.5 - cube_x, hand_z], axis=1)
        labels = np.array(["Carry"] * 20 + ["Release"] * 20, dtype=object)
        demos.append(Demonstration("p", f"d{i}", np.arange(40) * 0.1, labels, ["d_hand_cube", "dx_cube_box",
                                                                                 "dz_box_hand"], values))
    return demos


def test_the_goal_leaves_the_hand_out_unless_the_last_action_only_moves_the_hand() -> None:
    aligned = align_actions(_hand_demos())
    # the cube lies on the box only after Release: a world condition the last action changes
    conditions = condition_ranges(aligned, {}, {"Release": ["d_hand_cube", "dx_cube_box"]}, n_p=3, margin=0.01,
                                  **PAPER_RANGES)
    conditions["Release"].post["dx_cube_box"] = (-0.01, 0.01)
    # the paper's goal (no actor): every post-condition of the last action
    assert [g.condition.feature for g in goal_conditions(aligned, conditions, actor="")] == ["d_hand_cube",
                                                                                            "dx_cube_box"]
    # dx_cube_box already holds when Release starts (the carry put the cube there): Release only lets go, so its
    # effect stays in the goal as "the hand at least this far from the cube"
    goal = {g.condition.feature: g.condition for g in goal_conditions(aligned, conditions, actor="hand")}
    assert set(goal) == {"d_hand_cube", "dx_cube_box"}
    assert goal["d_hand_cube"].max == math.inf
    assert goal["d_hand_cube"].min == conditions["Release"].post["d_hand_cube"][0]
    # had the cube's relation changed during Release (it was pushed into place), the hand would be left out
    edited = []
    for demo in _hand_demos():
        demo.values[20:25, 1] = 0.2
        edited.append(demo)
    moved = align_actions(edited)
    assert [g.condition.feature for g in goal_conditions(moved, conditions, actor="hand")] == ["dx_cube_box"]


def test_a_precondition_the_motion_moves_is_checked_once_with_an_invariant_share() -> None:
    aligned = align_actions(_hand_demos())
    conditions = condition_ranges(aligned, {"Carry": ["d_hand_cube", "dz_box_hand"]}, {}, n_p=3, margin=0.01,
                                  **PAPER_RANGES)
    conditions["Carry"].pre["dz_box_hand"] = (0.05, 0.2)  # the wobble (up to 6 cm) stays in range
    paper = {p.condition.feature: p.stable
             for p in action_models(aligned, conditions, n_p=3, invariant_share=None)[0].pre}
    assert paper == {"d_hand_cube": True, "dz_box_hand": True}
    ours = {p.condition.feature: p.stable
            for p in action_models(aligned, conditions, n_p=3, invariant_share=0.25)[0].pre}
    assert ours == {"d_hand_cube": True, "dz_box_hand": False}  # the held cube is an invariant, the height is not


def _place_demos() -> list[Demonstration]:
    """Carry a cube over its base (``dz_base_cube`` from 0 to 0.12 m: the person carries high), then Place it
    (lowered to rest on the base at 0.050 m, 1 mm of marker noise) -- a cube stacked on a cube."""
    demos = []
    for i in range(3):
        s = np.linspace(0, 1, 20)
        noise = 0.001 * np.where(np.arange(20) % 2, 1.0, -1.0)
        dz = np.concatenate([0.12 * s, 0.12 - 0.07 * np.clip(s * 1.6, 0.0, 1.0)]) + np.concatenate([0 * s, noise])
        hand = np.concatenate([np.full(20, 0.04), np.full(20, 0.04)]) + 0.001 * i
        labels = np.array(["Carry"] * 20 + ["Place"] * 20, dtype=object)
        demos.append(Demonstration("p", f"d{i}", np.arange(40) * 0.1, labels, ["dz_base_cube", "d_hand_cube"],
                                   np.stack([dz, hand], axis=1)))
    return demos


def test_the_goal_at_rest_takes_the_end_states_range_not_the_distance_margin() -> None:
    aligned = align_actions(_place_demos())
    conditions = condition_ranges(aligned, {}, {"Place": ["dz_base_cube"]}, n_p=5)  # the default widening
    learned = conditions["Place"].post["dz_base_cube"]
    # widened by half the 5 cm between the cubes (to 0.076 m; the place's start at 0.12 m is farther): a robot's
    # cube still held 2 cm over the stack at the end of its lower carry passes as "placed"
    assert learned[0] <= 0.07 <= learned[1]
    goal = goal_at_rest(aligned, goal_conditions(aligned, conditions, actor="hand"), "hand", n_p=5)
    (rest,) = [g.condition for g in goal]
    # the end states: 0.050 +- 1 mm of noise; 4 standard deviations beyond the extremes, of the recording's 1 mm
    # or, more, of the 5 mm / 1.96 = 2.55 mm the margin allows a camera: 10.2 mm
    floor = 4 * 0.005 / 1.959964
    assert rest.min == pytest.approx(0.049 - floor, abs=1e-3) and rest.max == pytest.approx(0.051 + floor, abs=1e-3)
    assert not rest.holds(0.07) and rest.holds(0.050)
    assert learned[0] <= rest.min and rest.max <= learned[1]  # never wider than the learned range
    # the actor's relations and the open-ended "hand away" conditions are not touched
    away = Condition("d_hand_cube", 0.1, math.inf)
    assert goal_at_rest(aligned, [GoalCondition(away)], "hand", n_p=5)[0].condition == away
    # nor a horizontal offset (where the object was released, not set by contact)
    offset = Condition("dx_base_cube", -0.03, 0.03)
    assert goal_at_rest(aligned, [GoalCondition(offset)], "hand", n_p=5)[0].condition == offset


def test_the_goal_at_rest_bounds_a_distance_from_above_only() -> None:
    # the same place with the distance recorded too (the cube straight above its base: d = dz). Widened by half
    # the 5 cm, "placed" accepted the cube held 2.5 cm above the stack; at rest it ends 10 mm above the end states
    # (4 x the 2.55 mm of noise the margin allows for), and nearer than the person's cube rested stays "placed"
    # (released nearer the centre of the base)
    demos = [Demonstration(d.participant, d.name, d.t, d.actions, ["dz_base_cube", "d_base_cube", "d_hand_cube"],
                           np.stack([d.values[:, 0], d.values[:, 0], d.values[:, 1]], axis=1)) for d in _place_demos()]
    aligned = align_actions(demos)
    conditions = condition_ranges(aligned, {}, {"Place": ["dz_base_cube", "d_base_cube"]}, n_p=5)
    learned = conditions["Place"].post["d_base_cube"]
    assert learned[1] >= 0.075
    goal = goal_at_rest(aligned, goal_conditions(aligned, conditions, actor="hand"), "hand", n_p=5)
    (distance,) = [g.condition for g in goal if g.condition.feature == "d_base_cube"]
    assert distance.max == pytest.approx(0.051 + 4 * 0.005 / 1.959964, abs=1e-3) and not distance.holds(0.07)
    assert distance.min == learned[0] and distance.holds(0.03)


def test_the_goal_distance_at_rest_reaches_as_far_as_the_release_scatter() -> None:
    # the place, with the cube released 0, +4 and -4 mm off its base's centre (dx) and the distance recorded
    offsets = (0.0, 0.004, -0.004)
    demos = []
    for d, dx in zip(_place_demos(), offsets):
        dz = d.values[:, 0]
        names = ["dz_base_cube", "d_base_cube", "dx_base_cube"]
        demos.append(Demonstration(d.participant, d.name, d.t, d.actions, names,
                                   np.stack([dz, np.hypot(dz, dx), np.full_like(dz, dx)], axis=1)))
    aligned = align_actions(demos)
    distance, offset = Condition("d_base_cube", 0.0, 0.2), Condition("dx_base_cube", -0.03, 0.03)
    alone = {g.condition.feature: g.condition for g in
             goal_at_rest(aligned, [GoalCondition(distance), GoalCondition(offset)], "hand", n_p=5, pooled=False)}
    pooled = {g.condition.feature: g.condition for g in
              goal_at_rest(aligned, [GoalCondition(distance), GoalCondition(offset)], "hand", n_p=5)}
    # the end states' own bound: 0.0502 + 4 x 2.55 mm (the noise the margin allows a camera)
    assert alone["d_base_cube"].max == pytest.approx(0.0512 + 4 * 0.005 / 1.959964, abs=2e-4)
    # the offsets' scatter, one offset over 3 demonstrations: s = 0.004, k = 5.8514; from the distances' mean
    rest = float(np.mean([np.mean(d.values[-5:, 1]) for d in demos]))
    assert pooled["d_base_cube"].max == pytest.approx(rest + 5.8514 * 0.004 + 0.005, abs=1e-4)
    # still short of the place's start (0.12 m over the base) and, with the height, no cube held over it
    assert not pooled["d_base_cube"].holds(0.12) and pooled["d_base_cube"].min == distance.min
    assert pooled["dx_base_cube"] == offset == alone["dx_base_cube"]


def _offset(start: float, end: float) -> np.ndarray:
    """An offset waiting 5 samples at ``start``, moved to ``end`` over 15, resting there for 20."""
    return np.concatenate([np.full(5, start), np.linspace(start, end, 15), np.full(20, end)])


def _drop_demos(start_dy: float, end_dx: tuple[float, ...] = ()) -> list[Demonstration]:
    """Carry (the trash held 0.30 m from the can's marker, from sideways offset ``start_dy``, where it waits
    for 5 samples, to its end offset), then Drop (it falls and rests 0.045 m from the marker, the offset
    unchanged). The three demonstrations drop it on one side of the can's centre: end offsets -0.030,
    -0.025, -0.035 m. With ``end_dx``, a second offset, ``dx``, carried from 0.1 m to these."""
    demos = []
    for i, end in enumerate((-0.030, -0.025, -0.035)):
        columns = {"dy_trash_can": _offset(start_dy, end)}
        if end_dx:
            columns["dx_trash_can"] = _offset(0.1, end_dx[i])
        columns["d_trash_can"] = np.concatenate([np.full(20, 0.30), np.linspace(0.30, 0.045, 10), np.full(10, 0.045)])
        labels = np.array(["Carry"] * 20 + ["Drop"] * 20, dtype=object)
        demos.append(Demonstration("p", f"d{i}", np.arange(40) * 0.1, labels, list(columns),
                                   np.stack(list(columns.values()), axis=1)))
    return demos


def test_the_goal_offsets_share_one_release_scatter() -> None:
    # as _drop_demos, with a second offset, dx, that ended tightly: 0.000, 0.001, -0.001
    aligned = align_actions(_drop_demos(start_dy=0.006, end_dx=(0.000, 0.001, -0.001)))
    offset_y = GoalCondition(Condition("dy_trash_can", -0.045, -0.015))
    offset_x = GoalCondition(Condition("dx_trash_can", -0.006, 0.006))
    rest = GoalCondition(Condition("d_trash_can", 0.03, 0.06))
    goal = [offset_y, offset_x, rest]
    # s pooled over both offsets: deviations (0, 0.005, -0.005) and (0, 0.001, -0.001), 6 - 2 = 4 degrees of
    # freedom: s = sqrt(5.2e-5 / 4) = 0.0036056; k = 3.6833 (3 demonstrations, nu = 4); k s + margin = 0.018280
    y, x, _ = goal_centred(aligned, goal, ["Drop"], actor="hand", n_p=3, margin=0.005)
    assert (x.condition.min, x.condition.max) == pytest.approx((-0.018280, 0.018280), abs=1e-6)
    # dy: -0.030 +- 0.018280, then reaching past 0 by its tolerance beyond its end values (-0.035 - -0.048280)
    assert (y.condition.min, y.condition.max) == pytest.approx((-0.048280, 0.013280), abs=1e-6)
    # each offset on its own keeps the range it was given (dx's own tolerance interval is the learner's)
    _, alone_x, _ = goal_centred(aligned, goal, ["Drop"], actor="hand", n_p=3, margin=0.005, pooled=False)
    assert alone_x == offset_x


def test_the_goal_offset_reaches_the_centre_of_what_the_object_rests_in() -> None:
    aligned = align_actions(_drop_demos(start_dy=0.006))
    # the end offsets span [-0.035, -0.025]; the learned goal range has 1 cm of tolerance on either side
    offset = GoalCondition(Condition("dy_trash_can", -0.045, -0.015))
    rest = GoalCondition(Condition("d_trash_can", 0.03, 0.06))
    centred = goal_centred(aligned, [offset, rest], ["Drop"], actor="hand", n_p=3, margin=0.005, pooled=False)
    # hull of the end offsets and 0, [-0.035, 0], widened by the same 1 cm: the robot dropping at the centre
    # passes; the carry's start (offset 0.006) is no counter-example: the trash is 0.30 m away there
    assert centred[0].condition.min == pytest.approx(-0.045) and centred[0].condition.max == pytest.approx(0.010)
    assert centred[1] == rest  # a distance is not an offset
    # alone, the widened offset would accept the carry's start: clipped half-way from -0.015 to 0.006
    (alone,) = goal_centred(aligned, [offset], ["Drop"], actor="hand", n_p=3, margin=0.005, pooled=False)
    assert alone.condition.min == pytest.approx(-0.045) and alone.condition.max == pytest.approx(-0.0045)
    # a range that already holds 0 with its tolerance, and the actor's offsets, stay as learned
    around = GoalCondition(Condition("dy_trash_can", -0.045, 0.02))
    assert goal_centred(aligned, [around, rest], ["Drop"], actor="hand", n_p=3, pooled=False)[0] == around
    hand = GoalCondition(Condition("dy_hand_can", -0.045, -0.015))
    assert goal_centred(aligned, [hand], ["Drop"], actor="hand", n_p=3) == [hand]


def test_a_feature_an_action_brings_to_one_place_is_a_side_effect_of_its_model() -> None:
    from bt_learner_ros.learning.action_models import side_effects
    from bt_learner_ros.learning.plan_tree import ModelRun, PPA, tick_ppa
    from bt_learner_ros.learning.strips import ActionModel

    # three instances of 20 samples: "height" goes from 0.30 / 0.20 / 0.25 to 0.10 (+-2 mm): the end is known;
    # "offset" goes from 0 to 0.1 / 0.3 / 0.5: where it ends depends on the scene; "still" barely moves
    t = np.clip(np.linspace(0.0, 1.5, 20), 0.0, 1.0)[None, :]  # each motion done at two thirds of the action
    height = np.array([[0.30], [0.20], [0.25]]) + (np.array([[0.101], [0.099], [0.100]]) - [[0.30], [0.20], [0.25]]) * t
    offset = np.array([[0.1], [0.3], [0.5]]) * t
    still = np.full((3, 20), 0.05) + 0.002 * t
    # "scene" goes from 0.6 / 0.5 / 0.55 to 0.10 / 0.13 / 0.115: alike, but 3 cm apart -- not known to the margin
    scene = np.array([[0.6], [0.5], [0.55]]) + (np.array([[0.10], [0.13], [0.115]]) - [[0.6], [0.5], [0.55]]) * t
    values = np.stack([height, offset, still, scene], axis=2)
    found = side_effects(values, ["height", "offset", "still", "scene"],
                         {"height": 0, "offset": 1, "still": 2, "scene": 3}, 5, 0.005)
    assert list(found) == ["height"] and found["height"] == pytest.approx(0.0999, abs=1e-3)
    # running the action in backchaining's model sets it (the STRIPS frame rule would keep 0.3)
    run = ModelRun({"height": 0.3})
    assert tick_ppa(PPA(ActionModel("Reach", side_effects=found), []), run)
    assert run.state["height"] == pytest.approx(0.0999, abs=1e-3)


def _low_carry_place_demos() -> list[Demonstration]:
    """Carry a cube down to 6.2 cm over its base, then Place it: it waits 5 samples there, then rests at 5.0 cm
    with 3 mm of marker noise (a noisy recording)."""
    demos = []
    for i in range(3):
        carry = np.linspace(0.12, 0.062, 20)
        noise = 0.003 * np.where(np.arange(10) % 2, 1.0, -1.0)
        place = np.concatenate([np.full(5, 0.062), np.linspace(0.062, 0.050, 5), 0.050 + noise])
        dz = np.concatenate([carry, place])
        hand = np.full(40, 0.04) + 0.001 * i
        labels = np.array(["Carry"] * 20 + ["Place"] * 20, dtype=object)
        demos.append(Demonstration("p", f"d{i}", np.arange(40) * 0.1, labels, ["dz_base_cube", "d_hand_cube"],
                                   np.stack([dz, hand], axis=1)))
    return demos


def test_the_goal_at_rest_fails_where_the_pair_is_not_yet_at_rest() -> None:
    # the noise allowance of a noisy recording (4 x ~3.3 mm beyond the 4.7-5.3 cm the cube rests at) reaches
    # 6.6 cm, over the 6.2 cm at which every place starts: the carry would stand for the place. Clipped half-way
    # to it (5.75 cm), but never nearer than the 5 mm margin to the end states: 5.3 + 0.5 = 5.8 cm
    aligned = align_actions(_low_carry_place_demos())
    conditions = condition_ranges(aligned, {}, {"Place": ["dz_base_cube"]}, n_p=5)
    assert end_state_ranges(aligned, ["dz_base_cube"], n_p=5)["dz_base_cube"][1] > 0.062
    (rest,) = [g.condition for g in goal_at_rest(aligned, goal_conditions(aligned, conditions, actor="hand"), "hand",
                                                 n_p=5)]
    assert rest.max == pytest.approx(0.053 + 0.005, abs=2e-4)
    assert not rest.holds(0.062) and rest.holds(0.050) and rest.holds(0.047)
    # conditions that already exclude the pair's last not-yet-at-rest state are left as they were
    tight = [GoalCondition(Condition("dz_base_cube", 0.03, 0.060))]
    assert exclude_not_yet_at_rest(aligned, tight, ["dz_base_cube"], n_p=5) == tight
    wide = [GoalCondition(Condition("dz_base_cube", 0.03, 0.070))]
    assert exclude_not_yet_at_rest(aligned, wide, ["dz_base_cube"], n_p=5)[0].condition.max == pytest.approx(0.058,
                                                                                                          abs=2e-4)


def _bin_demos(bin_moves: float = 0.0) -> list[Demonstration]:
    """Carry the cup (from 0.10 m of the table's marker) over the bin, Drop it in (0.03 m from the bin's marker).
    The bin stands 0.25, 0.30 or 0.35 m from the table's marker; ``bin_moves``: how far it is pushed during
    the carry."""
    demos = []
    for i, bin_at in enumerate((0.25, 0.30, 0.35)):
        moved = bin_at + bin_moves
        table_bin = np.concatenate([np.full(10, bin_at), np.linspace(bin_at, moved, 10), np.full(20, moved)])
        cup_bin = np.concatenate([np.linspace(bin_at - 0.10, 0.30, 20), np.linspace(0.30, 0.03, 10), np.full(10, 0.03)])
        table_cup = np.concatenate([np.linspace(0.10, bin_at + 0.3, 20), np.linspace(bin_at + 0.3, bin_at, 10),
                                    np.full(10, bin_at)]) + np.where(np.arange(40) >= 20, bin_moves, 0.0)
        labels = np.array(["Carry"] * 20 + ["Drop"] * 20, dtype=object)
        demos.append(Demonstration("p", f"d{i}", np.arange(40) * 0.1, labels,
                                   ["d_cup_bin", "d_table_cup", "d_table_bin"],
                                   np.stack([cup_bin, table_cup, table_bin], axis=1)))
    return demos


def test_the_goal_leaves_out_an_objects_relation_to_what_it_does_not_rest_at() -> None:
    in_bin, from_table = Condition("d_cup_bin", 0.0, 0.05), Condition("d_table_cup", 0.2, 0.4)
    # the cup rests in the bin, which stood where the scene put it from the table's marker: the cup's
    # relation to that marker is the bin's place, not the task
    assert where_it_rests(align_actions(_bin_demos()), [in_bin, from_table], actor="hand", n_p=3) == [in_bin]
    # a bin pushed 3 cm during the carry (more than twice the margin) is no longer the scene's placing
    assert where_it_rests(align_actions(_bin_demos(0.03)), [in_bin, from_table], actor="hand", n_p=3) == [in_bin,
                                                                                                          from_table]
    # alone, the relation to the table is kept (nothing it is relayed through)
    assert where_it_rests(align_actions(_bin_demos()), [from_table], actor="hand", n_p=3) == [from_table]
