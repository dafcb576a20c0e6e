"""ArUco markers in a grey image to marker poses; poses to object positions in the reference frame.

- :class:`MarkerDetector` runs ``cv2.aruco.ArucoDetector`` (with the configured corner refinement, or
  :func:`refine_corners_lines` corrected by the camera's edge bias, :func:`measure_edge_bias`) and
  estimates each configured marker's pose with ``cv2.solvePnP(..., SOLVEPNP_IPPE_SQUARE)``.
- :func:`to_reference` expresses camera-frame points in a reference marker's frame.
- :class:`OcclusionHold` keeps the last known value of a row for a short time when it goes unseen.

Conventions: a marker's frame has its origin at the centre of the black square, x to the right and y
up as the marker is printed, z out of the printed side (OpenCV's convention); the camera frame is
OpenCV's (x right, y down, z forward). Positions in metres, pixel coordinates in pixels, times in seconds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import cv2
import numpy as np

from bt_learner_ros.perception.config import CORNER_REFINEMENTS, CameraModel, MarkerConfig


def marker_object_points(length: float) -> np.ndarray:
    """The 3D corners of a square marker of side ``length`` (metres) in its own frame, shape (4, 3).

    The order is ArUco's corner order (top-left, top-right, bottom-right, bottom-left as printed),
    which is the order ``SOLVEPNP_IPPE_SQUARE`` requires.
    """
    h = length / 2.0
    return np.array([[-h, h, 0.0], [h, h, 0.0], [h, -h, 0.0], [-h, -h, 0.0]])


def marker_side_bits(bits: np.ndarray) -> np.ndarray:
    """The inner bits next to each side of a marker, shape (4, n) (True = white), in the order the side runs.

    Side k runs from corner k to corner k+1 in ArUco's order (top, right, bottom, left as printed).

    Args:
        bits: the marker's code without its border, shape (n, n), 1 = white (as
            ``cv2.aruco.Dictionary.getBitsFromByteList`` gives it).
    """
    bits = np.asarray(bits).astype(bool)
    return np.stack([bits[0, :], bits[:, -1], bits[-1, ::-1], bits[::-1, 0]])


def marker_code_bits(dictionary: cv2.aruco.Dictionary, marker_id: int) -> np.ndarray:
    """The code of marker ``marker_id`` of ``dictionary`` as printed, shape (n, n), 1 = white."""
    return cv2.aruco.Dictionary.getBitsFromByteList(dictionary.bytesList[marker_id:marker_id + 1],
                                                    int(dictionary.markerSize))


#: Side k of a marker runs from corner k to corner ``_NEXT[k]``; corner k joins sides ``_PREV[k]`` and k.
_NEXT = np.array([1, 2, 3, 0])
_PREV = np.array([3, 0, 1, 2])
#: The 9 positions of a profile across an edge, in units of its reach.
_PROFILE_STEPS = np.linspace(-1.0, 1.0, 9)[None, :]

# The edge computations below hold x and y in separate arrays, the samples along a side on the last axis:
# NumPy's inner loops then run along the samples, not along pairs (x, y) -- ten times faster on such
# small arrays, where the whole refinement is a few dozen array operations per image.


@dataclass(frozen=True)
class _Sides:
    """The four sides of M quadrilaterals, side k from corner k to corner k+1 (ArUco order), pixels.

    Attributes:
        x, y: the corners, shape (M, 4) each.
        dx, dy: each side's vector from its start corner to its end, shape (M, 4) each.
        nx, ny: each side's inward unit normal, shape (M, 4) each.
    """

    x: np.ndarray
    y: np.ndarray
    dx: np.ndarray
    dy: np.ndarray
    nx: np.ndarray
    ny: np.ndarray

    @classmethod
    def of(cls, corners: np.ndarray) -> _Sides:
        """The sides of corners shape (M, 4, 2), pixels."""
        x, y = corners[..., 0], corners[..., 1]
        dx, dy = x[:, _NEXT] - x, y[:, _NEXT] - y
        length = np.sqrt(dx * dx + dy * dy)
        # image y points down and ArUco's corners run clockwise in the image, so (-dy, dx) points inward
        return cls(x, y, dx, dy, -dy / length, dx / length)

    def points(self, along: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The points at fractions ``along`` (shape (S,)) of each side, x and y, shape (M, 4, S) each."""
        return self.x[..., None] + along * self.dx[..., None], self.y[..., None] + along * self.dy[..., None]

    def normal(self) -> np.ndarray:
        """The inward unit normals, shape (M, 4, 2)."""
        return np.stack([self.nx, self.ny], axis=-1)


