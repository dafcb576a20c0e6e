"""The paper's two tasks and a tidy-up task: objects, feature layouts, actions and their skills,
necessary conditions.

Both tasks live on a table, in the table frame (the ``table`` marker is the origin, on the table
surface; x right, y away from the demonstrator, z up; metres). Each object's marker sits at its centre,
except containers (the trashcan), whose marker sits at the centre of their bottom.

**Trash disposal** (paper: 19 participants x 3 demonstrations, 67 features, 13 necessary conditions).
A crumpled paper ball (``trash``, radius 3 cm) lies somewhere on the table; the demonstrator picks it
up and drops it into a desk trashcan (``trashcan``, radius 10 cm, rim 22 cm) that stands on the table.
Tracked objects, in configuration order: ``hand, table, trash, trashcan, mug, box, book, lamp`` -- the
hand, the table (reference marker), the two task objects and four static distractors that stand on
the table and are never touched. The two moving objects (``hand``, ``trash``) keep all four pair
components (d, dx, dy, dz) with every other object: 13 pairs, 52 features. Pairs of two static
objects (``table, trashcan, mug, box, book, lamp``: 15 pairs) keep only their distance ``d``, as a
perception configuration that does not want three redundant constant columns per static pair would:
15 features. 52 + 15 = **67**. Those 15 distances are the "low-variance but irrelevant" features of a
real recording: they never change, so variance-based selectors take them as conditions.

Actions: ``Move-to-Trash`` (reach above the trash), ``Grasp-Trash`` (descend and close the hand; see
"Skill styles" for the other way),
``Move-to-Trashcan`` (carry it above the trashcan's opening), ``Drop-Trash`` (open the hand: it falls
in). Goal: the trash lies inside the trashcan.

**Stacking three cubes** (paper: 10 participants x 6 demonstrations, 97 features, 44 conditions).
Three 5 cm cubes lie on the table; ``cube2`` goes on ``cube1``, then ``cube3`` on ``cube2``.
Tracked objects: ``hand, table, cube1, cube2, cube3, mug, box, book``. Every pair with the hand or a
cube keeps all four components: 22 pairs, 88 features. The six pairs of scenery objects (``table,
mug, box, book``) keep their distance (6 features), and the three scenery objects' heights above the
table (``dz_table_mug``, ``dz_table_box``, ``dz_table_book``) are kept as a stacking perception
configuration tracks the height of everything above the support plane: 3 features. 88 + 6 + 3 = **97**.

Actions (each cube: reach, grasp, carry over its base, place): ``Move-to-Cube2``, ``Grasp-Cube2``,
``Move-Cube2-to-Cube1``, ``Place-Cube2``, ``Move-to-Cube3``, ``Grasp-Cube3``, ``Move-Cube3-to-Cube2``,
``Place-Cube3``. Goal: cube2 rests on cube1 and cube3 on cube2.

**Tidy-up** (not in the paper: a task whose demonstrated order really varies; 10 participants x 4
demonstrations, 117 features, 26 necessary conditions). A crumpled paper ball (``paper``) goes into
the trashcan and a crushed cup (``cup``, both radius 3 cm) into a second desk bin (``bin``, like the
trashcan); a participant handles them in either order, drawn per demonstration (each pair of a
participant's demonstrations shows both orders, in a random arrangement; :attr:`TaskDefinition.orders`).
Tracked objects, in configuration order: ``hand, table, paper, cup, trashcan, bin, mug, box, book,
lamp`` -- the trash task's scene with a second object and a second container. The three moving objects
keep all four pair components with every other object (9 + 8 + 7 = 24 pairs, 96 features), the 21 pairs
of static objects their distance: 96 + 21 = **117**. Actions per object, as in the trash task:
``Move-to-Paper``, ``Grasp-Paper``, ``Move-Paper-to-Trashcan``, ``Drop-Paper``, and ``Move-to-Cup``,
``Grasp-Cup``, ``Move-Cup-to-Bin``, ``Drop-Cup``. Goal: the paper lies in the trashcan and the cup in
the bin. Necessary conditions and baseline features: the trash task's 13 and 7 for each object.
(Two pieces into one can would let the second land on the first or beside it, so that the first
piece's height in the can -- part of its goal -- depends on the order.)

**Skill styles** (:data:`SKILL_STYLES`, :attr:`TaskDefinition.skill_style`; every task comes in both,
``get_task(name, skill_style)``, ``bt-learn simulate --style``; the demonstrations and the robot's
skills of a dataset share its style, written to ``task.yaml`` as ``skill_style``):

- ``descend`` (the default; the recordings the paper describes): a reach ends at a pre-grasp pose
  :data:`PREGRASP_HEIGHT` above the object; the grasp descends to :data:`GRASP_HEIGHT` and closes. "Hand
  at the object" and "holding it" differ in the hand-object distance.
- ``lift``: a reach ends at the grasp pose, :data:`GRASP_HEIGHT` above the object; the grasp closes the
  hand and lifts the object :data:`GRASP_LIFT` off its support. The hand marker's offset to the object
  does not change during the grasp (a marker on the back of a hand, a robot's pick skill that ends its
  reach at the grasp pose): the grasp's only effect is the object's height over what it lay on. The
  carry, drop and place that follow are the same in both styles (the object is carried from the lifted
  pose; a placed object is lowered onto its support from the carry's end). Each grasp's necessary
  post-conditions are what it changes: its post-condition on ``dz_table_<object>`` (lifted) instead of
  the descend style's two on the hand's distance and height to the object, which the lift style's grasp
  leaves as the reach left them (trash 12 necessary conditions, stacking 42, tidy 24; :func:`_held`).

**Skills** (what the robot does for each action kind, :class:`ActionSpec`; the world simulator runs
them with the same minimum-jerk kinematics the human demonstrations are generated with):

- ``reach``: move the hand to ``height`` above ``obj`` (replanning if the object moves). Fails at
  once if the hand already holds something.
- ``grasp``: ``descend`` style -- descend to ``height`` above ``obj`` and close: the object is attached
  to the hand. ``lift`` style -- close the hand at the grasp pose (a hand a halted reach left short of
  it is brought there as the fingers close) and lift hand and object by ``lift``. Succeeds at once if
  ``obj`` is already held; fails at once if another object is held or the hand is not at the grasp's
  start: ``descend`` -- within :data:`GRASP_REACH` of the
  pre-grasp pose (horizontally, and not below the object); ``lift`` -- within :data:`GRASP_REACH` of the
  grasp pose horizontally and within :data:`GRASP_HEIGHT_TOLERANCE` of its height.
- ``carry``: move the held ``obj`` to ``height`` above ``target``'s marker, with a lift on the way.
  Fails at once if ``obj`` is not held.
- ``drop``: open the hand; ``obj`` falls onto what lies below (into a container when above its
  opening); the hand then retreats upwards. Fails at once if ``obj`` is not held.
- ``place``: lower the held ``obj`` until it rests on what lies below, open, retreat. Fails at once if
  ``obj`` is not held.

**Necessary conditions** (the manually defined ones N_cs counts): for trash, 13 -- the hand-trash
distance and height around reaching and grasping, the trash-trashcan relation around carrying and
dropping. For stacking, 22 per cube -- the hand-cube relation for reaching and grasping, the
cube-on-cube relation (distance and all three components) for carrying and placing. Each holds in
every demonstration at the phase it names (tested).

**Baseline features** (the ILBERT baseline's pre-defined set; the paper uses 7 for trash): trash --
``d_hand_trash, dz_hand_trash, d_hand_trashcan, d_trash_trashcan, dx_trash_trashcan, dy_trash_trashcan,
dz_table_trash``; stacking -- the hand-cube distances and the cube-on-cube relations (11 features).
"""

