"""``grasp-cell calibrate``: redo the four-point top-camera calibration and print its errors."""

from __future__ import annotations

import argparse
import json
from dataclasses import replace
from pathlib import Path
from typing import Any

from grasp_cell.cli._args import check_output_file, seed_arg
from grasp_cell.errors import ConfigError


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``calibrate`` command."""
    p = subparsers.add_parser(
        "calibrate", help="four-point image-to-robot calibration of the top camera (Appendix C)",
        description="Put a marker at four known table points (and the same points on a second, "
                    "higher plane for parallax), locate it in the top image, solve the projective "
                    "mappings, store them and print the reprojection and check errors.")
    p.add_argument("--scene", type=Path, default=None, help="MJCF scene (default: the cell)")
    p.add_argument("--file", type=Path, default=None,
                   help="where to store the mapping (default: the cache directory)")
    p.add_argument("--check", type=int, default=0, metavar="N",
                   help="also measure the error on N random points (table and grasp heights)")
    p.add_argument("--seed", type=seed_arg, default=0, help="seed of the random check points")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Handler of ``grasp-cell calibrate``."""
    import numpy as np  # noqa: PLC0415

    from grasp_cell.cell.camera import calibration  # noqa: PLC0415 (keeps --help fast: no mujoco import)
    from grasp_cell.config import CalibrationConfig  # noqa: PLC0415

    if args.check < 0:
        raise ConfigError(f"--check {args.check}: must be >= 0")
    if args.file is not None:
        check_output_file(args.file, "--file")  # before calibrating; save() creates its folder
    config = CalibrationConfig() if args.file is None else replace(CalibrationConfig(), file=args.file)
    scene = args.scene if args.scene is not None else calibration.DEFAULT_SCENE
    if not Path(scene).is_file():
        raise ConfigError(f"--scene {scene}: no such file")
    calib = calibration.calibrate(scene, config)
    path = calibration.calibration_file(config)
    calibration.save(calib, path)
    result: dict[str, Any] = {
        "file": str(path),
        "scene_hash": calib.scene_hash,
        "reprojection_error_mm": calib.reprojection_error_mm,
        "check_points": len(config.check_xy),
        "check_error_mm": calib.check_error_mm,
        "check_max_error_mm": calib.check_max_error_mm,
        "planes_z_m": [calib.z_low, calib.z_high],
    }
    if args.check:
        rng = np.random.default_rng(args.seed)
        result["accuracy"] = calibration.measure_accuracy(
            calib, rng, args.check, heights=(0.0, 0.016, 0.04), scene=scene, config=config)
    if args.json:
        print(json.dumps(result))
        return 0
    print(f"calibration stored in {path} (scene {calib.scene_hash})")
    print(f"reprojection error (4 points x 2 planes, RMS): {calib.reprojection_error_mm:.4f} mm")
    print(f"check error ({len(config.check_xy)} held-out table points): mean "
          f"{calib.check_error_mm:.3f} mm, max {calib.check_max_error_mm:.3f} mm")
    for row in result.get("accuracy", []):
        print(f"{row['n']} random points at z = {row['z_m'] * 1e3:.0f} mm: single-plane mapping "
              f"mean {row['single_plane_mean_mm']:.3f} / max {row['single_plane_max_mm']:.3f} mm; "
              f"parallax-corrected mean {row['corrected_mean_mm']:.3f} / "
              f"max {row['corrected_max_mm']:.3f} mm")
    return 0
