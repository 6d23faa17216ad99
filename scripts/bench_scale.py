"""Benchmark of experiments at scale (a benchmark, not a timed test).

1. Throughput: the same experiment (default: Experiment 2 on the cell, ``--iterations 2
   --baseline-iterations 1 --seeds 2``: 4 units of 15-30 trials) with 1 local worker, 2 local
   workers and Ray with ``--workers`` CPUs; trials/s of each (wall time of ``run_experiment``,
   world builds included; Ray's start-up is timed apart), Ray's speed-up over 1 worker and its
   overhead against the local pool of the same size. The three runs' trials.csv must be equal.
2. Loop overhead (``--loop``): Experiment 1 on the cell with 1 worker at its default sizes,
   through a world that times its own ``observe``/``act``: the experiment's wall time per trial
   against the time inside the cell (what the runner, the policy, the CSV and the summary add),
   and against the median trial of ``scripts/bench_trial.py``'s loop (s5 on o2) in the same run.
3. Resident memory per worker: a fresh spawned process builds a ``CellWorld`` over 15 objects
   (Experiment 2's) and over 50 (those at scales 1, 0.9, 0.8 and 0.7), runs one trial on each,
   and reports its peak and final RSS, with ``max_cells`` unset (every cell kept) and set.

    python scripts/bench_scale.py [--workers 2] [--max-cells 2] [--iterations 2] [--baseline-iterations 1]
                                  [--seeds 2] [--skip-throughput] [--skip-memory] [--loop]
"""

from __future__ import annotations

import argparse
import multiprocessing
import os
import statistics
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import grasp_cell.cell  # noqa: F401  (selects the OpenGL backend before mujoco is imported)
import numpy as np

from grasp_cell.cell import control
from grasp_cell.cell.control import CellWorld
from grasp_cell.cell.object_sets import ObjectRef
from grasp_cell.cell.objects import get_object
from grasp_cell.errors import GraspCellError
from grasp_cell.experiments.executors import make_executor
from grasp_cell.experiments.registry import experiment_config
from grasp_cell.experiments.runner import run_experiment
from grasp_cell.experiments.worlds import world_factory
from grasp_cell.grasping.policies import make_policy
from grasp_cell.experiments.executors import single_threaded_workers
from grasp_cell.trial import run_trial

SCALES = (1.0, 0.9, 0.8, 0.7)


def _rss_mb(field: str = "VmRSS") -> float:
    """This process's resident set now (``VmRSS``) or its peak (``VmHWM``) [MB] (Linux /proc).
    Not ``ru_maxrss``: Linux carries that over an exec, so a spawned child would report its
    parent's peak."""
    with open("/proc/self/status", encoding="ascii") as f:
        for line in f:
            if line.startswith(field + ":"):
                return int(line.split()[1]) / 1024
    return float("nan")


def _memory_probe(refs: tuple[ObjectRef, ...], max_cells: int | None, q: multiprocessing.Queue) -> None:
    """In a fresh process: one trial on every object; RSS at the start, peak and end."""
    start = _rss_mb()
    world = CellWorld(objects=refs, max_cells=max_cells)
    policy = make_policy("s5")
    t = time.perf_counter()
    for i, r in enumerate(refs):
        run_trial(world, r.name, policy, np.random.default_rng(i), policy_rng=np.random.default_rng((i, 1)))
    seconds = time.perf_counter() - t
    end = _rss_mb()
    world.close()
    q.put({"start_mb": start, "end_mb": end, "peak_mb": _rss_mb("VmHWM"),
           "seconds": seconds, "cells_kept": len(refs) if max_cells is None else min(max_cells, len(refs))})


def object_refs(n: int) -> tuple[ObjectRef, ...]:
    """``n`` objects: Experiment 2's 15 at scale 1, then at 0.9, 0.8, 0.7 (names tell the scale);
    a scaled object that no longer fits the gripper is left out."""
    refs: list[ObjectRef] = []
    for s in SCALES:
        for name in experiment_config("2").objects:
            if len(refs) == n:
                return tuple(refs)
            try:
                get_object(name, scale=s)
            except GraspCellError:
                continue
            refs.append(ObjectRef(name if s == 1.0 else f"{name}@{s:g}", name, scale=None if s == 1.0 else s))
    return tuple(refs)


def memory(n: int, max_cells: int | None) -> dict[str, float]:
    """RSS of a fresh worker process over ``n`` objects."""
    ctx = multiprocessing.get_context("spawn")
    q = ctx.Queue()
    p = ctx.Process(target=_memory_probe, args=(object_refs(n), max_cells, q))
    p.start()
    res = q.get()
    p.join()
    return res


def throughput(workers: int, executor: str, exp, seeds: int, out: Path, max_cells: int | None = None
               ) -> tuple[float, int, float]:
    """(wall seconds of the run, trials, connect seconds) of one run."""
    ex = make_executor(executor, workers=workers)
    with single_threaded_workers(workers if executor == "local" else 2):
        t = time.perf_counter()
        with ex:
            connect = time.perf_counter() - t
            t = time.perf_counter()
            res = run_experiment(exp, world_factory("cell", max_cells=max_cells), out, seeds=seeds, workers=workers,
                                 executor=ex, progress=False, figures=False)
            wall = time.perf_counter() - t
    return wall, res.trials, connect


