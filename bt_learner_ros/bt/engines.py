"""The engines a tree runs in, behind one small interface: a *ticker*.

A ticker is a tree loaded in one engine, its leaves bound to a feature source (``Callable[[str], float]``,
metres, NaN when unknown) and a :class:`~bt_learner_ros.bt.behaviours.SkillRunner`:

- ``tick() -> str`` ticks the root exactly once and returns its status, ``SUCCESS``, ``FAILURE`` or
  ``RUNNING``;
- ``halt()`` stops every running node; the skills of running ``RunAction`` leaves are cancelled.

One adapter module per engine, the same leaf semantics in both (``FeatureInRange``: SUCCESS iff the
live value is known and lies in ``[min, max]``; ``RunAction``: starts its skill when first ticked and
polls it in the same tick, so a skill that fails at start fails that tick; halted, it cancels the skill):

- ``py_trees`` (:mod:`bt_learner_ros.bt.py_trees_engine`): the executor node's library, the tree model
  built by :func:`bt_learner_ros.bt.behaviours.build`;
- ``btcpp`` (:mod:`bt_learner_ros.bt.btcpp_engine`): BehaviorTree.CPP v4 through ``behaviortreepy``, the
  exported XML as a BehaviorTree.CPP user loads it. ``behaviortreepy`` is imported only when a BT.CPP
  ticker is made; without it :func:`make_ticker` and :func:`require_engine` raise :class:`EngineError`
  with the one line that says what to install.

Who uses them: the evaluation's execution runs (:func:`bt_learner_ros.simulation.harness.run_simulated`,
``engine=``), ``bt-learn run --engine`` and the tests.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol

from bt_learner_ros.errors import ConfigError, EngineError

if TYPE_CHECKING:  # importing the engines module pulls in neither engine (the CLI reads ENGINES)
    from bt_learner_ros.bt.behaviours import FeatureSource, SkillRunner
    from bt_learner_ros.bt.tree import Node

ENGINES: tuple[str, ...] = ("py_trees", "btcpp")
"""The engine names, as ``bt-learn run --engine`` and :func:`~bt_learner_ros.simulation.scenes.run_scene` take them."""
SUCCESS, FAILURE, RUNNING = "SUCCESS", "FAILURE", "RUNNING"
"""What :meth:`Ticker.tick` returns."""


class Ticker(Protocol):
    """A tree loaded in an engine, its leaves bound to a feature source and a skill runner."""

    def tick(self) -> str:
        """Tick the root once; ``SUCCESS``, ``FAILURE`` or ``RUNNING``."""

    def halt(self) -> None:
        """Stop every running node (running skills are cancelled)."""


def _check_engine(engine: str) -> None:
    if engine not in ENGINES:
        raise ConfigError(f"unknown engine {engine!r}; expected one of {', '.join(ENGINES)}")


def require_engine(engine: str) -> None:
    """Raise :class:`EngineError` (one line: what to install) when ``engine`` cannot run here, and
    :class:`ConfigError` when it is not one of :data:`ENGINES`; front ends call it before long work."""
    _check_engine(engine)
    if engine == "btcpp":
        from bt_learner_ros.bt.btcpp_engine import import_behaviortreepy

        import_behaviortreepy()


def make_ticker(engine: str, tree: Node | str, features: FeatureSource, skills: SkillRunner) -> Ticker:
    """``tree`` (a model node, or BT.CPP v4 XML) loaded in ``engine`` (:data:`ENGINES`), its conditions
    reading ``features`` and its actions driving ``skills``.

    Raises:
        ConfigError: an unknown engine.
        EngineError: ``btcpp`` without the behaviortreepy package.
        InvalidTreeError: XML that is not a tree of the contract.
    """
    _check_engine(engine)
    if engine == "py_trees":
        from bt_learner_ros.bt.py_trees_engine import PyTreesTicker

        return PyTreesTicker(tree, features, skills)
    from bt_learner_ros.bt.btcpp_engine import BtcppTicker

    return BtcppTicker(tree, features, skills)


__all__ = ["ENGINES", "SUCCESS", "FAILURE", "RUNNING", "EngineError", "Ticker", "make_ticker", "require_engine"]