from __future__ import annotations

import math
import zlib
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from bt_learner_ros.data.features import FeatureLayout, pair_feature_names, parse_feature
from bt_learner_ros.data.task import NecessaryCondition, TaskSpec
from bt_learner_ros.errors import ConfigError

ObjectRole = Literal["hand", "movable", "static"]
ActionKind = Literal["reach", "grasp", "carry", "drop", "place"]
SkillStyle = Literal["descend", "lift"]
SKILL_STYLES: tuple[str, ...] = ("descend", "lift")
"""How a task's hand picks an object up (module docstring, "Skill styles"): ``descend`` -- the reach ends
above the object and the grasp descends and closes (the paper's recordings, the default); ``lift`` -- the
reach ends at the grasp pose and the grasp closes and lifts the object."""
DEFAULT_SKILL_STYLE = "descend"

GRAVITY = 9.81  # m/s^2
FLOOR_Z = -0.75  # m, the floor below the table
GRASP_REACH = 0.05  # m: a grasp fails unless the hand is this close (horizontally) to its pre-grasp pose
ROBOT_SPEED = 0.30  # m/s: robot reach duration = ROBOT_MIN_DURATION + distance / ROBOT_SPEED
ROBOT_MIN_DURATION = 0.5  # s
RETREAT_HEIGHT = 0.08  # m the hand rises after releasing an object
SNAP_UP = 0.01  # m: an object released up to this far below a support's top still lands on it
GRASP_HEIGHT = 0.04  # m: the robot's hand marker above the grasped object's marker (both styles)
PREGRASP_HEIGHT = 0.085  # m: where a ``descend``-style reach ends, above the object's marker
GRASP_LIFT = 0.04
"""m: how far a ``lift``-style grasp lifts the object off its support (the robot's nominal; people vary it).

Derivation. From below: the lift is the grasp's only effect, so it must stand out of the marker noise of
the height of the object over its support, a difference of two markers with up to 3 mm noise per axis
each (the recordings' worst participant): sigma = 3 mm x sqrt(2) = 4.2 mm, and 4 sigma on either side of
a boundary between "lying" and "lifted" need 8 sigma = 3.4 cm. From above: it must stay below the world's
:data:`~bt_learner_ros.simulation.world.LIFTED` (5 cm), the height from which a held object counts as
carried (the ``carry`` perturbation trigger), so that a grasp is not yet a carry. 4 cm lies in between,
and within the 3-5 cm a person lifts an object off a table before carrying it away."""
GRASP_HEIGHT_TOLERANCE = 0.025
"""m: a ``lift``-style grasp fails unless the hand's height over the object is this close to the grasp
pose's (and the hand within :data:`GRASP_REACH` of it horizontally, as in the ``descend`` style).

Derivation: the grasp pose lies :data:`GRASP_HEIGHT` (4 cm) above the object's marker; the lowest
pre-grasp pose a demonstrator of the ``descend`` style stops at lies 7 cm above it (``ParticipantStyle``).
4 + 2.5 = 6.5 cm stays below it by 5 mm, more than twice the execution's marker noise (2 mm), so that a
grasp from any pre-grasp pose fails (the nominal one, 8.5 cm, by 2 cm), while a reach that a reactive tree
halted as soon as its post-conditions held, short of the grasp pose, still grasps."""


