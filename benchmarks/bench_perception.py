"""Perception benchmark: distance accuracy per corner refinement method, and frames per second on one core.

**Rendered scenes.**
Scenes: three 6 cm ArUco markers (DICT_4X4_50) at random poses 0.7-1.1 m from a 640x480 camera
(f = 615 px, about 55 degrees horizontal field of view), tilted up to 30 degrees, apart from each other,
rendered with anti-aliasing, Gaussian blur (sigma 0.7 px) and Gaussian noise (sigma 3 grey levels);
the same scenes through a 1280x720 camera with the same field of view. Rendering is not timed.

For each refinement method: median and 90th percentile of |estimated - true| over the pairwise
distances ``d_<a>_<b>`` (millimetres), the share of markers detected, and the frames per second of the
whole per-image path (bgr8 image -> grey -> detection -> refinement -> IPPE pose -> features) pinned to
one CPU core with OpenCV on one thread.

**Real photos** (``test/data/charuco_photos`` in the repository, or ``--photos DIR``):
four 640x480 webcam photos of OpenCV's printed ChArUco board (17 DICT_6X6_250 markers of 17.15 mm, a
known layout), with the camera's published calibration. Every pairwise marker distance (136 per
photo) against the board's: median and 95th percentile of the error, markers found, frames/s on one
core (median CPU time per frame of the whole path, BGR photo in, features out: the process's own
time, so other processes on the core do not count), and the errors after the
best single scale factor (the board's absolute size is known to about 1 %). Then ``bt-learn calibrate``'s
code on the same photos against the published calibration (focal lengths within 2 %, principal
point within 5 px, reprojection error within 0.1 px of 0.18 px) for three distortion models, and the
distance errors through each calibration. A folder without ``board.json`` fails, with a message.

    scripts/with_env.sh python benchmarks/bench_perception.py [--frames 150] [--seed 0] [--photos DIR]
        [--skip-rendered] [--skip-photos] [--dictionary D] [--marker-length M] [--focal F] [--gamma G]
        [--sizes 640x480,1280x720]

``--dictionary``, ``--marker-length``, ``--focal`` and ``--gamma`` render other scenes than the defaults
(another ArUco dictionary, marker size, camera, a non-linear response): the default refinement is
compared with OpenCV's own on the same frames, and with the edge-bias correction off.

Targets: rendered (issue #5) median distance error <= 2 mm at 640x480, >= 60 frames/s on one core, and
(issue #17) better than OpenCV's best refinement on the same frames at every size;
real photos (issue #11) median <= 1.5 mm, p95 <= 5 mm, every marker found, >= 60 frames/s on one core.
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from dataclasses import dataclass  # noqa: E402
from pathlib import Path  # noqa: E402

import cv2  # noqa: E402
import numpy as np  # noqa: E402

from bt_learner_ros.perception.config import (  # noqa: E402
    CORNER_REFINEMENTS,
    DEFAULT_CORNER_REFINEMENT,
    CameraModel,
    markers_from_dict,
)
from bt_learner_ros.perception.board_photos import BoardPhotos, load_board_photos, measure_distances  # noqa: E402
from bt_learner_ros.perception.calibration import (  # noqa: E402
    CharucoSpec,
    calibrate_views,
    detect_views,
    read_images,
)
from bt_learner_ros.perception.detector import MarkerDetector  # noqa: E402
from bt_learner_ros.perception.pipeline import PerceptionPipeline  # noqa: E402
from bt_learner_ros.perception.render import MarkerPose, MarkerRenderer, random_pose  # noqa: E402

TARGET_MEDIAN_MM = 2.0
TARGET_FPS = 60.0
PHOTOS_TARGET_MEDIAN_MM = 1.5
PHOTOS_TARGET_P95_MM = 5.0
PHOTOS_DIR = Path(__file__).resolve().parents[1] / "test" / "data" / "charuco_photos"
MARKER_LENGTH = 0.06
FOCAL_640 = 615.0


@dataclass
class Result:
    method: str
    size: str
    median_mm: float
    p90_mm: float
    detected: float
    fps: float
    errors_mm: np.ndarray | None = None  # per scene and distance feature, NaN where not measured


@dataclass(frozen=True)
class RenderedSetup:
    """What the rendered scenes look like: the markers' dictionary and size, the 640x480 camera's focal
    length (the 1280x720 camera has the same field of view) and the camera's response (gamma 1 = linear)."""

    dictionary: str = "DICT_4X4_50"
    marker_length: float = MARKER_LENGTH
    focal: float = FOCAL_640
    gamma: float = 1.0

    def describe(self) -> str:
        response = "linear response" if self.gamma == 1.0 else f"gamma {self.gamma:g} response"
        return (f"{self.dictionary} markers of {self.marker_length * 100:g} cm, f = {self.focal:g} px at 640x480, "
                f"{response}")


