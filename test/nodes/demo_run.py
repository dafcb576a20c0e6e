"""What a run of ``python -m bt_learner_ros.demo`` printed, and the outcome checks the demo tests share.

The demo's processes share the machine with whatever else runs, so the tests assert the outcome (the
goal reached, every demonstrated action run, the recovery after the perturbation, in an order that a
backchained tree allows), never an exact sequence of actions or a frame rate: under load a skill may be
restarted once more, or a tick may come a frame later, and the outcome is still right.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

# The time the robot gets to reach the goal, and the bound of the whole demo process. They only bound
# a hang: on this 2-core machine shared with other work (load average 11-20), the features-only demo
# took 34-41 s in all and the one through the camera 35-60 s.
TIME_LIMIT_S = 240.0
PROCESS_TIMEOUT_S = 420.0


def run_demo(out: Path, *args: str, replay_speed: float = 4.0) -> tuple[subprocess.CompletedProcess[str], str]:
    """Run the demo into ``out``, the demonstrations replayed ``replay_speed`` times faster than they were
    made; returns the finished process and the tail of every node's log."""
    result = subprocess.run(
        [sys.executable, "-m", "bt_learner_ros.demo", "--out", str(out), "--replay-speed", f"{replay_speed:g}",
         "--time-limit", f"{TIME_LIMIT_S:g}", *args],
        capture_output=True, text=True, timeout=PROCESS_TIMEOUT_S)
    logs = "\n".join(f"--- {p.name}\n{p.read_text()[-3000:]}" for p in sorted((out / "logs").glob("*.log")))
    return result, logs


def actions_run(lines: list[str]) -> list[str]:
    """The actions the executor started, in order, from the demo's ``actions run: A -> B -> ...`` line."""
    ran = next(line for line in lines if line.strip().startswith("actions run:")).split(":", 1)[1]
    return [a.strip() for a in ran.split("->") if a.strip()]


def demonstrated_actions(learned: Path) -> list[str]:
    """The demonstrated actions, in demonstrated order, from the learner's ``report.json``."""
    return list(json.loads((learned / "report.json").read_text(encoding="utf-8"))["actions"])


def check_recovered_run(actions: list[str], demonstrated: list[str]) -> list[str]:
    """Check a run of a sequential task that was disturbed once and recovered; returns the run up to and
    including the first start of the last demonstrated action (the one that achieves the goal).

    In that part of the run, as a backchained tree of a sequential task allows it:
    - the first action is the first demonstrated one (nothing else holds its pre-conditions at the start);
    - no action skips ahead: each action's demonstrated predecessor ran before it (an action's
      pre-conditions are what the one before it achieves); going back is allowed (a recovery, or the
      tree reacting to what it perceives), and so is going on from there to an effect that still holds;
    - at least one step goes back (the disturbance undid an effect, and the tree went back to redo it);
    - every demonstrated action ran.
    """
    assert demonstrated and set(actions) <= set(demonstrated), (actions, demonstrated)
    last = demonstrated[-1]
    assert last in actions, f"the goal's achiever {last} never ran: {actions}"
    run = actions[:actions.index(last) + 1]
    index = [demonstrated.index(a) for a in run]
    assert index[0] == 0, f"the run starts with {run[0]}, not with {demonstrated[0]}: {actions}"
    skips = [(run[k], run[k + 1]) for k in range(len(run) - 1)
             if index[k + 1] > 0 and demonstrated[index[k + 1] - 1] not in run[:k + 1]]
    assert not skips, f"the tree skipped ahead {skips}: {actions}"
    assert any(index[k + 1] < index[k] for k in range(len(run) - 1)), f"no recovery in {actions}"
    assert set(run) == set(demonstrated), f"not every demonstrated action ran: {actions}"
    return run
