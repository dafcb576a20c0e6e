"""``bt-learn plot``: pictures of what was learned, next to ``tree.xml``.

``bt-learn plot OUT_DIR [--action ACTION ...] [--demos DEMOS_DIR] [--to DIR]`` writes, for every action
(or the ``--action`` ones),
``conditions_<action>.png`` (each selected pre-/post-condition's feature over the aligned
demonstrations, mm, the learned range as a band, the phases shaded) and ``criteria_<action>.png``
(every candidate's VAD/SSD/VCA value against the threshold, the conditions marked), ``tree.png``
(the tree, no Graphviz needed) and ``replay_<participant>_<demo>.png`` per demonstration (the person's
action and the tree's choice over time, as ``bt-learn check`` replays it). The demonstrations are the
files ``report.json`` lists (``--demos`` overrides). Exit 0, or 2 with one line naming the file and the problem.
"""

from __future__ import annotations

import argparse
from pathlib import Path

HELP = "draw the learned conditions, the selection criteria, the tree and its replay as PNGs (matplotlib)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("out_dir", type=Path, metavar="OUT_DIR", help="a folder written by bt-learn learn or build")
    parser.add_argument("--demos", type=Path, default=None, metavar="DEMOS_DIR",
                        help="the demonstrations (default: the files report.json lists)")
    parser.add_argument("--to", type=Path, default=None, metavar="DIR", help="where to write (default OUT_DIR)")
    parser.add_argument("--action", action="append", default=None, metavar="ACTION",
                        help="draw only this action's pictures (repeatable; default all; large figures take seconds)")


def run(args: argparse.Namespace) -> int:
    from bt_learner_ros.learning.plots import write_plots  # matplotlib only when drawing

    written = write_plots(args.out_dir, args.demos, args.to, actions=args.action)
    print(f"wrote {len(written.files)} pictures to {args.to or args.out_dir}: "
          + ", ".join(p.name for p in written.files))
    return 0