def _profile_offsets(corners: np.ndarray, bits: int) -> np.ndarray:
    """Positions of the profile samples across an edge, shape (M, 9), pixels: half a bit either way
    (1.5 to 4 pixels)."""
    side = corners[:, _NEXT] - corners
    mean_side = np.add.reduce(np.sqrt(side[..., 0] ** 2 + side[..., 1] ** 2), axis=1) / 4.0  # (M,)
    reach = np.minimum(np.maximum(0.5 * mean_side / bits, 1.5), 4.0)
    return _PROFILE_STEPS * reach[:, None]


class _EdgeLocator:
    """Locates edges across the sides of M markers in one image: gradient centroids of intensity profiles.

    The profiles' positions across a side (``offsets``, pixels along the inward normal, shape (M, O),
    increasing) are fixed for the image, so what depends on them alone is computed once; each call then
    samples every profile of every marker with one ``cv2.remap`` (one row per side: it takes maps of fewer
    than 32767 columns) and a few whole-array operations -- no loop over markers, sides or samples.

    Args:
        gray: the image, uint8 or float32, HxW.
        offsets: shape (M, O), pixels.
    """

    def __init__(self, gray: np.ndarray, offsets: np.ndarray) -> None:
        self.gray = gray
        self._across = offsets.astype(np.float32)[:, None, :, None]  # (M, 1, O, 1)
        midpoints = 0.5 * (offsets[:, 1:] + offsets[:, :-1])  # where each gradient sample lies, (M, O-1)
        # one matrix product gives both sums of the centroid: of gradient x position, and of gradient
        self._weights = np.stack([midpoints, np.ones_like(midpoints)], axis=1).astype(np.float32)[:, None]

    def shifts(self, sides: _Sides, base: tuple[np.ndarray, np.ndarray], inset: np.ndarray | None = None
               ) -> np.ndarray:
        """Each edge's position along its side's inward normal from ``base``, shape (M, 4, S), pixels (NaN
        where the profile is flat).

        Args:
            sides: the markers' sides (their inward normals).
            base: the sample points on the sides, x and y, shape (M, 4, S) each, pixels.
            inset: where the profiles are centred, pixels inward from ``base``, shape (M, 4, S) (None: on it).
        """
        maps = []
        for b, n in zip(base, (sides.nx, sides.ny)):
            centre = b if inset is None else b + inset * n[..., None]
            maps.append(centre.astype(np.float32)[:, :, None, :] + self._across * n.astype(np.float32)[..., None, None])
        n_markers, _, across, samples = maps[0].shape  # (M, 4, O, S)
        profile = cv2.remap(self.gray, maps[0].reshape(n_markers * 4, -1), maps[1].reshape(n_markers * 4, -1),
                            cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE).astype(np.float32)  # (M * 4, O * S)
        gradient = np.abs(profile[:, samples:] - profile[:, :-samples]).reshape(n_markers, 4, across - 1, samples)
        sums = self._weights @ gradient  # (M, 4, 2, S)
        shift = sums[:, :, 0] / sums[:, :, 1]
        return shift if inset is None else shift + inset


def _stroke_widths(corners: np.ndarray, along: np.ndarray, bits: int, sides: _Sides) -> np.ndarray:
    """How far one bit inward from each sample point on each side is, along the side's inward normal.

    Args:
        corners: shape (M, 4, 2), pixels.
        along: sample positions along each side, fractions of its length, shape (S,).
        bits: the marker's side in bits.
        sides: the corners' sides (their inward normals).

    Returns:
        shape (M, 4, S), pixels: through the homography of the marker's square (perspective included),
        every marker's at once (what ``cv2.getPerspectiveTransform`` solves, batched).
    """
    square = np.array([[0.0, 0.0], [bits, 0.0], [bits, bits], [0.0, bits]])
    inward = np.array([[0.0, 1.0], [-1.0, 0.0], [0.0, -1.0], [1.0, 0.0]])  # one bit towards the centre
    outer = square[:, None, :] + along[None, :, None] * (square[_NEXT] - square)[:, None, :]  # (4, S, 2)
    points = np.concatenate([outer, outer + inward[:, None, :]]).reshape(-1, 2)  # (2 * 4 * S, 2)
    homography = _square_homographies(square, corners)  # (M, 3, 3)
    mapped = homography[:, :, :2] @ points.T + homography[:, :, 2:]  # (M, 3, P)
    xy = (mapped[:, :2] / mapped[:, 2:]).reshape(corners.shape[0], 2, 2, 4, along.size)  # (M, xy, outer/inner, 4, S)
    step = xy[:, :, 1] - xy[:, :, 0]  # (M, 2, 4, S)
    return step[:, 0] * sides.nx[..., None] + step[:, 1] * sides.ny[..., None]