@dataclass(frozen=True)
class SceneObject:
    """A tracked object.

    Attributes:
        name: marker/object name (no ``_``).
        role: ``hand``, ``movable`` (a task object the hand moves) or ``static`` (never touched).
        position: nominal position of the marker, table frame, metres.
        spread: start-pose variation between demonstrations, metres per axis: half-widths of a uniform
            box for movable objects, standard deviation for static ones (a bumped object).
        half_height: marker height above the object's bottom, metres (0 for a container's bottom marker).
        footprint: half-widths (x, y) of what the object offers below or as an opening, metres.
        container_height: rim height for an open container (objects dropped over its opening land on
            its bottom), 0 for a solid object.
    """

    name: str
    role: ObjectRole
    position: tuple[float, float, float]
    spread: tuple[float, float, float] = (0.0, 0.0, 0.0)
    half_height: float = 0.0
    footprint: tuple[float, float] = (0.0, 0.0)
    container_height: float = 0.0

    @property
    def is_container(self) -> bool:
        return self.container_height > 0.0


@dataclass(frozen=True)
class ActionSpec:
    """A demonstrated action and the robot skill behind it (see the module docstring).

    Attributes:
        name: the action label (``Grasp-Trash``).
        kind: ``reach``, ``grasp``, ``carry``, ``drop`` or ``place``.
        obj: the object reached/grasped, or the held object carried/dropped/placed.
        target: where ``carry`` takes the held object (``drop``/``place``: where it should land).
        height: the robot's nominal geometry, metres: ``reach``/``grasp`` -- hand height above ``obj``;
            ``carry`` -- the held object's marker height above ``target``'s marker.
        lift: ``grasp`` only: how far the closed hand lifts ``obj`` off its support, metres (0 = the
            ``descend`` style's grasp, which lifts nothing).
    """

    name: str
    kind: ActionKind
    obj: str
    target: str = ""
    height: float = 0.0
    lift: float = 0.0


@dataclass(frozen=True)
class GoalRelation:
    """Part of a goal: ``obj`` lies ``in`` the container ``support`` or ``on`` the object ``support``."""

    obj: str
    relation: Literal["in", "on"]
    support: str


