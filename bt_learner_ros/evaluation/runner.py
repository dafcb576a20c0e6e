"""Evaluation as in the paper's section 3, plus execution in the simulated world: running the methods.

For every method (condition selector, threshold, pre-selection -- or the ILBERT-style baseline with
its pre-defined features) and every participant of a dataset: learn from that participant's
demonstrations (:func:`bt_learner_ros.learning.pipeline.learn`), score N_cs against the necessary
conditions of ``task.yaml`` (:func:`bt_learner_ros.evaluation.metrics.necessary_condition_score`),
record whether a tree was built (N_sbb) and its size (N_nbt), N_cs in the tree and the share of the
tree's conditions on distractors -- and, when the dataset's task is one the simulation knows, run the
built tree:

- ``exec`` / ``exec+p`` (the headline): in ``n_scenes`` **new scenes** per participant, undisturbed and
  with a perturbation, with the robot's nominal skills, marker noise and occlusions, success = the tree
  returns SUCCESS and the goal holds (:mod:`bt_learner_ros.simulation.scenes`); the first
  ``btcpp_scenes`` scenes run in BehaviorTree.CPP too, and the outcomes of both engines are compared;
- ``exec demo`` / ``exec+p demo`` (secondary, the earlier protocol): once in the participant's own first
  demonstrated scene with skills ending where this participant's hand did
  (:func:`~bt_learner_ros.simulation.world.skill_geometry`), no noise, success = the goal held at some
  tick, with an object knocked away mid-task for ``+p``.

The methods (table columns) are :mod:`bt_learner_ros.evaluation.methods`; the tables made of the
results are :mod:`bt_learner_ros.evaluation.tables`. Jobs (method x participant) run in up to two
worker processes; :func:`threshold_sweep` runs every selector over a range of thresholds.
"""

from __future__ import annotations

import math
import multiprocessing
import os
import sys
import time
from dataclasses import asdict, dataclass, field, replace
from typing import TYPE_CHECKING, Callable, Iterable, Sequence

import numpy as np

from bt_learner_ros.data.dataset import DemonstrationSet
from bt_learner_ros.data.task import TaskSpec
from bt_learner_ros.errors import ConfigError, DatasetError, LearningError
from bt_learner_ros.evaluation.methods import SWEEP_THRESHOLDS, Method
from bt_learner_ros.learning.config import LearnConfig

if TYPE_CHECKING:  # pragma: no cover
    from bt_learner_ros.bt.tree import Node
    from bt_learner_ros.simulation.tasks import TaskDefinition
    from bt_learner_ros.simulation.world import World

PERTURB_FRACTION = 0.5  # demonstrated scene: perturb at this fraction of the undisturbed run's duration
DEFAULT_PERTURB_AT = {"trash": 2.5, "stacking": 5.0}  # s, when the undisturbed run failed
BTCPP_SCENES = 1
"""New scenes per participant also run in BehaviorTree.CPP (undisturbed and perturbed) to compare engines."""


@dataclass
class ParticipantResult:
    """One method on one participant.

    Attributes:
        participant: the participant's name.
        built: whether a tree was built.
        reason: why not ("" when built, or the learning error).
        n_cs: N_cs of this participant, in [0, 1] (NaN when learning raised).
        n_nodes: tree size (0 when not built).
        n_conditions: learned pre- plus post-conditions over all actions.
        learn_seconds: learning time, seconds.
        n_cs_tree: N_cs counting the necessary conditions the tree checks (NaN when learning raised).
        distractors: share of the tree's condition leaves on distractors (NaN: no tree or no list).
        threshold: the threshold used (chosen from the data for the default), None for the baseline.
        executed: whether the tree was run.
        success, success_perturbed: share of the new scenes in which it succeeded, undisturbed / perturbed
            (None = not run; 0 when no tree was built).
        failures: why runs in new scenes failed (the first few, ``kind: reason``).
        livelocks, livelocks_perturbed: runs in new scenes, undisturbed / perturbed, that ended as a
            livelock (an action started over and over without the tree succeeding,
            :class:`~bt_learner_ros.simulation.harness.LivelockDetector`), among the failures.
        engine_runs, engine_agree: runs executed in both py_trees and BehaviorTree.CPP, and how many of
            them had the same outcome.
        demo_success, demo_success_perturbed: the demonstrated-scene protocol's outcomes.
        replay_counts: our default only (:func:`~bt_learner_ros.learning.replay.leave_one_out`): per action,
            [samples at which the tree learned without a demonstration runs the person's action in it,
            samples of the action], summed over the demonstrations left out; empty when not computed.
        actions_skipped: our default only: segments of the demonstrations left out that the tree learned
            without them skips (None = not computed).
    """

    participant: str
    built: bool
    reason: str
    n_cs: float
    n_nodes: int
    n_conditions: int
    learn_seconds: float
    n_cs_tree: float = math.nan
    distractors: float = math.nan
    threshold: float | None = None
    executed: bool = False
    success: float | None = None
    success_perturbed: float | None = None
    failures: list[str] = field(default_factory=list)
    livelocks: int = 0
    livelocks_perturbed: int = 0
    engine_runs: int = 0
    engine_agree: int = 0
    demo_success: bool | None = None
    demo_success_perturbed: bool | None = None
    replay_counts: dict[str, list[int]] = field(default_factory=dict)
    actions_skipped: int | None = None