class _TimedWorld:
    """A world that adds the seconds spent in its ``observe`` and ``act`` to ``spent``."""

    def __init__(self, world, spent: list[float]) -> None:
        self.world, self.spent = world, spent

    def observe(self, object_name, rng):
        t = time.perf_counter()
        try:
            return self.world.observe(object_name, rng)
        finally:
            self.spent[0] += time.perf_counter() - t

    def act(self, obs, proposal):
        t = time.perf_counter()
        try:
            return self.world.act(obs, proposal)
        finally:
            self.spent[0] += time.perf_counter() - t

    def close(self) -> None:
        self.world.close()


def loop_overhead(out: Path) -> None:
    """Print Experiment 1's wall per trial against the cell's own time and a bare trial's median."""
    with control.Trial("o2") as trial:
        trial.run(0)  # the renderers' creation, once per process
        bare = statistics.median(min(trial.run(s).wall_s for _ in range(2)) for s in range(20))
    spent = [0.0]
    t = time.perf_counter()
    res = run_experiment(experiment_config("1"), lambda: _TimedWorld(world_factory("cell")(), spent), out,
                         progress=False, figures=False)
    wall = time.perf_counter() - t
    per = wall / res.trials
    print(f"loop: Experiment 1, {res.trials} trials in {wall:.1f} s = {per:.4f} s per trial; inside the "
          f"cell {spent[0] / res.trials:.4f} s per trial: the loop adds {100 * (wall / spent[0] - 1):.1f}% "
          f"(cell builds, policy, CSV, summary)")
    print(f"loop: bench_trial median (s5 on o2, 20 seeds, best of 2) {bare:.4f} s; experiment per trial / "
          f"that = {per / bare:.2f} (target <= 1.15; the experiment's objects and policy differ from o2's s5)")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--iterations", type=int, default=2)
    ap.add_argument("--baseline-iterations", type=int, default=1)
    ap.add_argument("--seeds", type=int, default=2)
    ap.add_argument("--max-cells", type=int, default=2)
    ap.add_argument("--skip-throughput", action="store_true")
    ap.add_argument("--skip-memory", action="store_true")
    ap.add_argument("--loop", action="store_true", help="also measure the experiment loop's overhead")
    args = ap.parse_args()
    print(f"machine: {os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.1f} at the start")
    if not args.skip_throughput:
        exp = replace(experiment_config("2"), iterations=(args.iterations,),
                      baseline_iterations=args.baseline_iterations)
        with tempfile.TemporaryDirectory() as tmp:
            runs = {}
            for label, workers, executor in (("local x1", 1, "local"), (f"local x{args.workers}", args.workers, "local"),
                                             (f"ray x{args.workers}", args.workers, "ray")):
                wall, trials, connect = throughput(workers, executor, exp, args.seeds, Path(tmp) / label)
                runs[label] = trials / wall
                extra = f" (+{connect:.1f} s Ray start-up, not counted)" if executor == "ray" else ""
                print(f"{label:>10}: {trials} trials in {wall:.1f} s = {trials / wall:.2f} trials/s{extra}")
            csv = {k: (Path(tmp) / k / "trials.csv").read_bytes() for k in runs}
            pool = csv[f"local x{args.workers}"]  # rows in the order they ended: compare sorted
            print(f"trials.csv: Ray's bytes equal 1 worker's: {csv[f'ray x{args.workers}'] == csv['local x1']}; "
                  f"the pool's rows (sorted) equal: {sorted(pool.splitlines()) == sorted(csv['local x1'].splitlines())}")
            wall, trials, _ = throughput(1, "local", exp, args.seeds, Path(tmp) / "lru", args.max_cells)
            print(f"local x1 with max_cells={args.max_cells}: {trials / wall:.2f} trials/s "
                  f"({trials / wall / runs['local x1']:.2f}x of all cells kept: evicted cells are rebuilt)")
        ray_rate, local_rate = runs[f"ray x{args.workers}"], runs[f"local x{args.workers}"]
        print(f"Ray speed-up over 1 worker: {ray_rate / runs['local x1']:.2f}x (target >= 1.7x); "
              f"overhead against the local pool: {100 * (local_rate / ray_rate - 1):+.1f}% (target <= 10%)")
    if args.loop:
        with tempfile.TemporaryDirectory() as tmp:
            loop_overhead(Path(tmp) / "loop")
    if not args.skip_memory:
        for n in (15, 50):
            for mc in (None, args.max_cells):
                m = memory(n, mc)
                print(f"RSS, {n} objects, max_cells={mc}: peak {m['peak_mb']:.0f} MB, end {m['end_mb']:.0f} MB "
                      f"(start {m['start_mb']:.0f} MB; {n} trials in {m['seconds']:.1f} s)")
    print(f"load average {os.getloadavg()[0]:.1f} at the end (other processes share the CPUs)")


if __name__ == "__main__":
    main()
