"""Regenerate docs/results.md: simulated datasets, threshold sweeps, our Tables 1-4 next to the paper's.

    scripts/with_env.sh python scripts/make_results.py [--out docs/results.md] [--seed 0]

Simulates the paper-sized datasets of both tasks, sweeps every selector's threshold, runs the whole
grid (with execution in the simulated world) and writes the page. Takes about three minutes on 2 cores.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from bt_learner_ros.data.dataset import read_dataset
from bt_learner_ros.data.files import atomic_write_text
from bt_learner_ros.evaluation.methods import PAPER_THRESHOLDS, THRESHOLDS, grid_methods
from bt_learner_ros.evaluation.runner import evaluate, threshold_sweep
from bt_learner_ros.evaluation.tables import markdown_table, paper_tables
from bt_learner_ros.simulation.tasks import get_task

# The paper's Tables 1-4: (N_cs, N_sbb, N_nbt) per column, columns as in grid_methods() order per table.
PAPER = {
    "trash": {
        "none": {"VAD": [(0.71, 1.0, 146), (0.92, 1.0, 276)], "SSD": [(0.72, 1.0, 120), (0.95, 1.0, 284)],
                 "VCA": [(0.81, 1.0, 180), (0.94, 0.95, 262)]},
        "pre": {"VAD+DT": [(0.47, 0.79, 58), (0.74, 1.0, 98)], "VAD+C": [(0.48, 0.84, 53), (0.76, 1.0, 92)],
                "SSD+DT": [(0.56, 0.89, 65), (0.76, 1.0, 102)], "SSD+C": [(0.49, 0.89, 64), (0.79, 1.0, 101)],
                "VCA+DT": [(0.59, 1.0, 76), (0.64, 1.0, 95)], "VCA+C": [(0.56, 0.84, 66), (0.74, 1.0, 89)],
                "ILBERT": [(0.69, 0.95, 37)]},
    },
    "stacking": {
        "none": {"VAD": [(0.91, 0.8, 511), (0.98, 0.9, 895)], "SSD": [(0.91, 0.5, 456), (0.98, 1.0, 843)],
                 "VCA": [(0.84, 0.6, 530), (1.0, 0.4, 763)]},
        "pre": {"VAD+DT": [(0.82, 0.8, 290), (0.91, 0.9, 473)], "VAD+C": [(0.75, 0.8, 232), (0.84, 0.9, 365)],
                "SSD+DT": [(0.82, 0.8, 283), (0.89, 1.0, 443)], "SSD+C": [(0.75, 0.8, 223), (0.84, 1.0, 347)],
                "VCA+DT": [(0.75, 0.5, 306), (0.91, 1.0, 419)], "VCA+C": [(0.66, 0.6, 233), (0.84, 0.8, 315)]},
    },
}


def _paper_markdown(task: str, part: str) -> str:
    columns = PAPER[task][part]
    base = {"VAD": "vad", "SSD": "ssd", "VCA": "vca"}
    header, cells = [""], {"N_cs": [], "N_sbb": [], "N_nbt": []}
    for label, values in columns.items():
        for i, (ncs, nsbb, nnbt) in enumerate(values):
            selector = base.get(label.split("+")[0])
            header.append(f"{label} {PAPER_THRESHOLDS[selector][i]:g}" if selector else f"{label} multiple")
            cells["N_cs"].append(f"{ncs:.2f}")
            cells["N_sbb"].append(f"{nsbb:.2f}")
            cells["N_nbt"].append(f"{nnbt:.0f}")
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join(["---"] + ["---:"] * (len(header) - 1)) + "|"]
    lines += [f"| {row} | " + " | ".join(values) + " |" for row, values in cells.items()]
    return "\n".join(lines)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path(__file__).resolve().parents[1] / "docs" / "results.md")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    started = time.perf_counter()
    sections: list[str] = []
    timing: list[str] = []
    with tempfile.TemporaryDirectory() as tmp:
        for task in ("trash", "stacking"):
            definition = get_task(task)
            from bt_learner_ros.simulation.demonstrations import simulate_dataset

            simulate_dataset(task, Path(tmp) / task, seed=args.seed)
            dataset = read_dataset(Path(tmp) / task)
            samples = [d.n_samples for d in dataset.demonstrations]
            t0 = time.perf_counter()
            sweep = threshold_sweep(dataset, seed=args.seed, progress=False)
            t1 = time.perf_counter()
            grid = evaluate(dataset, grid_methods(), seed=args.seed, progress=False)
            t2 = time.perf_counter()
            timing.append(f"{task}: sweep {t1 - t0:.0f} s, grid with execution {t2 - t1:.0f} s")
            jitter = (dataset.task.extra.get("jitter") or {}) if dataset.task else {}
            lines = [f"## {task.capitalize()}", "",
                     f"{len(dataset.participants())} participants x {definition.demos} demonstrations, "
                     f"{len(definition.feature_names)} features, {len(definition.necessary_conditions)} necessary "
                     f"conditions, {sum(samples) / len(samples):.0f} samples per demonstration on average "
                     f"(30 Hz); jittering {jitter.get('copies', 0)} copies x {jitter.get('sigma', 0)} m.", "",
                     "### Threshold sweep (no pre-selection, no execution)", ""]
            for selector in ("vad", "ssd", "vca"):
                lines += [f"**{selector.upper()}**", "",
                          markdown_table([m for m in sweep.methods if m.method.selector == selector]), ""]
            for (title, methods), part in zip(paper_tables(grid), ("none", "pre")):
                lines += [f"### {title}", "", "Ours:", "", markdown_table(methods), "", "The paper's:", "",
                          _paper_markdown(task, part), ""]
            sections.append("\n".join(lines))
    chosen = "\n".join(
        f"| {s.upper()} | {THRESHOLDS[s][0]:g} | {THRESHOLDS[s][1]:g} | {PAPER_THRESHOLDS[s][0]:g} | "
        f"{PAPER_THRESHOLDS[s][1]:g} |" for s in ("vad", "ssd", "vca"))
    page = f"""# Results on simulated demonstrations

