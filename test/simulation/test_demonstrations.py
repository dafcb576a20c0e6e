"""Simulated human demonstrations: reproducible, the stated shape, realistic defects, conditions that hold."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from bt_learner_ros.cli import main
from bt_learner_ros.data.dataset import action_sequence, read_dataset
from bt_learner_ros.simulation.demonstrations import (
    participant_style,
    simulate_dataset,
    simulate_demonstration,
    simulate_trajectory,
)
from bt_learner_ros.simulation.tasks import GRASP_LIFT, get_task

N_P = 5  # phase length, samples (the learner's default)


def _nan_runs(column: np.ndarray) -> list[int]:
    """Lengths of the runs of NaN in ``column``."""
    runs, length = [], 0
    for missing in np.isnan(column):
        if missing:
            length += 1
        elif length:
            runs.append(length)
            length = 0
    return runs + ([length] if length else [])


def _segments(labels: np.ndarray) -> list[tuple[str, int, int]]:
    change = [0, *(int(i) + 1 for i in np.flatnonzero(labels[1:] != labels[:-1])), len(labels)]
    return [(str(labels[a]), a, b) for a, b in zip(change[:-1], change[1:])]


def _phase(demo, action: str, kind: str, feature: str) -> np.ndarray:
    index = np.flatnonzero(demo.actions == action)
    assert index.size and np.all(np.diff(index) == 1), f"{demo.label}: {action} is not one segment"
    window = index[:N_P] if kind == "pre" else index[-N_P:]
    return demo.feature(feature)[window]


@pytest.mark.parametrize("name", ["trash", "stacking"])
def test_same_seed_same_demonstration_other_seed_other(name: str) -> None:
    task = get_task(name)
    a, b = simulate_demonstration(task, 1, 0, seed=3), simulate_demonstration(task, 1, 0, seed=3)
    np.testing.assert_array_equal(a.values, b.values)  # NaN in the same places too
    assert list(a.actions) == list(b.actions)
    c = simulate_demonstration(task, 1, 0, seed=4)
    assert c.n_samples != a.n_samples or not np.allclose(c.values, a.values, equal_nan=True)
    d = simulate_demonstration(task, 1, 1, seed=3)  # another demonstration of the same participant
    assert d.n_samples != a.n_samples or not np.allclose(d.values, a.values, equal_nan=True)


def test_dataset_on_disk_has_the_stated_shape(tmp_path: Path) -> None:
    written = simulate_dataset("trash", tmp_path / "ds", participants=3, demos=2, seed=1)
    dataset = read_dataset(tmp_path / "ds")
    assert dataset.participants() == ["p01", "p02", "p03"]
    assert sorted(p.name for p in (tmp_path / "ds" / "p02").iterdir()) == ["demo1.csv", "demo2.csv"]
    assert len(dataset.demonstrations) == 6
    task = get_task("trash")
    assert dataset.task is not None and dataset.task.name == "trash"
    assert len(dataset.task.necessary_conditions) == 13
    assert dataset.task.extra["baseline_features"] == list(task.baseline_features)
    for demo, original in zip(dataset.demonstrations, written.demonstrations):
        assert demo.feature_names == task.feature_names and demo.values.shape[1] == 67
        assert action_sequence(demo.actions) == task.action_names
        assert demo.actions[0] == "" and demo.actions[-1] == ""  # idle before and after
        assert np.allclose(np.diff(demo.t), 1 / 30, atol=1e-5)
        np.testing.assert_allclose(demo.values, original.values, equal_nan=True)
    again = simulate_dataset("trash", tmp_path / "again", participants=3, demos=2, seed=1)
    for a, b in zip(again.demonstrations, written.demonstrations):
        np.testing.assert_array_equal(a.values, b.values)


def test_default_counts_are_the_papers(tmp_path: Path) -> None:
    dataset = simulate_dataset("trash", tmp_path / "trash")
    assert len(dataset.participants()) == 19 and len(dataset.demonstrations) == 57
    stacking = get_task("stacking")
    lengths = [simulate_demonstration(stacking, p, d).n_samples for p in range(10) for d in range(0, 6, 2)]
    assert 450 <= np.mean(lengths) <= 750  # about 600 samples (20 s at 30 Hz)


@pytest.mark.parametrize("name", ["trash", "stacking"])
def test_recordings_have_noise_dropouts_and_jittered_labels(name: str) -> None:
    task = get_task(name)
    demos = [simulate_demonstration(task, p, d) for p in range(4) for d in range(task.demos)]
    runs = [r for demo in demos for column in demo.values.T for r in _nan_runs(column)]
    assert runs and max(runs) >= 4, "occlusion dropouts come in runs of NaN"
    assert 0.002 < np.mean([np.isnan(d.values).mean() for d in demos]) < 0.1
    for demo in demos:
        assert not np.isnan(demo.values[:3]).any() and not np.isnan(demo.values[-3:]).any()
        assert min(b - a for _, a, b in _segments(demo.actions)) >= 6
    # marker noise: a never-moving distractor pair still varies by a few millimetres, no more
    static = next(f for f in task.feature_names if f.startswith("d_mug_"))
    series = np.concatenate([d.feature(static) for d in demos])
    assert 0.0005 < np.nanstd(series) < 0.006
    # label boundaries are off: the true grasp instant is not always the labelled boundary
    true, _, labels = simulate_trajectory(task, 0, 0)
    assert true.shape == (len(labels), len(task.objects), 3)
    styles = {participant_style(task, p).label_jitter for p in range(10)}
    assert max(styles) >= 2


@pytest.mark.parametrize("style", ["descend", "lift"])
@pytest.mark.parametrize("name", ["trash", "stacking", "tidy"])
def test_every_necessary_condition_holds_in_every_demonstration_at_its_phase(name: str, style: str) -> None:
    """Per participant, each necessary feature stays in a tight range across demonstrations at the
    phase it names, while the same feature outside that phase varies far more (both skill styles)."""
    task = get_task(name, style)
    for participant in range(3):
        demos = [simulate_demonstration(task, participant, d) for d in range(task.demos)]
        for cond in task.necessary_conditions:
            values = np.concatenate([_phase(d, cond.action, cond.kind, cond.feature) for d in demos])
            assert np.isfinite(values).sum() >= len(values) // 2
            spread = np.nanmax(values) - np.nanmin(values)
            assert spread < 0.05, f"{cond}: spread {spread:.3f} m across demonstrations"
            whole = np.concatenate([d.feature(cond.feature) for d in demos])
            assert np.nanmax(whole) - np.nanmin(whole) > 2 * spread, f"{cond}: the feature never changes"


def test_hand_object_distances_at_grasp_are_a_few_centimetres() -> None:
    for name in ("trash", "stacking"):
        task = get_task(name)
        for spec in task.actions:
            if spec.kind != "grasp":
                continue
            for p in range(3):
                demo = simulate_demonstration(task, p, 0)
                closed = _phase(demo, spec.name, "post", f"d_hand_{spec.obj}")
                assert 0.02 < np.nanmedian(closed) < 0.06


def test_participants_differ_in_style() -> None:
    task = get_task("stacking")
    styles = [participant_style(task, p) for p in range(10)]
    assert len({round(s.speed, 3) for s in styles}) == 10
    assert max(s.pregrasp_height for s in styles) - min(s.pregrasp_height for s in styles) > 0.01


def test_simulate_command_writes_a_dataset(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "stack"
    assert main(["simulate", "--task", "stacking", "--out", str(out), "--participants", "2", "--demos", "2",
                 "--seed", "5"]) == 0
    assert "97 features" in capsys.readouterr().out
    dataset = read_dataset(out)
    assert len(dataset.demonstrations) == 4 and dataset.task is not None
    assert len(dataset.task.necessary_conditions) == 44


def test_simulate_command_rejects_unknown_task(tmp_path: Path) -> None:
    with pytest.raises(SystemExit):
        main(["simulate", "--task", "cooking", "--out", str(tmp_path)])


def test_tidy_demonstrations_show_both_orders_and_a_fixed_order_on_request(tmp_path: Path) -> None:
    task = get_task("tidy")
    paper_first, cup_first = (list(o) for o in task.demonstrated_orders)
    firsts = []
    for participant in range(4):
        orders = [action_sequence(simulate_demonstration(task, participant, d).actions) for d in range(4)]
        assert sorted(map(tuple, orders[:2])) == sorted(map(tuple, (paper_first, cup_first)))  # each pair: both
        assert sorted(map(tuple, orders[2:])) == sorted(map(tuple, (paper_first, cup_first)))
        firsts.append(orders[0][0])
    assert set(firsts) == {"Move-to-Paper", "Move-to-Cup"}  # which comes first is drawn
    fixed = simulate_dataset("tidy", tmp_path / "fixed", participants=2, demos=3, fixed_order=True)
    assert all(action_sequence(d.actions) == paper_first for d in fixed.demonstrations)
    assert fixed.task is not None and fixed.task.extra["simulation"]["orders"] == "fixed"
    # the goal holds at the end of every demonstration, whichever object was put away last
    for d in range(2):
        true, _, _ = simulate_trajectory(task, 0, d)
        assert task.goal_reached(true[-1])


@pytest.mark.parametrize("name", ["trash", "stacking", "tidy"])
def test_lift_style_grasps_keep_the_hand_object_offset_and_lift_the_object(name: str) -> None:
    """The reach ends at the grasp pose; during the grasp the hand's offset to the object stays what it
    was (exactly in the true poses, within the marker noise in the features); after it the object is
    lifted off the table by the participant's lift height, about GRASP_LIFT."""
    task = get_task(name, "lift")
    grasps = [a for a in task.actions if a.kind == "grasp"]
    for participant in range(3):
        style = participant_style(task, participant)
        assert abs(style.lift_height - GRASP_LIFT) <= 0.005
        true, _, labels = simulate_trajectory(task, participant, 0)
        np.testing.assert_array_equal(true[0], simulate_trajectory(get_task(name), participant, 0)[0][0])
        demo = simulate_demonstration(task, participant, 0)
        for spec in grasps:
            obj = task.index(spec.obj)
            index = np.flatnonzero(labels == spec.name)
            inside = index[style.label_jitter:len(index) - style.label_jitter]  # the true grasp, whatever the labels
            offset = true[inside, 0] - true[inside, obj]
            np.testing.assert_allclose(offset, np.repeat(offset[:1], len(offset), axis=0), atol=1e-9)
            assert 0.03 < offset[0, 2] < 0.05 and np.hypot(*offset[0, :2]) < 0.03  # at the grasp pose
            lying, lifted = true[inside[0], obj, 2], true[inside[-1], obj, 2]
            assert lying == pytest.approx(task.obj(spec.obj).half_height, abs=0.003)  # on the table (hand sway)
            assert lifted - lying == pytest.approx(GRASP_LIFT, abs=0.012)
            # the features: the hand-object relation barely moves, the height over the table does
            for component in ("d", "dx", "dy", "dz"):
                feature = f"{component}_hand_{spec.obj}"
                before = np.nanmedian(_phase(demo, spec.name, "pre", feature))
                after = np.nanmedian(_phase(demo, spec.name, "post", feature))
                assert abs(after - before) < 0.008, f"{feature}: {before:.3f} -> {after:.3f}"
            rise = (np.nanmedian(_phase(demo, spec.name, "post", f"dz_table_{spec.obj}"))
                    - np.nanmedian(_phase(demo, spec.name, "pre", f"dz_table_{spec.obj}")))
            assert rise == pytest.approx(GRASP_LIFT, abs=0.015)


def test_the_default_style_is_descend_and_the_lift_style_is_written_to_task_yaml(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    default = simulate_demonstration(get_task("trash"), 0, 0, seed=2)
    descend = simulate_demonstration(get_task("trash", "descend"), 0, 0, seed=2)
    np.testing.assert_array_equal(default.values, descend.values)
    pre = _phase(default, "Grasp-Trash", "pre", "d_hand_trash")
    post = _phase(default, "Grasp-Trash", "post", "d_hand_trash")
    assert np.nanmedian(pre) - np.nanmedian(post) > 0.02  # descend: the grasp changes the hand's distance
    out = tmp_path / "lift"
    assert main(["simulate", "--task", "trash", "--out", str(out), "--participants", "1", "--demos", "2",
                 "--style", "lift"]) == 0
    assert "trash (lift style)" in capsys.readouterr().out
    dataset = read_dataset(out)
    assert dataset.task is not None and dataset.task.extra["skill_style"] == "lift"
    assert len(dataset.task.necessary_conditions) == 12
    with pytest.raises(SystemExit):
        main(["simulate", "--task", "trash", "--out", str(tmp_path / "x"), "--style", "grab"])
