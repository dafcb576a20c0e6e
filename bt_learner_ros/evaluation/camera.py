"""The new-scene evaluation through the camera (``bt-learn evaluate DATASET --camera``).

For a simulated dataset (``bt-learn simulate``: its ``task.yaml`` names the seed, the skill style and
the orders), and for each participant of a subset:

- **perceived demonstrations**: every frame of each of the participant's demonstrations
  (:func:`~bt_learner_ros.simulation.camera.replayed_scenes`, the motion the dataset's recordings come
  from) is rendered by the simulated webcam (:class:`~bt_learner_ros.perception.webcam.SimulatedCamera`,
  its lens, blur, noise, JPEG and the hand hiding the markers it passes over) and perceived by the real
  pipeline (:class:`~bt_learner_ros.perception.pipeline.PerceptionPipeline`: OpenCV ArUco, pose checks,
  the occlusion hold) -- the demonstration a person recorded in front of a camera would give;
- **the default learner** (:func:`~bt_learner_ros.evaluation.methods.default_method`, ``LearnConfig()``)
  learns from them;
- **the tree runs in new scenes** as in the exact-feature protocol
  (:func:`~bt_learner_ros.evaluation.runner.run_in_new_scenes`: the same scenes, disturbances, tick rate
  and success rule), but its conditions tick on perceived features: at every tick the world's positions
  are rendered and perceived (:class:`CameraView`; the world's own marker noise and occlusions are not
  used -- the camera and perception make their own).

Beside it, the same default learner on the dataset's exact-feature demonstrations of the **same
participants**, run in the **same scenes** (the exact-feature protocol unchanged), so the two rows compare
sensing only. Learning runs without the leave-one-out replay and the demonstrated-scene protocol (not
needed for exec / exec+p; they would double the time). The cost is rendering and perceiving every frame
(about 10 ms per 640x480 frame on a quiet core, 29 ms on a loaded one): a participant's demonstrations
are perceived once, and in execution only the ticks are rendered (10 Hz).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Sequence

import numpy as np

from bt_learner_ros.data.dataset import Demonstration, DemonstrationSet
from bt_learner_ros.errors import ConfigError, DatasetError, LearningError
from bt_learner_ros.evaluation.methods import default_method
from bt_learner_ros.evaluation.runner import (Evaluation, MethodResult, ParticipantResult, _common_config,
                                              _participant_seed, _progress, _settings, run_in_new_scenes,
                                              run_jobs)
from bt_learner_ros.perception.config import CameraModel, MarkerConfig, load_camera, load_markers, package_config_file
from bt_learner_ros.perception.pipeline import FeatureFrameResult, PerceptionPipeline
from bt_learner_ros.perception.webcam import ImageQuality, SimulatedCamera
from bt_learner_ros.simulation.tasks import TaskDefinition

CAMERA_PARTICIPANTS = 4
"""Participants of ``--camera`` when none are named: the dataset's first four (for time: perceiving one
participant's demonstrations, 1 000 to 2 800 frames from trash to stacking, takes 10-80 s on one core)."""
CAMERA_SCENES = 4
"""New scenes per participant of ``--camera`` when ``--scenes`` is not given (each run undisturbed and
perturbed, every tick rendered and perceived)."""


@dataclass(frozen=True)
class CameraSetup:
    """The simulated webcam and the markers the objects wear.

    Attributes:
        camera: the webcam's intrinsics and lens distortion (``config/sim_camera.yaml``).
        markers: the markers configuration of the task (``config/sim_markers_<task>.yaml``), read by the
            webcam (where it draws each marker) and by perception alike.
        quality: what the webcam adds to the ideal rendering (its defaults: the world's webcam).
    """

    camera: CameraModel
    markers: MarkerConfig
    quality: ImageQuality = field(default_factory=ImageQuality)


def load_setup(task: str, camera_file: Path | None = None, markers_file: Path | None = None) -> CameraSetup:
    """The simulated webcam of ``task``: ``camera_file`` (default ``config/sim_camera.yaml``) and
    ``markers_file`` (default ``config/sim_markers_<task>.yaml``)."""
    camera = load_camera(camera_file or package_config_file("sim_camera.yaml"))
    return CameraSetup(camera, load_markers(markers_file or package_config_file(f"sim_markers_{task}.yaml")))