def make_scenes(n: int, seed: int, camera: CameraModel, marker_length: float = MARKER_LENGTH
                ) -> list[list[MarkerPose]]:
    """``n`` scenes of markers 0, 1, 2 in view of ``camera`` (the 1280x720 one, whose view the 640x480
    camera contains), their image centres at least 180 px (90 px at 640x480) apart."""
    rng = np.random.default_rng(seed)
    scenes = []
    while len(scenes) < n:
        poses = [random_pose(rng, camera, i, marker_length, depth=(0.7, 1.1), max_tilt_deg=30.0, margin_px=80.0)
                 for i in range(3)]
        centres = np.array([(camera.matrix @ p.translation)[:2] / p.translation[2] for p in poses])
        if min(np.linalg.norm(centres[i] - centres[j]) for i in range(3) for j in range(i)) > 180.0:
            scenes.append(poses)
    return scenes


def render_all(scenes: list[list[MarkerPose]], camera: CameraModel, seed: int,
               setup: RenderedSetup = RenderedSetup()) -> list[np.ndarray]:
    """The scenes' images: anti-aliased, blurred, noisy, then through the camera's response curve
    (``grey = 255 (linear / 255) ^ (1 / gamma)``, what a webcam's encoding does)."""
    renderer = MarkerRenderer(camera, setup.dictionary)
    rng = np.random.default_rng(seed + 1)
    lut = np.round(255.0 * (np.arange(256) / 255.0) ** (1.0 / setup.gamma)).astype(np.uint8)
    return [lut[renderer.render(poses, blur_sigma=0.7 * camera.width / 640.0, noise_sigma=3.0, rng=rng)]
            for poses in scenes]


def measure(method: str, size: str, camera: CameraModel, scenes: list[list[MarkerPose]],
            images: list[np.ndarray], extra: dict | None = None, setup: RenderedSetup = RenderedSetup(),
            options: dict | None = None) -> Result:
    markers = markers_from_dict({"dictionary": setup.dictionary, "marker_length": setup.marker_length,
                                 "markers": {0: "a", 1: "b", 2: "c"}, "hold_time": 0.0,
                                 "corner_refinement": method, "detector_parameters": extra or {}, **(options or {})})
    pipeline = PerceptionPipeline(markers, camera)
    distance = np.array([n.startswith("d_") for n in pipeline.names])
    pipeline.process(images[0], "bgr8", 0.0)  # warm-up
    errors, seen, elapsed = [], 0, 0.0
    for k, (poses, image) in enumerate(zip(scenes, images)):
        start = time.perf_counter()
        result = pipeline.process(image, "bgr8", float(k + 1))
        elapsed += time.perf_counter() - start
        truth = pipeline.layout.compute(np.array([p.translation for p in poses]))
        errors.append(np.abs(result.values - truth)[distance])
        seen += int(result.seen.sum())
    table = np.asarray(errors) * 1000.0
    measured = table[~np.isnan(table)]
    median = float(np.median(measured)) if measured.size else float("nan")
    p90 = float(np.percentile(measured, 90)) if measured.size else float("nan")
    return Result(method, size, median, p90, seen / (3 * len(scenes)), len(scenes) / elapsed, table)


def compare_on_common_pairs(ours: Result, others: list[Result]) -> tuple[Result, float, float, int]:
    """OpenCV's best refinement against ours on the distances both measured (a method that finds fewer
    markers is not judged on easier ones): (the best other, its median, ours on the same, pairs), mm."""
    best = None
    for other in others:
        common = ~np.isnan(ours.errors_mm) & ~np.isnan(other.errors_mm)
        if not common.any():
            continue
        entry = (other, float(np.median(other.errors_mm[common])), float(np.median(ours.errors_mm[common])),
                 int(common.sum()))
        if best is None or entry[1] < best[1]:
            best = entry
    assert best is not None, "no method measured a distance that the default measured"
    return best


#: Markers-file options that run OpenCV's detector as OpenCV does: every threshold window on every image.
OPENCV_AS_IS = {"threshold_cascade": False}

