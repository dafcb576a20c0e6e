"""Evaluation as in the paper's section 3, plus execution in the simulated world: running the methods.

For every method (condition selector, threshold, pre-selection -- or the ILBERT-style baseline with
its pre-defined features) and every participant of a dataset: learn from that participant's
demonstrations (:func:`bt_learner_ros.learning.pipeline.learn`), score N_cs against the necessary
conditions of ``task.yaml`` (:func:`bt_learner_ros.evaluation.metrics.necessary_condition_score`),
record whether a tree was built (N_sbb) and its size (N_nbt), and -- when the dataset's task is one the
simulation knows --
run the built tree in the :class:`~bt_learner_ros.simulation.world.World`, once undisturbed and once
with an object knocked away mid-task (execution success, ``exec`` and ``exec+p``).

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
from typing import Iterable, Sequence

import numpy as np

from bt_learner_ros.data.dataset import DemonstrationSet
from bt_learner_ros.data.task import TaskSpec
from bt_learner_ros.errors import ConfigError, DatasetError, LearningError
from bt_learner_ros.evaluation.methods import SWEEP_THRESHOLDS, Method
from bt_learner_ros.learning.config import LearnConfig

SCENES = ("demonstrated", "new")
PERTURB_FRACTION = 0.5  # perturb at this fraction of the undisturbed run's duration
DEFAULT_PERTURB_AT = {"trash": 2.5, "stacking": 5.0}  # s, when the undisturbed run failed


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
        executed, success, success_perturbed: whether the tree was run; the outcomes (None = not run).
        exec_time, exec_time_perturbed: simulated seconds the runs took.
        exec_reason: why the undisturbed run ended.
    """

    participant: str
    built: bool
    reason: str
    n_cs: float
    n_nodes: int
    n_conditions: int
    learn_seconds: float
    executed: bool = False
    success: bool | None = None
    success_perturbed: bool | None = None
    exec_time: float | None = None
    exec_time_perturbed: float | None = None
    exec_reason: str = ""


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
        return float(np.mean([bool(getattr(p, attribute)) for p in self.participants]))

    @property
    def exec_success(self) -> float:
        return self._rate("success")

    @property
    def exec_success_perturbed(self) -> float:
        return self._rate("success_perturbed")

    @property
    def learn_seconds(self) -> float:
        return float(np.mean([p.learn_seconds for p in self.participants])) if self.participants else 0.0

    def summary(self) -> dict:
        """The numbers of one table column (JSON-ready; NaN -> None)."""
        def clean(x: float) -> float | None:
            return None if math.isnan(x) else round(x, 4)
        return {"label": self.method.label, "key": self.method.key, "selector": self.method.selector,
                "threshold": self.method.threshold, "preselect": self.method.preselect, "role": self.method.role,
                "N_cs": clean(self.n_cs), "N_sbb": clean(self.n_sbb), "N_nbt": clean(self.n_nbt),
                "exec": clean(self.exec_success), "exec_perturbed": clean(self.exec_success_perturbed),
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
    """The evaluation's common configuration with the method's selector, threshold and pre-selection."""
    return replace(_WORKER["config"], selector=method.selector, threshold=method.threshold,
                   preselect=method.preselect)


def _participant_seed(seed: int, participant: str) -> int:
    return int(seed) * 1000 + sum((i + 1) * ord(c) for i, c in enumerate(participant))


def _run_one(method: Method, participant: str) -> ParticipantResult:
    """Learn, score and (optionally) execute one method on one participant (in a worker)."""
    from bt_learner_ros.evaluation.metrics import necessary_condition_score
    from bt_learner_ros.learning.pipeline import learn

    demos = _WORKER["demos"][participant]
    spec: TaskSpec = _WORKER["task"]
    settings: dict = _WORKER["settings"]
    config = _learn_config(method)
    try:
        result = learn(demos, config)
    except (LearningError, DatasetError) as err:
        return ParticipantResult(participant, False, f"{type(err).__name__}: {err}", math.nan, 0, 0, 0.0)
    n_cs = necessary_condition_score(result, spec) if spec.necessary_conditions else math.nan
    n_conditions = sum(len(c.pre) + len(c.post) for c in result.conditions.values())
    out = ParticipantResult(participant, result.built, result.reason, n_cs, result.n_nodes, n_conditions,
                            result.seconds)
    definition = _WORKER["definition"]
    if settings["execute"] and definition is not None and result.built and result.tree is not None:
        from bt_learner_ros.simulation.world import run_simulated

        plain = run_simulated(result.tree, _world(participant), tick_hz=settings["tick_hz"])
        at = plain.time * PERTURB_FRACTION if plain.success else DEFAULT_PERTURB_AT.get(definition.name, 3.0)
        perturbed = run_simulated(result.tree, _world(participant), tick_hz=settings["tick_hz"], perturb_at=at)
        out.executed = True
        out.success, out.success_perturbed = plain.success, perturbed.success
        out.exec_time, out.exec_time_perturbed = plain.time, perturbed.time
        out.exec_reason = plain.reason
    elif settings["execute"] and definition is not None:
        out.executed, out.success, out.success_perturbed = True, False, False
    return out


def _world(participant: str):
    """The world a participant's tree runs in: the robot's skills end where this participant's
    demonstrations end each action (:func:`~bt_learner_ros.simulation.world.skill_geometry`); the scene
    is the participant's first demonstrated start scene (``scene=demonstrated``, simulated datasets)
    or a new one drawn from the task's start regions (``scene=new``)."""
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
        if settings["scene"] == "demonstrated" and index is not None and "seed" in simulation:
            positions = demonstrated_scene(definition, index, 0, int(simulation["seed"]))
        cache[participant] = (positions, geometry)
    positions, geometry = cache[participant]
    return World(definition, seed=_participant_seed(settings["seed"], participant), positions=positions,
                 geometry=geometry)


def _init_worker(state: dict) -> None:
    _WORKER.clear()
    _WORKER.update(state)


def _job(args: tuple[int, str]) -> tuple[int, ParticipantResult]:
    index, participant = args
    return index, _run_one(_WORKER["methods"][index], participant)


def _definition_of(spec: TaskSpec):
    from bt_learner_ros.simulation.tasks import TASK_NAMES, get_task

    return get_task(spec.name) if spec.name in TASK_NAMES else None


def evaluate(dataset: DemonstrationSet, methods: Sequence[Method], *, execute: bool = True,
             participants: Sequence[str] | None = None, jitter_copies: int | None = None,
             jitter_sigma: float | None = None, n_p: int | None = None, window: int | None = None,
             seed: int = 0, workers: int | None = None, tick_hz: float = 10.0, scene: str = "demonstrated",
             progress: bool = True) -> Evaluation:
    """Run ``methods`` on every participant of ``dataset`` (see the module docstring).

    Args:
        dataset: demonstrations with a ``task.yaml`` (necessary conditions; ``baseline_features`` for
            the baseline; ``jitter`` hints).
        methods: the table columns.
        execute: also run built trees in the simulated world (only for the simulation's tasks).
        participants: a subset (default all).
        jitter_copies, jitter_sigma: jittering augmentation; default: ``task.yaml``'s ``jitter`` hint
            (trash: 4 copies of 4 mm), else none.
        n_p, window: phase length and VCA window, samples (default: the learner's).
        seed: jittering, decision tree and world seed.
        workers: processes (default: ``min(2, cpus)``; 1 = in this process).
        tick_hz: tree tick rate in the world, Hz.
        scene: ``demonstrated`` (the participant's first demonstrated start scene, for simulated
            datasets) or ``new`` (a fresh scene from the task's start regions: generalisation).
        progress: a tqdm progress bar on stderr.
    """
    if scene not in SCENES:
        raise ConfigError(f"unknown scene {scene!r}; expected one of {', '.join(SCENES)}")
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
    hint = spec.extra.get("jitter") or {}
    config = LearnConfig.from_options(
        task=spec, n_p=n_p, window=window, seed=int(seed),
        jitter_copies=hint.get("copies") if jitter_copies is None else jitter_copies,
        jitter_sigma=hint.get("sigma") if jitter_sigma is None else jitter_sigma)
    config = replace(config, jitter_copies=int(config.jitter_copies), jitter_sigma=float(config.jitter_sigma),
                     n_p=int(config.n_p), window=int(config.window))
    settings = {
        "execute": bool(execute),
        "jitter_copies": config.jitter_copies,
        "jitter_sigma": config.jitter_sigma,
        "n_p": config.n_p,
        "window": config.window,
        "seed": config.seed,
        "tick_hz": float(tick_hz),
        "scene": scene,
    }
    definition = _definition_of(spec) if execute else None
    settings["executed_in_world"] = definition is not None
    state = {"demos": {p: dataset.of_participant(p) for p in names}, "task": spec, "settings": settings,
             "config": config, "definition": definition, "methods": list(methods)}
    jobs = [(i, p) for i in range(len(methods)) for p in names]
    workers = min(2, os.cpu_count() or 1) if workers is None else max(1, int(workers))
    started = time.perf_counter()
    results: dict[tuple[int, str], ParticipantResult] = {}
    bar = _progress(len(jobs), f"evaluate {spec.name or dataset.root.name}", progress)
    try:
        if workers == 1 or len(jobs) < 4:
            _init_worker(state)
            for index, participant in jobs:
                results[(index, participant)] = _run_one(methods[index], participant)
                bar.update(1)
        else:
            context = multiprocessing.get_context("fork" if "fork" in multiprocessing.get_all_start_methods()
                                                  else None)
            with context.Pool(workers, initializer=_init_worker, initargs=(state,)) as pool:
                for index, result in pool.imap_unordered(_job, jobs, chunksize=max(1, len(jobs) // (8 * workers))):
                    results[(index, result.participant)] = result
                    bar.update(1)
    finally:
        bar.close()
    method_results = [MethodResult(m, [results[(i, p)] for p in names]) for i, m in enumerate(methods)]
    return Evaluation(spec.name, str(dataset.root), names, method_results, time.perf_counter() - started, settings)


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