def _square_homographies(square: np.ndarray, quads: np.ndarray) -> np.ndarray:
    """The homographies taking the 4 points ``square`` (shape (4, 2)) to each quadrilateral of ``quads``
    (shape (M, 4, 2)), shape (M, 3, 3) with h33 = 1: the 8x8 system of ``cv2.getPerspectiveTransform``."""
    n_quads = quads.shape[0]
    x, y = square[:, 0], square[:, 1]
    u, v = quads[..., 0], quads[..., 1]  # (M, 4)
    system = np.zeros((n_quads, 8, 8))
    system[:, :4, 0], system[:, :4, 1], system[:, :4, 2] = x, y, 1.0
    system[:, 4:, 3], system[:, 4:, 4], system[:, 4:, 5] = x, y, 1.0
    system[:, :4, 6], system[:, :4, 7] = -x * u, -y * u
    system[:, 4:, 6], system[:, 4:, 7] = -x * v, -y * v
    solution = np.linalg.solve(system, np.concatenate([u, v], axis=1)[..., None])[..., 0]  # (M, 8)
    return np.concatenate([solution, np.ones((n_quads, 1))], axis=1).reshape(n_quads, 3, 3)


def _intersections(px: np.ndarray, py: np.ndarray, dx: np.ndarray, dy: np.ndarray) -> np.ndarray:
    """Corner k where line k-1 meets line k, shape (M, 4, 2), each side's line through (px, py) along
    (dx, dy) (shape (M, 4) each)."""
    p1x, p1y, d1x, d1y = px[:, _PREV], py[:, _PREV], dx[:, _PREV], dy[:, _PREV]  # p1 + t d1 = p + u d
    cross = d1x * dy - d1y * dx
    t = ((px - p1x) * dy - (py - p1y) * dx) / cross
    return np.stack([p1x + t * d1x, p1y + t * d1y], axis=-1)


def _fit_corners(points: np.ndarray) -> np.ndarray:
    """Corners where the total-least-squares lines through each side's points meet.

    Args:
        points: edge points, shape (M, 4, S, 2), pixels (side k runs from corner k to corner k+1).

    Returns:
        shape (M, 4, 2), pixels: corner k is the intersection of the lines of sides k-1 and k.
    """
    return _fit_lines(points[..., 0], points[..., 1])[0]