@dataclass
class MethodResult:
    """A method on every participant, and the paper's summary numbers."""

    method: Method
    participants: list[ParticipantResult]

    @property
    def n_cs(self) -> float:
        """N_cs averaged over participants (those where learning ran)."""
        values = [p.n_cs for p in self.participants if not math.isnan(p.n_cs)]
        return float(np.mean(values)) if values else math.nan

    @property
    def n_sbb(self) -> float:
        """Fraction of participants with a built tree."""
        return float(np.mean([p.built for p in self.participants])) if self.participants else math.nan

    @property
    def n_nbt(self) -> float:
        """Mean tree size over built trees (NaN when none was built)."""
        sizes = [p.n_nodes for p in self.participants if p.built]
        return float(np.mean(sizes)) if sizes else math.nan

    def _rate(self, attribute: str) -> float:
        """Execution success over all participants (an unbuilt tree counts as a failure); NaN if not run."""
        if not any(p.executed for p in self.participants):
            return math.nan
        values = [getattr(p, attribute) for p in self.participants]
        if all(v is None for v in values):
            return math.nan
        return float(np.mean([float(v or 0.0) for v in values]))

    def _mean(self, attribute: str) -> float:
        values = [getattr(p, attribute) for p in self.participants if not math.isnan(getattr(p, attribute))]
        return float(np.mean(values)) if values else math.nan

    @property
    def exec_success(self) -> float:
        """Share of new-scene runs that succeeded, undisturbed (mean over participants)."""
        return self._rate("success")

    @property
    def exec_success_perturbed(self) -> float:
        """Share of new-scene runs that succeeded with a perturbation (mean over participants)."""
        return self._rate("success_perturbed")

    def _count(self, attribute: str) -> float:
        """A count summed over the participants whose trees ran; NaN if none did."""
        ran = [p for p in self.participants if p.executed]
        return float(sum(getattr(p, attribute) for p in ran)) if ran else math.nan

    @property
    def livelocks(self) -> float:
        """Undisturbed runs in new scenes that ended as a livelock, over all participants (NaN: not run)."""
        return self._count("livelocks")

    @property
    def livelocks_perturbed(self) -> float:
        """Perturbed runs in new scenes that ended as a livelock, over all participants (NaN: not run)."""
        return self._count("livelocks_perturbed")

    @property
    def demo_success(self) -> float:
        """Share of participants whose tree reached the goal in the demonstrated scene (earlier protocol)."""
        return self._rate("demo_success")

    @property
    def demo_success_perturbed(self) -> float:
        return self._rate("demo_success_perturbed")

    @property
    def n_cs_tree(self) -> float:
        """N_cs counting only the necessary conditions in the tree, mean over participants."""
        return self._mean("n_cs_tree")

    @property
    def distractors(self) -> float:
        """Share of the trees' conditions on distractors, mean over built trees."""
        return self._mean("distractors")

    @property
    def engine_agreement(self) -> float:
        """Share of the runs executed in both engines with the same outcome (NaN when none was)."""
        runs = sum(p.engine_runs for p in self.participants)
        return sum(p.engine_agree for p in self.participants) / runs if runs else math.nan

    @property
    def learn_seconds(self) -> float:
        return float(np.mean([p.learn_seconds for p in self.participants])) if self.participants else 0.0

    @property
    def replay_agreement(self) -> float:
        """Leave one out: the lowest, over the actions, of the share of an action's samples (pooled over
        participants and the demonstrations left out) at which the tree runs it; NaN when not computed."""
        pooled: dict[str, list[int]] = {}
        for p in self.participants:
            for action, (agree, total) in p.replay_counts.items():
                counts = pooled.setdefault(action, [0, 0])
                counts[0] += agree
                counts[1] += total
        shares = [agree / total for agree, total in pooled.values() if total]
        return min(shares) if shares else math.nan

    @property
    def actions_skipped(self) -> float:
        """Leave one out: skipped action segments over all participants; NaN when not computed."""
        counted = [p.actions_skipped for p in self.participants if p.actions_skipped is not None]
        return float(sum(counted)) if counted else math.nan

    def summary(self) -> dict:
        """The numbers of one table column (JSON-ready; NaN -> None)."""
        def clean(x: float) -> float | None:
            return None if math.isnan(x) else round(x, 4)
        return {"label": self.method.label, "key": self.method.key, "selector": self.method.selector,
                "threshold": self.method.threshold, "preselect": self.method.preselect, "role": self.method.role,
                "N_cs": clean(self.n_cs), "N_sbb": clean(self.n_sbb), "N_nbt": clean(self.n_nbt),
                "N_cs_tree": clean(self.n_cs_tree), "distractors": clean(self.distractors),
                "exec": clean(self.exec_success), "exec_perturbed": clean(self.exec_success_perturbed),
                "livelocks": clean(self.livelocks), "livelocks_perturbed": clean(self.livelocks_perturbed),
                "exec_demo": clean(self.demo_success), "exec_perturbed_demo": clean(self.demo_success_perturbed),
                "engine_agreement": clean(self.engine_agreement),
                "replay_agreement_loo": clean(self.replay_agreement),
                "actions_skipped_loo": clean(self.actions_skipped),
                "learn_seconds": round(self.learn_seconds, 4)}


