"""``bt-learn learn``: learn action conditions and a Behavior Tree from demonstrations.

``bt-learn learn DEMOS_DIR [--selector {vad,ssd,vca,baseline}] [--threshold X]
[--preselect {task,none,dt,corr}] --out OUT_DIR`` writes ``OUT_DIR/tree.xml`` (when built),
``OUT_DIR/conditions.json`` and ``OUT_DIR/report.json``. Exit 0 when the tree was built, 1 with a
one-line reason on stderr when it could not be (the report is still written), 2 on bad input. With no
option it runs the default (:class:`~bt_learner_ros.learning.config.LearnConfig`): VAD on the ``task``
pre-selection with a threshold chosen from the data -- what a user on a new task runs.

When the tree was built it prints, and ``report.json`` records under ``replay``, the tree replayed on
its demonstrations and, with three demonstrations or more, each demonstration replayed on the tree
learned without it (:mod:`bt_learner_ros.learning.replay`; ``bt-learn check`` prints the whole table).
Leaving one out learns once more per demonstration; ``--no-leave-one-out`` skips it.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from bt_learner_ros.data.dataset import read_dataset
from bt_learner_ros.learning.config import (
    DEFAULT_JITTER_SIGMA,
    DEFAULT_MARGIN,
    DEFAULT_N_P,
    DEFAULT_WINDOW,
    PRESELECTORS,
    SELECTORS,
    LearnConfig,
    thresholds_help,
)
from bt_learner_ros.learning.pipeline import learn, write_outputs
from bt_learner_ros.learning.replay import leave_one_out

HELP = "learn action conditions and a Behavior Tree from demonstrations (tree.xml, conditions.json, report.json)"
EXIT_NOT_BUILT = 1


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("demos_dir", type=Path, metavar="DEMOS_DIR",
                        help="folder of demonstration CSVs (one participant's, typically)")
    default = LearnConfig()
    parser.add_argument("--selector", choices=SELECTORS, default=None,
                        help=f"condition selection (default {default.selector})")
    parser.add_argument("--threshold", type=float, default=None,
                        help="the selector's threshold M, m^2 (default: chosen from the data; where the data "
                             f"do not split, {thresholds_help()})")
    parser.add_argument("--preselect", choices=PRESELECTORS, default=None,
                        help=f"feature pre-selection (default {default.preselect}: the objects the demonstrations "
                             "interact with; none, dt and corr are the paper's)")
    parser.add_argument("--paper", action="store_true",
                        help="the paper's steps only: min/max ranges plus the margin, the goal = every "
                             "post-condition of the last action, pre-conditions in range re-checked (with "
                             "--preselect none|dt|corr and --threshold, the paper's method)")
    parser.add_argument("--out", type=Path, required=True, metavar="OUT_DIR", help="where to write the outputs")
    parser.add_argument("--n-p", type=int, default=None, help=f"phase length N_p, samples ({DEFAULT_N_P})")
    parser.add_argument("--window", type=int, default=None, help=f"VCA rolling window, samples ({DEFAULT_WINDOW})")
    parser.add_argument("--margin", type=float, default=None,
                        help=f"margin added to every range, metres ({DEFAULT_MARGIN})")
    parser.add_argument("--baseline-features", default=None, metavar="A,B,C",
                        help="the baseline's feature list (default: baseline_features of task.yaml)")
    parser.add_argument("--jitter-copies", type=int, default=None, help="jittering: noisy copies per demonstration")
    parser.add_argument("--jitter-sigma", type=float, default=None,
                        help=f"jittering noise, metres ({DEFAULT_JITTER_SIGMA})")
    parser.add_argument("--seed", type=int, default=None, help="seed of jittering and the decision tree (0)")
    parser.add_argument("--no-leave-one-out", action="store_true",
                        help="do not replay each demonstration on the tree learned without it (it learns once "
                             "more per demonstration)")


def run(args: argparse.Namespace) -> int:
    dataset = read_dataset(args.demos_dir)
    baseline = None
    if args.baseline_features:
        baseline = [f.strip() for f in args.baseline_features.split(",") if f.strip()]
    config = LearnConfig.from_options(task=dataset.task, selector=args.selector, threshold=args.threshold,
                                      preselect=args.preselect, n_p=args.n_p, window=args.window,
                                      margin=args.margin, baseline_features=baseline,
                                      jitter_copies=args.jitter_copies, jitter_sigma=args.jitter_sigma,
                                      seed=args.seed)
    if args.paper:
        config = config.as_in_paper()
    result = learn(dataset.demonstrations, config)
    if result.built and not args.no_leave_one_out:
        result.leave_one_out = leave_one_out(dataset.demonstrations, config, result.actions)
    write_outputs(result, args.out)
    if not result.built:
        print(f"bt-learn learn: tree not built: {result.reason}", file=sys.stderr)
        return EXIT_NOT_BUILT
    print(f"built a tree of {result.n_nodes} nodes from {len(dataset.demonstrations)} demonstrations "
          f"({len(result.features_selected)} features in conditions) in {result.seconds:.3f} s -> {args.out}")
    if result.replay is not None:
        print(f"replayed on its demonstrations: {result.replay.describe()}")
    if result.leave_one_out is not None:
        print(f"leaving each demonstration out: {result.leave_one_out.describe()} (bt-learn check {args.out})")
    return 0