class CameraView:
    """A task's objects seen by the simulated webcam and perceived: positions in, perceived features out.

    Args:
        setup: the webcam and the markers.
        task: the simulated task (its objects, in the order of the positions' rows).
        seed: the webcam's noise seed.

    Raises:
        ConfigError: the perceived features are not the task's (another task's markers file).
    """

    def __init__(self, setup: CameraSetup, task: TaskDefinition, seed: int = 0) -> None:
        self.task = task
        self.webcam = SimulatedCamera(setup.camera, setup.markers, task.object_names, quality=setup.quality,
                                      seed=seed)
        self.pipeline = PerceptionPipeline(setup.markers, setup.camera)
        if self.pipeline.names != task.feature_names:
            raise ConfigError(f"markers: the perceived features are not those of the task {task.name} "
                              f"({len(self.pipeline.names)} against {len(task.feature_names)}); give its markers file")

    def perceive(self, positions: np.ndarray, t: float) -> FeatureFrameResult:
        """Render the objects at ``positions`` (n_objects, 3), table frame, metres) at time ``t`` (seconds)
        and perceive the image."""
        return self.pipeline.process(self.webcam.render(positions, t), "bgr8", t)

    def demonstration(self, participant: int, demo: int, seed: int, fixed_order: bool = False) -> Demonstration:
        """Demonstration ``demo`` of ``participant`` (both from 0) of a dataset simulated with ``seed``
        (and ``fixed_order``), every frame rendered and perceived (a new recording: the hold starts afresh)."""
        from bt_learner_ros.simulation.camera import replayed_scenes

        scenes = replayed_scenes(self.task, participant, demo, seed, fixed_order)
        self.pipeline.reset()
        values = np.array([self.perceive(p, float(t)).values for p, t in zip(scenes.positions, scenes.t)])
        return Demonstration(scenes.participant, scenes.name, scenes.t, scenes.labels, self.task.feature_names,
                             values)

    def watch(self, world) -> None:  # noqa: ANN001 - a simulation World
        """Make ``world``'s features what this camera perceives of its positions: rendered and perceived
        once per world state (time and positions: the tree reads them at its ticks, and a disturbance
        moves objects without time passing). The world's own noisy features are still computed, unused,
        so that its random stream (the spots of the disturbances) stays that of the exact-feature run of
        the same scene.

        A disturbance (:meth:`~bt_learner_ros.simulation.world.World.perturb`) moves an object to its new
        place in no time, which no camera follows: the pose checks would reject the jump as faster than
        anything on a table moves (``pose_checks.max_speed``) and the hold would keep the old place for a
        tick or two, long enough for a tree to return SUCCESS on an object no longer where it is seen.
        A person's disturbance takes the better part of a second, which the camera would track; so
        perception forgets its held positions after each disturbance
        (:meth:`~bt_learner_ros.perception.pipeline.PerceptionPipeline.restart_tracking`; the objects hidden
        under others stay known: the camera could not have seen them move)."""
        self.pipeline.reset()
        own = world.features
        perturb = world.perturb

        def perturbed(*args, **kwargs) -> str:  # noqa: ANN002, ANN003 - World.perturb's
            done = perturb(*args, **kwargs)
            self.pipeline.restart_tracking()
            return done
        cache: dict[tuple[float, bytes], np.ndarray] = {}

        def features() -> np.ndarray:
            own()
            key = (world.time, world.positions.tobytes())
            if key not in cache:
                cache.clear()
                cache[key] = self.perceive(world.positions, world.time).values
            return cache[key]

        world.features = features
        world.perturb = perturbed


def perceived_demonstrations(view: CameraView, dataset: DemonstrationSet, participant: str) -> list[Demonstration]:
    """The demonstrations of ``participant`` in ``dataset`` as the camera sees them (:meth:`CameraView.demonstration`).

    Raises:
        DatasetError: the dataset is not one the simulation made (no seed in its ``task.yaml``, a participant
            not named ``pNN``), or its recordings are not the simulated motion (another length or labels).
    """
    from bt_learner_ros.simulation.demonstrations import participant_index

    simulation = (dataset.task.extra.get("simulation") or {}) if dataset.task else {}
    index = participant_index(participant)
    if "seed" not in simulation or index is None:
        raise DatasetError(f"{dataset.root}: --camera needs a simulated dataset (bt-learn simulate: task.yaml "
                           f"with simulation.seed, participants pNN); got {participant!r}")
    fixed = simulation.get("orders") == "fixed"
    perceived = []
    for k, recorded in enumerate(dataset.of_participant(participant)):
        demo = view.demonstration(index, k, int(simulation["seed"]), fixed)
        if demo.n_samples != recorded.n_samples or list(demo.actions) != list(recorded.actions):
            raise DatasetError(f"{recorded.source or recorded.label}: not the simulated demonstration "
                               f"{demo.participant}/{demo.name} (other samples or labels); was the dataset edited?")
        perceived.append(demo)
    return perceived


def _run_default(demos: list[Demonstration], participant: str, state: dict,
                 view: CameraView | None) -> ParticipantResult:
    """The default learner on ``demos`` and its tree in the participant's new scenes (sensing through
    ``view``, or the exact-feature protocol when None)."""
    from bt_learner_ros.evaluation.metrics import in_tree_score, necessary_condition_score
    from bt_learner_ros.learning.pipeline import learn

    spec, definition, settings = state["task"], state["definition"], state["settings"]
    method = default_method()
    config = replace(state["config"], selector=method.selector, threshold=method.threshold,
                     preselect=method.preselect)
    try:
        result = learn(demos, config, replay=False)
    except (LearningError, DatasetError) as err:
        return ParticipantResult(participant, False, f"{type(err).__name__}: {err}", math.nan, 0, 0, 0.0)
    out = ParticipantResult(participant, result.built, result.reason, necessary_condition_score(result, spec),
                            result.n_nodes, sum(len(c.pre) + len(c.post) for c in result.conditions.values()),
                            result.seconds, threshold=result.threshold)
    out.n_cs_tree = in_tree_score(result, spec)
    out.executed = True
    if not result.built or result.tree is None:
        out.success = out.success_perturbed = 0.0
        return out
    run_in_new_scenes(out, result.tree, definition, settings, settings["n_scenes"],
                      see=None if view is None else view.watch)
    return out


