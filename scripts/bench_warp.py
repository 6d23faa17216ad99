#!/usr/bin/env python
"""Throughput of the warp engine by world count, beside MuJoCo's C path in the same run.

For each N of ``--worlds``: one batch of N graded trials (object ``--object``, seeds 0..N-1, s5)
on MuJoCo Warp (``--device``), after a warm-up (kernel compilation and render contexts
excluded); and ``--c-trials`` trials of the C path (one world per call, one core).
Prints and writes (``--out``) graded trials/s, renders/s (images per second of rendering wall
time) and physics world-steps/s.

    python scripts/bench_warp.py --worlds 1,8,64 --device cpu --out out/bench_warp
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from pathlib import Path

import numpy as np

from grasp_cell._io import write_atomic
from grasp_cell.cell.control import Trial
from grasp_cell.cell.engines.batch import RENDERERS, BatchConfig, BatchTrial, Steps, import_warp
from grasp_cell.grasping.policies import make_policy
from grasp_cell.trial import ask_policy


def bench_c(name: str, n: int) -> dict:
    """The C path: n trials one after the other."""
    trial = Trial(name)
    trial.run(1000)  # warm-up: renderers, caches
    t = time.perf_counter()
    recs = [trial.run(s) for s in range(n)]
    wall = time.perf_counter() - t
    render = sum(r.timings.get("render_top", 0.0) + r.timings.get("render_side", 0.0) for r in recs)
    trial.close()
    steps = sum(round(r.sim_s / 0.002) for r in recs)
    return {"engine": "mujoco", "device": "cpu (1 core)", "worlds": 1, "trials": n,
            "wall_s": round(wall, 3), "trials_per_s": round(n / wall, 3),
            "renders_per_s": round(sum(r.renders for r in recs) / render, 2) if render else None,
            "world_steps_per_s": round(steps / wall, 1), "graded": sum(r.reason is None for r in recs)}


def _idle(n: int):
    yield Steps(n)


def bench_warp(name: str, n: int, device: str, renderer: str, calib: object) -> dict:
    """One batch of n trials on n worlds (after a warm-up: render contexts, a few steps)."""
    bt = BatchTrial(Trial(name, calib=calib), BatchConfig(worlds=n, device=device, renderer=renderer))

    def batch(seeds: list[int]) -> list:
        rngs = [np.random.default_rng(s) for s in seeds]
        obs = bt.observe_many(rngs, seeds)
        props = [ask_policy(make_policy("s5"), o, r) for o, r in zip(obs, rngs, strict=True)]
        return bt.act_many(list(zip(obs, props, strict=True)))

    b = bt.batch
    for cam in ("top", "side"):  # warm-up: render contexts and first launches (kernels are cached on disk)
        b.render_worlds(cam, [0])
    b.run([_idle(10)])
    b.steps, b.renders, b.wall_step, b.wall_render = 0, 0, 0.0, 0.0
    t = time.perf_counter()
    recs = batch(list(range(n)))
    wall = time.perf_counter() - t
    bt.close()
    return {"engine": "warp", "device": device, "renderer": renderer, "worlds": n, "trials": n,
            "wall_s": round(wall, 3), "trials_per_s": round(n / wall, 3),
            "renders_per_s": round(b.renders * n / b.wall_render, 2) if b.wall_render else None,
            "world_steps_per_s": round(b.steps * n / b.wall_step, 1) if b.wall_step else None,
            "batch_steps": b.steps, "step_s": round(b.wall_step, 3), "render_s": round(b.wall_render, 3),
            "graded": sum(r.reason is None for r in recs)}


def bench_steps(name: str, n: int, device: str, renderer: str, calib: object, steps: int) -> dict:
    """Physics and rendering alone: n worlds at the home pose with the object resting (the arm's
    servos holding), ``steps`` batch steps and one top and one side batch render."""
    bt = BatchTrial(Trial(name, calib=calib), BatchConfig(worlds=n, device=device, renderer=renderer))
    b = bt.batch
    for cam in ("top", "side"):  # warm-up
        b.render_worlds(cam, [0])
    b.run([_idle(2) for _ in range(n)])
    b.steps, b.renders, b.wall_step, b.wall_render = 0, 0, 0.0, 0.0
    b.run([_idle(steps) for _ in range(n)])
    for cam in ("top", "side"):
        b.render_worlds(cam, list(range(n)))
    bt.close()
    return {"engine": "warp", "device": device, "renderer": renderer, "worlds": n, "what": "steps+renders only",
            "world_steps_per_s": round(n * b.steps / b.wall_step, 1), "renders_per_s": round(2 * n / b.wall_render, 2),
            "step_s": round(b.wall_step, 3), "render_s": round(b.wall_render, 3), "trials_per_s": None}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--worlds", default="1,8,64", help="comma-separated world counts (default 1,8,64)")
    p.add_argument("--device", default="cpu", help="Warp device: cpu or cuda (default cpu)")
    p.add_argument("--renderer", choices=RENDERERS, default="warp", help="batch images (default warp)")
    p.add_argument("--object", default="o2", help="object (default o2)")
    p.add_argument("--c-trials", type=int, default=5, help="C path trials (default 5)")
    p.add_argument("--out", default=None, help="folder for bench_warp.json (default: print only)")
    p.add_argument("--step-worlds", default="", help="world counts for physics+render alone (no trial script)")
    p.add_argument("--steps", type=int, default=10, help="batch steps of --step-worlds (default 10)")
    args = p.parse_args(argv)
    wp, _ = import_warp()
    counts = [int(v) for v in args.worlds.split(",") if v.strip()]
    rows = [bench_c(args.object, args.c_trials)]
    print(json.dumps(rows[-1]), flush=True)
    calib = Trial(args.object).calib
    for n in counts:
        rows.append(bench_warp(args.object, n, args.device, args.renderer, calib))
        print(json.dumps(rows[-1]), flush=True)
    for n in [int(v) for v in args.step_worlds.split(",") if v.strip()]:
        rows.append(bench_steps(args.object, n, args.device, args.renderer, calib, args.steps))
        print(json.dumps(rows[-1]), flush=True)
    rows.append(bench_c(args.object, args.c_trials))  # again: the load of a shared machine drifts
    print(json.dumps(rows[-1]), flush=True)
    dev = wp.get_device(args.device)
    info = {"machine": platform.processor() or platform.machine(), "warp_device": str(dev.name),
            "object": args.object, "rows": rows}
    if args.out:
        write_atomic(Path(args.out) / "bench_warp.json", json.dumps(info, indent=1) + "\n")
    print("| engine | device | worlds | trials/s | renders/s | world-steps/s |")
    print("|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['engine']} | {r['device']} | {r['worlds']} | {r['trials_per_s']} | {r['renders_per_s']} | "
              f"{r['world_steps_per_s']} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