#: The rendered variants: (label, corner refinement, detector parameters, markers-file options). OpenCV's
#: refinements run on OpenCV's own detection (:data:`OPENCV_AS_IS`).
RENDERED_VARIANTS: list[tuple[str, str, dict, dict]] = [
    ("none", "none", {}, OPENCV_AS_IS),
    ("subpix", "subpix", {}, OPENCV_AS_IS),
    ("subpix (win 4, tuned)", "subpix", {"cornerRefinementWinSize": 4, "relativeCornerRefinmentWinSize": 1.0,
                                         "cornerRefinementMinAccuracy": 0.01, "cornerRefinementMaxIterations": 50},
     OPENCV_AS_IS),
    ("contour", "contour", {}, OPENCV_AS_IS),
    ("apriltag", "apriltag", {}, OPENCV_AS_IS),
    ("lines (no edge-bias corr.)", "lines", {}, {"edge_bias_correction": False}),
    ("lines, every window", "lines", {}, OPENCV_AS_IS),
    ("lines [default]", "lines", {}, {}),
]


def bench_rendered(frames: int, seed: int, setup: RenderedSetup = RenderedSetup(),
                   sizes: tuple[str, ...] = ("640x480", "1280x720")) -> bool:
    """The rendered scenes: every method at each of ``sizes``; True when the targets are met."""
    small = CameraModel.pinhole(640, 480, setup.focal)
    large = CameraModel.pinhole(1280, 720, setup.focal * 2.0)
    scenes = make_scenes(frames, seed, large, setup.marker_length)
    cameras = {"640x480": small, "1280x720": large}
    images = {size: render_all(scenes, cameras[size], seed, setup) for size in sizes}
    assert DEFAULT_CORNER_REFINEMENT == "lines" and set(CORNER_REFINEMENTS) == {v[1] for v in RENDERED_VARIANTS}

    print(f"Rendered: {frames} scenes x 3 {setup.describe()}, at 0.7-1.1 m, tilt <= 30 deg, blur 0.7 px, "
          "noise 3 grey levels")
    header = f"{'refinement':<28}{'image':>10}{'median mm':>11}{'p90 mm':>9}{'detected':>10}{'frames/s':>10}"
    print(header)
    print("-" * len(header))
    results: list[Result] = []
    for size in sizes:
        for label, method, extra, options in RENDERED_VARIANTS:
            result = measure(method, size, cameras[size], scenes, images[size], extra, setup, options)
            result.method = label
            results.append(result)
            print(f"{label:<28}{size:>10}{result.median_mm:>11.2f}{result.p90_mm:>9.2f}"
                  f"{result.detected:>10.1%}{result.fps:>10.0f}", flush=True)
    print()
    ok = True
    for size in sizes:
        ours = next(r for r in results if r.size == size and r.method.endswith("[default]"))
        uncorrected = next(r for r in results if r.size == size and r.method.startswith("lines (no"))
        opencv, theirs, same, pairs = compare_on_common_pairs(
            ours, [r for r in results if r.size == size and not r.method.startswith("lines")])
        ahead = same < theirs
        print(f"{size}: on the {pairs} distances both measured, the default {same:.2f} mm, OpenCV's best "
              f"refinement ({opencv.method}) {theirs:.2f} mm -> {'better' if ahead else 'NOT better'}; the "
              f"edge-bias correction: {ours.median_mm:.2f} mm with, {uncorrected.median_mm:.2f} mm without")
        ok = ok and ahead
    if "640x480" in sizes:
        default = next(r for r in results if r.size == "640x480" and r.method.endswith("[default]"))
        accuracy_ok = default.median_mm <= TARGET_MEDIAN_MM
        speed_ok = default.fps >= TARGET_FPS
        print(f"target median distance error <= {TARGET_MEDIAN_MM} mm at 640x480: {default.median_mm:.2f} mm "
              f"({DEFAULT_CORNER_REFINEMENT}) -> {'PASS' if accuracy_ok else 'FAIL'}")
        print(f"target >= {TARGET_FPS:.0f} frames/s on one core at 640x480: {default.fps:.0f} -> "
              f"{'PASS' if speed_ok else 'FAIL'}")
        ok = ok and accuracy_ok and speed_ok
    return ok