def _fit_lines(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`_fit_corners` of the points (x, y), shape (M, 4, S) each, and each side's RMS distance of its
    points from its line, shape (M, 4), pixels.

    Each side's line goes through its points' centroid along the principal axis of their 2x2 scatter
    matrix [[a, b], [b, c]], in closed form: at the angle atan2(2b, a - c) / 2, the smaller eigenvalue
    (a + c) / 2 - sqrt(((a - c) / 2)^2 + b^2) being the sum of squared distances from the line.
    """
    n_points = x.shape[2]
    mx, my = np.add.reduce(x, axis=2) / n_points, np.add.reduce(y, axis=2) / n_points  # (M, 4)
    x, y = x - mx[..., None], y - my[..., None]
    a, b, c = np.add.reduce(x * x, axis=2), np.add.reduce(x * y, axis=2), np.add.reduce(y * y, axis=2)
    half_gap = 0.5 * (a - c)
    smaller = 0.5 * (a + c) - np.sqrt(half_gap * half_gap + b * b)
    residual = np.sqrt(np.maximum(smaller, 0.0) / n_points)
    angle = 0.5 * np.arctan2(b, half_gap)
    return _intersections(mx, my, np.cos(angle), np.sin(angle)), residual


def refine_corners_lines(gray: np.ndarray, corners: np.ndarray, bits: int, samples: int = 24,
                         iterations: int = 4) -> np.ndarray:
    """Sub-pixel marker corners from straight-line fits of the marker's four outer edges.

    For each side, ``samples`` points between 12 % and 88 % of its length are moved along the side's
    normal to the edge, located as the centroid of the absolute intensity gradient of a profile
    across the edge (half a bit either way, 1.5 to 4 pixels); a total-least-squares line is fitted
    through them and each corner becomes the intersection of its two sides' lines. Using every edge
    pixel rather than the few around a corner is what makes the corners precise (the AprilTag
    detector's idea), at a fraction of the AprilTag detector's cost. Lines stay lines under the pinhole
    projection; lens distortion over one small marker is neglected.

    The edges found are where the image's intensity changes fastest; through a non-linear camera
    response that is not where the print's edges are (see :func:`measure_edge_bias`).

    Args:
        gray: the image, uint8 or float32, HxW.
        corners: initial corners in ArUco order, shape (M, 4, 2), pixels (within about a pixel).
        bits: the marker's side in bits including its black border (dictionary ``markerSize + 2``).
        samples: edge points per side.
        iterations: fits, each starting from the previous corners.

    Returns:
        shape (M, 4, 2), pixels; a marker whose fit fails or moves a corner more than a bit (clipped to
        3-8 pixels) keeps its initial corners.
    """
    return fit_marker_lines(gray, corners, bits, samples, iterations)[0]


def fit_marker_lines(gray: np.ndarray, corners: np.ndarray, bits: int, samples: int = 24,
                     iterations: int = 4) -> tuple[np.ndarray, np.ndarray]:
    """:func:`refine_corners_lines` and how straight each marker's edges were found.

    Returns:
        the corners, shape (M, 4, 2), pixels, and each marker's *straightness*: the largest over its four
        sides of the RMS distance of the last fit's edge points from their line, shape (M,), pixels (NaN
        when a fit failed). A print's edges are straight; an edge partly covered (a hand, another
        marker's margin over it) or cut by the image's border is not.
    """
    initial = np.asarray(corners, dtype=np.float64).reshape(-1, 4, 2)
    if initial.shape[0] == 0:
        return initial.copy(), np.zeros(0)
    along = np.linspace(0.12, 0.88, samples)
    offsets = _profile_offsets(initial, bits)
    locator = _EdgeLocator(gray, offsets)
    c = initial
    residual = np.full((initial.shape[0], 4), np.nan)
    with np.errstate(invalid="ignore", divide="ignore"):
        for _ in range(iterations):
            sides = _Sides.of(c)
            bx, by = sides.points(along)
            shift = locator.shifts(sides, (bx, by))
            c, residual = _fit_lines(bx + shift * sides.nx[..., None], by + shift * sides.ny[..., None])
    moved = np.sqrt(np.max(np.add.reduce((c - initial) ** 2, axis=2), axis=1))
    bad = ~np.isfinite(moved) | (moved > 2.0 * offsets[:, -1])
    c[bad] = initial[bad]
    straightness = np.max(residual, axis=1)
    straightness[bad] = np.nan
    return c, straightness


def measure_edge_bias(gray: np.ndarray, corners: np.ndarray, codes: np.ndarray,
                      samples_per_bit: int = 0, iterations: int = 2) -> tuple[np.ndarray, np.ndarray]:
    """How far each marker's located edges lie inside the printed black square, from its border's stroke.

    A blurred edge seen through a non-linear camera response (the gamma of every webcam), a print's
    ink spread or a compressed image's threshold is located off the print's edge, towards the dark side
    for a gamma response: the black square looks smaller than it is, which moves every marker away from
    the camera by the same few per cent. The marker's black border is a stroke one bit wide whose two
    edges move by the same amount in opposite directions (towards the stroke's inside, for a gamma
    response). Where the bit inside the border is white (known from the decoded id), the border's inner
    edge is located like the outer one, one bit (through the marker's homography, so perspective is
    accounted for) inside the fitted outer line; half the stroke's shortfall is the edge bias.

    Args:
        gray: the image, uint8 or float32, HxW.
        corners: refined corners (:func:`refine_corners_lines`), shape (M, 4, 2), pixels.
        codes: the markers' codes as printed, shape (M, n, n), 1 = white (:func:`marker_code_bits`);
            the marker is ``n + 2`` bits wide.
        samples_per_bit: points per inner bit along each side; 0 = about 16 points per side.
        iterations: inner-edge locations, each with its profiles centred on the previous one.

    Returns:
        ``bias`` shape (M,), pixels (positive: the located square is smaller than the print; NaN when
        no bit along the border is white) and ``weight`` shape (M,), the number of edge points behind it.
    """
    c = np.asarray(corners, dtype=np.float64).reshape(-1, 4, 2)
    codes = np.asarray(codes).reshape(c.shape[0], *np.shape(codes)[-2:])
    n_markers, inner = c.shape[0], codes.shape[-1]
    bits = inner + 2
    if n_markers == 0:
        return np.zeros(0), np.zeros(0)
    per_bit = samples_per_bit or max(2, -(-16 // inner))
    within = np.linspace(-0.25, 0.25, per_bit)  # fractions of a bit, clear of the bit's neighbours
    along = ((1.5 + np.arange(inner)[:, None] + within[None, :]) / bits).reshape(-1)  # (S,), bit-major
    locator = _EdgeLocator(gray, _profile_offsets(c, bits))
    with np.errstate(invalid="ignore", divide="ignore"):
        sides = _Sides.of(c)
        base = sides.points(along)
        expected = _stroke_widths(c, along, bits, sides)  # (M, 4, S), pixels
        inner_edge = expected
        for _ in range(iterations):  # each profile centred on the previous estimate
            centre = np.where(np.isfinite(inner_edge), inner_edge, expected)
            inner_edge = locator.shifts(sides, base, inset=centre)
        side_bits = np.stack([codes[:, 0, :], codes[:, :, -1], codes[:, -1, ::-1], codes[:, ::-1, 0]], axis=1)
        white = np.repeat(side_bits.astype(bool), per_bit, axis=2)  # (M, 4, S): marker_side_bits of each code
        shortfall = expected - inner_edge  # the outer line is the fit: the stroke's width is inner_edge
        usable = white & np.isfinite(shortfall)
        weight = np.add.reduce(usable.reshape(n_markers, -1), axis=1).astype(float)
        bias = np.add.reduce(np.where(usable, shortfall, 0.0).reshape(n_markers, -1), axis=1) / (2.0 * weight)
    return np.where(weight > 0, bias, np.nan), weight


def move_edges_out(corners: np.ndarray, distance: np.ndarray | float) -> np.ndarray:
    """The corners of the quadrilaterals whose four sides are moved outward by ``distance`` pixels.

    Args:
        corners: shape (M, 4, 2), pixels, ArUco order.
        distance: shape (M,) or a number, pixels (negative moves the sides inward).

    Returns:
        shape (M, 4, 2), pixels.
    """
    sides = _Sides.of(np.asarray(corners, dtype=np.float64).reshape(-1, 4, 2))
    shift = np.broadcast_to(np.asarray(distance, dtype=np.float64).reshape(-1), (sides.x.shape[0],))[:, None]
    return _intersections(sides.x - shift * sides.nx, sides.y - shift * sides.ny, sides.dx, sides.dy)


#: Smallest edge bias corrected, pixels. In rendered images, whose true bias is zero, the pooled
#: measurement reads within +-0.01 pixels (the measurement's own systematic error: interpolation,
#: the fit); correcting by that would add error. Real webcam images read 0.1-0.3 pixels.
EDGE_BIAS_RESOLUTION = 0.02


class EdgeBiasEstimate:
    """The camera's edge bias (:func:`measure_edge_bias`) pooled over the markers of recent images.

    The bias is a property of the camera (its response curve, its focus), not of one marker, and one
    marker's measurement is noisy (about 0.02 pixels in rendered images, where the true bias is zero):
    the estimate is the mean over every marker measured, each weighted by its edge points, with older
    images' weights decaying by ``decay`` per image (0.97: a memory of about 30 images, a second at
    30 frames/s).
    """

    def __init__(self, decay: float = 0.97) -> None:
        self.decay = float(decay)
        self._sum = 0.0
        self._weight = 0.0

    def reset(self) -> None:
        """Forget every measurement."""
        self._sum = self._weight = 0.0

    def update(self, bias: np.ndarray, weight: np.ndarray) -> float:
        """Add one image's measurements (shape (M,) pixels and weights) and return the estimate, pixels."""
        bias, weight = np.asarray(bias, dtype=float), np.asarray(weight, dtype=float)
        ok = np.isfinite(bias) & (weight > 0)
        self._sum = self.decay * self._sum + float((bias[ok] * weight[ok]).sum())
        self._weight = self.decay * self._weight + float(weight[ok].sum())
        return self.value

    @property
    def value(self) -> float:
        """The current estimate, pixels (0 before any measurement)."""
        return self._sum / self._weight if self._weight > 0 else 0.0


