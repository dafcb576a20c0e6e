"""``bt-learn calibrate IMAGES... --board charuco --squares 5x7 --square-length S --marker-length M
--dictionary D --out camera.yaml``.

Calibrates a camera from photos (or videos) of a printed ChArUco board with OpenCV
(:mod:`bt_learner_ros.perception.calibration`) and writes the ROS camera_info YAML that perception
reads. Prints the corners each image gave, the RMS reprojection error and the intrinsics with their
standard deviations. Bad input (unreadable or missing images, images of different sizes, no board in
any image, too few views) ends with one line on stderr and exit status 2.
"""

from __future__ import annotations

import argparse
from pathlib import Path

HELP = "calibrate a camera from photos or a video of a ChArUco board and write its camera_info YAML"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("images", type=Path, nargs="+", metavar="IMAGES",
                        help="photos of the board (any format OpenCV reads) and/or videos (.avi, .mp4, ...)")
    parser.add_argument("--board", choices=("charuco",), default="charuco", help="the calibration target")
    parser.add_argument("--squares", required=True, metavar="COLSxROWS", help="chessboard squares, e.g. 5x7")
    parser.add_argument("--square-length", type=float, required=True, metavar="S",
                        help="side of a chessboard square as printed, metres")
    parser.add_argument("--marker-length", type=float, required=True, metavar="M",
                        help="side of a marker's black square as printed, metres")
    parser.add_argument("--dictionary", required=True, metavar="D",
                        help="the markers' ArUco dictionary, e.g. DICT_6X6_250")
    parser.add_argument("--out", type=Path, required=True, metavar="camera.yaml",
                        help="the camera_info YAML to write")
    parser.add_argument("--camera-name", default="camera", help="camera_name in the file (default: camera)")
    parser.add_argument("--every", type=int, default=10, metavar="N",
                        help="of a video, use every N-th frame (default 10)")
    parser.add_argument("--fix-k3", action="store_true",
                        help="keep k3 = 0 (ROS camera_calibration's default; only with many varied views)")
    parser.add_argument("--zero-tangent", action="store_true", help="keep the tangential coefficients p1 = p2 = 0")
    parser.add_argument("--legacy-pattern", action="store_true",
                        help="the board comes from OpenCV < 4.6 or calib.io and has an even number of rows")


def run(args: argparse.Namespace) -> int:
    import numpy as np

    from bt_learner_ros.errors import ConfigError
    from bt_learner_ros.perception.calibration import (
        CharucoSpec,
        calibrate_views,
        detect_views,
        parse_squares,
        read_images,
        write_camera_yaml,
    )

    if args.every < 1:
        raise ConfigError(f"--every: expected a positive number of frames, got {args.every}")
    spec = CharucoSpec(parse_squares(args.squares), args.square_length, args.marker_length, args.dictionary,
                       args.legacy_pattern)
    views, size = detect_views(read_images(args.images, args.every), spec)
    calibration = calibrate_views(views, size, spec, args.fix_k3, args.zero_tangent, name=args.camera_name)
    errors = iter(calibration.per_view_rms)
    for view, used in zip(views, calibration.used):
        if view.n_corners == 0:
            print(f"{view.source}: no board ({view.markers} markers)")
        else:
            tail = f"reprojection {next(errors):.3f} px" if used else "not used (too few or collinear corners)"
            print(f"{view.source}: {view.n_corners} corners, {view.markers} markers; {tail}")
    camera, std = calibration.camera, calibration.std_intrinsics
    k = camera.matrix
    print(f"{int(calibration.used.sum())} views, {size[0]}x{size[1]}: RMS reprojection error {calibration.rms:.3f} px")
    print(f"fx {k[0, 0]:.2f} +- {std[0]:.2f}, fy {k[1, 1]:.2f} +- {std[1]:.2f}, cx {k[0, 2]:.2f} +- {std[2]:.2f}, "
          f"cy {k[1, 2]:.2f} +- {std[3]:.2f} px; distortion (k1 k2 p1 p2 k3) "
          f"{' '.join(f'{d:.4g}' for d in camera.distortion)}")
    if std[0] > 0.01 * k[0, 0]:
        print(f"note: the focal length is uncertain by {100 * std[0] / k[0, 0]:.1f} %; add views (10-20, the board "
              "tilted up to 45 degrees, covering the whole image)")
    write_camera_yaml(camera, args.out)
    print(f"wrote {args.out}")
    return 0 if np.isfinite(calibration.rms) else 1
