"""Benchmark of the vision subsystem: ms per top-image analysis and per side-image grading.

Targets on the project's 2-core machine: <= 10 ms per top image (segmentation, moments, boundary)
and <= 5 ms per side image. Images are rendered once, outside the timed loops.

    python scripts/bench_vision.py [--repeat 50] [--objects box o1 o3 hammer]
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import numpy as np

import grasp_cell.cell  # noqa: F401  (picks MUJOCO_GL before mujoco is imported)
from grasp_cell import vision
from grasp_cell.cell import grading
from grasp_cell.cell.camera import calibration


def _time_ms(fn, repeat: int) -> tuple[float, float]:
    """Median and best wall time [ms] of ``fn()`` over ``repeat`` calls (after one warm-up)."""
    fn()
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(1e3 * (time.perf_counter() - t0))
    return statistics.median(times), min(times)


def _present(name: str, calib: calibration.TopCalibration):
    """A real presentation of ``name``: top image, grasp across the axis, side frame."""
    from grasp_cell.cell.action import Arm
    from grasp_cell.cell.objects.lookup import get_object
    from grasp_cell.cell.workcell import Workcell

    obj = get_object(name)
    with Workcell(obj) as cell:
        cell.reset(np.random.default_rng(0))
        top = cell.render_top()
        sil = vision.analyse(top)
        i1 = vision.ray_to_boundary(sil, sil.center, sil.minor_axis)
        i2 = vision.ray_to_boundary(sil, sil.center, -sil.minor_axis)
        p1, p2 = sil.boundary[i1], sil.boundary[i2]
        z = max(float(v[:, 2].max()) for v, _ in obj.pieces)
        x, y, th = calibration.grasp_to_action(calib, p1, p2, z)
        arm = Arm(cell)
        arm.approach(x, y, th)
        arm.descend()
        arm.close()
        z_close = float(arm.pose()[2])
        arm.lift()
        arm.present()
        side = cell.render_side()
        view = grading.SideView.from_model(cell.model, cell.geometry.present_pose[:3])
        opt = grading.optimal_height(z_close, float(arm.pose()[2]), cell.geometry.table_z)
        profile = grading.near_profile(calib, sil, p1, p2, z)
    return top, sil, side, view, opt, profile


def main() -> None:
    """Run the benchmark and print one JSON line per measurement."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=50)
    ap.add_argument("--objects", nargs="+", default=["box", "o1", "o3", "hammer", "cup"])
    args = ap.parse_args()
    calib = calibration.calibrate()
    rng = np.random.default_rng(0)
    for name in args.objects:
        top, sil, side, view, opt, profile = _present(name, calib)
        med, best = _time_ms(lambda: vision.analyse(top), args.repeat)
        print(json.dumps({"bench": "top_analysis", "object": name, "image": list(top.shape),
                          "median_ms": round(med, 3), "best_ms": round(best, 3),
                          "boundary_px": len(sil.boundary), "target_ms": 10}))
        starts = sil.center + rng.normal(0, 5, (200, 2))
        dirs = rng.normal(size=(200, 2))
        med_r, _ = _time_ms(lambda: [vision.ray_to_boundary(sil, s, d) for s, d in zip(starts, dirs)], 5)
        idx = rng.integers(0, len(sil.boundary), 200)
        med_n, _ = _time_ms(lambda: [vision.internal_normal(sil, i) for i in idx], 5)
        print(json.dumps({"bench": "primitives", "object": name,
                          "ray_us": round(1e3 * med_r / 200, 2), "normal_us": round(1e3 * med_n / 200, 2)}))

        def grade_one() -> float:
            h = grading.measure_height(side, view, profile).height
            return grading.grade_from_sag(opt - h) if h is not None else 0.0

        med, best = _time_ms(grade_one, args.repeat)
        print(json.dumps({"bench": "side_grading", "object": name, "image": list(side.shape),
                          "median_ms": round(med, 3), "best_ms": round(best, 3),
                          "grade": round(grade_one(), 2), "target_ms": 5}))


if __name__ == "__main__":
    main()
