"""``bt-learn edit``: correct learned conditions and rebuild the tree, recording each edit.

``bt-learn edit OUT_DIR [--drop ACTION:pre|post:FEATURE] [--widen ACTION:pre|post:FEATURE:MM]
[--add ACTION:pre|post:FEATURE:MIN:MAX] [--forbid-object NAME] [--demos DEMOS_DIR]``: every option may
be repeated; the edits apply in the order given (see :mod:`bt_learner_ros.learning.corrections`). ``MM`` is
millimetres on each side, ``MIN``/``MAX`` metres. Edits ``OUT_DIR/conditions.json``, rebuilds
``tree.xml`` and records each edit in ``report.json`` under ``edits``. Exit 0 when rebuilt; 2 with one
line naming the edit and the problem, nothing written.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from bt_learner_ros.errors import BtLearnerError
from bt_learner_ros.learning.corrections import correct, edit_from_option

HELP = "correct learned conditions (drop, widen, add, forbid an object) and rebuild the tree"


class _Collect(argparse.Action):
    """Keeps every edit option, in command-line order, as (kind, value)."""

    def __call__(self, parser: argparse.ArgumentParser, namespace: argparse.Namespace, values: object,
                 option_string: str | None = None) -> None:
        edits = list(getattr(namespace, "edits", None) or [])
        edits.append((self.dest, str(values)))
        namespace.edits = edits


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("out_dir", type=Path, metavar="OUT_DIR", help="a folder written by bt-learn learn or build")
    parser.add_argument("--drop", dest="drop", action=_Collect, metavar="ACTION:pre|post:FEATURE",
                        help="remove a condition")
    parser.add_argument("--widen", dest="widen", action=_Collect, metavar="ACTION:pre|post:FEATURE:MM",
                        help="widen a range by MM millimetres on each side (negative narrows)")
    parser.add_argument("--add", dest="add", action=_Collect, metavar="ACTION:pre|post:FEATURE:MIN:MAX",
                        help="add a condition (or replace its range), MIN and MAX in metres")
    parser.add_argument("--forbid-object", dest="forbid-object", action=_Collect, metavar="NAME",
                        help="remove every condition on a feature of object NAME, of every action")
    parser.add_argument("--demos", type=Path, default=None, metavar="DEMOS_DIR",
                        help="the demonstrations (default: the files report.json lists)")
    parser.set_defaults(edits=[])


def run(args: argparse.Namespace) -> int:
    if not args.edits:
        raise BtLearnerError(f"{args.out_dir}: no edit given (--drop, --widen, --add or --forbid-object)")
    edits = [edit_from_option(kind, value) for kind, value in args.edits]
    rebuilt = correct(args.out_dir, edits, args.demos)
    for entry in rebuilt.report["edits"][-len(edits):]:
        changes = "; ".join(entry["changes"][:3]) or "nothing to change"
        if len(entry["changes"]) > 3:
            changes += f"; ... ({len(entry['changes'])} conditions in all, listed in report.json)"
        print(f"{entry['edit']}: {changes}")
    result = rebuilt.result
    print(f"rebuilt a tree of {result.n_nodes} nodes (plan {' > '.join(result.plan)}) -> {args.out_dir}")
    return 0
