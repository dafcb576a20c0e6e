"""Pictures of what was learned: the data behind the condition and criterion plots of a hand-made dataset,
valid PNG files, ``bt-learn plot``, and matplotlib staying out of the core's imports."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from png_files import assert_png
from tiny_world import demonstrations

from bt_learner_ros import cli
from bt_learner_ros.bt.tree import Action, Condition, Control
from bt_learner_ros.data.dataset import Demonstration, write_demonstration
from bt_learner_ros.learning.config import LearnConfig
from bt_learner_ros.learning.pipeline import learn, write_outputs
from bt_learner_ros.learning.plots import plot_replay, write_plots
from bt_learner_ros.learning.replay import replay_recorded

def hand_made(value_a: float, offset_g: float, name: str) -> Demonstration:
    """Actions A then B, 10 samples each. ``d_hand_cube`` stays at ``value_a`` through A and rises
    linearly by 0.1 m through B; ``d_hand_lamp`` sits at ``offset_g`` (far apart between demonstrations)."""
    n = 10
    f = np.concatenate([np.full(n, value_a), np.linspace(value_a, value_a + 0.1, n)])
    g = np.full(2 * n, offset_g)
    return Demonstration("p01", name, np.arange(2 * n) / 30.0, np.array(["A"] * n + ["B"] * n, dtype=object),
                         ["d_hand_cube", "d_hand_lamp"], np.stack([f, g], axis=1))


@pytest.fixture()
def learned(tmp_path: Path, capsys) -> Path:
    root = tmp_path / "data" / "p01"
    write_demonstration(hand_made(0.100, 0.0, "demo1"), root / "demo1.csv")
    write_demonstration(hand_made(0.102, 0.5, "demo2"), root / "demo2.csv")
    out = tmp_path / "learned"
    # the paper's method, so that the ranges are min/max plus 5 mm and the threshold is 1e-3, by hand
    assert cli.main(["learn", str(root), "--selector", "vad", "--paper", "--preselect", "none", "--threshold", "1e-3",
                     "--out", str(out)]) == 0, capsys.readouterr().err
    return out


def test_condition_plots_show_the_learned_ranges_of_a_hand_made_dataset(learned: Path) -> None:
    written = write_plots(learned)
    panels = {(p.action, p.phase, p.feature): p for a in written.conditions.values() for p in a}
    # d_hand_cube: 100 and 102 mm through A (margin 5 mm) -> [95, 107] mm; B's last 5 of 10 samples of
    # the ramps 100 -> 200 and 102 -> 202 mm: from 100 + 100 * 5/9 to 202 mm
    assert set(panels) == {("A", "pre", "d_hand_cube"), ("A", "post", "d_hand_cube"), ("B", "pre", "d_hand_cube"),
                           ("B", "post", "d_hand_cube")}
    a_pre = panels[("A", "pre", "d_hand_cube")]
    assert a_pre.range_mm == pytest.approx((95.0, 107.0))
    assert a_pre.series_mm.shape == (2, 10)
    assert a_pre.series_mm[:, 0] == pytest.approx([100.0, 102.0])
    assert a_pre.instances == ["p01/demo1", "p01/demo2"] and a_pre.phase_samples == (0, 5)
    assert panels[("B", "post", "d_hand_cube")].range_mm == pytest.approx((100 + 100 * 5 / 9 - 5, 207.0))
    assert panels[("B", "post", "d_hand_cube")].phase_samples == (5, 10)
    names = sorted(p.name for p in written.files)
    assert names == ["conditions_A.png", "conditions_B.png", "criteria_A.png", "criteria_B.png",
                     "replay_p01_demo1.png", "replay_p01_demo2.png", "tree.png"]
    for path in written.files:
        assert path.parent == learned
        assert_png(path)
    assert list(written.replay) == ["p01/demo1", "p01/demo2"]
    assert all(list(r.person) == [0] * 10 + [1] * 10 for r in written.replay.values())


def test_criterion_plots_show_every_candidate_against_the_threshold(learned: Path) -> None:
    written = write_plots(learned, target=learned / "pictures")
    pre, post = written.criteria["A"]
    assert pre.features == ["d_hand_cube", "d_hand_lamp"] and pre.threshold == 1e-3
    # VAD = population variance across the two demonstrations: (0.001)^2 and (0.25)^2 m^2
    assert pre.values == pytest.approx([1e-6, 0.0625])
    assert list(pre.passes) == [True, False] and list(pre.conditions) == [True, False]
    assert (learned / "pictures" / "criteria_A.png").is_file()


def test_an_edited_condition_shows_as_a_condition_the_criterion_did_not_select(learned: Path, capsys) -> None:
    assert cli.main(["edit", str(learned), "--add", "A:pre:d_hand_lamp:-0.1:0.6"]) == 0, capsys.readouterr().err
    pre, _ = write_plots(learned).criteria["A"]
    assert list(pre.passes) == [True, False] and list(pre.conditions) == [True, True]


def test_the_replay_plot_shows_the_persons_action_and_the_trees_choice(tmp_path: Path) -> None:
    """A tree that runs B from the start: B is started while the person does A (A skipped), runs until
    B's goal holds at B's last sample (d_hand_cube reaches 0.2 m there), then the root succeeds."""
    tree = Control("ReactiveFallback", [Condition("d_hand_cube", 0.19, 0.21), Action("B")])
    demo = hand_made(0.100, 0.0, "demo1")
    replayed = replay_recorded(tree, [demo], ["A", "B"]).demonstrations[0]
    data = plot_replay(replayed, ["A", "B"], tmp_path / "replay.png")
    assert_png(tmp_path / "replay.png")
    assert data.demonstration == "p01/demo1" and data.actions == ["A", "B"]
    assert list(data.person) == [0] * 10 + [1] * 10
    assert list(data.tree) == [1] * 19 + [-1]
    assert list(np.flatnonzero(data.success)) == [19]
    assert data.agreement == {"A": 0.0, "B": 0.9} and data.skipped == [("A", 0.0)]
    assert data.t == pytest.approx(np.arange(20) / 30.0)


@pytest.mark.parametrize(("selector", "jitter_copies"), [("vad", 0), ("ssd", 0), ("ssd", 2), ("vca", 0)])
def test_the_criteria_plotted_are_the_scores_learning_selected_with(selector: str, jitter_copies: int,
                                                                   tmp_path: Path) -> None:
    """The plot of a learned folder shows the very scores and threshold learn() used: the default
    configuration (automatic threshold, task pre-selection), read back from the folder's report; with
    jittered copies too (they change SSD's K_max, which a recomputation from the points would miss)."""
    demos = demonstrations(6, seed=0)
    result = learn(demos, LearnConfig(selector=selector, jitter_copies=jitter_copies))
    assert result.threshold_automatic and result.scores
    write_outputs(result, tmp_path)
    drawn_actions = result.actions[:2]  # drawing is what takes the time; the data of two actions suffice
    written = write_plots(tmp_path, demonstrations=demos, actions=drawn_actions)
    assert list(written.criteria) == drawn_actions
    sign = -1.0 if selector == "vca" else 1.0  # VCA is drawn as VWD - VAD against M (eq. 8)
    cut = -result.threshold if selector == "vca" else result.threshold
    for action, drawn in written.criteria.items():
        for values in drawn:
            scores = result.scores[(action, values.phase)]
            assert values.features == list(scores) == result.features_preselected
            assert values.threshold == result.threshold
            assert values.values.tolist() == [sign * v for v in scores.values()]
            assert values.passes.tolist() == [v < cut for v in scores.values()]
            # scoping to the task's objects only removes: every learned condition passed the criterion
            learned = getattr(result.conditions[action], values.phase)
            assert values.conditions.tolist() == [f in learned for f in values.features]
            assert set(learned) <= {f for f, ok in zip(values.features, values.passes) if ok}


def test_plot_command_writes_the_pictures_and_names_a_missing_folder(learned: Path, tmp_path: Path, capsys) -> None:
    assert cli.main(["plot", str(learned)]) == 0
    assert "wrote 7 pictures" in capsys.readouterr().out
    assert cli.main(["plot", str(learned), "--action", "B", "--to", str(tmp_path / "b")]) == 0
    assert sorted(p.name for p in (tmp_path / "b").iterdir()) == ["conditions_B.png", "criteria_B.png",
                                                                   "replay_p01_demo1.png", "replay_p01_demo2.png",
                                                                   "tree.png"]
    capsys.readouterr()
    assert cli.main(["plot", str(learned), "--action", "Fly"]) == 2
    assert "unknown action 'Fly'; the actions are A, B" in capsys.readouterr().err
    code = cli.main(["plot", str(tmp_path / "nowhere")])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "nowhere/report.json: no such file" in err


def test_core_and_cli_do_not_import_matplotlib() -> None:
    code = ("import sys\nimport bt_learner_ros.cli, bt_learner_ros.learning.pipeline\n"
            "import bt_learner_ros.learning.corrections, bt_learner_ros.bt.executor\n"
            "cli = bt_learner_ros.cli.build_parser()\n"
            "sys.exit(1 if 'matplotlib' in sys.modules else 0)")
    assert subprocess.run([sys.executable, "-c", code], check=False).returncode == 0
    # and the check can fail: the plotting module does pull it in
    code = "import sys\nimport bt_learner_ros.learning.plots\nsys.exit(1 if 'matplotlib' in sys.modules else 0)"
    assert subprocess.run([sys.executable, "-c", code], check=False).returncode == 1
