"""The execution harness of the evaluation: a tree ticked against a :class:`~.world.World` in simulated time.

This is not a second executor: the executor node's :class:`~bt_learner_ros.bt.executor.TreeExecutor`
ticks on the wall clock against live features (staleness, tree swaps, status). Here the world's clock
advances exactly ``1 / tick_hz`` simulated seconds per tick, so a run is deterministic and much faster
than real time -- what :mod:`bt_learner_ros.evaluation.runner` needs for its execution-success rows. The
tree runs in either engine of :mod:`bt_learner_ros.bt.engines` (py_trees, or BehaviorTree.CPP on the
exported XML), its leaves bound to the world (a feature source and a skill runner).

The run protocol of :func:`run_simulated`:

- **each tick**: perturb when due, tick the tree once, judge, then advance the world by ``1 / tick_hz`` s.
  A perturbation is due at simulated ``perturb_at`` seconds, on ``perturb_on`` (:data:`TRIGGERS`:
  ``carry``, ``placed``), or when a ``disturbance`` at a moment of one action says so
  (:class:`~.scenes.Disturbance`); when the tree returns SUCCESS while one is still pending, it is done
  then and the run goes on.
- **success** (:data:`SUCCESS_RULES`): ``tree`` (default, DESIGN.md's contract) -- the run ends the first
  time the root returns SUCCESS (after the perturbation), and succeeds iff the world's goal holds at that
  moment (objects still falling, e.g. a cube released 2 mm above its support, are let land first, for at
  most :data:`SETTLE_SECONDS`); ``goal`` -- the run succeeds as soon as the goal holds at any tick after
  the perturbation, whatever the tree returns (the laxer rule of the "demonstrated scene" figures).
  Like the executor node, a tick that returns FAILURE does not end the run (the tree is ticked again at
  its rate: a reactive tree often fails for a tick while an object falls).
- **failure**: the run ends at the time limit; early as a *livelock* when one action has been started
  :data:`LIVELOCK_STARTS` times without the root returning SUCCESS in between (:class:`LivelockDetector`;
  ``livelock`` is set in the result, so that livelocks are counted apart); or when it is stuck: for
  :data:`STUCK_SECONDS` of consecutive ticks the tree returns SUCCESS or FAILURE, no skill runs, nothing
  falls, nothing moves and no skill starts. (One such tick is not enough: a tree with memory nodes, or a
  skill that ends at once because the hand is already there, fails for a tick and goes on at the next.)

Simulated time only advances in :meth:`~.world.World.step`; nothing here sleeps.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Sequence

import numpy as np

from bt_learner_ros.bt.engines import RUNNING, SUCCESS, make_ticker
from bt_learner_ros.bt.restarts import MAX_STARTS, RestartCounter
from bt_learner_ros.bt.tree import Node
from bt_learner_ros.errors import ConfigError
from bt_learner_ros.simulation.world import PERTURBATIONS, World

if TYPE_CHECKING:  # pragma: no cover
    from bt_learner_ros.simulation.scenes import Disturbance

TRIGGERS: tuple[str, ...] = ("carry", "placed")
"""When :func:`run_simulated` perturbs without a time: ``carry`` -- the first tick an object is held and lifted
more than :data:`~.world.LIFTED` above where it would rest; ``placed`` -- the first tick a goal relation holds."""
SUCCESS_RULES: tuple[str, ...] = ("tree", "goal")
"""``tree``: a run succeeds when the root first returns SUCCESS and the goal holds then (DESIGN.md's
contract); ``goal``: when the goal holds at any tick, whatever the tree returns (the earlier, laxer rule)."""
LIVELOCK_STARTS = MAX_STARTS
"""Starts of one action without root SUCCESS after which a run is a livelock: the executor's bound,
:data:`~bt_learner_ros.bt.restarts.MAX_STARTS` (see there for its measurement). Here the run ends; the
executor node reports the tree as blocked and goes on ticking."""
SETTLE_SECONDS = 0.5  # s the world may take, without ticks, for falling objects to land before a SUCCESS is judged
STUCK_SECONDS = 1.0  # s of idle ticks (no skill, no motion, the tree not RUNNING) after which a run is stuck


@dataclass
class ExecutionResult:
    """The outcome of :func:`run_simulated`.

    Attributes:
        success: the goal held (after the perturbation, when one was requested) within the time limit.
        time: simulated seconds at the end of the run.
        actions: the actions started, in order (repeats included).
        ticks: how many times the tree was ticked.
        reason: why the run ended (``goal reached``, ``time limit ...``, ``stuck: ...``, ``livelock: ...``).
        perturbation: what the perturbation did, ``""`` when there was none.
        livelock: the run ended as a livelock (:class:`LivelockDetector`), not as another failure.
    """

    success: bool
    time: float
    actions: list[str] = field(default_factory=list)
    ticks: int = 0
    reason: str = ""
    perturbation: str = ""
    livelock: bool = False


class LivelockDetector(RestartCounter):
    """Tells a tree that cycles (reach -> carry -> reach -> carry ...) from one that recovers: the
    executor's rule (:class:`~bt_learner_ros.bt.restarts.RestartCounter`), its reason prefixed ``livelock:``.

    Args:
        max_starts: the bound, :data:`LIVELOCK_STARTS` (see there for its derivation).
    """

    def __init__(self, max_starts: int) -> None:
        if max_starts < 1:
            raise ConfigError(f"the livelock bound must be >= 1 start, got {max_starts}")
        super().__init__(max_starts)

    def observe(self, started: Sequence[str], root: str) -> str:  # type: ignore[override]
        """Count the actions ``started`` since the last call, then the root's status of this tick;
        returns ``"livelock: ..."`` once one action reached the bound, else ``""``."""
        reason = super().observe(started, root == SUCCESS)
        return f"livelock: {reason}" if reason else ""


def run_simulated(tree: Node, world: World, time_limit: float | None = None, tick_hz: float = 10.0,
                  perturb_at: float | None = None, perturb_kind: str = "default", perturb_on: str | None = None,
                  success_rule: str = "tree", engine: str = "py_trees",
                  disturbance: Disturbance | None = None) -> ExecutionResult:
    """Tick ``tree`` against ``world`` in simulated time until the run is decided (the protocol: module doc).

    Args:
        tree: the tree to run (model nodes of :mod:`bt_learner_ros.bt.tree`).
        world: the world; it is advanced in place.
        time_limit: simulated seconds; default: the task's ``time_limit`` (plus ``perturb_at``, or plus
            the same again when a perturbation is triggered by an event).
        tick_hz: tick rate, Hz.
        perturb_at: when to perturb, simulated seconds; None = never (unless ``perturb_on``).
        perturb_kind: see :meth:`World.perturb`.
        perturb_on: perturb on this event (:data:`TRIGGERS`) instead of (or before) ``perturb_at``.
        success_rule: ``tree`` or ``goal`` (:data:`SUCCESS_RULES`).
        engine: ``py_trees`` or ``btcpp`` (:data:`~bt_learner_ros.bt.engines.ENGINES`; BehaviorTree.CPP
            runs the tree's exported XML).
        disturbance: instead of ``perturb_*``, a disturbance at a moment of one action
            (:class:`~.scenes.Disturbance`: ``due(world)`` says when, ``apply(world)`` does it).
    """
    _check_arguments(tick_hz, perturb_kind, perturb_on, success_rule)
    limit = _time_limit(world, time_limit, perturb_at, perturb_on is not None or disturbance is not None)
    ticker = make_ticker(engine, tree, world.feature, world)
    result = ExecutionResult(success=False, time=world.time)
    first_action = len(world.started)
    pending = perturb_at is not None or perturb_on is not None or disturbance is not None
    dt = 1.0 / tick_hz
    stuck_ticks, idle_ticks = max(2, math.ceil(STUCK_SECONDS * tick_hz)), 0
    livelock = LivelockDetector(LIVELOCK_STARTS)

    def perturb() -> str:
        return disturbance.apply(world) if disturbance is not None else world.perturb(perturb_kind)

    try:
        while True:
            if pending and ((disturbance is not None and disturbance.due(world))
                            or _perturbation_due(world, perturb_at, perturb_on, success_rule)):
                result.perturbation, pending = perturb(), False
            before, n_started = world.positions.copy(), len(world.started)
            status = ticker.tick()
            result.ticks += 1
            if success_rule == "tree" and status == SUCCESS:
                if pending:  # done before the perturbation came: perturb now and go on
                    result.perturbation, pending = perturb(), False
                    status = ticker.tick()
                    result.ticks += 1
                if status == SUCCESS:
                    _judge_success(world, dt, result)
                    break
            if success_rule == "goal" and not pending and world.goal_reached():
                result.success, result.reason = True, "goal reached"
                break
            result.reason = _limit_reached(world, limit, status)
            if result.reason:
                break
            cycling = livelock.observe(world.started[n_started:], status)
            if cycling:
                result.reason, result.livelock = cycling, True
                break
            world.step(dt)
            idle = (status != RUNNING and not pending and world.idle() and len(world.started) == n_started
                    and np.allclose(before, world.positions, atol=1e-9))
            idle_ticks = idle_ticks + 1 if idle else 0
            if idle_ticks >= stuck_ticks:
                result.reason = f"stuck: the tree returns {status} and nothing moves for {STUCK_SECONDS:g} s"
                break
    finally:
        ticker.halt()
    result.time = world.time
    result.actions = world.started[first_action:]
    return result


def _check_arguments(tick_hz: float, perturb_kind: str, perturb_on: str | None, success_rule: str) -> None:
    """:class:`ConfigError` naming the first bad argument of :func:`run_simulated`."""
    if tick_hz <= 0:
        raise ConfigError(f"tick_hz must be > 0, got {tick_hz}")
    if perturb_kind not in PERTURBATIONS:
        raise ConfigError(f"unknown perturbation {perturb_kind!r}; expected one of {', '.join(PERTURBATIONS)}")
    if perturb_on is not None and perturb_on not in TRIGGERS:
        raise ConfigError(f"unknown perturbation trigger {perturb_on!r}; expected one of {', '.join(TRIGGERS)}")
    if success_rule not in SUCCESS_RULES:
        raise ConfigError(f"unknown success rule {success_rule!r}; expected one of {', '.join(SUCCESS_RULES)}")


def _time_limit(world: World, time_limit: float | None, perturb_at: float | None, on_event: bool) -> float:
    """The run's limit, simulated seconds: ``time_limit``, else the task's (see :func:`run_simulated`;
    ``on_event``: the perturbation waits for an event, a trigger or a disturbance's moment)."""
    if time_limit is not None:
        return time_limit
    if on_event:
        return 2.0 * world.task.time_limit
    return world.task.time_limit + (perturb_at or 0.0)


def _perturbation_due(world: World, perturb_at: float | None, perturb_on: str | None, success_rule: str) -> bool:
    """The pending perturbation is due now: its time came, its trigger holds, or (``goal`` rule) the goal
    holds before it came."""
    if perturb_at is not None and world.time >= perturb_at:
        return True
    if perturb_on == "carry" and world.carrying():
        return True
    if perturb_on == "placed" and world.placed():
        return True
    return success_rule == "goal" and world.goal_reached()


def _judge_success(world: World, dt: float, result: ExecutionResult) -> None:
    """The root returned SUCCESS: let falling objects land (at most :data:`SETTLE_SECONDS`, in steps of
    ``dt`` seconds), then the run succeeds iff the goal holds."""
    settle = 0.0  # an object released a few mm above its support is still falling: let it land
    while world.falling and settle < SETTLE_SECONDS:
        world.step(dt)
        settle += dt
    result.success = world.goal_reached()
    result.reason = "goal reached" if result.success else "the tree returned SUCCESS but the goal does not hold"


def _limit_reached(world: World, limit: float, status: str) -> str:
    """Why the run ends without success at this tick (the time limit), ``""`` when it goes on."""
    if world.time >= limit:
        return f"time limit ({limit:.0f} s), last tick {status}"
    return ""
