"""Simulated human demonstrations: marker poses over time, through the perception feature function.

A demonstration is generated as a real recording would come about:

1. **Scene.** Movable objects start at a random pose in their start region (different in every
   demonstration); static objects stand at their nominal pose, bumped by a millimetre or so; the
   hand starts from a rest pose that varies by a few centimetres.
2. **Motion.** The demonstrator performs the task's actions (:mod:`.tasks`) with human-like
   minimum-jerk reaches over an arc (Flash & Hogan), with a participant's own *style*: speed, arc
   heights, how high above an object they stop before grasping, where on it they close the hand,
   how high they carry and where they let go, how long they pause. Each demonstration varies that
   style a little again. The task's *skill style* (:data:`~.tasks.SKILL_STYLES`) says how the hand
   picks an object up: ``descend`` -- the reach stops above it and the grasp descends and closes;
   ``lift`` -- the reach ends at the grasp pose and the grasp closes the hand (the hand-object offset
   stays as it is) and lifts hand and object a few centimetres. A grasped object follows the hand; a
   released one falls (under gravity) onto what lies below -- into the trashcan, onto a cube, onto the
   table.
3. **Recording.** Marker positions get Gaussian noise of a few millimetres (per participant: their
   session's camera set-up), markers drop out in short runs (NaN), and the grasped object's marker is
   often hidden by the hand while grasping. Features are computed with the task's
   :class:`~bt_learner_ros.data.features.FeatureLayout` -- the function the perception node uses -- so an
   unseen marker makes every feature it takes part in NaN.
4. **Order.** A task with several :attr:`~.tasks.TaskDefinition.orders` (tidy-up: either piece of
   trash first) is performed in one drawn per demonstration: each pair of a participant's
   demonstrations shows both orders, which one first is random (:func:`demonstration_order`);
   ``fixed_order`` always uses the first order.
5. **Labels.** Every action boundary is shifted by a few frames, as a human annotator's would be;
   a short unlabelled idle precedes the first and follows the last action.

Everything is reproducible from ``(seed, task, participant, demo)`` (and ``fixed_order``).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from bt_learner_ros.data.dataset import Demonstration, DemonstrationSet, write_demonstration
from bt_learner_ros.data.files import ensure_folder
from bt_learner_ros.data.task import TASK_FILE, write_task
from bt_learner_ros.errors import ConfigError
from bt_learner_ros.simulation.tasks import (
    DEFAULT_SKILL_STYLE,
    GRASP_LIFT,
    GRAVITY,
    RETREAT_HEIGHT,
    ActionSpec,
    TaskDefinition,
    get_task,
    reach_path,
)

VALUE_DECIMALS = 5  # features are written to 10 micrometres, far below the marker noise


@dataclass(frozen=True)
class ParticipantStyle:
    """How one participant demonstrates (drawn once per participant, varied slightly per demonstration).

    Attributes:
        speed: multiplier of every duration (larger = slower).
        reach_lift, carry_lift: peak height of the arc over the straight reach, empty / carrying, metres.
        pregrasp_height: hand height above the object at the end of a reach, metres.
        grasp_height: hand height above the object once the hand has closed, metres.
        approach_bias: horizontal offset (x, y) of the hand from the object's centre when grasping, metres.
        carry_height: offset added to the task's nominal carry height (drop height over the trashcan,
            clearance over a cube), metres.
        place_bias: horizontal offset (x, y) of the released object from its target, metres.
        dwell: pause at the end of a reach or carry, seconds.
        marker_noise: standard deviation of the marker position noise per axis, metres.
        dropout_rate: marker dropouts per second per marker.
        grasp_occlusion: probability that the hand hides the grasped object's marker while grasping.
        label_jitter: largest shift of an action boundary, frames.
        lift_height: how far a ``lift``-style grasp lifts the object off its support, metres (unused in
            the ``descend`` style).
    """

    speed: float
    reach_lift: float
    carry_lift: float
    pregrasp_height: float
    grasp_height: float
    approach_bias: tuple[float, float]
    carry_height: float
    place_bias: tuple[float, float]
    dwell: float
    marker_noise: float
    dropout_rate: float
    grasp_occlusion: float
    label_jitter: int
    lift_height: float = GRASP_LIFT


def _rng(task: TaskDefinition, seed: int, *keys: int) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence([int(seed), task.seed_key, *map(int, keys)]))


def participant_style(task: TaskDefinition, participant: int, seed: int = 0) -> ParticipantStyle:
    """The style of participant number ``participant`` (from 0) of ``task``, reproducible from ``seed``."""
    rng = _rng(task, seed, participant, 1_000_000)
    into_a_can = task.name in ("trash", "tidy")  # dropped from a height, not placed on a cube
    carry_spread = 0.03 if into_a_can else 0.012
    bias_spread = 0.012 if into_a_can else 0.004
    return ParticipantStyle(
        speed=float(rng.uniform(1.9, 3.0)),
        reach_lift=float(rng.uniform(0.02, 0.10)),
        carry_lift=float(rng.uniform(0.05, 0.15)),
        pregrasp_height=float(rng.uniform(0.07, 0.10)),
        grasp_height=float(rng.uniform(0.035, 0.045)),
        approach_bias=(float(rng.normal(0, 0.008)), float(rng.normal(0, 0.008))),
        carry_height=float(rng.uniform(-carry_spread, carry_spread)),
        place_bias=(float(rng.normal(0, bias_spread)), float(rng.normal(0, bias_spread))),
        dwell=float(rng.uniform(0.25, 0.5)),
        marker_noise=float(rng.uniform(0.001, 0.003)),
        dropout_rate=float(rng.uniform(0.02, 0.08)),
        grasp_occlusion=float(rng.uniform(0.3, 0.9)),
        label_jitter=int(rng.integers(1, 5)),
        lift_height=float(rng.uniform(GRASP_LIFT - 0.005, GRASP_LIFT + 0.005)),  # drawn last: the others as before
    )


class _Recorder:
    """Builds the true marker trajectory frame by frame: shape (T, n_objects, 3), metres."""

    def __init__(self, task: TaskDefinition, positions: np.ndarray, rate: float, rng: np.random.Generator) -> None:
        self.task = task
        self.p = positions.copy()
        self.rate = rate
        self.rng = rng
        self.held: int | None = None
        self.offset = np.zeros(3)
        self.frames: list[np.ndarray] = []
        self.labels: list[str] = []
        self.grasp_frames: list[tuple[int, int, int]] = []  # (object, first frame, last frame) while closing

    def _n(self, duration: float) -> int:
        return max(2, int(round(duration * self.rate)))

    def _append(self, hand_path: np.ndarray, label: str) -> None:
        block = np.repeat(self.p[None], len(hand_path), axis=0)
        block[:, 0] = hand_path
        if self.held is not None:
            block[:, self.held] = hand_path + self.offset
        self.frames.append(block)
        self.labels.extend([label] * len(hand_path))
        self.p = block[-1].copy()

    def idle(self, duration: float, label: str) -> None:
        """The hand nearly still (a slow sway of a few millimetres)."""
        n = self._n(duration)
        sway = np.cumsum(self.rng.normal(0.0, 0.0004, (n, 3)), axis=0)
        self._append(self.p[0] + sway, label)

    def move(self, target: np.ndarray, duration: float, lift: float, label: str) -> None:
        """A minimum-jerk reach of the hand to ``target`` over ``duration`` seconds, arc ``lift``."""
        n = self._n(duration)
        s = np.arange(1, n + 1) / n
        self._append(reach_path(self.p[0].copy(), target, s, lift), label)

    def grasp(self, index: int) -> None:
        self.held = index
        self.offset = self.p[index] - self.p[0]

    def release(self, label: str, retreat_duration: float, bounce: float) -> None:
        """Let go of the held object: it falls onto what lies below while the hand retreats upwards."""
        index = self.held
        if index is None:
            raise ConfigError("release without a held object")
        self.held = None
        start = self.p[index].copy()
        rest = self.task.rest_height(self.p, index, frozenset({0}))
        fall = max(start[2] - rest, 0.0)
        n = self._n(retreat_duration)
        t = np.arange(1, n + 1) / self.rate
        z = np.maximum(start[2] - 0.5 * GRAVITY * t**2, rest)
        landed = z <= rest + 1e-9
        xy = np.repeat(start[None, :2], n, axis=0)
        if bounce > 0 and fall > 0.05:
            angle = self.rng.uniform(0, 2 * np.pi)
            shift = bounce * self.rng.uniform(0.2, 1.0) * np.array([np.cos(angle), np.sin(angle)])
            support = self._support_under(index)
            if support is not None:
                centre = self.p[support, :2]
                limit = self.task.objects[support].footprint[0] - self.task.objects[index].footprint[0]
                target = start[:2] + shift
                if np.linalg.norm(target - centre) > limit:
                    target = centre + (target - centre) * limit / np.linalg.norm(target - centre)
                shift = target - start[:2]
            settle = np.clip((np.cumsum(landed) / max(1.0, 0.15 * self.rate)), 0.0, 1.0)
            xy = start[None, :2] + settle[:, None] * shift[None, :]
        hand_path = reach_path(self.p[0].copy(), self.p[0] + np.array([0.0, -0.03, RETREAT_HEIGHT]), t / t[-1])
        block = np.repeat(self.p[None], n, axis=0)
        block[:, 0] = hand_path
        block[:, index, :2] = xy
        block[:, index, 2] = z
        self.frames.append(block)
        self.labels.extend([label] * n)
        self.p = block[-1].copy()

    def _support_under(self, index: int) -> int | None:
        x, y = self.p[index, :2]
        for j, spec in enumerate(self.task.objects):
            if spec.is_container and np.hypot(x - self.p[j, 0], y - self.p[j, 1]) <= spec.footprint[0]:
                return j
        return None

    def trajectory(self) -> tuple[np.ndarray, np.ndarray]:
        return np.concatenate(self.frames, axis=0), np.asarray(self.labels, dtype=object)


def _perform(task: TaskDefinition, rec: _Recorder, style: ParticipantStyle, rng: np.random.Generator,
             order: tuple[str, ...] | None = None) -> None:
    """Play the task's actions (in ``order``, default the task's) with ``style`` (already varied for this
    demonstration)."""
    speed = style.speed
    bias = np.array([*style.approach_bias, 0.0])
    place_bias = np.array([*style.place_bias, 0.0])
    rec.idle(rng.uniform(0.2, 0.5), "")
    for spec in (task.action(name) for name in order) if order is not None else task.actions:
        obj = task.index(spec.obj)
        if spec.kind == "reach":
            target = rec.p[obj] + bias + rng.normal(0, 0.003, 3) * [1, 1, 0]
            if task.skill_style == "lift":  # the reach ends at the grasp pose
                target[2] = rec.p[obj, 2] + style.grasp_height + rng.normal(0, 0.002)
            else:
                target[2] = rec.p[obj, 2] + style.pregrasp_height + rng.normal(0, 0.003)
            distance = float(np.linalg.norm(target - rec.p[0]))
            rec.move(target, speed * (0.6 + 1.3 * distance) * rng.uniform(0.9, 1.1), style.reach_lift, spec.name)
            rec.idle(style.dwell * rng.uniform(0.7, 1.3), spec.name)
        elif spec.kind == "grasp" and task.skill_style == "lift":
            _close_and_lift(rec, spec, obj, style, rng)
        elif spec.kind == "grasp":
            target = rec.p[0].copy()
            target[2] = rec.p[obj, 2] + style.grasp_height + rng.normal(0, 0.002)
            start = len(rec.labels)
            rec.move(target, speed * rng.uniform(0.25, 0.35), 0.0, spec.name)
            rec.idle(speed * rng.uniform(0.12, 0.2), spec.name)
            rec.grasp(obj)
            rec.grasp_frames.append((obj, start + 2, len(rec.labels) - 3))
        elif spec.kind == "carry":
            goal = rec.p[task.index(spec.target)] + place_bias + rng.normal(0, 0.004, 3) * [1, 1, 0]
            base = task.index(spec.target)
            lowest = rec.p[base, 2] + task.objects[base].half_height + task.objects[obj].half_height + 0.01
            goal[2] = max(rec.p[base, 2] + spec.height + style.carry_height + rng.normal(0, 0.006), lowest)
            target = goal - rec.offset
            distance = float(np.linalg.norm(target - rec.p[0]))
            rec.move(target, speed * (0.7 + 1.3 * distance) * rng.uniform(0.9, 1.1), style.carry_lift, spec.name)
            rec.idle(style.dwell * rng.uniform(0.7, 1.3), spec.name)
        elif spec.kind == "drop":
            rec.idle(speed * rng.uniform(0.12, 0.2), spec.name)  # opening the hand
            rec.release(spec.name, speed * rng.uniform(0.3, 0.45), bounce=0.025)
        elif spec.kind == "place":
            rest = task.rest_height(rec.p, obj, frozenset({0, obj}))
            target = rec.p[0].copy()
            target[2] += rest + 0.002 - rec.p[obj, 2]
            rec.move(target, speed * rng.uniform(0.25, 0.35), 0.0, spec.name)
            rec.idle(speed * rng.uniform(0.06, 0.12), spec.name)
            rec.release(spec.name, speed * rng.uniform(0.25, 0.35), bounce=0.0)
        else:  # pragma: no cover - ActionKind is closed
            raise ConfigError(f"unknown action kind {spec.kind!r}")
    rec.idle(rng.uniform(0.2, 0.5), "")


def _close_and_lift(rec: _Recorder, spec: ActionSpec, obj: int, style: ParticipantStyle,
                    rng: np.random.Generator) -> None:
    """A ``lift``-style grasp: the hand closes where the reach left it (the object is held from the first
    frame on, so the hand-object offset stays what it was), then lifts hand and object together by the
    participant's ``lift_height`` (about :data:`~.tasks.GRASP_LIFT`) in a short minimum-jerk motion."""
    start = len(rec.labels)
    rec.grasp(obj)
    rec.idle(style.speed * rng.uniform(0.12, 0.2), spec.name)  # closing the hand
    rec.grasp_frames.append((obj, start + 2, len(rec.labels) - 3))
    target = rec.p[0] + np.array([0.0, 0.0, style.lift_height])
    rec.move(target, style.speed * rng.uniform(0.25, 0.35), 0.0, spec.name)