@dataclass(frozen=True)
class TaskDefinition:
    """Everything the simulation knows about a task (see the module docstring for the two tasks).

    Attributes:
        name: ``trash`` or ``stacking``.
        goal: one-line goal description.
        objects: the tracked objects, in configuration order (``objects[0]`` is the hand).
        layout: the feature layout (objects and kept features), shared with the perception node.
        actions: the demonstrated actions in order.
        goal_relations: what must hold at the end.
        necessary_conditions: the manually defined conditions (N_cs).
        baseline_features: the baseline's pre-defined feature set.
        participants, demos: the paper's dataset size.
        sample_rate: Hz.
        jitter_copies, jitter_sigma: the jittering augmentation recommended for learning (copies per
            demonstration, metres); 0 copies = none. The paper jitters the trash task's 3 demonstrations.
        time_limit: seconds a robot execution may take.
        table_extent: half-widths (x, y) of the table top, metres.
        start_regions: per movable object, the (x_min, x_max, y_min, y_max) box it starts in, metres.
        min_separation: minimum horizontal distance between movable start poses, metres.
        hand_rest: the hand's nominal rest pose, metres.
        orders: the orders (each a permutation of the action names) participants demonstrate the task
            in, drawn per demonstration; empty = always the order of ``actions``.
        skill_style: how the hand picks objects up (:data:`SKILL_STYLES`), in the demonstrations and in
            the robot's skills alike.
    """

    name: str
    goal: str
    objects: tuple[SceneObject, ...]
    layout: FeatureLayout
    actions: tuple[ActionSpec, ...]
    goal_relations: tuple[GoalRelation, ...]
    necessary_conditions: tuple[NecessaryCondition, ...]
    baseline_features: tuple[str, ...]
    participants: int
    demos: int
    sample_rate: float = 30.0
    jitter_copies: int = 0
    jitter_sigma: float = 0.0
    time_limit: float = 60.0
    table_extent: tuple[float, float] = (0.6, 0.4)
    start_regions: dict[str, tuple[float, float, float, float]] = field(default_factory=dict)
    min_separation: float = 0.1
    hand_rest: tuple[float, float, float] = (-0.05, -0.35, 0.12)
    orders: tuple[tuple[str, ...], ...] = ()
    skill_style: SkillStyle = "descend"

    def __post_init__(self) -> None:
        names = [o.name for o in self.objects]
        if tuple(names) != self.layout.objects:
            raise ConfigError(f"task {self.name}: layout objects {self.layout.objects} != objects {names}")
        if self.objects[0].role != "hand":
            raise ConfigError(f"task {self.name}: the first object must be the hand, got {names[0]!r}")
        features = set(self.layout.names)
        for cond in self.necessary_conditions:
            if cond.feature not in features:
                raise ConfigError(f"task {self.name}: necessary condition on unknown feature {cond.feature!r}")
            if cond.action not in self.action_names:
                raise ConfigError(f"task {self.name}: necessary condition on unknown action {cond.action!r}")
        unknown = sorted(set(self.baseline_features) - features)
        if unknown:
            raise ConfigError(f"task {self.name}: baseline features {unknown} are not features of the layout")
        for order in self.orders:
            if sorted(order) != sorted(self.action_names):
                raise ConfigError(f"task {self.name}: order {' > '.join(order)} is not a permutation of its actions")
        if self.skill_style not in SKILL_STYLES:
            raise ConfigError(f"task {self.name}: unknown skill style {self.skill_style!r}; "
                              f"expected one of {', '.join(SKILL_STYLES)}")

    @property
    def demonstrated_orders(self) -> tuple[tuple[str, ...], ...]:
        """The orders participants demonstrate the task in (:attr:`orders`, else ``actions``' own)."""
        return self.orders or (tuple(self.action_names),)

    @property
    def object_names(self) -> list[str]:
        return [o.name for o in self.objects]

    @property
    def action_names(self) -> list[str]:
        return [a.name for a in self.actions]

    @property
    def feature_names(self) -> list[str]:
        return self.layout.names

    @property
    def distractors(self) -> list[str]:
        """The static objects the task never uses: not the reference (``objects[1]``), not named by an
        action or a goal relation. Evaluation displaces them between demonstration and execution."""
        used = {a.obj for a in self.actions} | {a.target for a in self.actions if a.target}
        used |= {r.obj for r in self.goal_relations} | {r.support for r in self.goal_relations}
        return [o.name for o in self.objects[2:] if o.role == "static" and o.name not in used]

    @property
    def seed_key(self) -> int:
        """A stable number for this task, mixed into random seeds (the task's name only: both skill
        styles of a task draw the same scenes and participants)."""
        return zlib.crc32(self.name.encode())

    def index(self, name: str) -> int:
        """Index of object ``name`` in :attr:`objects` (and in position arrays)."""
        try:
            return self.object_names.index(name)
        except ValueError as err:
            raise ConfigError(f"task {self.name}: no object {name!r}; have {self.object_names}") from err

    def obj(self, name: str) -> SceneObject:
        return self.objects[self.index(name)]

    def action(self, name: str) -> ActionSpec:
        for spec in self.actions:
            if spec.name == name:
                return spec
        raise ConfigError(f"task {self.name}: no action {name!r}; have {self.action_names}")

    def task_spec(self) -> TaskSpec:
        """What ``task.yaml`` says: goal, necessary conditions, baseline features, learning hints."""
        extra = {
            "objects": self.object_names,
            "actions": self.action_names,
            "sample_rate": self.sample_rate,
            "baseline_features": list(self.baseline_features),
            "distractors": self.distractors,
            "jitter": {"copies": self.jitter_copies, "sigma": self.jitter_sigma},
            "skill_style": self.skill_style,
        }
        if self.orders:
            extra["orders"] = [list(o) for o in self.orders]
        return TaskSpec(self.name, self.goal, list(self.necessary_conditions), extra)

    # -- scenes ---------------------------------------------------------------------------------------

    def nominal_positions(self) -> np.ndarray:
        """Nominal marker positions, shape (n_objects, 3), metres; the hand at its rest pose."""
        positions = np.array([o.position for o in self.objects], dtype=float)
        positions[0] = self.hand_rest
        return positions

    def sample_scene(self, rng: np.random.Generator) -> np.ndarray:
        """A start scene: movable objects placed in their start regions (apart from each other), static
        ones at their nominal pose plus a small bump, the hand at rest. Shape (n_objects, 3), metres."""
        positions = self.nominal_positions()
        placed: list[np.ndarray] = []
        for i, spec in enumerate(self.objects):
            if spec.role == "static":
                positions[i] += rng.normal(0.0, 1.0, 3) * np.asarray(spec.spread)
                positions[i, 2] = spec.position[2]  # it still stands on the table
            elif spec.role == "movable":
                x0, x1, y0, y1 = self.start_regions[spec.name]
                for _ in range(200):
                    xy = np.array([rng.uniform(x0, x1), rng.uniform(y0, y1)])
                    if all(np.linalg.norm(xy - p) >= self.min_separation for p in placed):
                        break
                placed.append(xy)
                positions[i, :2] = xy
                positions[i, 2] = spec.half_height
        return positions

    def random_table_spot(self, rng: np.random.Generator, positions: np.ndarray, obj: str) -> np.ndarray:
        """Where a knocked-off ``obj`` ends up: a free spot in its start region, resting on the table."""
        spec = self.obj(obj)
        x0, x1, y0, y1 = self.start_regions[spec.name]
        others = [positions[self.index(o.name), :2] for o in self.objects if o.role == "movable" and o.name != obj]
        xy = np.array([rng.uniform(x0, x1), rng.uniform(y0, y1)])
        for _ in range(200):
            if all(np.linalg.norm(xy - p) >= self.min_separation for p in others):
                break
            xy = np.array([rng.uniform(x0, x1), rng.uniform(y0, y1)])
        return np.array([xy[0], xy[1], spec.half_height])

    # -- physics: what lies below ---------------------------------------------------------------------

    def rest_height(self, positions: np.ndarray, index: int, ignore: frozenset[int] = frozenset()) -> float:
        """The marker height at which object ``index`` comes to rest when let go at its current x, y.

        It lands on the highest support below its bottom (or at most :data:`SNAP_UP` above it): the
        bottom of a container whose opening it is over, the top of an object whose footprint it is
        over, the table top, or the floor. Objects in ``ignore`` (the held one, falling ones) are no
        support. Metres.
        """
        spec = self.objects[index]
        x, y, z = positions[index]
        bottom = z - spec.half_height
        best = FLOOR_Z
        tx, ty = self.table_extent
        if abs(x) <= tx and abs(y) <= ty:
            best = 0.0
        for j, other in enumerate(self.objects):
            if j == index or j in ignore or other.role == "hand" or other.name == "table":
                continue
            ox, oy, oz = positions[j]
            if np.isnan(ox):
                continue
            fx, fy = other.footprint
            if other.is_container:
                if math.hypot(x - ox, y - oy) <= fx and bottom >= oz - 1e-6:
                    best = max(best, oz)
            elif abs(x - ox) <= fx and abs(y - oy) <= fy:
                top = oz + other.half_height
                if top <= bottom + SNAP_UP:
                    best = max(best, top)
        return best + spec.half_height

    def relation_holds(self, relation: GoalRelation, positions: np.ndarray) -> bool:
        """Whether ``relation`` holds for marker positions ``positions`` (n_objects, 3), metres."""
        p = positions[self.index(relation.obj)]
        s = positions[self.index(relation.support)]
        spec, support = self.obj(relation.obj), self.obj(relation.support)
        if np.isnan(p).any() or np.isnan(s).any():
            return False
        if relation.relation == "in":
            return bool(math.hypot(*(p[:2] - s[:2])) <= support.footprint[0]
                        and s[2] <= p[2] - spec.half_height + 1e-3 <= s[2] + support.container_height)
        fx, fy = support.footprint
        dz = p[2] - s[2] - (support.half_height + spec.half_height)
        return bool(abs(p[0] - s[0]) <= 0.6 * fx and abs(p[1] - s[1]) <= 0.6 * fy and abs(dz) <= 0.01)

    def goal_reached(self, positions: np.ndarray) -> bool:
        """Whether every goal relation holds (the caller checks that nothing is held or falling)."""
        return all(self.relation_holds(r, positions) for r in self.goal_relations)