@dataclass(frozen=True, eq=False)
class MarkerObservation:
    """One detected marker and its pose in the camera frame.

    Attributes:
        marker_id: the ArUco id.
        corners: image corners in ArUco order, shape (4, 2), pixels.
        rvec: rotation marker -> camera as a Rodrigues vector, shape (3,), radians.
        rotation: the same rotation as a matrix, shape (3, 3).
        translation: the marker's centre in the camera frame, shape (3,), metres.
        reprojection_error: RMS distance of the reprojected corners to the detected ones, pixels.
        straightness: with the ``lines`` refinement, the RMS distance of the edge points from their fitted
            line on the marker's least straight side, pixels (NaN otherwise; :func:`fit_marker_lines`).
        ambiguity: the reprojection error of IPPE's best pose over that of its other pose (0..1; near 1:
            the corners cannot tell the two apart -- a small or nearly frontal marker; NaN with one pose).
        alternative_rotation: the other pose's rotation marker -> camera, shape (3, 3) (None with one pose).
        alternative_translation: the other pose's marker centre in the camera frame, shape (3,), metres.
    """

    marker_id: int
    corners: np.ndarray
    rvec: np.ndarray
    rotation: np.ndarray
    translation: np.ndarray
    reprojection_error: float
    straightness: float = float("nan")
    ambiguity: float = float("nan")
    alternative_rotation: np.ndarray | None = None
    alternative_translation: np.ndarray | None = None