@dataclass
class Evaluation:
    """All methods on one dataset."""

    task: str
    dataset: str
    participants: list[str]
    methods: list[MethodResult]
    seconds: float
    settings: dict = field(default_factory=dict)

    def result(self, selector: str, preselect: str = "none", role: str = "") -> MethodResult | None:
        for m in self.methods:
            same = m.method.selector == selector and m.method.preselect == preselect
            if same and (not role or m.method.role == role):
                return m
        return None

    def to_json(self) -> dict:
        return {
            "task": self.task,
            "dataset": self.dataset,
            "participants": self.participants,
            "seconds": round(self.seconds, 3),
            "settings": self.settings,
            "methods": [{**m.summary(), "per_participant": [_no_nan(asdict(p)) for p in m.participants]}
                        for m in self.methods],
        }


def _no_nan(record: dict) -> dict:
    return {k: None if isinstance(v, float) and math.isnan(v) else v for k, v in record.items()}


# -- running -------------------------------------------------------------------------------------------

_WORKER: dict = {}


def _learn_config(method: Method) -> LearnConfig:
    """The evaluation's common configuration with the method's selector, threshold and pre-selection
    (and the paper's steps only, for the paper's methods)."""
    config = replace(_WORKER["config"], selector=method.selector, threshold=method.threshold,
                     preselect=method.preselect)
    return config.as_in_paper() if method.paper else config


def _participant_seed(seed: int, participant: str) -> int:
    return int(seed) * 1000 + sum((i + 1) * ord(c) for i, c in enumerate(participant))


