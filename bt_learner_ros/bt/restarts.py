"""The one rule for a tree that cycles: one action started over and over without the root succeeding.

A reactive tree restarts an action when the world undoes what it did (a carried object knocked out of
the hand) and the tree recovers; it also restarts it for ever when no order of its actions makes the
goal hold (a reach and a carry that keep undoing each other, a goal range that the robot's skill never
reaches). Both look alike for a while; what tells them apart is how often. :class:`RestartCounter`
counts every start of every action (also a start whose skill fails at once: a carry with nothing in
the hand is half of a reach -> carry cycle) since the root last returned SUCCESS, and calls the tree
cycling once one action was started :data:`MAX_STARTS` times.

The same rule, with the same bound, serves the executor (:class:`~bt_learner_ros.bt.executor.TreeExecutor`:
its ``blocked`` status names the condition that keeps the tree from going on; the node goes on
ticking) and the evaluation's runs (:func:`~bt_learner_ros.simulation.harness.run_simulated`: the run
ends as a *livelock*, counted apart from other failures).
"""

from __future__ import annotations

from collections import Counter
from typing import Sequence

from bt_learner_ros.errors import ConfigError

MAX_STARTS = 32
"""Starts of one action without root SUCCESS after which a tree counts as cycling (:class:`RestartCounter`).

Measured across tasks and both skill styles (``benchmarks/bench_livelock_bound.py --style S --seed 21``:
the default learner on ``bt-learn simulate --seed 21``, every participant, 10 new scenes each, run
undisturbed and disturbed at a random moment of a random action, the bound lifted out of the way): a
reactive tree under marker noise restarts an action whose conditions flicker at a range boundary, and
tries a reach that fails at once while the hand is full, so a run that recovers from one disturbance and
succeeds may start one action many times. The most starts of one action in a successful run were, in
the descend style, 11 (trash), 14 (stacking) and 10 (tidy); in the lift style 23 (trash, one run of 358;
the next 17), 9 (stacking) and 10 (tidy). 32 keeps the margin of 40 % above the largest (23 x 1.4), so
no measured recovery is called a cycle (the earlier bound, 20, cut that lift-style trash run short). A
cycling tree is then named after about 3 s when an action fails at once on every tick (0.1 s per start
at 10 Hz), and after about 20 s when every start of the cycle is a reach of its minimum duration."""


class RestartCounter:
    """Counts the starts of each action since the root last returned SUCCESS (the module doc's rule).

    Args:
        max_starts: the bound, :data:`MAX_STARTS` unless measured otherwise; 0 = never cycling.
    """

    def __init__(self, max_starts: int = MAX_STARTS) -> None:
        if max_starts < 0:
            raise ConfigError(f"the bound on restarts must be >= 0 starts (0 = off), got {max_starts}")
        self.max_starts = max_starts
        self.starts: Counter[str] = Counter()
        self.recent: list[str] = []
        self.cycling = ""  # the action that reached the bound at the last observe, "" when none

    def observe(self, started: Sequence[str], succeeded: bool) -> str:
        """Count the actions ``started`` since the last call, then the root's outcome of this tick
        (``succeeded``: it returned SUCCESS, which clears the counts). Returns ``"<action> started <n>
        times without SUCCESS (<cycle>)"`` while one action has reached the bound, else ``""``."""
        self.starts.update(started)
        self.recent = (self.recent + list(started))[-4 * max(1, self.max_starts):]
        self.cycling = ""
        if succeeded:
            self.clear()
            return ""
        action, count = max(self.starts.items(), key=lambda item: item[1], default=("", 0))
        if not self.max_starts or count < self.max_starts:
            return ""
        self.cycling = action
        return f"{action} started {count} times without SUCCESS ({self.cycle()})"

    def clear(self) -> None:
        """Forget every start (the root succeeded, or a new tree is set)."""
        self.starts.clear()
        self.recent = []
        self.cycling = ""

    def cycle(self) -> str:
        """The shortest sequence of starts that the last ones repeat, ``A -> B -> A -> ...``."""
        recent = self.recent
        for period in range(1, len(recent) // 2 + 1):
            if recent[-period:] == recent[-2 * period:-period]:
                return " -> ".join(recent[-period:] + recent[-period:][:1]) + " -> ..."
        return " -> ".join(recent[-6:])
