"""``bt-learn check``: the learned tree replayed on its demonstrations, before any robot moves.

``bt-learn check OUT_DIR [--demos DEMOS_DIR] [--bound B] [--no-leave-one-out]`` ticks ``OUT_DIR/tree.xml``
against the features of every demonstration ``report.json`` lists (``--demos`` overrides) and prints,
per action, the share of the person's samples at which the tree runs the person's action and in how
many demonstrations it would skip it (:mod:`bt_learner_ros.learning.replay`). Then, with three
demonstrations or more, the same with each demonstration left out: learned from the others with the
configuration ``report.json`` recorded, replayed on the one left out -- how the tree does on a new
demonstration.

Exit 0 when no action is skipped and every action's agreement is at least the bound
(:data:`~bt_learner_ros.learning.replay.AGREEMENT_BOUND`, 0.90) in both; 1 otherwise, or when
``OUT_DIR`` has no tree (not built), with one line on stderr saying why; 2 on bad input (a missing
folder or ``report.json``, a file that does not parse), one line naming the file.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from bt_learner_ros.bt.tree import count_nodes, from_xml
from bt_learner_ros.learning.corrections import REPORT_FILE, CorrectionError, config_from_report, report_demonstrations
from bt_learner_ros.learning.learned_files import read_json
from bt_learner_ros.learning.replay import AGREEMENT_BOUND, Replay, leave_one_out, replay_recorded

HELP = "replay the learned tree on its demonstrations (and leaving each out): agreement and skipped actions"
EXIT_FAILED = 1


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("out_dir", type=Path, metavar="OUT_DIR", help="a folder written by bt-learn learn or build")
    parser.add_argument("--demos", type=Path, default=None, metavar="DEMOS_DIR",
                        help="the demonstrations (default: the files report.json lists)")
    parser.add_argument("--bound", type=float, default=AGREEMENT_BOUND,
                        help=f"least agreement per action that passes (default {AGREEMENT_BOUND:g})")
    parser.add_argument("--no-leave-one-out", action="store_true",
                        help="replay the tree of OUT_DIR only (leaving one out learns once per demonstration)")


def _read_report(out: Path) -> dict:
    if not out.is_dir():
        raise CorrectionError(f"{out}: no such folder (check a folder written by bt-learn learn)")
    path = out / REPORT_FILE
    if not path.exists():
        raise CorrectionError(f"{path}: no such file (check a folder written by bt-learn learn)")
    report = read_json(path)
    if not isinstance(report, dict):
        raise CorrectionError(f"{path}: expected an object, got {type(report).__name__}")
    return report


def _failures(replayed: Replay, bound: float, what: str) -> list[str]:
    """Why ``replayed`` does not pass, one short phrase per reason."""
    found = []
    skipped = replayed.skipped()
    if skipped:
        actions = list(dict.fromkeys(a for _, a, _ in skipped))
        found.append(f"{', '.join(actions)} skipped in {len(skipped)} segment(s) ({what})")
    low = [(a, v) for a, v in replayed.agreement().items() if v < bound]
    if low:
        found.append(", ".join(f"{a} agreement {v:.2f}" for a, v in low) + f" < {bound:g} ({what})")
    if replayed.not_built():
        found.append(f"no tree without {', '.join(d for d, _ in replayed.not_built())} ({what})")
    return found


def _print(title: str, replayed: Replay) -> None:
    print(title)
    for line in replayed.table():
        print("  " + line)
    for demonstration, action, at in replayed.skipped():
        print(f"  skipped: {action} in {demonstration} (the person started it at {at:.2f} s)")
    for demonstration, samples, first in replayed.early_success():
        print(f"  early success: {demonstration}, the root returns SUCCESS from {first:.2f} s "
              f"({samples} samples before the last action)")
    for demonstration, reason in replayed.not_built():
        print(f"  no tree without {demonstration}: {reason}")


def run(args: argparse.Namespace) -> int:
    out = Path(args.out_dir)
    report = _read_report(out)
    where = str(out / REPORT_FILE)
    if not 0.0 <= args.bound <= 1.0:
        raise CorrectionError(f"--bound: expected a share in [0, 1], got {args.bound:g}")
    tree_path = out / "tree.xml"
    if not tree_path.is_file():
        reason = report.get("reason") or "no tree.xml"
        print(f"bt-learn check: {out} has no tree to check (not built: {reason})", file=sys.stderr)
        return EXIT_FAILED
    try:
        tree = from_xml(tree_path.read_text())
    except (OSError, UnicodeDecodeError) as err:
        raise CorrectionError(f"{tree_path}: cannot be read: {err}") from None
    config = config_from_report(report, where)
    demos = report_demonstrations(report, out, Path(args.demos) if args.demos else None, where)
    actions = [a for a in report.get("actions") or [] if isinstance(a, str)]
    mine = replay_recorded(tree, demos, actions)
    _print(f"the tree of {out} ({count_nodes(tree)} nodes) replayed on its {len(demos)} demonstrations:", mine)
    failures = _failures(mine, args.bound, "replay")
    if not args.no_leave_one_out:
        left = leave_one_out(demos, config, actions)
        if left is None:
            print(f"leave one out: needs at least 3 demonstrations, {out} has {len(demos)}")
        else:
            _print(f"leave one out: each demonstration replayed on the tree learned from the other "
                   f"{len(demos) - 1} ({left.seconds:.1f} s):", left)
            failures += _failures(left, args.bound, "leave one out")
    if failures:
        print(f"bt-learn check: {'; '.join(failures)}", file=sys.stderr)
        return EXIT_FAILED
    print(f"check passed: no action skipped, every action's agreement >= {args.bound:g}")
    return 0