_STATE: dict = {}


def _job(job: tuple[str, str]) -> tuple[str, str, ParticipantResult, float]:
    """One (participant, ``exact`` or ``camera``) job: learn and run; returns the seconds it took."""
    participant, sensing = job
    state = _STATE
    started = time.perf_counter()
    if sensing == "exact":
        return participant, sensing, _run_default(state["dataset"].of_participant(participant), participant, state,
                                                  None), time.perf_counter() - started
    seed = _participant_seed(state["settings"]["seed"], participant)
    view = CameraView(state["setup"], state["definition"], seed)
    demos = perceived_demonstrations(view, state["dataset"], participant)
    return participant, sensing, _run_default(demos, participant, state, view), time.perf_counter() - started


def _init(state: dict) -> None:
    import cv2

    cv2.setNumThreads(1)  # one core per worker
    _STATE.clear()
    _STATE.update(state)


def evaluate_through_camera(dataset: DemonstrationSet, setup: CameraSetup | None = None,
                            participants: Sequence[str] | None = None, n_scenes: int = CAMERA_SCENES,
                            seed: int = 0, workers: int | None = None, tick_hz: float = 10.0,
                            disturbances: str = "random", progress: bool = True) -> Evaluation:
    """The default learner through the camera against exact features, on the same participants and scenes
    (see the module docstring): an :class:`Evaluation` with two methods, ``default`` (exact features) and
    ``default (camera)``; its settings name the participants, the scenes and the camera files' task.

    Args:
        dataset: a dataset ``bt-learn simulate`` wrote (task.yaml with the seed, the skill style, the orders).
        setup: the webcam and markers (default :func:`load_setup` of the dataset's task).
        participants: the participants (default the first :data:`CAMERA_PARTICIPANTS`).
        n_scenes: new scenes per participant, each run undisturbed and perturbed.
        seed: the learner's and the scenes' seed (as ``evaluate``'s).
        workers: processes (default ``min(2, cpus)``; 1 = in this process).
        tick_hz: the trees' tick rate in the world, Hz.
        disturbances: the perturbed runs' protocol (``random`` or ``fixed``).
        progress: a progress bar on stderr.

    Raises:
        DatasetError: not a simulated dataset of a task the simulation knows, unknown participants.
    """
    from bt_learner_ros.evaluation.runner import _check_inputs, _definition_of

    spec, names = _check_inputs(dataset, [default_method()], participants)
    definition = _definition_of(spec)
    if definition is None:
        raise DatasetError(f"{dataset.root}: --camera needs a task the simulation knows (trash, stacking, tidy), "
                           f"got {spec.name!r}")
    names = names if participants else names[:CAMERA_PARTICIPANTS]
    setup = setup or load_setup(definition.name)
    config = _common_config(spec, None, None, seed, None, None)
    settings = _settings(config, True, tick_hz, n_scenes, None, 0, disturbances)
    settings.update(executed_in_world=True, skill_style=definition.skill_style, camera=True,
                    camera_participants=list(names))
    state = {"dataset": dataset, "task": spec, "definition": definition, "settings": settings, "config": config,
             "setup": setup}
    jobs = [(p, sensing) for p in names for sensing in ("camera", "exact")]  # the long ones first
    started = time.perf_counter()
    results, seconds = _run(state, jobs, workers, _progress(len(jobs), f"evaluate {spec.name} --camera", progress))
    settings["seconds_per_participant"] = {s: round(seconds[s] / len(names), 1) for s in seconds}
    methods = [MethodResult(replace(default_method(), sensing=sensing), [results[(p, sensing)] for p in names])
               for sensing in ("exact", "camera")]
    return Evaluation(spec.name, str(dataset.root), list(names), methods, time.perf_counter() - started, settings)


def _run(state: dict, jobs: list[tuple[str, str]], workers: int | None, bar
         ) -> tuple[dict[tuple[str, str], ParticipantResult], dict[str, float]]:
    """Every job, in this process or in a pool of up to ``workers``; the results and the seconds per sensing."""
    results: dict[tuple[str, str], ParticipantResult] = {}
    seconds: dict[str, float] = {"exact": 0.0, "camera": 0.0}

    def collect(outcome: tuple[str, str, ParticipantResult, float]) -> None:
        participant, sensing, result, took = outcome
        results[(participant, sensing)] = result
        seconds[sensing] += took

    run_jobs(_job, jobs, _init, state, workers, bar, collect)
    return results, seconds
