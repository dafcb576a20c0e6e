"""Object permanence: an object at rest that the camera stops seeing stays where it is, while nothing
could have moved it.

The occlusion hold (``hold_time``) keeps an unseen object's last position for a short while, then gives
up. Two occlusions last longer though the object does not move, and in a third the object moves with
the hand, where its last position is wrong at once:

- **covered**: a marker on an object's top is covered once something is put on the object (a cube
  stacked on another); nothing can take the object away without first taking away what rests on it;
- **untouched**: the hand carrying one object over another (the cup carried past the paper lying in
  the trashcan) hides the other's marker for longer than the hold, but only the hand moves objects, and
  it never came near that one;
- **carried**: the hand holding an object hides its marker at some poses (the hand over a carried cube,
  seen from the camera's side); the object moves with the hand, and the hold's last position lags
  behind by as far as the hand went (4 cm a tick at 10 Hz: the tree's conditions on the object fail,
  and once the hold has run out, a robot that stops with the object in its hand never sees it again).

The markers file's ``object_permanence`` (:class:`~bt_learner_ros.perception.config.PermanenceRule`)
names the ``movers`` (the hand) and when an unseen object counts as covered: another object's point
(seen or itself kept) lies over its last known point -- at most ``footprint`` away across the
reference's z axis and at most ``height`` above it along that axis (the reference lies on the table, so
its z axis is up). A mover is never a cover. An unseen object is kept

- while covered: where it was while a mover is within :data:`MOVER_REACH` of the cover (the cover may
  be in its grasp, being put down or taken away), otherwise at its offset from the cover, which it
  moves with (a stack pushed as a whole);
- while untouched: if it was at rest at a sighting (two sightings in a row within :data:`REST_MOTION`)
  since which every mover stayed known and farther than :data:`MOVER_REACH` from it, at that resting
  point. A last sighting off the resting point while no mover came near is a partly hidden marker's,
  not a motion: only movers move objects (an object let go falls with the hand at it). In a perceived
  tidy run the cup carried past the paper lying in the trashcan first covered part of the paper's
  marker: that image read the paper 1.4 cm off and was the last one accepted, so a rule that asked for
  the last two sightings to agree dropped the paper, its goal condition failed with the cup in the
  hand, and the tree started Move-to-Paper 32 times;
- while carried: if it moved with a mover when last seen (between two sightings it moved by more than
  :data:`REST_MOTION` while its offset from the mover, within :data:`MOVER_REACH`, changed by at most
  :data:`REST_MOTION`; it stays carried until that offset changes), at that offset from the mover
  while the mover is known -- also within ``hold_time``, in place of the hold's last position -- and
  until the mover, having stopped since the object was hidden (it moved at most :data:`REST_MOTION`
  from one image to the next), rises by more than :data:`REST_MOTION` over its lowest point since then
  (a put-down: the hand slows to a stop to set the object down, and leaves it where it was released;
  without this, the hand rising from a cube it had just put down, hidden under it, took the cube 8 cm up
  in one of stacking p03's perceived demonstrations, and the place's post-conditions lost the
  cube-on-cube relation). A hand that rises without having stopped is still carrying: in the
  exact-feature protocol cube3's marker, hidden at 35 % of a carry while the arc still rose, was taken
  for put down, the hold read it 8 cm behind the hand, and the tree halted the carry mid-arc, where its
  check of the hand's height over the target failed for good (stacking descend seed 0, p05: a livelock).

A hidden *mover* is kept too, the other way round: while an object it carries (it moved with it when both
were last seen together) is seen moving -- its last two sightings more than :data:`REST_MOTION` apart --
the mover is at that object's point plus the offset last measured between them. The hold's last place of
a hand hidden while it carries a cube lags behind as far as the hand went, as the carried object's does
(the exact-feature protocol's occlusions, stacking descend seed 0 p08: the hand's marker hidden for 0.2 s
at 72 % of the carry read the hand 4.6 cm ahead of the cube it held, the carry's 'held' failed, the tree
halted the carry and put the cube down there, 2.1 cm off the cube under it). An object at rest says
nothing of where the hand is (it may have let go and be leaving it): then the hold decides.

Once its marker is seen again, its measurement replaces the kept value; otherwise, when neither holds
any more, the kept value is dropped (unknown, beyond the ordinary hold). Positions in the reference
object's frame, metres.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from bt_learner_ros.perception.config import PermanenceRule

#: How close (metres) a mover's point must come to an object for the object to count as possibly in its
#: grasp: 0.10 m, the contact radius of the learner's ``task`` pre-selection (``LearnConfig.contact_radius``):
#: a carried object's point is within a few millimetres of the hand's grip point (the markers' object
#: frames put both on the objects' own points), and a hand 10 cm from an object is not touching it.
MOVER_REACH = 0.10
#: How far (metres) an object's last two sightings may lie apart for it to count as at rest: 1 cm, the
#: frame-to-frame scatter of a resting object's measured point (p99 9 mm for the farthest, most tilted
#: marker of the rendered sequences, ``trust.JUMP_TOLERANCE``); an object falling or carried at the
#: simulated hand's 0.5 m/s moves 1.7 cm between two images at 30 frames/s, 5 cm at the 10 Hz ticks.
#: The same bound tells an object that moves with a mover (carried): its offset from the mover's point
#: stays within it between two sightings while the object itself moves farther.
REST_MOTION = 0.01
COVERED, UNTOUCHED, CARRIED, NOT_KEPT = 1, 2, 3, 0


class ObjectPermanence:
    """Keeps the unseen objects of each image that nothing could have moved known (see the module doc).

    Args:
        objects: the object names, in the order of the rows of the positions.
        rule: the movers and when an object is covered (None: nothing kept; :meth:`update` changes nothing).
        reference_row: the row of the reference object (never kept, never a cover), or None.
    """

    def __init__(self, objects: Sequence[str], rule: PermanenceRule | None, reference_row: int | None = None) -> None:
        self.rule = rule
        n = len(objects)
        self._movers = [k for k, name in enumerate(objects) if rule is not None and name in rule.movers]
        self._candidates = [k for k in range(n) if k not in self._movers and k != reference_row]
        self._why = np.full(n, NOT_KEPT)  # why each row is kept
        self._cover = np.full(n, -1)  # the row of each covered object's cover, -1: none
        self._offset = np.full((n, 3), np.nan)  # cover's point minus the covered object's, metres
        self._place = np.full((n, 3), np.nan)  # the kept point, metres
        self._sightings = np.full((2, n, 3), np.nan)  # each row's last two measured points, latest first
        self._lost = np.zeros(n, bool)  # unseen and not kept at some image since its last sighting
        self._jumped = False  # objects moved in no time before the next image
        self._grips = np.full((2, n, len(self._movers), 3), np.nan)  # mover's point minus the row's, at its sightings
        self._carrier = np.full(n, -1)  # the row of the mover each row moved with at its last sightings, -1: none
        self._lowest: dict[int, float] = {}  # carried rows: the mover's lowest height since the object was hidden
        self._settled: dict[int, bool] = {}  # carried rows: whether the mover has stopped since the object was hidden
        self._mover_at: dict[int, np.ndarray] = {}  # carried rows: the mover's point at the previous image
        self._rest = np.full((n, 3), np.nan)  # each row's latest point at rest no mover came near since, NaN: none
        self._carry_grip = np.full((n, len(self._movers), 3), np.nan)  # mover minus row, last measured while carried
        self._carrying: dict[int, int] = {}  # hidden movers kept at an object they carry: mover row -> object row

    def reset(self) -> None:
        """Forget every kept object and every sighting."""
        self._why[:] = NOT_KEPT
        self._cover[:] = -1
        self._offset[:] = np.nan
        self._place[:] = np.nan
        self._sightings[:] = np.nan
        self._lost[:] = False
        self._jumped = False
        self._grips[:] = np.nan
        self._carrier[:] = -1
        self._lowest.clear()
        self._settled.clear()
        self._mover_at.clear()
        self._rest[:] = np.nan
        self._carry_grip[:] = np.nan
        self._carrying.clear()

    def moved_in_no_time(self) -> None:
        """Objects were moved without the camera seeing them move (a disturbance of a simulated world): in the
        next image a covered object follows its cover wherever it went, even with a mover near it, and an
        object kept as untouched or carried is unknown (it may have been moved, or taken from the mover)."""
        self._jumped = True

    @property
    def covered(self) -> dict[int, int]:
        """The rows kept as covered in the latest :meth:`update`, each with its cover's row."""
        return {int(k): int(self._cover[k]) for k in np.flatnonzero(self._why == COVERED)}

    @property
    def untouched(self) -> list[int]:
        """The rows kept as untouched in the latest :meth:`update`."""
        return [int(k) for k in np.flatnonzero(self._why == UNTOUCHED)]

    @property
    def carrying(self) -> dict[int, int]:
        """The hidden movers kept at an object they carry in the latest :meth:`update`, each with its object's row."""
        return dict(self._carrying)

    @property
    def carried(self) -> dict[int, int]:
        """The rows kept as carried in the latest :meth:`update`, each with its mover's row."""
        return {int(k): int(self._cover[k]) for k in np.flatnonzero(self._why == CARRIED)}

    def _sighted(self, row: int, positions: np.ndarray, seen: np.ndarray) -> None:
        """Record a measurement of ``row`` (its point and its offsets from the movers measured in the same
        image) and whether it moves with a mover (:attr:`_carrier`)."""
        self._sightings[1, row], self._sightings[0, row] = self._sightings[0, row], positions[row]
        self._grips[1, row] = self._grips[0, row]
        for j, mover in enumerate(self._movers):
            self._grips[0, row, j] = positions[mover] - positions[row] if seen[mover] else np.nan
        moved = bool(np.linalg.norm(self._sightings[0, row] - self._sightings[1, row]) > REST_MOTION)
        if self._at_rest(row):
            self._rest[row] = positions[row]
        for j, mover in enumerate(self._movers):
            grip, before = self._grips[0, row, j], self._grips[1, row, j]
            if np.isnan(grip).any() or np.isnan(before).any():
                continue  # not measured together twice: nothing new about it
            if np.linalg.norm(grip - before) > REST_MOTION or np.linalg.norm(grip) > MOVER_REACH:
                if self._carrier[row] == mover:
                    self._carrier[row] = -1  # the mover went its own way
            elif moved:
                self._carrier[row] = mover  # moved by more than a resting object's scatter, as the mover did
            if self._carrier[row] == mover:
                self._carry_grip[row, j] = grip

    def _cover_of(self, row: int, point: np.ndarray, positions: np.ndarray) -> int:
        """The row of the object resting over ``point`` (the previous cover if it still is), else -1."""
        rule = self.rule
        assert rule is not None
        best, nearest = -1, np.inf
        for k in self._candidates:
            if k == row or np.isnan(positions[k]).any():
                continue
            rise = positions[k, 2] - point[2]
            across = float(np.hypot(*(positions[k, :2] - point[:2])))
            if 0.0 < rise <= rule.height and across <= rule.footprint:
                if k == self._cover[row]:
                    return k
                if across < nearest:
                    best, nearest = k, across
        return best

    def _in_reach(self, positions: np.ndarray, point: np.ndarray) -> bool:
        """Whether a mover is within :data:`MOVER_REACH` of ``point``, or unknown (it might be)."""
        return any(np.isnan(positions[m]).any() or np.linalg.norm(positions[m] - point) <= MOVER_REACH
                   for m in self._movers)

    def _at_rest(self, row: int) -> bool:
        latest, before = self._sightings[0, row], self._sightings[1, row]
        return bool(np.linalg.norm(latest - before) <= REST_MOTION)  # NaN (fewer than two) compares False

    def _carried_on(self, row: int, out: np.ndarray) -> bool:
        """Keep the unseen ``row`` at its offset from the mover it moved with, if any and that mover is known
        (``out`` updated in place); False: not carried (the other rules decide). Once the mover, having
        stopped since the object was hidden, has risen by more than :data:`REST_MOTION` over its lowest point
        since then, the object may have been put down and left: from then on it is not kept (True, the hold's
        value left as it is)."""
        carrier = self._carrier[row]
        if carrier < 0 or self._why[row] not in (NOT_KEPT, CARRIED) or self._jumped or np.isnan(out[carrier]).any():
            return False
        height = float(out[carrier, 2])
        # the mover's lowest height since the object was hidden (its height then, at the first unseen image),
        # and whether it has stopped since: moved at most REST_MOTION from one image to the next
        if self._why[row] != CARRIED:
            lowest, settled = height, False
        else:
            lowest = min(self._lowest[row], height)
            settled = self._settled[row] or bool(np.linalg.norm(out[carrier] - self._mover_at[row]) <= REST_MOTION)
        self._lowest[row], self._settled[row], self._mover_at[row] = lowest, settled, out[carrier].copy()
        if settled and height - lowest > REST_MOTION:
            # the mover rises while the object is hidden: it may have put the object down and be leaving it
            self._carrier[row], self._why[row], self._lost[row] = -1, NOT_KEPT, True
            return True  # not kept any further (the hold's value stays)
        grip = self._grips[0, row, self._movers.index(carrier)]
        self._why[row], self._cover[row], self._offset[row] = CARRIED, carrier, grip
        out[row] = self._place[row] = out[carrier] - grip
        return True

    def _keep_movers(self, out: np.ndarray, seen: np.ndarray) -> None:
        """Each hidden mover at the seen, moving object it carries (the module doc), ``out`` updated in place."""
        for j, mover in enumerate(self._movers):
            if seen[mover]:
                continue
            for k in self._candidates:
                grip = self._carry_grip[k, j]
                if (seen[k] and self._carrier[k] == mover and not np.isnan(grip).any()
                        and np.linalg.norm(self._sightings[0, k] - self._sightings[1, k]) > REST_MOTION):
                    out[mover] = out[k] + grip
                    self._carrying[mover] = k
                    break

    def update(self, positions: np.ndarray, seen: np.ndarray) -> np.ndarray:
        """``positions`` (after the occlusion hold; shape (n, 3), metres, NaN = unknown) with the kept
        objects filled in; ``seen`` (shape (n,)): which rows were measured in this image."""
        if self.rule is None:
            return positions
        out = np.array(positions, dtype=float)
        if self._jumped:
            self._rest[:] = np.nan  # moved in no time: no object is known to be where it rested
        for k in self._candidates:  # a mover near (or unknown): it may have moved the object since it rested
            if not np.isnan(self._rest[k]).any() and self._in_reach(out, self._rest[k]):
                self._rest[k] = np.nan
        for k in np.flatnonzero(seen):
            if k in self._candidates:
                self._sighted(k, out, seen)
            else:
                self._sightings[1, k], self._sightings[0, k] = self._sightings[0, k], out[k]
        self._carrying.clear()
        if not self._jumped:
            self._keep_movers(out, seen)
        unseen = [k for k in self._candidates if not seen[k] and not self._lost[k]]
        self._why[seen] = NOT_KEPT
        self._lost[seen] = False
        # the highest first, so that an object under a covered one finds its cover's kept point
        last = {k: self._place[k] if self._why[k] != NOT_KEPT else
                self._sightings[0, k] if np.isnan(out[k]).any() else out[k] for k in unseen}  # out: the hold's
        carried = [k for k in unseen if self._carried_on(k, out)]
        unseen = [k for k in unseen if k not in carried]
        for row in sorted((k for k in unseen if not np.isnan(last[k]).any()), key=lambda k: -last[k][2]):
            point, previous = last[row], (self._cover[row] if self._why[row] == COVERED else -1)
            if previous >= 0 and not np.isnan(out[previous]).any() \
                    and (self._jumped or not self._in_reach(out, out[previous])):
                point = out[previous] - self._offset[row]  # nothing holds its cover: it moves with it
            cover = self._cover_of(row, point, out)
            if cover >= 0:
                self._why[row], self._cover[row], self._offset[row] = COVERED, cover, out[cover] - point
            elif self._movers and not self._jumped and not np.isnan(self._rest[row]).any():
                point = self._rest[row]  # at rest where no mover came near since: where it rested
                self._why[row], self._cover[row] = UNTOUCHED, -1
            else:  # it may have been moved: unknown until seen again (beyond the ordinary hold)
                self._why[row], self._cover[row], self._lost[row] = NOT_KEPT, -1, True
                continue
            self._place[row] = point
            out[row] = point
        self._jumped = False
        return out
