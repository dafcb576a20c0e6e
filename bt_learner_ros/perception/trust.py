"""Poses that can be trusted: which detected markers are published as measurements.

A marker partly hidden (the hand's marker, with its white margin, passing over it), seen at a grazing
angle, or too small to tell its two possible tilts apart gives a pose that is wrong by centimetres while
the detector still reports it. :class:`PoseScreen` tells such poses apart by six signals
(:class:`~bt_learner_ros.perception.config.PoseChecks` holds their limits, the ``pose_checks`` key of
the markers file):

- **edge straightness** (``lines`` refinement only): a print's edges are straight; an edge partly
  covered is not. A marker whose least straight side's edge points lie farther from their fitted line
  (RMS, :func:`~bt_learner_ros.perception.detector.fit_marker_lines`) than ``edge_straightness`` times
  the camera's typical value (pooled over the accepted markers of recent images, like the edge bias:
  it depends on the camera's noise and blur) is rejected;
- **reprojection error**: the RMS distance between the detected corners and the corners of the square
  the pose projects; four corners that are no square's image (a corner found on an occluder) leave one;
- **ambiguity**: IPPE's two poses of a square fit the corners almost equally well (error ratio above
  ``ambiguity``) *and* they put the object's point (the marker's pose composed with its object frame)
  more than :data:`AMBIGUITY_TOLERANCE` apart -- only then does the ambiguity matter for the features;
- **jump**: the object's point moved farther since its last accepted measurement than anything on a
  table can move in that time (``max_speed``, plus :data:`JUMP_TOLERANCE` for the measurement's noise);
- **below its rest**: with a reference lying on the table, the marker's centre lies lower than where it
  sits when its object rests on the table (``resting_heights``, else the table's plane) by more than
  ``below_rest`` (:func:`sunken`): a marker partly covered along a side looks smaller, so farther along
  the viewing ray, and a camera looking down at the table sees it sink;
- **margin overlap**: the marker's outline comes within ``margin_overlap`` bits of a nearer marker's
  outline (:func:`margin_overlaps`): the nearer marker's white margin lies over its quiet zone or cuts
  its black square along a side -- an edge moved straight and uniformly, which the other signals miss.

A rejected marker is not a measurement: the pipeline treats its object as unseen this image, so the
occlusion hold (``hold_time``) keeps its last good value. Metres, seconds, pixels.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from bt_learner_ros.perception.config import PoseChecks
from bt_learner_ros.perception.detector import MarkerObservation

#: How far apart (metres) IPPE's two poses may put the object's point before an ambiguous pose is
#: rejected: 5 mm, half the 10 mm a pair distance may be off before it counts as an outlier. For a
#: marker on its object's point (no object frame) the two poses' centres differ by far less (the real
#: photos' nearly frontal 20-pixel markers, ambiguity up to 0.96: under 1 mm), so ambiguity rejects
#: nothing there; it matters for markers mounted off the object (a 6 cm offset turned by IPPE's other
#: tilt, 10-20 degrees, moves the point by 1-2 cm) and for the reference (its tilt turns every feature).
AMBIGUITY_TOLERANCE = 0.005
#: Metres a point may move between two measurements beyond ``max_speed`` times the time between them:
#: the measurement's own noise. 2 cm is twice the largest frame-to-frame change of a well measured
#: static object in the rendered trash sequences (the far lamp at a grazing 51 degrees: p99 of its
#: position error 9 mm, ``benchmarks/bench_occlusion.py``).
JUMP_TOLERANCE = 0.02
#: Straightness (pixels) below which no marker is rejected, whatever the pooled typical value: the
#: rendered images' good markers read 0.05 px (p99.9 0.14 px), the real photos' 0.18 px (max 0.24 px);
#: an edge with 0.1 px RMS scatter is straight at any camera noise.
STRAIGHTNESS_FLOOR = 0.1


def _quad_gap(a: np.ndarray, b: np.ndarray) -> float:
    """The smallest distance between two quadrilaterals' outlines (shape (4, 2) each, pixels); 0 when a
    corner of one lies inside the other."""
    for inner, outer in ((a, b), (b, a)):
        contour = outer.reshape(-1, 1, 2).astype(np.float32)
        if any(cv2.pointPolygonTest(contour, (float(x), float(y)), False) >= 0 for x, y in inner):
            return 0.0
    best = math.inf
    for points, quad in ((a, b), (b, a)):
        start, end = quad, np.roll(quad, -1, axis=0)
        d = end - start  # (4, 2)
        u = np.clip(np.einsum("pki,ki->pk", points[:, None, :] - start[None], d) / np.sum(d * d, axis=1), 0.0, 1.0)
        nearest = start[None] + u[..., None] * d[None]
        best = min(best, float(np.min(np.linalg.norm(points[:, None, :] - nearest, axis=2))))
    return best


def margin_overlaps(observations: dict[int, MarkerObservation], bits: int, limit: float) -> dict[int, str]:
    """The markers whose outline comes within ``limit`` bits (of the other marker) of a nearer marker's
    outline, with the reason, by id.

    A marker's white margin (its quiet zone) is one bit wide. When a nearer marker (the hand's, passing
    over an object) lies so close in the image that its margin reaches this marker's black square, the
    margin may cut a side straight along its whole length: the side is found straight, the corners fit a
    square, but the square is smaller and the pose centimetres farther along the viewing ray. Only the
    farther marker of a close pair is rejected (the nearer is painted over it, as a camera sees it).

    Args:
        observations: one image's markers, by id.
        bits: a marker's side in bits including its black border (dictionary ``markerSize + 2``).
        limit: the closest gap allowed, in bits of the nearer marker.
    """
    rejected: dict[int, str] = {}
    items = list(observations.items())
    for k, (id_a, a) in enumerate(items):
        for id_b, b in items[k + 1:]:
            far_id, far, near_id, near = (id_a, a, id_b, b) if a.translation[2] > b.translation[2] \
                else (id_b, b, id_a, a)
            bit = float(np.mean(np.linalg.norm(near.corners - np.roll(near.corners, -1, axis=0), axis=1))) / bits
            gap = _quad_gap(far.corners, near.corners)
            if gap < limit * bit and far_id not in rejected:
                rejected[far_id] = f"margin of marker {near_id} over it ({gap:.1f} px < {limit:g} x {bit:.1f} px bits)"
    return rejected


class PoseScreen:
    """Screens each image's marker observations against the limits of ``checks`` (see the module doc).

    ``bits``: a marker's side in bits with its border (the dictionary's ``markerSize + 2``), for the margin overlap.
    Stateful: the typical edge straightness is pooled over recent images (weights decaying by ``decay``
    per image, as :class:`~bt_learner_ros.perception.detector.EdgeBiasEstimate`); :meth:`reset` forgets it.
    """

    def __init__(self, checks: PoseChecks, decay: float = 0.97, bits: int = 6) -> None:
        self.checks = checks
        self.decay = float(decay)
        self.bits = int(bits)
        self._sum = 0.0
        self._weight = 0.0

    def reset(self) -> None:
        """Forget the pooled straightness."""
        self._sum = self._weight = 0.0

    @property
    def typical_straightness(self) -> float:
        """The pooled straightness of accepted markers, pixels (NaN before any)."""
        return self._sum / self._weight if self._weight > 0 else math.nan

    def screen(self, observations: dict[int, MarkerObservation],
               object_points: dict[int, tuple[np.ndarray, np.ndarray]]) -> dict[int, str]:
        """Why each untrustworthy observation is rejected, by marker id (the others are absent).

        Args:
            observations: one image's detected markers, by id.
            object_points: per id, the object's point in the camera frame under the best pose and under
                IPPE's other pose, each shape (3,), metres (ids without a second pose absent).
        """
        checks = self.checks
        rejected: dict[int, str] = {}
        straight = {i: o.straightness for i, o in observations.items() if math.isfinite(o.straightness)}
        if checks.edge_straightness is not None and straight:
            typical = self.typical_straightness
            if not math.isfinite(typical):  # the first image: its own median
                typical = float(np.median(list(straight.values())))
            limit = max(checks.edge_straightness * typical, STRAIGHTNESS_FLOOR)
            for marker_id, value in straight.items():
                if value > limit:
                    rejected[marker_id] = f"edges not straight ({value:.2f} px > {limit:.2f} px)"
        if checks.margin_overlap is not None:
            for marker_id, reason in margin_overlaps(observations, self.bits, checks.margin_overlap).items():
                rejected.setdefault(marker_id, reason)
        for marker_id, observation in observations.items():
            if marker_id in rejected:
                continue
            error = observation.reprojection_error
            if checks.max_reprojection_error is not None and error > checks.max_reprojection_error:
                rejected[marker_id] = f"reprojection error {error:.2f} px > {checks.max_reprojection_error:g} px"
                continue
            if checks.ambiguity is not None and marker_id in object_points \
                    and observation.ambiguity > checks.ambiguity:
                best, other = object_points[marker_id]
                apart = float(np.linalg.norm(best - other))
                if apart > AMBIGUITY_TOLERANCE:
                    rejected[marker_id] = (f"ambiguous pose (error ratio {observation.ambiguity:.2f}, the other pose "
                                           f"{1000 * apart:.0f} mm away)")
        accepted = [v for i, v in straight.items() if i not in rejected]
        if accepted:
            self._sum = self.decay * self._sum + float(np.median(accepted)) * len(accepted)
            self._weight = self.decay * self._weight + len(accepted)
        return rejected


def jumps(points: np.ndarray, last: np.ndarray, elapsed: np.ndarray, max_speed: float) -> np.ndarray:
    """Which points moved farther from their last accepted position than anything moves in the time between.

    Args:
        points: this image's points, shape (n, 3), metres (NaN rows: unseen, never a jump).
        last: each point's last accepted position, shape (n, 3), metres (NaN rows: none, never a jump).
        elapsed: seconds since each last acceptance, shape (n,).
        max_speed: metres per second; a point may move ``max_speed * elapsed + JUMP_TOLERANCE``.

    Returns:
        shape (n,), bool.
    """
    allowed = max_speed * np.maximum(np.asarray(elapsed, dtype=float), 0.0) + JUMP_TOLERANCE
    with np.errstate(invalid="ignore"):
        return np.linalg.norm(np.asarray(points, dtype=float) - last, axis=1) > allowed  # NaN compares False


def sunken(heights: np.ndarray, rest: np.ndarray, tolerance: float) -> np.ndarray:
    """Which markers lie lower than their resting height by more than ``tolerance``.

    Args:
        heights: the markers' centres' heights over the reference's plane, shape (n,), metres.
        rest: each one's height when its object rests on the table, shape (n,), metres.
        tolerance: metres.

    Returns:
        shape (n,), bool.
    """
    return np.asarray(heights, dtype=float) < np.asarray(rest, dtype=float) - float(tolerance)