def _run_one(method: Method, participant: str) -> ParticipantResult:
    """Learn, score and (optionally) execute one method on one participant (in a worker)."""
    from bt_learner_ros.evaluation.metrics import distractor_share, in_tree_score, necessary_condition_score
    from bt_learner_ros.learning.pipeline import learn

    demos = _WORKER["demos"][participant]
    spec: TaskSpec = _WORKER["task"]
    settings: dict = _WORKER["settings"]
    config = _learn_config(method)
    try:
        result = learn(demos, config, replay=False,  # the default is replayed leaving one out, below
                       preselection_cache=_WORKER["preselection_cache"])
    except (LearningError, DatasetError) as err:
        return ParticipantResult(participant, False, f"{type(err).__name__}: {err}", math.nan, 0, 0, 0.0)
    n_cs = necessary_condition_score(result, spec) if spec.necessary_conditions else math.nan
    n_conditions = sum(len(c.pre) + len(c.post) for c in result.conditions.values())
    out = ParticipantResult(participant, result.built, result.reason, n_cs, result.n_nodes, n_conditions,
                            result.seconds, threshold=result.threshold)
    out.n_cs_tree = in_tree_score(result, spec) if spec.necessary_conditions else math.nan
    if method.role == "default" and result.built:  # the tree on demonstrations it has not seen
        from bt_learner_ros.learning.replay import leave_one_out

        left = leave_one_out(demos, config, result.actions)
        if left is not None:
            out.replay_counts = {a: [agree, total] for a, (agree, total) in left.counts().items()}
            out.actions_skipped = len(left.skipped())
    distractors = spec.extra.get("distractors")
    if distractors:
        out.distractors = distractor_share(result, [str(d) for d in distractors])
    definition = _WORKER["definition"]
    if not (settings["execute"] and definition is not None):
        return out
    out.executed = True
    if not result.built or result.tree is None:
        out.success = out.success_perturbed = 0.0
        out.demo_success = out.demo_success_perturbed = False
        return out
    _run_in_new_scenes(out, result.tree, method, definition)
    _run_in_demonstrated_scene(out, result.tree, definition)
    return out


def _run_in_new_scenes(out: ParticipantResult, tree: Node, method: Method, definition: TaskDefinition) -> None:
    """The headline protocol: ``tree`` in new scenes, undisturbed and perturbed (``out.success``,
    ``success_perturbed``, ``livelocks``, ``failures``, the engine comparison)."""
    settings: dict = _WORKER["settings"]
    n_scenes = settings["paper_scenes"] if method.paper else settings["n_scenes"]
    run_in_new_scenes(out, tree, definition, settings, n_scenes)


def run_in_new_scenes(out: ParticipantResult, tree: Node, definition: TaskDefinition, settings: dict,
                      n_scenes: int, see: Callable[[World], None] | None = None) -> None:
    """``tree`` in the ``n_scenes`` new scenes of ``out.participant`` (from ``settings``' seed, tick rate,
    disturbance protocol and BehaviorTree.CPP scenes), undisturbed and perturbed: fills ``out.success``,
    ``success_perturbed``, ``livelocks``, ``failures`` and the engine comparison. ``see``: how the tree
    senses each scene's world (:func:`~bt_learner_ros.simulation.scenes.run_scene`; None = its features)."""
    from bt_learner_ros.simulation.scenes import make_scenes, run_scene

    tick_hz = settings["tick_hz"]
    scenes = make_scenes(definition, _participant_seed(settings["seed"], out.participant), n_scenes,
                         settings["disturbances"])
    if see is None:
        see = perceived_occlusions(definition)
    outcomes: dict[bool, list[bool]] = {False: [], True: []}
    for scene in scenes:
        for perturbed in (False, True):
            run = run_scene(tree, definition, scene, perturbed, tick_hz=tick_hz, see=see)
            outcomes[perturbed].append(run.success)
            if perturbed:
                out.livelocks_perturbed += int(run.livelock)
            else:
                out.livelocks += int(run.livelock)
            if not run.success and len(out.failures) < 3:
                out.failures.append(f"{scene.label if perturbed else 'undisturbed'}: {run.reason}")
            if scene.index < settings["btcpp_scenes"]:
                other = run_scene(tree, definition, scene, perturbed, engine="btcpp", tick_hz=tick_hz, see=see)
                out.engine_runs += 1
                out.engine_agree += int(other.success == run.success)
    out.success = float(np.mean(outcomes[False]))
    out.success_perturbed = float(np.mean(outcomes[True]))