def _vary(style: ParticipantStyle, rng: np.random.Generator) -> ParticipantStyle:
    """This demonstration's style: the participant's, varied a little."""
    return ParticipantStyle(
        speed=style.speed * rng.uniform(0.92, 1.08),
        reach_lift=style.reach_lift * rng.uniform(0.8, 1.2),
        carry_lift=style.carry_lift * rng.uniform(0.8, 1.2),
        pregrasp_height=style.pregrasp_height + rng.normal(0, 0.004),
        grasp_height=style.grasp_height + rng.normal(0, 0.0015),
        approach_bias=(style.approach_bias[0] + rng.normal(0, 0.003), style.approach_bias[1] + rng.normal(0, 0.003)),
        carry_height=style.carry_height + rng.normal(0, 0.004),
        place_bias=(style.place_bias[0] + rng.normal(0, 0.002), style.place_bias[1] + rng.normal(0, 0.002)),
        dwell=style.dwell * rng.uniform(0.8, 1.2),
        marker_noise=style.marker_noise,
        dropout_rate=style.dropout_rate,
        grasp_occlusion=style.grasp_occlusion,
        label_jitter=style.label_jitter,
        lift_height=style.lift_height + rng.normal(0, 0.002),  # drawn last: the others as before
    )


def _observe(true: np.ndarray, style: ParticipantStyle, grasp_frames: list[tuple[int, int, int]],
             rate: float, rng: np.random.Generator) -> np.ndarray:
    """Marker observations: noise, dropout runs and grasp occlusions. (T, n, 3) -> (T, n, 3), NaN = unseen."""
    n_frames, n_objects, _ = true.shape
    observed = true + rng.normal(0.0, style.marker_noise, true.shape)
    hidden = np.zeros((n_frames, n_objects), dtype=bool)
    margin = 3
    for obj in range(n_objects):
        if obj == 1:  # the table is the reference marker, always seen
            continue
        n_runs = rng.poisson(style.dropout_rate * n_frames / rate)
        for _ in range(n_runs):
            start = int(rng.integers(margin, max(margin + 1, n_frames - margin - 8)))
            hidden[start:start + int(rng.integers(2, 9)), obj] = True
    for obj, first, last in grasp_frames:
        if rng.uniform() < style.grasp_occlusion and last > first + 4:
            length = int(rng.integers(4, min(15, last - first) + 1))
            start = int(rng.integers(first, last - length + 2))
            hidden[start:start + length, obj] = True
    hidden[:margin] = hidden[-margin:] = False
    observed[hidden] = np.nan
    return observed