# -- kinematics shared by the demonstration generator and the world -----------------------------------


def minimum_jerk(s: np.ndarray | float) -> np.ndarray:
    """Minimum-jerk time scaling 10 s^3 - 15 s^4 + 6 s^5 of normalised time ``s`` in [0, 1] (clipped)."""
    s = np.clip(np.asarray(s, dtype=float), 0.0, 1.0)
    return s**3 * (10.0 - 15.0 * s + 6.0 * s**2)


def reach_path(start: np.ndarray, end: np.ndarray, s: np.ndarray | float, lift: float = 0.0) -> np.ndarray:
    """Points of a minimum-jerk reach from ``start`` to ``end`` (3,) at normalised times ``s`` (N,).

    The straight-line minimum-jerk profile (Flash & Hogan) plus an upward bump of peak ``lift`` metres
    halfway, the arc a hand takes over the table. Returns shape (N, 3) (or (3,) for a scalar ``s``).
    """
    scalar = np.ndim(s) == 0
    s = np.atleast_1d(np.clip(np.asarray(s, dtype=float), 0.0, 1.0))
    profile = minimum_jerk(s)[:, None]
    points = start[None, :] + (end - start)[None, :] * profile
    points[:, 2] += lift * 4.0 * profile[:, 0] * (1.0 - profile[:, 0])
    return points[0] if scalar else points


def robot_duration(distance: float) -> float:
    """Seconds the robot takes for a reach of ``distance`` metres."""
    return ROBOT_MIN_DURATION + distance / ROBOT_SPEED


def fall_time(height: float) -> float:
    """Seconds an object takes to fall ``height`` metres from rest."""
    return math.sqrt(2.0 * max(height, 0.0) / GRAVITY)


# -- the tasks ------------------------------------------------------------------------------------------


