"""Benchmark: all of Table 1 (5 strategies x 20 cones x 100 grasps = 10,000 graded grasps with
their 20 features and safety checks) on one core. Target: <= 3 s.

    python scripts/bench_study.py [--repeat 3] [--seed 0]

Prints the best of ``--repeat`` runs for: cones + vision (prepare), Table 1 (strategies,
features, safety, grades), and the two together.
"""

from __future__ import annotations

import os

# One core: pin BLAS threads before numpy loads, and the process to one CPU.
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import time  # noqa: E402
from dataclasses import replace  # noqa: E402

from grasp_cell.config import StudyConfig  # noqa: E402
from grasp_cell.study import tables as study  # noqa: E402


def main() -> int:
    """Run the benchmark and print its measurements; the exit status."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})
    cfg = replace(StudyConfig(), seed=args.seed)
    best_prep = best_t1 = float("inf")
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        objects = study.prepare_objects(cfg)
        t1 = time.perf_counter()
        rows, test, sets = study.table1(cfg, objects)
        t2 = time.perf_counter()
        best_prep, best_t1 = min(best_prep, t1 - t0), min(best_t1, t2 - t1)
    n = sum(len(s.grade) for s in sets.values())
    print(f"graded grasps: {n} (with 20 features each)")
    print(f"prepare (cones + vision): {best_prep:.3f} s")
    print(f"table 1 (strategies + features + safety + grades): {best_t1:.3f} s")
    print(f"total: {best_prep + best_t1:.3f} s  (target <= 3 s)")
    for name, vals in rows.items():
        print(name, " ".join(f"{v:6.1f}" for v in vals))
    print(f"s5 vs s4 Welch one-sided p = {test['welch_p']:.3g}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