def _jitter_labels(labels: np.ndarray, max_shift: int, rng: np.random.Generator, min_length: int = 6) -> np.ndarray:
    """Shift every boundary between two labels by up to ``max_shift`` frames (segments keep ``min_length``)."""
    change = [0, *(int(i) + 1 for i in np.flatnonzero(labels[1:] != labels[:-1])), len(labels)]
    segments = [(labels[a], a, b) for a, b in zip(change[:-1], change[1:])]
    bounds = [s[1] for s in segments] + [len(labels)]
    for k in range(1, len(segments)):
        low, high = bounds[k - 1] + min_length, bounds[k + 1] - min_length
        shifted = bounds[k] + int(rng.integers(-max_shift, max_shift + 1))
        bounds[k] = int(np.clip(shifted, low, max(low, high)))
    out = np.empty(len(labels), dtype=object)
    for k, (label, _, _) in enumerate(segments):
        out[bounds[k]:bounds[k + 1]] = label
    return out


def participant_name(participant: int) -> str:
    """Folder name of participant number ``participant`` (from 0): ``p01``, ``p02``, ..."""
    return f"p{participant + 1:02d}"


def demo_name(demo: int) -> str:
    """File stem of demonstration number ``demo`` (from 0): ``demo1``, ``demo2``, ..."""
    return f"demo{demo + 1}"