def _static_pair_features(objects: tuple[SceneObject, ...], keep_dz_with: str = "") -> list[str]:
    """The layout's features: all four components for pairs with a non-static object; for two static
    objects only ``d`` (plus ``dz`` when one of them is ``keep_dz_with``)."""
    role = {o.name: o.role for o in objects}
    kept = []
    for name in pair_feature_names([o.name for o in objects]):
        component, a, b = parse_feature(name, role)  # type: ignore[misc]  # a name of these objects
        if role[a] != "static" or role[b] != "static" or component == "d":
            kept.append(name)
        elif component == "dz" and keep_dz_with in (a, b):
            kept.append(name)
    return kept


_DESK_DISTRACTORS = (
    SceneObject("mug", "static", (-0.42, 0.18, 0.05), spread=(0.001, 0.001, 0.0), half_height=0.05,
                footprint=(0.04, 0.04)),
    SceneObject("box", "static", (0.05, 0.33, 0.04), spread=(0.001, 0.001, 0.0), half_height=0.04,
                footprint=(0.08, 0.05)),
    SceneObject("book", "static", (-0.32, -0.22, 0.015), spread=(0.001, 0.001, 0.0), half_height=0.015,
                footprint=(0.1, 0.07)),
    SceneObject("lamp", "static", (0.5, 0.33, 0.2), spread=(0.001, 0.001, 0.0), half_height=0.2,
                footprint=(0.06, 0.06)),
)
"""The four static distractors on the desk of the trash and tidy-up tasks (never touched)."""


def _pick(move: str, grasp: str, obj: str, style: str) -> tuple[ActionSpec, ActionSpec]:
    """The reach to ``obj`` and its grasp, in skill style ``style`` (module docstring, "Skill styles")."""
    if style == "lift":
        return (ActionSpec(move, "reach", obj, height=GRASP_HEIGHT),
                ActionSpec(grasp, "grasp", obj, height=GRASP_HEIGHT, lift=GRASP_LIFT))
    return ActionSpec(move, "reach", obj, height=PREGRASP_HEIGHT), ActionSpec(grasp, "grasp", obj, height=GRASP_HEIGHT)


def _held(grasp: str, obj: str, style: str) -> tuple[NecessaryCondition, ...]:
    """The grasp's necessary post-conditions: what the grasp changes in style ``style``.

    ``descend``: the hand's distance and height to ``obj`` (the hand comes down from the pre-grasp pose to
    the grasp pose: "held" differs from "hand at the object" in these two relations). ``lift``: the reach
    already ends at the grasp pose, and the grasp only closes the hand and lifts ``obj`` by
    :data:`GRASP_LIFT`: the hand's relations to ``obj`` stay as the reach left them (no demonstration can
    show them as an effect of the grasp), and the grasp's one effect is ``obj``'s height over the table it
    lay on, ``dz_table_<obj>``."""
    if style == "lift":
        return (NecessaryCondition(grasp, "post", f"dz_table_{obj}"),)
    return NecessaryCondition(grasp, "post", f"d_hand_{obj}"), NecessaryCondition(grasp, "post", f"dz_hand_{obj}")


def _trash(style: str = DEFAULT_SKILL_STYLE) -> TaskDefinition:
    objects = (
        SceneObject("hand", "hand", (-0.05, -0.35, 0.12)),
        SceneObject("table", "static", (0.0, 0.0, 0.0), footprint=(0.6, 0.4)),
        SceneObject("trash", "movable", (-0.1, 0.05, 0.03), half_height=0.03, footprint=(0.03, 0.03)),
        SceneObject("trashcan", "static", (0.35, 0.12, 0.0), spread=(0.004, 0.004, 0.0), footprint=(0.1, 0.1),
                    container_height=0.22),
        *_DESK_DISTRACTORS,
    )
    layout = FeatureLayout(tuple(o.name for o in objects), tuple(_static_pair_features(objects)))
    actions = (
        *_pick("Move-to-Trash", "Grasp-Trash", "trash", style),
        ActionSpec("Move-to-Trashcan", "carry", "trash", "trashcan", height=0.31),
        ActionSpec("Drop-Trash", "drop", "trash", "trashcan"),
    )
    nc = NecessaryCondition
    necessary = (
        nc("Move-to-Trash", "post", "d_hand_trash"),
        nc("Move-to-Trash", "post", "dz_hand_trash"),
        nc("Grasp-Trash", "pre", "d_hand_trash"),
        nc("Grasp-Trash", "pre", "dz_hand_trash"),
        *_held("Grasp-Trash", "trash", style),
        nc("Move-to-Trashcan", "pre", "d_hand_trash"),
        nc("Move-to-Trashcan", "post", "d_trash_trashcan"),
        nc("Move-to-Trashcan", "post", "dx_trash_trashcan"),
        nc("Move-to-Trashcan", "post", "dy_trash_trashcan"),
        nc("Drop-Trash", "pre", "d_trash_trashcan"),
        nc("Drop-Trash", "post", "d_trash_trashcan"),
        nc("Drop-Trash", "post", "dz_trash_trashcan"),
    )
    baseline = ("d_hand_trash", "dz_hand_trash", "d_hand_trashcan", "d_trash_trashcan", "dx_trash_trashcan",
                "dy_trash_trashcan", "dz_table_trash")
    return TaskDefinition(
        name="trash",
        goal="the trash lies inside the trashcan",
        objects=objects,
        layout=layout,
        actions=actions,
        goal_relations=(GoalRelation("trash", "in", "trashcan"),),
        necessary_conditions=necessary,
        baseline_features=baseline,
        participants=19,
        demos=3,
        jitter_copies=4,
        jitter_sigma=0.004,
        time_limit=30.0,
        start_regions={"trash": (-0.3, 0.1, -0.1, 0.2)},
        skill_style=style,
    )