#: The share of each bit cell's side left out on either side when the cascade's last stage reads the bits of
#: a candidate again (``perspectiveRemoveIgnoredMarginPerCell``; OpenCV's default 0.13 reads the middle 74 %).
#: The middle 40 % of a cell stays more than a pixel from its neighbours' blur for cells down to 6 px (a 4x4
#: marker 36 px wide, with its border): the simulated webcam's hand marker, 35 px wide, rotated and blurred
#: beside another marker, was found as a candidate and read as no code at a pose where a robot stood still
#: (tidy, perceived, p01): unseen for 1.5 s, the hand's hold ran out and the tree restarted the reach 20 times.
#: The stage runs only on images where a configured marker is still missing, and keeps only those markers.
RETRY_IGNORED_MARGIN = 0.3


def build_aruco_detector(config: MarkerConfig, windows: Sequence[int] | None = None,
                         ignored_margin: float | None = None) -> cv2.aruco.ArucoDetector:
    """An ``ArucoDetector`` for the configured dictionary, corner refinement and detector parameters.

    ``windows``: run only these adaptive-threshold windows (pixels, evenly spaced, a subset of
    :func:`threshold_windows`) instead of the configured ones. ``ignored_margin``: read the bits with at
    least this ``perspectiveRemoveIgnoredMarginPerCell`` (never less than configured).
    """
    dictionary = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, config.dictionary))
    parameters = cv2.aruco.DetectorParameters()
    parameters.cornerRefinementMethod = CORNER_REFINEMENTS[config.corner_refinement]
    for name, value in config.detector_parameters.items():
        setattr(parameters, name, value)
    if ignored_margin is not None:
        parameters.perspectiveRemoveIgnoredMarginPerCell = max(
            float(parameters.perspectiveRemoveIgnoredMarginPerCell), float(ignored_margin))
    if windows is not None:
        parameters.adaptiveThreshWinSizeMin = int(windows[0])
        parameters.adaptiveThreshWinSizeMax = int(windows[-1])
        if len(windows) > 1:
            parameters.adaptiveThreshWinSizeStep = int(windows[1] - windows[0])
    return cv2.aruco.ArucoDetector(dictionary, parameters)