Regenerate with `scripts/with_env.sh python scripts/make_results.py` (seed {args.seed}; it took
{time.perf_counter() - started:.0f} s). The datasets are simulated
(`bt-learn simulate`, see `bt_learner_ros/simulation/`), the method is `bt_learner_ros/learning/`, the
numbers come from `bt-learn evaluate --grid` (`bt_learner_ros/evaluation/`).

- **N_cs**: share of the necessary conditions (task.yaml) found, mean over participants.
- **N_sbb**: share of participants whose tree was built.
- **N_nbt**: tree nodes, mean over built trees.
- **exec / exec+p** (ours, not in the paper): share of participants whose tree reached the goal in the
  simulated world (`bt_learner_ros.simulation.world`), undisturbed / with the carried object knocked
  out of the hand (or the placed one moved away) half-way; an unbuilt tree counts as a failure. The
  world starts in the participant's first demonstrated scene and the robot's skills end where that
  participant's demonstrations end each action (`skill_geometry`).

## Thresholds

The selectors compare variances of features in metres (m^2). The paper's thresholds fit its own
feature scales: on ours, VAD 0.025 m^2 (a standard deviation of 16 cm) admits every feature. The
sweeps below show how N_cs, N_sbb and N_nbt move with the threshold; we chose, per selector, a
*restrictive* threshold where N_cs first reaches about 0.9 (fewer conditions, smaller trees) and a
*permissive* one ten times larger, where N_cs is about 1 and trees are larger -- the two roles the
paper's columns play.

| selector | our restrictive | our permissive | paper restrictive | paper permissive |
|---|---:|---:|---:|---:|
{chosen}

(VCA selects a feature when M < VWD - VAD: a more negative M is the permissive one.)

{chr(10).join(sections)}
## What moves, and why

- Static distractors (a mug, a box, a book, a lamp) give 15 (trash) or 9 (stacking) distances that
  never change: their variance is marker noise only, so every variance-based selector takes them as
  conditions of every action at every threshold. They hold from the start and no action achieves
  them, so backchaining keeps them in `conditions.json` but leaves them out of the tree (*scene
  conditions*, `report.json`); without that (`LearnConfig(check_scene_conditions=True)`) they make up
  most of N_nbt and stop the robot as soon as anything is moved.
- The trees include *recovery expansions* (a bare condition that an earlier action achieves gets that
  action, at most doubling the tree): they let a tree redo an action when the world undoes its effect
  (exec+p), and they count in N_nbt.
- Builds fail (rarely on trash; on stacking N_sbb stays below the paper's at the restrictive
  thresholds) on conditions no demonstrated action achieves: a hand-to-
  distractor or object-to-distractor component that happens to be consistent at one phase
  (``d_hand_book`` as a pre-condition, ``dz_cube1_cube3`` before cube3 is carried), and on cycles;
  see ``reason`` per participant in ``evaluation.json``. Two last resorts of the backchaining
  (``bt_learner_ros.learning.backchain``) turn many of these into trees: a condition that already held when
  the action whose post-condition it is started (the hand high over the table after the last
  placement) is given that action; a condition that no post-condition holds (a hand-to-distractor
  offset selected as a pre-condition of the drop, not as a post-condition of the carry just before)
  is given the action that moved it into range in the demonstrations; both are tried too when every
  regular achiever is already being expanded on the branch (a cycle). Without them, trash with VAD
  1e-4 builds for 3 of 19 participants instead of 19, stacking with VAD 1e-3 for 5 of 10 instead of 9.
- Lower thresholds miss the necessary conditions whose values depend on participant style (pre-grasp
  height, carry height, where the object is released): N_cs falls; higher ones admit hand-to-distractor
  features that vary with the start poses, and trees grow (the paper's N_cs vs N_nbt trade-off).
- Pre-selection (DT, correlation) shrinks the trees, at a price in N_cs -- correlation most, as in the
  paper.
- Execution fails mostly on conditions that do not generalise (a start-pose-dependent range, the
  hand's retreat pose in the goal, a hand-to-distractor range that the robot's skill misses by a
  millimetre): smaller trees with the necessary conditions execute best. Wider range margins are no
  cure: 1 and 2 cm instead of 5 mm lower trash's exec (VAD 1e-3: 0.74, 0.58, 0.37) while stacking's
  barely moves (0.60, 0.60, 0.70).

Timing: {"; ".join(timing)}.
"""
    atomic_write_text(args.out, page)
    print(f"wrote {args.out} in {time.perf_counter() - started:.0f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
