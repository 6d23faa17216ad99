#!/usr/bin/env python
"""The warp engine against MuJoCo's C path: the same trials (object, seed, s5) on both.

For every object and seed: the C path's :meth:`Trial.run` and the same trial in a batch of
MuJoCo Warp worlds (:class:`grasp_cell.cell.engines.batch.BatchTrial`, all seeds of an object in one
batch). Writes ``agreement.csv`` (one row per trial, both engines' values) and ``agreement.md``
(the table and the checks: same held / success, grades within 2 points, a1 / a2 / d9 within the
pixel resolution), and prints the table.

    python scripts/warp_agreement.py --objects o1,o2,o3,cup --seeds 5 --device cpu --out out/warp_agreement
"""

from __future__ import annotations

import argparse
import csv
import io
import math
import sys
import time
from pathlib import Path

import numpy as np

from grasp_cell._io import write_atomic
from grasp_cell.cell.control import Trial
from grasp_cell.cell.engines.batch import RENDERERS, BatchConfig, BatchTrial
from grasp_cell.config import LearningConfig, VisionConfig
from grasp_cell.grasping.policies import make_policy
from grasp_cell.trial import TrialRecord, ask_policy

FIELDS = ("grade", "held", "reason", "a1_deg", "a2_deg", "d9", "min_height_mm", "sag_true_mm", "sim_s")


def pixel_tolerances(record: TrialRecord, vision: VisionConfig = VisionConfig()) -> tuple[float, float]:
    """(angle [deg], d9) that one pixel of the boundary moves: a normal is the chord of two boundary
    points ``normal_neighbour_px`` apart, so one pixel turns it by atan(1 / n); d9 is a distance
    over h1, so one pixel is 1 / h1 [px] (h1 from f1 / f1_m's scale is not kept: d9 per pixel is
    taken at the grasp's own width, the p1-p2 distance)."""
    ang = math.degrees(math.atan(1.0 / vision.normal_neighbour_px))
    if record.p1_px is None or record.p2_px is None:
        return ang, float("nan")
    width = math.dist(record.p1_px, record.p2_px)
    return ang, 1.0 / max(width, 1.0)


def run(objects: list[str], seeds: list[int], config: BatchConfig) -> tuple[list[dict], dict]:
    """Both engines on every (object, seed); rows and the timings."""
    rows, timing = [], {"c_s": 0.0, "warp_s": 0.0, "warp_step_s": 0.0, "warp_render_s": 0.0}
    success = LearningConfig().success_grade
    for name in objects:
        trial = Trial(name)
        t = time.perf_counter()
        ref = [trial.run(s, keep_images=True) for s in seeds]
        timing["c_s"] += time.perf_counter() - t
        bt = BatchTrial(Trial(name, calib=trial.calib), config)
        t = time.perf_counter()
        rngs = [np.random.default_rng(s) for s in seeds]
        obs = bt.observe_many(rngs, seeds, keep_images=True)
        props = [ask_policy(make_policy(trial.config.strategy), o, r) for o, r in zip(obs, rngs, strict=True)]
        recs = bt.act_many(list(zip(obs, props, strict=True)))
        timing["warp_s"] += time.perf_counter() - t
        timing["warp_step_s"] += bt.batch.wall_step
        timing["warp_render_s"] += bt.batch.wall_render
        for s, a, b in zip(seeds, ref, recs, strict=True):
            ja, jb = a.to_json(wall=False), b.to_json(wall=False)
            top_a, top_b = a.images["top"], b.images["top"]
            thr = VisionConfig().threshold
            ang_tol, d9_tol = pixel_tolerances(a)
            row = {"object": name, "seed": s,
                   "top_px_differ": int(np.count_nonzero(top_a != top_b)),
                   "top_grey_max_diff": int(np.max(np.abs(top_a.astype(int) - top_b.astype(int)))),
                   "silhouette_px_differ": int(np.count_nonzero((top_a > thr) != (top_b > thr))),
                   "same_points": ja["p1_px"] == jb["p1_px"] and ja["p2_px"] == jb["p2_px"]}
            for k in FIELDS:
                row[f"c_{k}"], row[f"warp_{k}"] = ja[k], jb[k]
            row["same_held"] = ja["held"] == jb["held"]
            row["same_success"] = (ja["grade"] >= success) == (jb["grade"] >= success)
            row["grade_diff"] = round(abs(ja["grade"] - jb["grade"]), 3)
            for k, tol in (("a1_deg", ang_tol), ("a2_deg", ang_tol), ("d9", d9_tol)):
                va, vb = ja[k], jb[k]
                diff = None if va is None or vb is None else abs(va - vb)
                row[f"{k}_diff"] = None if diff is None else round(diff, 5)
                row[f"{k}_ok"] = (va is None and vb is None) or (diff is not None and diff <= tol)
            rows.append(row)
        bt.close()
        trial.close()
    return rows, timing


def markdown(rows: list[dict], timing: dict, config: BatchConfig) -> str:
    """The agreement table and its checks."""
    n = len(rows)
    cols = ["object", "seed", "c_grade", "warp_grade", "c_held", "warp_held", "grade_diff", "a1_deg_diff",
            "a2_deg_diff", "d9_diff", "silhouette_px_differ", "same_points", "c_reason", "warp_reason"]
    out = [f"# Warp engine vs MuJoCo C: {n} trials (device {config.device}, renderer {config.renderer})", "",
           "| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for r in rows:
        out.append("| " + " | ".join("" if r[c] is None else str(r[c]) for c in cols) + " |")

    def count(key: str) -> str:
        return f"{sum(bool(r[key]) for r in rows)}/{n}"

    within = sum(r["grade_diff"] <= 2.0 for r in rows)
    out += ["", f"- same held: {count('same_held')}; same success (grade >= 80): {count('same_success')}",
            f"- grades within 2 points: {within}/{n} (largest difference {max(r['grade_diff'] for r in rows):.2f})",
            f"- a1 within a pixel: {count('a1_deg_ok')}; a2: {count('a2_deg_ok')}; d9: {count('d9_ok')}",
            f"- same grasp points: {count('same_points')}; identical top silhouettes: "
            f"{sum(r['silhouette_px_differ'] == 0 for r in rows)}/{n}",
            f"- wall: C path {timing['c_s']:.1f} s; warp {timing['warp_s']:.1f} s "
            f"(steps {timing['warp_step_s']:.1f} s, renders {timing['warp_render_s']:.1f} s)", ""]
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--objects", default="o1,o2,o3,cup", help="comma-separated objects (default o1,o2,o3,cup)")
    p.add_argument("--seeds", type=int, default=5, help="seeds 0..N-1 per object, one batch (default 5)")
    p.add_argument("--device", default="cpu", help="Warp device (default cpu)")
    p.add_argument("--renderer", choices=RENDERERS, default="warp", help="batch images (default warp)")
    p.add_argument("--out", default="out/warp_agreement", help="output folder")
    args = p.parse_args(argv)
    seeds = list(range(args.seeds))
    config = BatchConfig(worlds=len(seeds), device=args.device, renderer=args.renderer)
    rows, timing = run([o.strip() for o in args.objects.split(",") if o.strip()], seeds, config)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(rows[0]))
    w.writeheader()
    w.writerows(rows)
    write_atomic(out / "agreement.csv", buf.getvalue())
    md = markdown(rows, timing, config)
    write_atomic(out / "agreement.md", md)
    print(md)
    return 0


if __name__ == "__main__":
    sys.exit(main())
