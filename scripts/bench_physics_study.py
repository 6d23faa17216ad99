"""Benchmark: the physics-graded study (``grasp-cell study physics``) on a few grasps per object,
and the default run's size extrapolated from it. Target: the default run (2610 grasps: 15
objects x (134 s5 + 4 x 10)) in <= 30 minutes on a 2-core machine.

    python scripts/bench_physics_study.py [--grasps 4] [--workers 1] [--objects experiment2]

Prints the wall time of the run (cell compilation included) and seconds per graded grasp.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from dataclasses import replace

from grasp_cell.benchmarks.physics import run_physics
from grasp_cell.cell.objects.sets import load_object_set
from grasp_cell.config import PhysicsStudyConfig
from grasp_cell.experiments.spec import Execution, RunSpec


def main() -> int:
    """Run the benchmark and print its measurements; the exit status."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--grasps", type=int, default=4, help="s5 grasps per object (default 4)")
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--objects", default="experiment2")
    args = parser.parse_args()
    refs = load_object_set(args.objects)
    cfg = replace(PhysicsStudyConfig(), grasps=args.grasps, table1_grasps=1)
    default = PhysicsStudyConfig()
    default_n = len(refs) * (default.grasps + default.table1_grasps * (len(default.strategies) - 1))
    with tempfile.TemporaryDirectory() as out:
        t0 = time.perf_counter()
        run = run_physics(RunSpec(objects=refs), out, cfg, Execution(workers=args.workers, progress=False))
        wall = time.perf_counter() - t0
    per = wall / run.ran
    print(f"{run.ran} graded grasps on {len(refs)} objects with {args.workers} worker(s): "
          f"{wall:.1f} s, {per:.3f} s per grasp (compilation included)")
    print(f"default run ({default_n} grasps) extrapolated: {default_n * per / 60:.1f} min "
          f"(target <= 30 min)")
    return 0 if default_n * per <= 30 * 60 else 1


if __name__ == "__main__":
    raise SystemExit(main())
