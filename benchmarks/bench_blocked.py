"""What naming the blocking condition costs the executor: tick rate of a stuck 1000-node tree.

The tree of ``bench_executor.py`` with every condition failing and no skill able to run, ticked by
:class:`bt_learner_ros.bt.executor.TreeExecutor` with a stuck timeout that never fires and with one
that has fired (every tick then looks for the blocking condition).

    scripts/with_env.sh python benchmarks/bench_blocked.py [--nodes 1000] [--seconds 3]
"""

from __future__ import annotations

import argparse
import time

from bench_executor import backchained_tree

from bt_learner_ros.bt.behaviours import SkillState
from bt_learner_ros.bt.executor import TreeExecutor
from bt_learner_ros.bt.tree import Condition, count_nodes, iter_nodes


class _FailingSkills:
    def start(self, action: str) -> None: ...

    def poll(self, action: str) -> SkillState:
        return SkillState.FAILED

    def cancel(self, action: str) -> None: ...


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--nodes", type=int, default=1000)
    parser.add_argument("--seconds", type=float, default=3.0)
    args = parser.parse_args()
    tree = backchained_tree(args.nodes)
    features = {n.feature: 5.0 for n in iter_nodes(tree) if isinstance(n, Condition)}  # every condition fails
    for label, timeout in (("not stuck", 1e9), ("stuck", 1e-6)):
        clock = [0.0]
        executor = TreeExecutor(_FailingSkills(), feature_timeout_s=1e9, clock=lambda c=clock: c[0],
                                stuck_timeout_s=timeout)
        executor.set_tree(tree)
        executor.features.update(features, 0.0)
        executor.tick(0.0)
        clock[0] = 1.0
        ticks, start = 0, time.perf_counter()
        while time.perf_counter() - start < args.seconds:
            report = executor.tick()
            ticks += 1
        rate = ticks / (time.perf_counter() - start)
        print(f"{count_nodes(tree)} nodes, {label}: {rate:.0f} ticks/s  {report.blocked or '(nothing blocked)'}")


if __name__ == "__main__":
    main()