def detection_seconds(photos: BoardPhotos, cascade: bool, seconds: float = 1.5) -> float:
    """Median CPU time (this process's) of the ArUco detection alone on the photos' grey images, seconds:
    ``detectMarkers`` with every threshold window, or the threshold cascade (``MarkerDetector``'s, no
    refinement): the floor under every refinement's time per frame."""
    detector = MarkerDetector(photos.markers("none", threshold_cascade=cascade))
    grays = [cv2.cvtColor(image, cv2.COLOR_BGR2GRAY) for image in photos.photos.values()]
    times: list[float] = []
    deadline = time.process_time() + seconds
    while time.process_time() < deadline or not times:
        start = time.process_time()
        detector.detect_corners(grays[len(times) % len(grays)])
        times.append(time.process_time() - start)
    return float(np.median(times))


def bench_photos(directory: Path) -> bool:
    """The real board photos: every method; True when the targets are met (False when the photos are absent)."""
    if not (directory / "board.json").is_file():
        print(f"Real photos: FAIL, no board.json in {directory} (the repository's photos are in "
              "test/data/charuco_photos; pass --photos DIR)")
        return False
    photos = load_board_photos(directory)
    size = next(iter(photos.photos.values())).shape
    print(f"Real photos: {len(photos.photos)} photos {size[1]}x{size[0]} of a {photos.squares[0]}x{photos.squares[1]} "
          f"ChArUco board, {len(photos.ids)} {photos.dictionary} markers of {photos.marker_length * 1000:.2f} mm, "
          f"{len(photos.true_distances())} pairs per photo, the published calibration")
    variants = [(m, m, OPENCV_AS_IS) for m in CORNER_REFINEMENTS if m != "lines"]
    variants += [("lines (no edge-bias correction)", "lines", {"edge_bias_correction": False}),
                 (f"lines{' [default]' if DEFAULT_CORNER_REFINEMENT == 'lines' else ''}", "lines", {}),
                 ("lines, every window (no cascade)", "lines", OPENCV_AS_IS)]
    header = (f"{'refinement':<34}{'median mm':>10}{'p95 mm':>8}{'markers':>10}{'frames/s':>10}"
              f"{'scale':>8}{'median*':>9}{'p95*':>7}")
    print(header)
    print("-" * len(header))
    default = None
    for label, method, extra in variants:
        result = measure_distances(photos, photos.markers(method, **extra), timing_seconds=1.5)
        errors, scaled = result.errors * 1000.0, result.scaled_errors * 1000.0
        found = f"{result.found.sum()}/{result.n_markers * len(result.found)}"
        print(f"{label:<34}{np.median(errors):>10.2f}{np.percentile(errors, 95):>8.2f}{found:>10}"
              f"{1.0 / result.seconds_per_frame:>10.0f}{result.scale:>8.4f}{np.median(scaled):>9.2f}"
              f"{np.percentile(scaled, 95):>7.2f}", flush=True)
        if label.endswith("[default]"):
            default = result
    print("(* after the best single scale factor)")
    assert default is not None
    for cascade, what in ((False, "every threshold window (3, 13, 23 px)"), (True, "the threshold cascade")):
        detection = detection_seconds(photos, cascade)
        print(f"ArUco detection alone, {what}: {1000 * detection:.1f} ms per photo, so at most "
              f"{1.0 / detection:.0f} frames/s on this core")
    median, p95 = np.median(default.errors) * 1000.0, np.percentile(default.errors, 95) * 1000.0
    all_found = bool(np.all(default.found == default.n_markers))
    fps = 1.0 / default.seconds_per_frame
    ok = median <= PHOTOS_TARGET_MEDIAN_MM and p95 <= PHOTOS_TARGET_P95_MM and all_found and fps >= TARGET_FPS
    print(f"target on real photos: median <= {PHOTOS_TARGET_MEDIAN_MM} mm, p95 <= {PHOTOS_TARGET_P95_MM} mm, every "
          f"marker found, >= {TARGET_FPS:.0f} frames/s: {median:.2f} mm, {p95:.2f} mm, "
          f"{'all found' if all_found else 'markers missing'}, {fps:.0f} frames/s -> {'PASS' if ok else 'FAIL'}")
    return ok