def demonstration_order(task: TaskDefinition, participant: int, demo: int, seed: int = 0,
                        fixed_order: bool = False) -> tuple[str, ...]:
    """The order of the actions in demonstration ``demo`` of ``participant`` (both from 0).

    With several :attr:`~.tasks.TaskDefinition.orders`, a participant's demonstrations come in blocks
    of that many; each block shows every order once, in a random arrangement (so two demonstrations
    show both orders, and the first one's order is either). ``fixed_order``: always the first order.
    """
    orders = task.demonstrated_orders
    if fixed_order or len(orders) == 1:
        return orders[0]
    block, within = divmod(demo, len(orders))
    arrangement = _rng(task, seed, participant, block, 3).permutation(len(orders))
    return orders[int(arrangement[within])]


def simulate_trajectory(task: TaskDefinition, participant: int, demo: int, seed: int = 0,
                        fixed_order: bool = False) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The true and the observed marker trajectories and the labels of one demonstration (in
    :func:`demonstration_order`).

    Returns:
        ``true`` (T, n_objects, 3) and ``observed`` (T, n_objects, 3, NaN = unseen), metres, and the
        jittered labels (T,) (``""`` = none).
    """
    if participant < 0 or demo < 0:
        raise ConfigError(f"participant and demo are numbered from 0, got {participant}, {demo}")
    style = _vary(participant_style(task, participant, seed), _rng(task, seed, participant, demo, 1))
    rng = _rng(task, seed, participant, demo, 2)
    scene = task.sample_scene(rng)
    scene[0] += rng.normal(0.0, 1.0, 3) * np.array([0.04, 0.03, 0.02])
    rec = _Recorder(task, scene, task.sample_rate, rng)
    _perform(task, rec, style, rng, demonstration_order(task, participant, demo, seed, fixed_order))
    true, labels = rec.trajectory()
    observed = _observe(true, style, rec.grasp_frames, task.sample_rate, rng)
    return true, observed, _jitter_labels(labels, style.label_jitter, rng)


def demonstrated_scene(task: TaskDefinition, participant: int, demo: int, seed: int = 0) -> np.ndarray:
    """The true start scene of a simulated demonstration (hand at that demonstration's rest pose),
    shape (n_objects, 3), metres -- e.g. to start a :class:`~.world.World` in a demonstrated situation."""
    true, _, _ = simulate_trajectory(task, participant, demo, seed)
    return true[0].copy()


def participant_index(name: str) -> int | None:
    """The number (from 0) of a participant folder named as :func:`participant_name` does, else None."""
    if len(name) >= 2 and name[0] == "p" and name[1:].isdigit():
        return int(name[1:]) - 1
    return None


def simulate_demonstration(task: TaskDefinition, participant: int, demo: int, seed: int = 0,
                           fixed_order: bool = False) -> Demonstration:
    """One simulated demonstration of ``task`` by participant ``participant`` (from 0), number ``demo``
    (``fixed_order``: see :func:`demonstration_order`).

    Returns a :class:`~bt_learner_ros.data.dataset.Demonstration` with ``t`` in seconds at the task's sample
    rate and the task's features (metres, rounded to 10 micrometres, NaN where a marker was unseen).
    """
    _, observed, labels = simulate_trajectory(task, participant, demo, seed, fixed_order)
    values = np.round(task.layout.compute(observed), VALUE_DECIMALS)
    t = np.round(np.arange(len(labels)) / task.sample_rate, 6)
    return Demonstration(participant_name(participant), demo_name(demo), t, labels, task.feature_names, values)


def simulate_dataset(task: str, out: Path, participants: int | None = None, demos: int | None = None,
                     seed: int = 0, fixed_order: bool = False,
                     skill_style: str = DEFAULT_SKILL_STYLE) -> DemonstrationSet:
    """Simulate ``participants`` x ``demos`` demonstrations of ``task`` and write them under ``out``.

    Writes ``out/<participant>/<demo>.csv`` (the dataset contract) and ``out/task.yaml`` (goal,
    necessary conditions, ``baseline_features``, learning hints, ``skill_style``). ``None`` = the paper's
    counts (trash 19 x 3, stacking 10 x 6, tidy 10 x 4). ``fixed_order``: a task with several orders is
    demonstrated in its first one only (:func:`demonstration_order`). ``skill_style``: how the hand
    picks objects up (:data:`~.tasks.SKILL_STYLES`); ``bt-learn evaluate`` runs the robot's skills of
    the same style. Returns the set as written.
    """
    definition = get_task(task, skill_style)
    participants = definition.participants if participants is None else participants
    demos = definition.demos if demos is None else demos
    if participants < 1 or demos < 1:
        raise ConfigError(f"expected at least 1 participant and 1 demonstration, got {participants} x {demos}")
    out = Path(out)
    ensure_folder(out)
    spec = definition.task_spec()
    spec.extra["simulation"] = {"seed": int(seed), "participants": participants, "demos": demos}
    if len(definition.demonstrated_orders) > 1:
        spec.extra["simulation"]["orders"] = "fixed" if fixed_order else "mixed"
    written = []
    for p in range(participants):
        for d in range(demos):
            demo = simulate_demonstration(definition, p, d, seed, fixed_order)
            write_demonstration(demo, out / demo.participant / f"{demo.name}.csv")
            written.append(demo)
    write_task(spec, out / TASK_FILE)
    return DemonstrationSet(out, written, spec)
