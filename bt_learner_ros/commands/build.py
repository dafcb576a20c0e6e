"""``bt-learn build``: a Behavior Tree from a conditions file a person edited (backchaining alone).

``bt-learn build CONDITIONS.json --out DIR [--demos DEMOS_DIR]`` reads the conditions (the JSON of
``conditions.json``), takes the demonstrations and configuration from the ``report.json`` next to it
(``--demos`` overrides the demonstrations), and writes ``DIR/tree.xml``, ``DIR/conditions.json`` and
``DIR/report.json`` (with the edits so far and this build recorded under ``edits``). Exit 0 when the
tree was built; 2 with one line naming the file, the entry and the problem otherwise (unknown action
or feature, min > max, a range that is not two numbers, an empty goal, a tree that cannot be built).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from bt_learner_ros.learning.corrections import build_conditions_file

HELP = "build a Behavior Tree from an edited conditions.json (backchaining alone, no re-learning)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("conditions", type=Path, metavar="CONDITIONS.json", help="the (edited) conditions file")
    parser.add_argument("--out", type=Path, required=True, metavar="DIR", help="where to write the outputs")
    parser.add_argument("--demos", type=Path, default=None, metavar="DEMOS_DIR",
                        help="the demonstrations (default: the files report.json next to CONDITIONS.json lists)")


def run(args: argparse.Namespace) -> int:
    rebuilt = build_conditions_file(args.conditions, args.out, args.demos)
    result = rebuilt.result
    print(f"built a tree of {result.n_nodes} nodes from {args.conditions} "
          f"({len(result.features_selected)} features in conditions, plan {' > '.join(result.plan)}) -> {args.out}")
    return 0