def perceived_occlusions(definition: TaskDefinition) -> Callable[[World], None]:
    """How the exact-feature protocol senses a scene's briefly hidden markers: as the perception node does,
    the occlusion hold and then its object permanence
    (:class:`~bt_learner_ros.perception.permanence.ObjectPermanence`, with the ``object_permanence`` rule of
    the task's ``config/sim_markers_<task>.yaml``). With the hold alone, the carried object whose marker
    was hidden for 0.1-0.3 s stayed where it was last seen while the hand went on (4 cm a tick): the
    carry's 'held' failed for a tick, the tree halted the carry, and where the carried object was by then
    inside the carry's post-condition the tree released it there, beside its target (stacking descend,
    seed 0, p08: cube 2 put 2.1 cm off cube 1, 'SUCCESS but the goal does not hold'). The perception node
    keeps such an object at its offset from the hand; the camera protocol runs that code itself."""
    from bt_learner_ros.perception.config import load_markers, package_config_file
    from bt_learner_ros.perception.permanence import ObjectPermanence

    names = [o.name for o in definition.objects]
    rule = load_markers(package_config_file(f"sim_markers_{definition.name}.yaml")).object_permanence
    reference = names.index("table") if "table" in names else None

    def see(world: World) -> None:
        world.sensing.tracker = ObjectPermanence(names, rule, reference)

    return see


def _run_in_demonstrated_scene(out: ParticipantResult, tree: Node, definition: TaskDefinition) -> None:
    """The earlier protocol (``out.demo_success``, ``demo_success_perturbed``): see the module docstring."""
    from bt_learner_ros.simulation.harness import run_simulated

    tick_hz = _WORKER["settings"]["tick_hz"]
    plain = run_simulated(tree, _world(out.participant), tick_hz=tick_hz, success_rule="goal")
    at = plain.time * PERTURB_FRACTION if plain.success else DEFAULT_PERTURB_AT.get(definition.name, 3.0)
    perturbed = run_simulated(tree, _world(out.participant), tick_hz=tick_hz, perturb_at=at, success_rule="goal")
    out.demo_success, out.demo_success_perturbed = plain.success, perturbed.success


def _world(participant: str):
    """The world of the demonstrated-scene protocol: the robot's skills end where this participant's
    demonstrations end each action (:func:`~bt_learner_ros.simulation.world.skill_geometry`); the scene
    is the participant's first demonstrated start scene (simulated datasets; else one drawn from the
    task's start regions)."""
    from bt_learner_ros.simulation.demonstrations import demonstrated_scene, participant_index
    from bt_learner_ros.simulation.world import World, skill_geometry

    definition = _WORKER["definition"]
    settings = _WORKER["settings"]
    cache = _WORKER.setdefault("worlds", {})
    if participant not in cache:
        geometry = skill_geometry(definition, _WORKER["demos"][participant], settings["n_p"])
        positions = None
        index = participant_index(participant)
        simulation = (_WORKER["task"].extra.get("simulation") or {})
        if index is not None and "seed" in simulation:
            positions = demonstrated_scene(definition, index, 0, int(simulation["seed"]))
        cache[participant] = (positions, geometry)
    positions, geometry = cache[participant]
    return World(definition, seed=_participant_seed(settings["seed"], participant), positions=positions,
                 geometry=geometry)


def _init_worker(state: dict) -> None:
    from bt_learner_ros.learning.pipeline import PreselectionCache

    _WORKER.clear()
    _WORKER.update(state)
    # every method of the grid on one participant shares its dt / corr pre-selection: fitted once per worker
    _WORKER["preselection_cache"] = PreselectionCache()


def _job(args: tuple[int, str]) -> tuple[int, ParticipantResult]:
    index, participant = args
    return index, _run_one(_WORKER["methods"][index], participant)


def _definition_of(spec: TaskSpec):
    """The simulation's task of ``spec`` in the skill style its ``task.yaml`` names, None for other tasks."""
    from bt_learner_ros.simulation.tasks import TASK_NAMES, get_task, skill_style_of

    return get_task(spec.name, skill_style_of(spec)) if spec.name in TASK_NAMES else None


