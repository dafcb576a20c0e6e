"""Regenerate docs/results.md: simulated datasets, threshold sweeps, our Tables 1-4 next to the paper's.

    scripts/with_env.sh python scripts/make_results.py [--out docs/results.md] [--seed 0]
    scripts/with_env.sh python scripts/make_results.py --only camera [--seed 0] [--workers N]   (that section only)

Simulates the paper-sized datasets of both tasks, sweeps every selector's threshold, runs the whole
grid (with execution in new scenes of the simulated world, and in the demonstrated scene), runs the
default learner on every task in both skill styles (the headline), the same through the camera on a subset
(:func:`camera_section`) and writes the page. Takes a few minutes on 2 cores.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from bt_learner_ros.commands.evaluate import GRID_PAPER_SCENES
from bt_learner_ros.data.dataset import read_dataset
from bt_learner_ros.data.files import atomic_write_text
from bt_learner_ros.evaluation.methods import PAPER_THRESHOLDS, THRESHOLDS, default_method, grid_methods
from bt_learner_ros.evaluation.camera import CAMERA_PARTICIPANTS as DEFAULT_CAMERA_PARTICIPANTS
from bt_learner_ros.evaluation.camera import CAMERA_SCENES as DEFAULT_CAMERA_SCENES
from bt_learner_ros.evaluation.camera import evaluate_through_camera
from bt_learner_ros.evaluation.runner import MethodResult, evaluate, threshold_sweep
from bt_learner_ros.evaluation.tables import EXEC_NOTE, markdown_table, paper_tables
from bt_learner_ros.simulation.demonstrations import participant_name, simulate_dataset
from bt_learner_ros.simulation.scenes import N_SCENES
from bt_learner_ros.simulation.tasks import SKILL_STYLES, TASK_NAMES, get_task

HEADLINE_COLUMNS = ("N_cs", "N_sbb", "N_nbt", "N_cs tree", "distractors", "exec", "exec+p", "livelocks",
                    "livelocks+p", "replay loo", "skipped loo")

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


def _headline_row(task: str, style: str, m: MethodResult) -> str:
    """One row of the headline table: the default learner on ``task`` in skill style ``style``."""
    values = (f"{m.n_cs:.2f}", f"{m.n_sbb:.2f}", f"{m.n_nbt:.0f}", f"{m.n_cs_tree:.2f}", f"{m.distractors:.2f}",
              f"{m.exec_success:.2f}", f"{m.exec_success_perturbed:.2f}", f"{m.livelocks:.0f}",
              f"{m.livelocks_perturbed:.0f}", f"{m.replay_agreement:.2f}", f"{m.actions_skipped:.0f}")
    return f"| {task} | {style} | {len(m.participants)} | " + " | ".join(values) + " |"


def _default_in(task: str, style: str, folder: Path, seed: int) -> MethodResult:
    """Simulate ``task`` in ``style`` into ``folder`` and evaluate the default learner on it."""
    simulate_dataset(task, folder, seed=seed, skill_style=style)
    return evaluate(read_dataset(folder), [default_method()], seed=seed, progress=False).methods[0]


CAMERA_PARTICIPANTS = DEFAULT_CAMERA_PARTICIPANTS
"""Participants per task and style of the "Through the camera" section (the first ones): ``bt-learn evaluate
--camera``'s default, 4. Every frame of their demonstrations is rendered and perceived (about 10 ms a frame on a
quiet core; a stacking participant's six demonstrations are 2 700 frames), 6 datasets in all: about 8 minutes
on 2 cores. Two participants x two scenes, the earlier subset, showed stacking descend at 1.00 through the
camera where 4 x 4 showed 0.75 (one participant's tree stuck in every scene)."""
CAMERA_SCENES = DEFAULT_CAMERA_SCENES
"""New scenes per participant of that section (each run undisturbed and perturbed, every tick perceived): 4."""
CAMERA_COLUMNS = ("participants", "scenes", "N_cs", "N_nbt", "exec", "exec+p", "livelocks", "livelocks+p")


def _camera_cells(m: MethodResult) -> str:
    return " | ".join((f"{m.n_cs:.2f}", f"{m.n_nbt:.0f}", f"{m.exec_success:.2f}", f"{m.exec_success_perturbed:.2f}",
                       f"{m.livelocks:.0f}", f"{m.livelocks_perturbed:.0f}"))


def camera_section(seed: int, folder: Path, participants: int = CAMERA_PARTICIPANTS,
                   scenes: int = CAMERA_SCENES, workers: int | None = None) -> tuple[str, str]:
    """The "Through the camera" section (Markdown) and its timing: ``bt-learn evaluate --camera`` on every task
    in both skill styles, the first ``participants`` x ``scenes`` new scenes, exact features beside."""
    t0 = time.perf_counter()
    names = [participant_name(p) for p in range(participants)]
    rows = []
    for style in SKILL_STYLES:
        for task in TASK_NAMES:
            root = folder / f"camera-{task}-{style}"
            simulate_dataset(task, root, participants=participants, seed=seed, skill_style=style)
            exact, camera = evaluate_through_camera(read_dataset(root), participants=names, n_scenes=scenes,
                                                    seed=seed, workers=workers, progress=False).methods
            rows.append(f"| {task} | {style} | {', '.join(names)} | {scenes} | {_camera_cells(exact)} | "
                        f"{_camera_cells(camera)} |")
    header = " | ".join(CAMERA_COLUMNS[:2] + tuple(f"{c} exact" for c in CAMERA_COLUMNS[2:])
                        + tuple(f"{c} camera" for c in CAMERA_COLUMNS[2:]))
    text = f"""## Through the camera (default learner, a subset)

`bt-learn evaluate DATASET --camera` (`bt_learner_ros/evaluation/camera.py`): every frame of a participant's
demonstrations is rendered by the simulated webcam (`config/sim_camera.yaml`, the markers of
`config/sim_markers_<task>.yaml` where their object frames put them; blur, noise, JPEG, the hand hiding what
it passes over) and perceived by the real pipeline (OpenCV ArUco, the pose checks, the occlusion hold); the
default learner learns from these perceived demonstrations, and its tree runs in new scenes (the headline's
protocol: same scenes, disturbances and success rule) with its conditions ticking on perceived features,
every tick rendered and perceived. Beside it, *exact*: the same default learner on the exact-feature
recordings of the same participants, run in the same scenes. For time, {participants} participants x
{scenes} new scenes per task and style (each run undisturbed and perturbed), seed {seed}; more with
`bt-learn evaluate DATASET --camera --participants ... --scenes N`.

| task | style | {header} |
|---|---|---|---:|{"---:|" * (2 * (len(CAMERA_COLUMNS) - 2))}
{chr(10).join(rows)}
"""
    return text, f"through the camera, {len(rows)} datasets: {time.perf_counter() - t0:.0f} s"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path(__file__).resolve().parents[1] / "docs" / "results.md")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--only", choices=("camera",), default=None,
                        help="print only this section (no page written): camera = 'Through the camera'")
    parser.add_argument("--workers", type=int, default=None, help="processes of --only camera (default: up to 2)")
    args = parser.parse_args()
    started = time.perf_counter()
    if args.only == "camera":
        with tempfile.TemporaryDirectory() as tmp:
            text, took = camera_section(args.seed, Path(tmp), workers=args.workers)
        print(text)
        print(f"Timing: {took}.")
        return 0
    sections: list[str] = []
    headline: dict[tuple[str, str], MethodResult] = {}
    timing: list[str] = []
    with tempfile.TemporaryDirectory() as tmp:
        for task in ("trash", "stacking"):
            definition = get_task(task)
            simulate_dataset(task, Path(tmp) / task, seed=args.seed)
            dataset = read_dataset(Path(tmp) / task)
            samples = [d.n_samples for d in dataset.demonstrations]
            t0 = time.perf_counter()
            sweep = threshold_sweep(dataset, seed=args.seed, progress=False)
            t1 = time.perf_counter()
            grid = evaluate(dataset, grid_methods(), seed=args.seed, paper_scenes=GRID_PAPER_SCENES, progress=False)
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
            tables = paper_tables(grid)
            default = [m for m in grid.methods if not m.method.paper]
            headline[(task, "descend")] = default[0]
            paper_parts = [(title, methods) for title, methods in tables if all(m.method.paper for m in methods)]
            for (title, methods), part in zip(paper_parts, ("none", "pre")):
                lines += [f"### {title}", "", "Ours (the paper's steps):", "", markdown_table(methods), "",
                          "The paper's:", "", _paper_markdown(task, part), ""]
            agreement = [p for m in grid.methods for p in m.participants if p.engine_runs]
            runs = sum(p.engine_runs for p in agreement)
            agree = sum(p.engine_agree for p in agreement)
            lines += [f"py_trees and BehaviorTree.CPP: the same outcome in {agree} of {runs} runs executed in both.",
                      ""]
            sections.append("\n".join(lines))
        # the tidy-up task (not in the paper): the order varies; the default only, mixed vs one order
        tidy_rows = []
        t0 = time.perf_counter()
        for label, fixed in (("mixed orders", False), ("one order", True)):
            folder = Path(tmp) / f"tidy-{'fixed' if fixed else 'mixed'}"
            simulate_dataset("tidy", folder, seed=args.seed, fixed_order=fixed)
            tidy = evaluate(read_dataset(folder), [default_method()], seed=args.seed, progress=False)
            m = tidy.methods[0]
            if not fixed:
                headline[("tidy", "descend")] = m
            tidy_rows.append(f"| {label} | {m.n_cs:.2f} | {m.n_sbb:.2f} | {m.n_nbt:.0f} | {m.n_cs_tree:.2f} | "
                             f"{m.distractors:.2f} | {m.exec_success:.2f} | {m.exec_success_perturbed:.2f} |")
        timing.append(f"tidy: {time.perf_counter() - t0:.0f} s")
        tidy_definition = get_task("tidy")
        # the other skill style(s), every task: the default learner only
        for style in SKILL_STYLES[1:]:
            t0 = time.perf_counter()
            for task in TASK_NAMES:
                headline[(task, style)] = _default_in(task, style, Path(tmp) / f"{task}-{style}", args.seed)
            timing.append(f"{style} style, 3 tasks: {time.perf_counter() - t0:.0f} s")
        camera_text, camera_timing = camera_section(args.seed, Path(tmp))
        timing.append(camera_timing)
    headline_rows = "\n".join(_headline_row(task, style, headline[(task, style)])
                               for style in SKILL_STYLES for task in TASK_NAMES)
    chosen = "\n".join(
        f"| {s.upper()} | {THRESHOLDS[s][0]:g} | {THRESHOLDS[s][1]:g} | {PAPER_THRESHOLDS[s][0]:g} | "
        f"{PAPER_THRESHOLDS[s][1]:g} |" for s in ("vad", "ssd", "vca"))
    page = f"""# Results on simulated demonstrations

Regenerate with `scripts/with_env.sh python scripts/make_results.py` (seed {args.seed}; it took
{time.perf_counter() - started:.0f} s). The datasets are simulated
(`bt-learn simulate`, see `bt_learner_ros/simulation/`), the method is `bt_learner_ros/learning/`, the
numbers come from `bt-learn evaluate --grid` (`bt_learner_ros/evaluation/`).

## Headline: the default learner in new scenes

What `bt-learn learn DEMOS --out DIR` does with no options (VAD on the `task` pre-selection with the
automatic threshold, tolerant ranges, the goal without the hand's retreat, invariant re-checks; see
docs/method.md), learned from each participant's demonstrations and run in
{N_SCENES} new scenes per participant, each once undisturbed and once perturbed (the paper's columns
below: {GRID_PAPER_SCENES} new scenes per participant, for time) -- every task in both skill styles
(`bt-learn simulate --style`): `descend`, the reach ends above the object and the grasp descends and
closes (the paper's recordings); `lift`, the reach ends at the grasp pose and the grasp closes the hand and
lifts the object, so the hand's offset to the object does not change during the grasp (tidy: mixed
orders).

| task | style | participants | {" | ".join(HEADLINE_COLUMNS)} |
|---|---|---:|{"---:|" * len(HEADLINE_COLUMNS)}
{headline_rows}

- **N_cs**: share of the necessary conditions (task.yaml) found, mean over participants; **N_cs tree**:
  the same, counting only the conditions the built tree checks (a post-condition counts where the tree checks
  its feature on the value that action leaves it at: achieved by running it, checked bare after it ran, or
  re-checked by the goal; `evaluation/metrics.py`, `in_tree_score`). The necessary conditions are the paper's
  in the `descend` style (trash 13, stacking 44, tidy 26). In the `lift` style a grasp's necessary
  post-condition is what that grasp changes, the object's height over the table it lay on
  (`dz_table_<object>`), instead of the hand's distance and height to the object: the reach already ends
  at the grasp pose, so no demonstration of that style can show those two as the grasp's effect (trash
  12, stacking 42, tidy 24; `bt_learner_ros/simulation/tasks.py`, `_held`). The learner shows the lift
  against the trashcan or another cube instead, which stand on the same table (the support group's
  representative, `learning/relevance.py`, rule 4, which gives the measurement against the table), so
  the lift-style N_cs and N_cs tree miss that one condition per grasp.
- **N_sbb**: share of participants whose tree was built. **N_nbt**: tree nodes, mean over built trees.
- **distractors**: share of the tree's condition leaves that involve an object the task does not use.
- **replay loo**: each demonstration replayed on the tree learned from the participant's others (no world,
  no skills: at each sample, the action the tree would run), the share of an action's samples at which
  it runs the person's action, the lowest over the actions; **skipped loo**: the action segments of the
  demonstrations left out that those trees skip, over all participants (`bt-learn check`,
  `bt_learner_ros/learning/replay.py`).
- {EXEC_NOTE}.

## Thresholds of the paper's columns

The selectors compare variances of features in metres (m^2). The paper's thresholds fit its own
feature scales: on ours, VAD 0.025 m^2 (a standard deviation of 16 cm) admits every feature. The
sweeps below show how N_cs, N_sbb and N_nbt move with the threshold; we chose, per selector, a
*restrictive* threshold (fewer conditions, smaller trees, most trees still built) and a *permissive*
one (N_cs about 1, larger trees) -- the two roles the paper's columns play. The default learner needs
neither: it chooses its threshold from the data (`bt_learner_ros.learning.selection.auto_threshold`).

| selector | our restrictive | our permissive | paper restrictive | paper permissive |
|---|---:|---:|---:|---:|
{chosen}

(VCA selects a feature when M < VWD - VAD: a more negative M is the permissive one.) The paper's
columns run with the paper's steps only (`LearnConfig.as_in_paper()`: min/max ranges plus 5 mm, the goal
= every post-condition of the last action, a pre-condition in range throughout its action re-checked);
they share the fixes of steps that degenerated (SSD's K_max from the real demonstrations, not the
jittered copies; pre-selection and ranges from the recorded demonstrations; backchaining's recovery
subtrees never merge a condition checked once with one re-checked every tick).

{chr(10).join(sections)}
{camera_text}
## Tidy-up: the order varies (not in the paper)

A paper ball goes into the trashcan and a cup into a bin, in either order: each pair of a participant's
demonstrations shows both orders ({tidy_definition.participants} participants x {tidy_definition.demos}
demonstrations, {len(tidy_definition.feature_names)} features, {len(tidy_definition.necessary_conditions)}
necessary conditions). Each action's conditions are learned from all its instances, the goal is the
last actions' post-conditions that hold at the end of every demonstration, and backchaining orders the
actions from their conditions. The default learner, {N_SCENES} new scenes per participant
(`bt-learn simulate --task tidy [--fixed-order]`, then `bt-learn evaluate DATASET --selector vad`):

| demonstrations | N_cs | N_sbb | N_nbt | N_cs tree | distractors | exec | exec+p |
|---|---:|---:|---:|---:|---:|---:|---:|
{chr(10).join(tidy_rows)}

Mixed orders teach the task as well as one order does: each action's conditions are kept to the objects
it touches (`LearnConfig.scope_conditions`), so a relation that holds in both orders by coincidence (the
hand's distance to the other object before a drop) does not become a pre-condition that halts a carry;
without that scoping, mixed-order trees executed in 52 % of new scenes against 66 % from one order. A
condition that different actions make true in different demonstrations (the height difference of the
two resting objects) is recognised as an artefact of the order and left out
(`report.json: order_dependent_preconditions`). With one order every participant's tree is built:
where the reach to the cup ends just outside the range of the hand's distance that the carry needs,
backchaining takes the grasp, whose effect lies in that range, rather than re-running the reach (which
led one participant's plan into a cycle, and made another's mixed-order tree skip the grasp).

## What moves, and why

- **Distractors.** Variance-based selectors take every feature that is consistent across
  demonstrations, and a moving object's relation to a static object the task never uses is as
  consistent as its relation to the container it is carried to. The paper's columns therefore check the
  trash's offset to a lamp or a mug (the *distractors* row: half of their conditions) and fail when the
  lamp stands elsewhere: their *exec* in new scenes is near 0, while in the demonstrated scene (*exec
  demo*) most succeed. The default's `task` pre-selection keeps only the objects the demonstrations
  touch (`bt_learner_ros.learning.relevance`): no condition on a distractor is left.
- **Ranges.** Three demonstrations by one person are tighter than the difference between that person
  and a robot's skill; the default widens each range to the tolerance interval of the demonstrations
  and to half the distance between the feature's two objects, but only as far as the range still
  excludes the states before the action that achieves it (`bt_learner_ros.learning.ranges`).
- **Goal.** The last action's post-conditions include where the person's hand went afterwards; the
  default's goal leaves the hand's offsets out (and keeps "the hand has let go" only when the last
  action does nothing else).
- **Re-checks.** A pre-condition that the person's motion happened to keep in range (the hand's height
  over a cube during a carry) halts a robot whose arc is higher; the default re-checks only invariants
  of the action (the held object stays in the hand).
- **Where the default still fails** (see `failures` per participant in `evaluation.json`): a relation
  between the hand and the target that is consistent in one participant's three demonstrations only
  because the object happened to start in similar places (its range then excludes a new start), and,
  on stacking, a few livelocks between recovery subtrees.

Timing: {"; ".join(timing)}.
"""
    atomic_write_text(args.out, page)
    print(f"wrote {args.out} in {time.perf_counter() - started:.0f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