def _cube_actions(cube: str, base: str, clearance: float, style: str) -> tuple[ActionSpec, ...]:
    c, b = cube.capitalize(), base.capitalize()
    return (
        *_pick(f"Move-to-{c}", f"Grasp-{c}", cube, style),
        ActionSpec(f"Move-{c}-to-{b}", "carry", cube, base, height=0.05 + clearance),
        ActionSpec(f"Place-{c}", "place", cube, base),
    )


def _cube_conditions(cube: str, base: str, style: str) -> tuple[NecessaryCondition, ...]:
    """The 22 necessary conditions of moving ``cube`` onto ``base`` (21 in the ``lift`` style, :func:`_held`)."""
    c, b = cube.capitalize(), base.capitalize()
    move, grasp, carry, place = f"Move-to-{c}", f"Grasp-{c}", f"Move-{c}-to-{b}", f"Place-{c}"
    nc = NecessaryCondition
    on = [f"{k}_{base}_{cube}" for k in ("d", "dx", "dy", "dz")]
    hand = [f"{k}_hand_{cube}" for k in ("d", "dx", "dy", "dz")]
    return (
        *(nc(move, "post", f) for f in hand),                                   # 4: hand over the cube
        nc(grasp, "pre", hand[0]), nc(grasp, "pre", hand[3]),                   # 2: close enough to grasp
        *_held(grasp, cube, style),                                             # 2: held (lift: 1, lifted)
        nc(carry, "pre", hand[0]),                                              # 1: still held
        *(nc(carry, "post", f) for f in on), nc(carry, "post", f"d_hand_{base}"),  # 5: over its base
        nc(place, "pre", on[0]), nc(place, "pre", on[1]), nc(place, "pre", on[2]), nc(place, "pre", hand[0]),  # 4
        *(nc(place, "post", f) for f in on),                                    # 4: on its base
    )


def _stacking(style: str = DEFAULT_SKILL_STYLE) -> TaskDefinition:
    cube = {"half_height": 0.025, "footprint": (0.025, 0.025)}
    objects = (
        SceneObject("hand", "hand", (-0.05, -0.35, 0.12)),
        SceneObject("table", "static", (0.0, 0.0, 0.0), footprint=(0.6, 0.4)),
        SceneObject("cube1", "movable", (0.1, 0.05, 0.025), **cube),
        SceneObject("cube2", "movable", (-0.2, 0.0, 0.025), **cube),
        SceneObject("cube3", "movable", (-0.25, 0.2, 0.025), **cube),
        SceneObject("mug", "static", (0.42, 0.2, 0.05), spread=(0.001, 0.001, 0.0), half_height=0.05,
                    footprint=(0.04, 0.04)),
        SceneObject("box", "static", (0.05, 0.34, 0.04), spread=(0.001, 0.001, 0.0), half_height=0.04,
                    footprint=(0.08, 0.05)),
        SceneObject("book", "static", (0.35, -0.2, 0.015), spread=(0.001, 0.001, 0.0), half_height=0.015,
                    footprint=(0.1, 0.07)),
    )
    layout = FeatureLayout(tuple(o.name for o in objects), tuple(_static_pair_features(objects, "table")))
    actions = _cube_actions("cube2", "cube1", 0.035, style) + _cube_actions("cube3", "cube2", 0.035, style)
    necessary = _cube_conditions("cube2", "cube1", style) + _cube_conditions("cube3", "cube2", style)
    baseline = ("d_hand_cube1", "d_hand_cube2", "d_hand_cube3",
                "d_cube1_cube2", "dx_cube1_cube2", "dy_cube1_cube2", "dz_cube1_cube2",
                "d_cube2_cube3", "dx_cube2_cube3", "dy_cube2_cube3", "dz_cube2_cube3")
    return TaskDefinition(
        name="stacking",
        goal="cube2 rests on cube1 and cube3 on cube2",
        objects=objects,
        layout=layout,
        actions=actions,
        goal_relations=(GoalRelation("cube2", "on", "cube1"), GoalRelation("cube3", "on", "cube2")),
        necessary_conditions=necessary,
        baseline_features=baseline,
        participants=10,
        demos=6,
        time_limit=60.0,
        start_regions={"cube1": (0.0, 0.25, -0.05, 0.15), "cube2": (-0.35, -0.05, -0.15, 0.05),
                       "cube3": (-0.35, -0.05, 0.1, 0.25)},
        skill_style=style,
    )