def threshold_windows(parameters: cv2.aruco.DetectorParameters) -> list[int]:
    """The adaptive-threshold window sizes (pixels) ``detectMarkers`` runs, in its order: from
    ``adaptiveThreshWinSizeMin`` up to ``adaptiveThreshWinSizeMax`` in steps of ``adaptiveThreshWinSizeStep``
    (OpenCV's ``(max - min) / step + 1`` windows; one when the step is 0)."""
    low, high, step = (int(parameters.adaptiveThreshWinSizeMin), int(parameters.adaptiveThreshWinSizeMax),
                       int(parameters.adaptiveThreshWinSizeStep))
    if step <= 0 or high <= low:
        return [low]
    return [low + k * step for k in range((high - low) // step + 1)]


class MarkerDetector:
    """Detects the configured markers in grey images and estimates their poses.

    Markers whose id is neither an object's nor the reference's are ignored. When an id is detected
    twice in one image (a reflection, a second print) the detection with the smaller reprojection
    error is kept.

    With the ``lines`` refinement and ``edge_bias_correction`` the camera's edge bias is measured on
    every marker's border (:func:`measure_edge_bias`), pooled over the markers of recent images
    (:class:`EdgeBiasEstimate`) and the marker's sides are moved out by it: feed images in time order
    and :meth:`reset` when the camera changes.
    """

    def __init__(self, config: MarkerConfig) -> None:
        self.config = config
        self._aruco = build_aruco_detector(config)
        windows = threshold_windows(self._aruco.getDetectorParameters())
        # the cascade: the smallest window alone, the others only for the images where it missed a marker
        self._first, self._rest = (None, None) if not config.threshold_cascade or len(windows) < 2 else \
            (build_aruco_detector(config, windows[:1]), build_aruco_detector(config, windows[1:]))
        self._retry = build_aruco_detector(config, windows[:1], RETRY_IGNORED_MARGIN) \
            if config.threshold_cascade else None
        self._wanted = set(config.ids) | ({config.reference} if config.reference is not None else set())
        self._object_points = {i: marker_object_points(config.length_of(i)) for i in self._wanted}
        self._refine_lines = config.corner_refinement == "lines"
        dictionary = self._aruco.getDictionary()
        self._bits = int(dictionary.markerSize) + 2
        self._codes = {i: marker_code_bits(dictionary, i) for i in self._wanted}
        self._correct_bias = self._refine_lines and config.edge_bias_correction
        self.edge_bias = EdgeBiasEstimate()
        # IPPE's second pose matters only where its other tilt can move what the features are made of: a
        # marker off its object's point, and the reference (its tilt turns the features' axes)
        self._both_poses = set() if config.pose_checks.ambiguity is None else \
            set(config.object_frames) | ({config.reference} if config.reference is not None else set())

    def reset(self) -> None:
        """Forget the edge bias measured so far."""
        self.edge_bias.reset()

    @property
    def bits(self) -> int:
        """A marker's side in bits, its black border included (the dictionary's ``markerSize + 2``)."""
        return self._bits

    def detect_corners(self, gray: np.ndarray) -> tuple[list[np.ndarray], list[int]]:
        """Corners (each shape (4, 2), pixels) and ids of the configured markers found in ``gray`` (uint8, HxW)."""
        corners, ids, _ = self.detect_corners_straightness(gray)
        return corners, ids

    def detect_corners_straightness(self, gray: np.ndarray) -> tuple[list[np.ndarray], list[int], list[float]]:
        """:meth:`detect_corners` and each marker's edge straightness (pixels; NaN without ``lines``)."""
        found = self._detect_markers(gray)
        if not found:
            return [], [], []
        refined = [c.astype(np.float64) for c, _ in found]
        straightness = [float("nan")] * len(found)
        if self._refine_lines:
            lines, straight = fit_marker_lines(gray, np.stack(refined), self._bits)
            straightness = [float(v) for v in straight]
            if self._correct_bias:
                bias, weight = measure_edge_bias(gray, lines, np.stack([self._codes[i] for _, i in found]))
                estimate = self.edge_bias.update(bias, weight)
                if abs(estimate) >= EDGE_BIAS_RESOLUTION:
                    lines = move_edges_out(lines, estimate)
            refined = list(lines)
        return refined, [i for _, i in found], straightness

    def _detect_markers(self, gray: np.ndarray) -> list[tuple[np.ndarray, int]]:
        """The configured markers ``detectMarkers`` finds in ``gray``: (corners, shape (4, 2), id) each.

        With ``threshold_cascade`` the smallest adaptive-threshold window runs alone, and the other windows
        only when a configured marker is still missing; the markers they find are added to the first's.
        An image whose markers all show in the smallest window costs one threshold pass instead of every
        window's, and a marker missing there is looked for in all the others, so the cascade finds every
        marker that all windows at once find. The smallest window goes first (OpenCV's order) because its
        contours hug a small marker best: where several windows find a marker, ``detectMarkers`` keeps the
        biggest of their contours, and a window as wide as a small marker blends it with its surroundings
        -- a start the four line fits do not fully recover from. The simulated webcam's cube3 (about 20 px
        wide) read a median edge straightness of 0.052 px from the smallest window's start, 0.054 px from
        every window's and 0.11 px from the largest's, where the pose checks rejected it in most frames.
        The cascade's last stage, for a configured marker still missing, reads the smallest window's
        candidates again with the middle of each bit cell only (:data:`RETRY_IGNORED_MARGIN`).
        """
        first = self._aruco if self._first is None else self._first
        found = _wanted_markers(first.detectMarkers(gray), self._wanted)
        stages = ([] if self._first is None else [self._rest]) + ([] if self._retry is None else [self._retry])
        for stage in stages:  # each only for the markers still missing
            have = {i for _, i in found}
            if have >= self._wanted:
                break
            found += [(c, i) for c, i in _wanted_markers(stage.detectMarkers(gray), self._wanted) if i not in have]
        return found

    def estimate_pose(self, marker_id: int, corners: np.ndarray, camera: CameraModel,
                      straightness: float = float("nan")) -> MarkerObservation | None:
        """The pose of one marker from its image corners (shape (4, 2), pixels); None when PnP fails.

        For a marker with an object frame and for the reference (with the ambiguity check on),
        ``cv2.solvePnPGeneric(..., SOLVEPNP_IPPE_SQUARE)`` gives IPPE's two poses, best first (the one
        ``cv2.solvePnP`` returns), and the other is kept with the ratio of their reprojection errors; for
        the others ``cv2.solvePnP`` (a third faster) gives the best alone.
        """
        image_points = np.ascontiguousarray(corners, dtype=np.float64).reshape(4, 1, 2)
        object_points = self._object_points[marker_id]
        if marker_id in self._both_poses:
            count, rvecs, tvecs, errors = cv2.solvePnPGeneric(object_points, image_points, camera.matrix,
                                                              camera.distortion, flags=cv2.SOLVEPNP_IPPE_SQUARE)
        else:
            ok, rvec, tvec = cv2.solvePnP(object_points, image_points, camera.matrix, camera.distortion,
                                          flags=cv2.SOLVEPNP_IPPE_SQUARE)
            count, rvecs, tvecs, errors = int(ok), [rvec], [tvec], [np.nan]
        if not count or not np.isfinite(tvecs[0]).all():
            return None
        rvec, tvec = rvecs[0], tvecs[0]
        projected, _ = cv2.projectPoints(object_points, rvec, tvec, camera.matrix, camera.distortion)
        residual = projected.reshape(8) - image_points.reshape(8)
        error = math.sqrt(float(residual @ residual) / 4.0)  # RMS over the 4 corners
        ambiguity, other_rotation, other_translation = float("nan"), None, None
        errors = np.asarray(errors, dtype=float).reshape(-1)
        if count > 1 and np.isfinite(tvecs[1]).all():
            ambiguity = float(errors[0] / errors[1]) if errors[1] > 0 else 1.0
            other_rotation = cv2.Rodrigues(rvecs[1])[0]
            other_translation = tvecs[1].reshape(3).astype(float)
        rvec = rvec.reshape(3)
        return MarkerObservation(marker_id, np.asarray(corners, dtype=float), rvec, cv2.Rodrigues(rvec)[0],
                                 tvec.reshape(3).astype(float), error, float(straightness), ambiguity,
                                 other_rotation, other_translation)

    def detect(self, gray: np.ndarray, camera: CameraModel) -> dict[int, MarkerObservation]:
        """Poses of the configured markers visible in ``gray`` (uint8, HxW), by id."""
        observations: dict[int, MarkerObservation] = {}
        for corners, marker_id, straightness in zip(*self.detect_corners_straightness(gray)):
            observation = self.estimate_pose(marker_id, corners, camera, straightness)
            if observation is None:
                continue
            previous = observations.get(marker_id)
            if previous is None or observation.reprojection_error < previous.reprojection_error:
                observations[marker_id] = observation
        return observations


def _wanted_markers(detection: tuple, wanted: set[int]) -> list[tuple[np.ndarray, int]]:
    """(corners, shape (4, 2), id) of each marker of ``detectMarkers``' result whose id is in ``wanted``."""
    corners, ids, _rejected = detection
    if ids is None:
        return []
    return [(c.reshape(4, 2), int(i)) for c, i in zip(corners, ids.reshape(-1)) if int(i) in wanted]


def to_reference(points: np.ndarray, rotation: np.ndarray, translation: np.ndarray) -> np.ndarray:
    """Camera-frame points in the frame of a reference whose pose in the camera is (rotation, translation).

    Args:
        points: shape (..., 3), metres, camera frame.
        rotation: reference -> camera rotation, shape (3, 3).
        translation: the reference's origin in the camera frame, shape (3,), metres.

    Returns:
        shape (..., 3), metres: ``rotation.T @ (p - translation)`` for every point.
    """
    return (np.asarray(points, dtype=float) - translation) @ np.asarray(rotation, dtype=float)


class OcclusionHold:
    """Keeps the last seen value of each row for ``hold_time`` seconds while the row is unseen (NaN).

    A row is "seen" when none of its values is NaN. A sample older than the previous one (a video
    restarted, a bag replayed) clears the memory.
    """

    def __init__(self, n_rows: int, hold_time: float) -> None:
        """``n_rows`` rows (objects) held for at most ``hold_time`` seconds (0 disables the hold)."""
        self.hold_time = float(hold_time)
        self._last = np.full((n_rows, 3), np.nan)
        self._last_t = np.full(n_rows, -np.inf)
        self._previous_t = -np.inf

    def reset(self) -> None:
        """Forget every held value."""
        self._last[:] = np.nan
        self._last_t[:] = -np.inf
        self._previous_t = -np.inf

    @property
    def last_seen(self) -> tuple[np.ndarray, np.ndarray]:
        """Each row's last seen value, shape (n_rows, 3) (NaN: none), and when, shape (n_rows,), seconds."""
        return self._last.copy(), self._last_t.copy()

    @property
    def previous_time(self) -> float:
        """The time of the latest :meth:`update`, seconds (-inf before any)."""
        return self._previous_t

    def update(self, t: float, values: np.ndarray) -> np.ndarray:
        """The values of time ``t`` (seconds) with unseen rows filled from their last sighting when recent enough.

        Args:
            t: sample time, seconds.
            values: shape (n_rows, 3), NaN rows = unseen.

        Returns:
            shape (n_rows, 3): ``values`` with held rows filled, the rest NaN.
        """
        if t < self._previous_t:
            self.reset()
        self._previous_t = t
        values = np.array(values, dtype=float)
        seen = ~np.isnan(values).any(axis=1)
        self._last[seen] = values[seen]
        self._last_t[seen] = t
        held = ~seen & (t - self._last_t <= self.hold_time)
        values[held] = self._last[held]
        values[~seen & ~held] = np.nan
        return values
