"""``bt-learn evaluate DATASET``: learn per participant, score N_cs / N_sbb / N_nbt, run the trees, print
the paper's tables and write ``evaluation.json`` and ``evaluation.md``.

Default: our default learner (what ``bt-learn learn`` does with no options), the paper's Table 1/2
columns (VAD, SSD, VCA at our restrictive and permissive thresholds, no pre-selection) and the baseline,
with execution in new scenes of the simulated world (10 per participant, undisturbed and perturbed;
see :mod:`bt_learner_ros.simulation.scenes`; ``--disturbances``) in the skill style the dataset's
``task.yaml`` names (``bt-learn simulate --style``) and, secondary, in the participant's demonstrated scene.
``--camera``: the default learner through the simulated webcam against exact features, on the same
participants and new scenes (:mod:`bt_learner_ros.evaluation.camera`; a simulated dataset; every frame
rendered and perceived: 10-30 ms a frame, 1 000 to 2 800 frames of demonstrations per participant).
``--grid``: the whole grid of Tables 1-4 (3 selectors x 2 thresholds x {none, DT, correlation}) plus
the baseline and the default. ``--sweep``: every selector over a range of thresholds.

Execution compares the engines on the first ``--btcpp-scenes`` scenes (default 1): BehaviorTree.CPP needs
the ``behaviortreepy`` package. Without it the command stops before any work with one line saying what
to install (exit 2); ``--btcpp-scenes 0`` (or ``--no-execute``) runs without it.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from bt_learner_ros.errors import ConfigError, EngineError, OutputError
from bt_learner_ros.evaluation.methods import THRESHOLDS

GRID_PAPER_SCENES = 3
"""New scenes per participant for the paper's columns of ``--grid`` (the default learner's: 10)."""
HELP = "learn per participant and print the paper's tables (N_cs, N_sbb, N_nbt, execution success)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("dataset", type=Path, help="dataset folder with task.yaml (e.g. from bt-learn simulate)")
    parser.add_argument("--out", type=Path, default=None,
                        help="folder for evaluation.json and evaluation.md (default: DATASET/evaluation)")
    mode = parser.add_mutually_exclusive_group()
    mode.add_argument("--grid", action="store_true",
                      help="the whole grid of Tables 1-4: 3 selectors x 2 thresholds x {none, dt, corr} + baseline")
    mode.add_argument("--sweep", action="store_true", help="sweep every selector's threshold (no execution)")
    mode.add_argument("--camera", action="store_true",
                      help="the default learner through the simulated webcam (demonstrations rendered and perceived, "
                           "trees ticking on perceived features) beside exact features, same participants and "
                           "scenes (default: the first 4 participants x 4 scenes; a simulated dataset)")
    parser.add_argument("--camera-file", type=Path, default=None,
                        help="--camera: the webcam's camera_info YAML (default config/sim_camera.yaml)")
    parser.add_argument("--markers-file", type=Path, default=None,
                        help="--camera: the markers YAML (default config/sim_markers_<task>.yaml)")
    parser.add_argument("--selector", choices=("vad", "ssd", "vca", "baseline"), action="append", default=None,
                        help="only these selectors (repeatable)")
    parser.add_argument("--preselect", choices=("none", "dt", "corr"), default="none",
                        help="pre-selection for the default table and the sweep (default none)")
    parser.add_argument("--thresholds", default="",
                        help="our thresholds as 'vad=R,P;ssd=R,P;vca=R,P' (restrictive, permissive; metres^2)")
    parser.add_argument("--no-execute", action="store_true", help="do not run the trees in the simulated world")
    parser.add_argument("--scenes", type=int, default=None,
                        help="new scenes per participant, each run undisturbed and perturbed (default 10)")
    parser.add_argument("--paper-scenes", type=int, default=None,
                        help="new scenes per participant for the paper's columns (default: --scenes; with --grid 3)")
    parser.add_argument("--btcpp-scenes", type=int, default=1,
                        help="of those, how many also run in BehaviorTree.CPP to compare engines (default 1)")
    parser.add_argument("--disturbances", choices=("random", "fixed"), default="random",
                        help="the perturbed runs: one disturbance at a random moment of a random action (default) "
                             "or the four fixed kinds cycled over the scenes (the earlier protocol)")
    parser.add_argument("--participants", nargs="+", default=None, help="only these participants")
    parser.add_argument("--jitter-copies", type=int, default=None,
                        help="jittering augmentation copies per demonstration (default: task.yaml's hint)")
    parser.add_argument("--jitter-sigma", type=float, default=None, help="jittering noise, metres")
    parser.add_argument("--n-p", type=int, default=None, help="phase length N_p, samples")
    parser.add_argument("--window", type=int, default=None, help="VCA window, samples")
    parser.add_argument("--seed", type=int, default=0, help="seed of jittering, decision tree and world")
    parser.add_argument("--workers", type=int, default=None, help="processes (default: up to 2)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def run(args: argparse.Namespace) -> int:
    from bt_learner_ros.data.dataset import read_dataset
    from bt_learner_ros.evaluation.methods import Method, default_method, grid_methods, paper_methods
    from bt_learner_ros.evaluation.runner import evaluate, threshold_sweep
    from bt_learner_ros.evaluation.tables import format_evaluation, format_table, write_evaluation

    out = args.out if args.out is not None else args.dataset / "evaluation"
    if out.exists() and not out.is_dir():  # before minutes of evaluation, not after
        raise OutputError(f"{out}: exists and is not a folder; expected an output folder")
    dataset = read_dataset(args.dataset)
    thresholds = parse_thresholds(args.thresholds)
    if not (args.sweep or args.no_execute or args.camera) and args.btcpp_scenes > 0:
        require_btcpp()
    common = dict(participants=args.participants, jitter_copies=args.jitter_copies, jitter_sigma=args.jitter_sigma,
                  n_p=args.n_p, window=args.window, seed=args.seed, workers=args.workers,
                  progress=not args.no_progress)
    selectors = args.selector
    if args.camera:
        evaluation = _through_the_camera(args, dataset, common)
        text = format_evaluation(evaluation)
    elif args.sweep:
        chosen = [s for s in (selectors or ["vad", "ssd", "vca"]) if s != "baseline"]
        if not chosen:
            raise ConfigError("--sweep needs at least one of the selectors vad, ssd, vca")
        evaluation = threshold_sweep(dataset, chosen, preselect=args.preselect, **common)
        text = "\n\n".join(format_table([m for m in evaluation.methods if m.method.selector == s],
                                        f"{evaluation.task}: {s.upper()} threshold sweep") for s in chosen)
    else:
        if args.grid:
            methods = grid_methods(thresholds)
        else:
            methods = [default_method()] + paper_methods(args.preselect, thresholds) + [Method("baseline")]
        if selectors:
            methods = [m for m in methods if m.selector in selectors]
        paper_scenes = args.paper_scenes
        if paper_scenes is None and args.grid:
            paper_scenes = GRID_PAPER_SCENES
        evaluation = evaluate(dataset, methods, execute=not args.no_execute, n_scenes=args.scenes,
                              paper_scenes=paper_scenes, btcpp_scenes=args.btcpp_scenes,
                              disturbances=args.disturbances, **common)
        text = format_evaluation(evaluation)
    json_path, md_path = write_evaluation(evaluation, out)
    print(text)
    print(f"\nwrote {json_path} and {md_path}", file=sys.stderr)
    return 0


def _through_the_camera(args: argparse.Namespace, dataset, common: dict):  # noqa: ANN001, ANN202
    """``--camera``: :func:`~bt_learner_ros.evaluation.camera.evaluate_through_camera` (the camera files
    read before any work)."""
    from bt_learner_ros.evaluation.camera import CAMERA_SCENES, evaluate_through_camera, load_setup

    if args.no_execute or args.selector:
        raise ConfigError("--camera runs the default learner's trees: no --no-execute, no --selector")
    if dataset.task is None:
        raise ConfigError(f"{args.dataset}: no task.yaml; --camera needs a simulated dataset")
    setup = load_setup(dataset.task.name, args.camera_file, args.markers_file)
    return evaluate_through_camera(dataset, setup, participants=common["participants"],
                                   n_scenes=CAMERA_SCENES if args.scenes is None else args.scenes,
                                   seed=common["seed"], workers=common["workers"], disturbances=args.disturbances,
                                   progress=common["progress"])


def require_btcpp() -> None:
    """:class:`EngineError` (one line: what to install, or how to run without it) when BehaviorTree.CPP
    cannot run here -- before minutes of evaluation, not after."""
    from bt_learner_ros.bt.engines import require_engine

    try:
        require_engine("btcpp")
    except EngineError as err:
        raise EngineError(f"{err} (or --btcpp-scenes 0 to run py_trees only)") from err


def parse_thresholds(text: str) -> dict[str, tuple[float, float]]:
    """``vad=2e-5,3e-4;ssd=...`` -> {selector: (restrictive, permissive)}, the others from :data:`THRESHOLDS`."""
    thresholds = dict(THRESHOLDS)
    for part in filter(None, (p.strip() for p in text.split(";"))):
        name, _, values = part.partition("=")
        name = name.strip()
        if name not in THRESHOLDS:
            raise ConfigError(f"thresholds: unknown selector {name!r}; expected one of {', '.join(THRESHOLDS)}")
        try:
            low, high = (float(v) for v in values.split(","))
        except ValueError as err:
            raise ConfigError(f"thresholds: expected {name}=RESTRICTIVE,PERMISSIVE, got {part!r}") from err
        thresholds[name] = (low, high)
    return thresholds
