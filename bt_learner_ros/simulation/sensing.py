"""How the simulated world's markers are sensed: marker noise, brief occlusions and what perception makes of
them (the exact-feature protocol's stand-in for a camera and the perception node).

:class:`MarkerSensing` turns the world's true positions into the positions a tree's conditions see: each
frame adds Gaussian marker noise, an occluded marker keeps its last observed position (the perception
node's occlusion hold, for :data:`OCCLUSION_SECONDS`), and an optional :class:`OcclusionTracker` then does
what the perception node does beyond the hold (its object permanence: a hidden hand carrying a cube is where
the cube says, a hidden cube it carries moves with it, one hidden under another stays put). Occlusions
start at random, ``occlusion_rate`` per second per marker, the reference marker (row 1, the table) excepted.
"""

from __future__ import annotations

import math
from typing import Protocol

import numpy as np

OCCLUSION_SECONDS = (0.1, 0.3)  # s, how long one occlusion of a marker lasts


class OcclusionTracker(Protocol):
    """What perception does with the objects it does not see in an image, beyond the occlusion hold
    (:class:`bt_learner_ros.perception.permanence.ObjectPermanence` is one)."""

    def update(self, positions: np.ndarray, seen: np.ndarray) -> np.ndarray:
        """``positions`` after the hold (n, 3) with the kept unseen objects filled in; ``seen``: (n,) bool."""

    def moved_in_no_time(self) -> None:
        """Objects were moved without the camera seeing them move (a disturbance)."""


class MarkerSensing:
    """The sensed positions of the markers (see the module doc).

    Args:
        initial: the true positions at the start, (n, 3), metres (row 1 is the reference, never occluded):
            what a marker hidden before its first frame keeps.
        rng: the world's random stream (noise and occlusion draws come from it, in the world's order).
        noise: standard deviation of the marker noise, metres (0 = exact).
        occlusion_rate: occlusions per second per marker (0 = never).
        tracker: see the module doc (None = the hold only).
    """

    def __init__(self, initial: np.ndarray, rng: np.random.Generator, noise: float = 0.0,
                 occlusion_rate: float = 0.0, tracker: OcclusionTracker | None = None) -> None:
        self.rng = rng
        self.noise = float(noise)
        self.occlusion_rate = float(occlusion_rate)
        self.tracker = tracker
        self.observed = np.array(initial, dtype=float)  # the last sensed positions
        self.occluded_until = np.zeros(len(self.observed))  # s, per marker: hidden until then

    def sense(self, positions: np.ndarray, time: float) -> np.ndarray:
        """One frame: what is seen of the true ``positions`` (n, 3) at ``time`` seconds (``positions`` itself
        when sensing is exact)."""
        if self.noise <= 0 and self.occlusion_rate <= 0:
            return positions
        sensed = positions.copy()
        if self.noise > 0:
            sensed += self.rng.normal(0.0, self.noise, sensed.shape)
        hidden = self.occluded_until > time
        sensed[hidden] = self.observed[hidden]
        if self.tracker is not None:
            sensed = self.tracker.update(sensed, ~hidden)
        self.observed = sensed
        return sensed

    def step(self, time: float, dt: float) -> None:
        """Occlusions that start in the ``dt`` seconds up to ``time``."""
        if self.occlusion_rate > 0 and dt > 0:
            start = self.rng.random(len(self.occluded_until)) < -math.expm1(-self.occlusion_rate * dt)
            start[1] = False  # the reference marker
            start &= self.occluded_until <= time
            self.occluded_until[start] = time + self.rng.uniform(*OCCLUSION_SECONDS, int(start.sum()))

    def moved_in_no_time(self) -> None:
        """A disturbance moved objects between two frames: the tracker is told. (The hold's last positions
        stay: forgetting them too, as the perception node's ``restart_tracking`` does, was measured neutral --
        3 tasks x 2 styles x seeds 0, 21: executions within 0.01 either way, livelocks 4 -> 5.)"""
        if self.tracker is not None:
            self.tracker.moved_in_no_time()