def bench_calibration(photos: BoardPhotos) -> bool:
    """ChArUco calibration on the photos against the published one; True when the full model meets the targets."""
    published = photos.camera
    assert published is not None
    spec = CharucoSpec(photos.squares, photos.square_length, photos.marker_length, photos.dictionary)
    paths = sorted(p for p in photos.directory.iterdir() if p.name in photos.photos)
    views, size = detect_views(read_images(paths), spec)
    print(f"Calibration (bt-learn calibrate) on the {len(views)} photos: corners per photo "
          f"{', '.join(str(v.n_corners) for v in views)}")
    header = (f"{'model':<30}{'fx':>8}{'fy':>8}{'cx':>8}{'cy':>8}{'+-fx':>7}{'RMS px':>8}"
              f"{'median mm':>11}{'p95 mm':>8}")
    print(header)
    print("-" * len(header))
    k = published.matrix
    base = measure_distances(photos, photos.markers(), published).errors * 1000.0
    print(f"{'published (plumb_bob, 5)':<30}{k[0, 0]:>8.1f}{k[1, 1]:>8.1f}{k[0, 2]:>8.1f}{k[1, 2]:>8.1f}{'':>7}"
          f"{0.1823:>8.3f}{np.median(base):>11.2f}{np.percentile(base, 95):>8.2f}")
    ok = True
    for label, fix_k3, zero_tangent in (("plumb_bob, 5 [default]", False, False), ("k3 = 0 (--fix-k3)", True, False),
                                        ("k3 = p1 = p2 = 0", True, True)):
        calibration = calibrate_views(views, size, spec, fix_k3, zero_tangent)
        m = calibration.camera.matrix
        errors = measure_distances(photos, photos.markers(), calibration.camera).errors * 1000.0
        print(f"{label:<30}{m[0, 0]:>8.1f}{m[1, 1]:>8.1f}{m[0, 2]:>8.1f}{m[1, 2]:>8.1f}"
              f"{calibration.std_intrinsics[0]:>7.1f}{calibration.rms:>8.3f}{np.median(errors):>11.2f}"
              f"{np.percentile(errors, 95):>8.2f}", flush=True)
        if not fix_k3:
            focal = np.abs(np.diag(m)[:2] / np.diag(k)[:2] - 1.0).max()
            centre = np.abs(m[:2, 2] - k[:2, 2]).max()
            as_accurate = (np.median(errors) <= np.median(base) + 0.1
                           and np.percentile(errors, 95) <= np.percentile(base, 95) + 0.2)
            ok = focal <= 0.02 and centre <= 5.0 and abs(calibration.rms - 0.1823) <= 0.1 and as_accurate
            print(f"target: focal lengths within 2 % ({100 * focal:.1f} %), principal point within 5 px "
                  f"({centre:.1f} px), RMS within 0.1 px of 0.18 ({calibration.rms:.3f}), distances as accurate "
                  f"as with the published calibration -> {'PASS' if ok else 'FAIL'}")
    return ok


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=150, help="rendered scenes per method (default 150)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--photos", type=Path, default=PHOTOS_DIR, help="folder of board photos (board.json)")
    parser.add_argument("--skip-rendered", action="store_true", help="only the real photos")
    parser.add_argument("--skip-photos", action="store_true", help="only the rendered scenes")
    parser.add_argument("--dictionary", default="DICT_4X4_50", help="rendered markers' ArUco dictionary")
    parser.add_argument("--marker-length", type=float, default=MARKER_LENGTH, help="rendered markers' side, metres")
    parser.add_argument("--focal", type=float, default=FOCAL_640,
                        help="the rendered 640x480 camera's focal length, pixels (1280x720: twice, the same view)")
    parser.add_argument("--gamma", type=float, default=1.0,
                        help="the rendered camera's response: grey = 255 (linear / 255) ^ (1 / gamma); 1 = linear")
    parser.add_argument("--sizes", default="640x480,1280x720", help="rendered image sizes (640x480, 1280x720)")
    args = parser.parse_args(argv)
    sizes = tuple(s.strip() for s in args.sizes.split(","))
    if not set(sizes) <= {"640x480", "1280x720"} or not hasattr(cv2.aruco, args.dictionary) \
            or not args.marker_length > 0 or not args.focal > 0 or not args.gamma > 0:
        parser.error("--sizes takes 640x480 and/or 1280x720; --dictionary an OpenCV dictionary (DICT_6X6_250); "
                     "--marker-length, --focal and --gamma positive numbers")
    setup = RenderedSetup(args.dictionary, args.marker_length, args.focal, args.gamma)
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})
    cv2.setNumThreads(1)
    print(f"OpenCV {cv2.__version__}; one core, cv2.setNumThreads(1)")
    ok = True
    if not args.skip_rendered:
        ok = bench_rendered(args.frames, args.seed, setup, sizes) and ok
        print()
    if not args.skip_photos:
        ok = bench_photos(args.photos) and ok
        if (args.photos / "board.json").is_file():
            print()
            ok = bench_calibration(load_board_photos(args.photos)) and ok
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