def evaluate(dataset: DemonstrationSet, methods: Sequence[Method], *, execute: bool = True,
             participants: Sequence[str] | None = None, jitter_copies: int | None = None,
             jitter_sigma: float | None = None, n_p: int | None = None, window: int | None = None,
             seed: int = 0, workers: int | None = None, tick_hz: float = 10.0, n_scenes: int | None = None,
             paper_scenes: int | None = None, btcpp_scenes: int = BTCPP_SCENES, disturbances: str = "random",
             progress: bool = True) -> Evaluation:
    """Run ``methods`` on every participant of ``dataset`` (see the module docstring).

    Args:
        dataset: demonstrations with a ``task.yaml`` (necessary conditions; ``baseline_features`` for
            the baseline; ``jitter`` hints; ``skill_style``: the robot's skills run in that style).
        methods: the table columns.
        execute: also run built trees in the simulated world (only for the simulation's tasks).
        participants: a subset (default all).
        jitter_copies, jitter_sigma: jittering augmentation; default: ``task.yaml``'s ``jitter`` hint
            (trash: 4 copies of 4 mm), else none.
        n_p, window: phase length and VCA window, samples (default: the learner's).
        seed: jittering, decision tree and world seed.
        workers: processes (default: ``min(2, cpus)``; 1 = in this process).
        tick_hz: tree tick rate in the world, Hz.
        n_scenes: new scenes per participant (default :data:`~bt_learner_ros.simulation.scenes.N_SCENES`).
        paper_scenes: new scenes per participant for the paper's columns (default ``n_scenes``; the grid of
            ``bt-learn evaluate --grid`` runs them in fewer, for time).
        btcpp_scenes: of those, how many also run in BehaviorTree.CPP (0 = none).
        disturbances: the perturbed runs' protocol, ``random`` (a random moment of a random action) or
            ``fixed`` (:data:`~bt_learner_ros.simulation.scenes.PROTOCOLS`).
        progress: a tqdm progress bar on stderr.
    """
    spec, names = _check_inputs(dataset, methods, participants)
    config = _common_config(spec, n_p, window, seed, jitter_copies, jitter_sigma)
    settings = _settings(config, execute, tick_hz, n_scenes, paper_scenes, btcpp_scenes, disturbances)
    definition = _definition_of(spec) if execute else None
    settings["executed_in_world"] = definition is not None
    if definition is not None:
        settings["skill_style"] = definition.skill_style
    state = {"demos": {p: dataset.of_participant(p) for p in names}, "task": spec, "settings": settings,
             "config": config, "definition": definition, "methods": list(methods)}
    started = time.perf_counter()
    results = _run_jobs(state, [(i, p) for i in range(len(methods)) for p in names], workers,
                        _progress(len(methods) * len(names), f"evaluate {spec.name or dataset.root.name}", progress))
    method_results = [MethodResult(m, [results[(i, p)] for p in names]) for i, m in enumerate(methods)]
    return Evaluation(spec.name, str(dataset.root), names, method_results, time.perf_counter() - started, settings)


def _check_inputs(dataset: DemonstrationSet, methods: Sequence[Method],
                  participants: Sequence[str] | None) -> tuple[TaskSpec, list[str]]:
    """The dataset's task (with the necessary conditions, and the baseline's features when asked for)
    and the participants to run; :class:`DatasetError` naming what is missing."""
    if dataset.task is None:
        raise DatasetError(f"{dataset.root}: no task.yaml; evaluation needs its necessary_conditions")
    spec = dataset.task
    if not spec.necessary_conditions:
        raise DatasetError(f"{dataset.root}/task.yaml: no necessary_conditions, so N_cs cannot be computed")
    names = list(participants) if participants else dataset.participants()
    unknown = sorted(set(names) - set(dataset.participants()))
    if unknown:
        raise DatasetError(f"{dataset.root}: no participants {unknown}; have {dataset.participants()}")
    if any(m.selector == "baseline" for m in methods) and not spec.baseline_features():
        raise DatasetError(f"{dataset.root}/task.yaml: the baseline needs a baseline_features list")
    return spec, names


def _common_config(spec: TaskSpec, n_p: int | None, window: int | None, seed: int, jitter_copies: int | None,
                   jitter_sigma: float | None) -> LearnConfig:
    """The learning configuration every method starts from (jittering from ``task.yaml``'s hint)."""
    hint = spec.extra.get("jitter") or {}
    config = LearnConfig.from_options(
        task=spec, n_p=n_p, window=window, seed=int(seed),
        jitter_copies=hint.get("copies") if jitter_copies is None else jitter_copies,
        jitter_sigma=hint.get("sigma") if jitter_sigma is None else jitter_sigma)
    return replace(config, jitter_copies=int(config.jitter_copies), jitter_sigma=float(config.jitter_sigma),
                   n_p=int(config.n_p), window=int(config.window))


