"""The ``bt-learn`` command (see the README and DESIGN.md for the contract of each sub-command).

Each sub-command lives in ``bt_learner_ros.commands.<name>`` and provides ``HELP`` (one line),
``add_arguments(parser)`` and ``run(args) -> int``. Bad input ends the command with exit status 2 and
one line on stderr that names the problem.
"""

from __future__ import annotations

import argparse
import importlib
import importlib.util
import sys
from typing import Sequence

from bt_learner_ros.errors import BtLearnerError

# In the order the help lists them; a sub-command is offered once its module exists.
SUBCOMMANDS = ("learn", "build", "edit", "check", "plot", "run", "simulate", "evaluate", "perceive", "calibrate")
EXIT_BAD_INPUT = 2


def _available() -> list[str]:
    return [n for n in SUBCOMMANDS if importlib.util.find_spec(f"bt_learner_ros.commands.{n}") is not None]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="bt-learn",
        description="Learn Behavior Trees from human demonstrations (pre-selection, condition selection, "
        "backchaining).",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in _available():
        module = importlib.import_module(f"bt_learner_ros.commands.{name}")
        command = sub.add_parser(name, help=module.HELP, description=module.HELP)
        module.add_arguments(command)
        command.set_defaults(_run=module.run)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args._run(args))
    except BtLearnerError as err:
        print(f"bt-learn {args.command}: error: {err}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print(f"bt-learn {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