def _into_container(obj: str, container: str, style: str) -> tuple[tuple[ActionSpec, ...],
                                                                  tuple[NecessaryCondition, ...], tuple[str, ...]]:
    """The actions, the 13 necessary conditions (12 in the ``lift`` style, :func:`_held`) and the 7 baseline features of
    putting ``obj`` into ``container``: the trash task's, named after ``obj`` and ``container``."""
    label, into = obj.capitalize(), container.capitalize()
    move, grasp, carry, drop = f"Move-to-{label}", f"Grasp-{label}", f"Move-{label}-to-{into}", f"Drop-{label}"
    actions = (
        *_pick(move, grasp, obj, style),
        ActionSpec(carry, "carry", obj, container, height=0.31),
        ActionSpec(drop, "drop", obj, container),
    )
    nc = NecessaryCondition
    hand, rel = f"hand_{obj}", f"{obj}_{container}"
    necessary = (
        nc(move, "post", f"d_{hand}"), nc(move, "post", f"dz_{hand}"),
        nc(grasp, "pre", f"d_{hand}"), nc(grasp, "pre", f"dz_{hand}"),
        *_held(grasp, obj, style),
        nc(carry, "pre", f"d_{hand}"),
        nc(carry, "post", f"d_{rel}"), nc(carry, "post", f"dx_{rel}"), nc(carry, "post", f"dy_{rel}"),
        nc(drop, "pre", f"d_{rel}"),
        nc(drop, "post", f"d_{rel}"), nc(drop, "post", f"dz_{rel}"),
    )
    baseline = (f"d_{hand}", f"dz_{hand}", f"d_hand_{container}", f"d_{rel}", f"dx_{rel}", f"dy_{rel}",
                f"dz_table_{obj}")
    return actions, necessary, baseline


def _tidy(style: str = DEFAULT_SKILL_STYLE) -> TaskDefinition:
    piece = {"half_height": 0.03, "footprint": (0.03, 0.03)}
    container = {"spread": (0.004, 0.004, 0.0), "footprint": (0.1, 0.1), "container_height": 0.22}
    objects = (
        SceneObject("hand", "hand", (-0.05, -0.35, 0.12)),
        SceneObject("table", "static", (0.0, 0.0, 0.0), footprint=(0.6, 0.4)),
        SceneObject("paper", "movable", (-0.2, 0.05, 0.03), **piece),
        SceneObject("cup", "movable", (0.0, -0.05, 0.03), **piece),
        SceneObject("trashcan", "static", (0.35, 0.12, 0.0), **container),
        SceneObject("bin", "static", (0.38, -0.2, 0.0), **container),
        *_DESK_DISTRACTORS,
    )
    layout = FeatureLayout(tuple(o.name for o in objects), tuple(_static_pair_features(objects)))
    paper, necessary_paper, baseline_paper = _into_container("paper", "trashcan", style)
    cup, necessary_cup, baseline_cup = _into_container("cup", "bin", style)
    paper_first = tuple(a.name for a in paper + cup)
    cup_first = tuple(a.name for a in cup + paper)
    return TaskDefinition(
        name="tidy",
        goal="the paper lies in the trashcan and the cup in the bin",
        objects=objects,
        layout=layout,
        actions=paper + cup,
        goal_relations=(GoalRelation("paper", "in", "trashcan"), GoalRelation("cup", "in", "bin")),
        necessary_conditions=necessary_paper + necessary_cup,
        baseline_features=baseline_paper + baseline_cup,
        participants=10,
        demos=4,
        jitter_copies=4,
        jitter_sigma=0.004,
        time_limit=60.0,
        start_regions={"paper": (-0.3, -0.05, -0.1, 0.2), "cup": (-0.05, 0.15, -0.15, 0.15)},
        orders=(paper_first, cup_first),
        skill_style=style,
    )


_TASKS = {"trash": _trash, "stacking": _stacking, "tidy": _tidy}
TASK_NAMES: tuple[str, ...] = tuple(_TASKS)
_CACHE: dict[tuple[str, str], TaskDefinition] = {}


def get_task(name: str, skill_style: str = DEFAULT_SKILL_STYLE) -> TaskDefinition:
    """The definition of task ``name`` (``trash``, ``stacking`` or ``tidy``) in skill style ``skill_style``
    (:data:`SKILL_STYLES`); :class:`ConfigError` for an unknown task or style."""
    if name not in _TASKS:
        raise ConfigError(f"unknown task {name!r}; expected one of {', '.join(TASK_NAMES)}")
    if skill_style not in SKILL_STYLES:
        raise ConfigError(f"unknown skill style {skill_style!r}; expected one of {', '.join(SKILL_STYLES)}")
    key = (name, skill_style)
    if key not in _CACHE:
        _CACHE[key] = _TASKS[name](skill_style)
    return _CACHE[key]


def skill_style_of(spec: TaskSpec) -> str:
    """The skill style a dataset's ``task.yaml`` names (``skill_style``; absent = :data:`DEFAULT_SKILL_STYLE`,
    the style of datasets written before there were two).

    Raises:
        ConfigError: an unknown style, naming the file.
    """
    style = spec.extra.get("skill_style", DEFAULT_SKILL_STYLE)
    if style not in SKILL_STYLES:
        raise ConfigError(f"{spec.source or 'task.yaml'}: skill_style must be one of {', '.join(SKILL_STYLES)}, "
                          f"got {style!r}")
    return str(style)