def _settings(config: LearnConfig, execute: bool, tick_hz: float, n_scenes: int | None, paper_scenes: int | None,
              btcpp_scenes: int, disturbances: str) -> dict:
    """The evaluation's settings (validated; recorded in ``evaluation.json``)."""
    from bt_learner_ros.simulation.scenes import N_SCENES, PROTOCOLS

    n_scenes = N_SCENES if n_scenes is None else int(n_scenes)
    paper_scenes = n_scenes if paper_scenes is None else int(paper_scenes)
    if n_scenes < 1 or paper_scenes < 1:
        raise ConfigError(f"the number of scenes must be >= 1, got {min(n_scenes, paper_scenes)}")
    if btcpp_scenes < 0:
        raise ConfigError(f"the number of BehaviorTree.CPP scenes must be >= 0, got {btcpp_scenes}")
    if disturbances not in PROTOCOLS:
        raise ConfigError(f"unknown disturbance protocol {disturbances!r}; expected one of {', '.join(PROTOCOLS)}")
    return {
        "execute": bool(execute),
        "jitter_copies": config.jitter_copies,
        "jitter_sigma": config.jitter_sigma,
        "n_p": config.n_p,
        "window": config.window,
        "seed": config.seed,
        "tick_hz": float(tick_hz),
        "n_scenes": n_scenes,
        "paper_scenes": paper_scenes,
        "btcpp_scenes": min(int(btcpp_scenes), n_scenes, paper_scenes),
        "disturbances": disturbances,
    }


def _run_jobs(state: dict, jobs: list[tuple[int, str]], workers: int | None,
              bar: "_NoBar") -> dict[tuple[int, str], ParticipantResult]:
    """Every (method index, participant) job, in this process or in a pool of up to ``workers``."""
    results: dict[tuple[int, str], ParticipantResult] = {}

    def collect(outcome: tuple[int, ParticipantResult]) -> None:
        index, result = outcome
        results[(index, result.participant)] = result

    run_jobs(_job, jobs, _init_worker, state, workers, bar, collect, min_pool_jobs=4)
    return results


def run_jobs(job: Callable, jobs: Sequence, init: Callable[[dict], None], state: dict, workers: int | None,
             bar: "_NoBar", collect: Callable, min_pool_jobs: int = 1) -> None:
    """``collect(job(j))`` for every ``j`` of ``jobs``, in any order: in this process (after ``init(state)``)
    with one worker or fewer than ``min_pool_jobs`` jobs, else in a pool of up to ``workers`` processes
    (default ``min(2, cpus)``), each started with ``init(state)``; ``bar`` advances by one per job and is
    closed at the end. ``job`` and ``init`` are module-level functions (a pool pickles them)."""
    workers = min(2, os.cpu_count() or 1) if workers is None else max(1, int(workers))
    try:
        if workers == 1 or len(jobs) < min_pool_jobs:
            init(state)
            for args in jobs:
                collect(job(args))
                bar.update(1)
        else:
            context = multiprocessing.get_context("fork" if "fork" in multiprocessing.get_all_start_methods()
                                                  else None)
            with context.Pool(workers, initializer=init, initargs=(state,)) as pool:
                for outcome in pool.imap_unordered(job, jobs, chunksize=max(1, len(jobs) // (8 * workers))):
                    collect(outcome)
                    bar.update(1)
    finally:
        bar.close()


class _NoBar:
    def update(self, n: int = 1) -> None:
        pass

    def close(self) -> None:
        pass


def _progress(total: int, description: str, enabled: bool):
    if not enabled:
        return _NoBar()
    from tqdm import tqdm

    return tqdm(total=total, desc=description, unit="run", file=sys.stderr, leave=False, dynamic_ncols=True)


# -- threshold sweep -----------------------------------------------------------------------------------


def threshold_sweep(dataset: DemonstrationSet, selectors: Iterable[str] = ("vad", "ssd", "vca"),
                    thresholds: dict[str, Sequence[float]] | None = None, preselect: str = "none",
                    **kwargs) -> Evaluation:
    """Every selector at every threshold of ``thresholds`` (default :data:`SWEEP_THRESHOLDS`); the
    keyword arguments go to :func:`evaluate` (execution off unless asked)."""
    thresholds = thresholds or SWEEP_THRESHOLDS
    methods = [Method(s, t, preselect) for s in selectors for t in thresholds[s]]
    kwargs.setdefault("execute", False)
    return evaluate(dataset, methods, **kwargs)
