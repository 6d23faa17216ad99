"""Benchmark of experiments at scale, this tree beside a baseline commit (a
benchmark, not a timed test).

Every measurement runs in a fresh process, on this tree and on the baseline (default commit
2ca7e30, unpacked with ``git archive``; ``--baseline-tree DIR`` for an unpacked one), one after
the other (old, new), so both see the same load; the figures to compare are the ratios of one run.

1. Throughput: the same experiment (default: Experiment 2 on the cell, ``--iterations 2
   --baseline-iterations 1 --seeds 2``: 4 units of 15-30 trials) with 1 local worker, 2 local
   workers and Ray with ``--workers`` CPUs; trials/s of each (wall time of ``run_experiment``,
   world builds included; Ray's start-up is timed apart), Ray's speed-up over 1 worker and its
   overhead against the local pool of the same size. The three runs' trials.csv must be equal.
2. Loop overhead (``--loop``): Experiment 1 on the cell with 1 worker at its default sizes,
   through a world that times its own ``observe``/``act``: the experiment's wall time per trial
   against the time inside the cell (what the runner, the policy, the CSV and the summary add),
   and against the median trial of ``scripts/bench_trial.py``'s loop (s5 on o2) in the same run.
3. Resident memory per worker: a fresh process builds a ``CellWorld`` over 15 objects
   (Experiment 2's) and over 50 (those at scales 1, 0.9, 0.8 and 0.7), runs one trial on each,
   and reports its peak and final RSS, by default (``max_cells`` unset) and with ``--max-cells``.
   On this tree, the default and every cell keeping a render context of its own (none shared,
   ``rendering.MAX_CONTEXTS`` >= the objects) also run ``--memory-rounds`` more rounds over every object in a random order (as
   an experiment presents them), both at the same time: the rate the default keeps (>= 0.9x).

    python scripts/bench_scale.py [--workers 2] [--max-cells 2] [--iterations 2] [--baseline-iterations 1]
                                  [--seeds 2] [--repeats 1] [--skip-throughput] [--skip-memory] [--loop]
                                  [--baseline 2ca7e30 | --baseline-tree DIR] [--memory-rounds 2]
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

import grasp_cell.cell  # noqa: F401  (selects the OpenGL backend before mujoco is imported)
from grasp_cell.cell import control
from grasp_cell.cell.control import CellWorld
from grasp_cell.cell.objects.lookup import get_object
from grasp_cell.cell.objects.sets import ObjectRef
from grasp_cell.errors import GraspCellError
from grasp_cell.experiments.executors import make_executor
from grasp_cell.experiments.registry import experiment_config
from grasp_cell.experiments.runner import run_experiment
from grasp_cell.experiments.worlds import world_factory
from grasp_cell.grasping.policies import make_policy
from grasp_cell.trial import run_trial

try:
    from grasp_cell.experiments.executors import single_threaded_workers
except ImportError:  # the baseline commit (2ca7e30) kept it in the report
    from grasp_cell.report.reproduce import single_threaded_workers

SCALES = (1.0, 0.9, 0.8, 0.7)
ROOT = Path(__file__).resolve().parents[1]


def _rss_mb(field: str = "VmRSS") -> float:
    """This process's resident set now (``VmRSS``) or its peak (``VmHWM``) [MB] (Linux /proc).
    Not ``ru_maxrss``: Linux carries that over an exec, so a spawned child would report its
    parent's peak."""
    with open("/proc/self/status", encoding="ascii") as f:
        for line in f:
            if line.startswith(field + ":"):
                return int(line.split()[1]) / 1024
    return float("nan")


def _memory_probe(n: int, max_cells: int | None, rounds: int, keep_contexts: bool) -> dict:
    """In this fresh process: one trial on every object (the cells are built), then ``rounds``
    rounds over every object in a random order; RSS at the start, the peak and the end."""
    refs = object_refs(n)
    if keep_contexts:  # every cell keeps a render context of its own: none shared, none evicted
        from grasp_cell.cell.camera import rendering
        rendering.MAX_CONTEXTS = max(rendering.MAX_CONTEXTS, n)
        if hasattr(rendering, "scene_key"):
            rendering.scene_key = lambda model: None
    start = _rss_mb()
    world = CellWorld(objects=refs, max_cells=max_cells)
    policy = make_policy("s5")
    t = time.perf_counter()
    for i, r in enumerate(refs):
        run_trial(world, r.name, policy, np.random.default_rng(i), policy_rng=np.random.default_rng((i, 1)))
    seconds = time.perf_counter() - t
    order = np.random.default_rng(0)
    t = time.perf_counter()
    for k in range(rounds):
        for i in order.permutation(len(refs)):
            seed = (k + 1) * 1000 + int(i)
            run_trial(world, refs[i].name, policy, np.random.default_rng(seed), policy_rng=np.random.default_rng((seed, 1)))
    rate = rounds * len(refs) / (time.perf_counter() - t) if rounds else float("nan")  # NaN: not measured
    end = _rss_mb()
    world.close()
    return {"start_mb": start, "end_mb": end, "peak_mb": _rss_mb("VmHWM"), "seconds": seconds,
            "rate": rate, "cells_kept": len(refs) if max_cells is None else min(max_cells, len(refs))}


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


def _run(exp, out: Path, *, seeds: int = 1, workers: int = 1, executor=None, max_cells: int | None = None,
         factory=None):
    """``run_experiment`` on the cell, without figures or progress, through the API of the tree
    this process runs (a run description, or the keywords of trees before it)."""
    try:
        from grasp_cell.experiments.spec import Execution, RunSpec  # noqa: PLC0415
    except ImportError:  # an older tree: the run's options as keywords
        return run_experiment(exp, factory or world_factory("cell", max_cells=max_cells), out, seeds=seeds,
                              workers=workers, executor=executor, progress=False, figures=False)
    execution = Execution(workers=workers, max_cells=max_cells, progress=False)
    return run_experiment(RunSpec(exp, seeds=seeds), out, execution=execution, executor=executor, factory=factory, figures=False)


def throughput(workers: int, executor: str, seeds: int, iterations: int, baseline_iterations: int,
               max_cells: int | None = None) -> dict:
    """One run of Experiment 2 in a temporary folder: wall seconds, trials, Ray's connect seconds,
    and trials.csv's rows (hashes, to compare the runs)."""
    exp = replace(experiment_config("2"), iterations=(iterations,), baseline_iterations=baseline_iterations)
    ex = make_executor(executor, workers=workers)
    with tempfile.TemporaryDirectory() as tmp, single_threaded_workers(workers if executor == "local" else 2):
        t = time.perf_counter()
        with ex:
            connect = time.perf_counter() - t
            t = time.perf_counter()
            res = _run(exp, Path(tmp), workers=workers, executor=ex,
                       max_cells=max_cells, seeds=seeds)
            wall = time.perf_counter() - t
        data = (Path(tmp) / "trials.csv").read_bytes()
    return {"wall": wall, "trials": res.trials, "connect": connect,
            "csv": hashlib.sha256(data).hexdigest(),
            "rows": hashlib.sha256(b"\n".join(sorted(data.splitlines()))).hexdigest()}


def _measure(tree: Path, what: str, **kw) -> dict:
    """``what(**kw)`` in a fresh process on ``tree``'s grasp_cell (its JSON result)."""
    return _measure_all([(tree, what, kw)])[0]


def _measure_all(jobs: list[tuple[Path, str, dict]]) -> list[dict]:
    """Several measurements at the same time, each in a fresh process (so that they share the
    machine's load alike); their JSON results in order."""
    procs = []
    for tree, what, kw in jobs:
        env = dict(os.environ, PYTHONPATH=str(tree))
        procs.append(subprocess.Popen([sys.executable, str(Path(__file__).resolve()), "--measure",
                                       json.dumps([what, kw])], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                      text=True, env=env, cwd=str(tree)))
    out = []
    for p, (tree, what, _) in zip(procs, jobs, strict=True):
        stdout, stderr = p.communicate()
        if p.returncode != 0:
            raise SystemExit(f"{what} on {tree} failed:\n{stderr[-3000:]}")
        out.append(json.loads(stdout.strip().splitlines()[-1]))
    return out


def _tree(args: argparse.Namespace, tmp: str) -> Path:
    if args.baseline_tree:
        return Path(args.baseline_tree)
    dest = Path(tmp) / "baseline"
    dest.mkdir()
    archive = subprocess.run(["git", "-C", str(ROOT), "archive", args.baseline], check=True, capture_output=True)
    subprocess.run(["tar", "-x", "-C", str(dest)], input=archive.stdout, check=True)
    return dest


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
    res = _run(experiment_config("1"), out, factory=lambda: _TimedWorld(world_factory("cell")(), spent))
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
    ap.add_argument("--memory-rounds", type=int, default=2)
    ap.add_argument("--repeats", type=int, default=1, help="throughput runs per configuration (medians reported)")
    ap.add_argument("--skip-throughput", action="store_true")
    ap.add_argument("--skip-memory", action="store_true")
    ap.add_argument("--loop", action="store_true", help="also measure the experiment loop's overhead")
    ap.add_argument("--baseline", default="2ca7e30", help="git revision to compare with (git archive)")
    ap.add_argument("--baseline-tree", help="an unpacked tree to compare with instead of --baseline")
    ap.add_argument("--throughput-trees", default="old,new", help="trees whose throughput is measured (old,new)")
    ap.add_argument("--measure", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.measure:
        what, kw = json.loads(args.measure)
        print(json.dumps({"throughput": throughput, "memory": _memory_probe}[what](**kw)))
        return
    print(f"machine: {os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.1f} at the start "
          "(other processes share the CPUs: compare the ratios of this run)", flush=True)
    with tempfile.TemporaryDirectory() as tmp:
        trees = {"old": _tree(args, tmp), "new": ROOT}
        if not args.skip_throughput:
            _throughput_table(args, trees)
        if args.loop:
            with tempfile.TemporaryDirectory() as tmp2:
                loop_overhead(Path(tmp2) / "loop")
        if not args.skip_memory:
            _memory_table(args, trees)
    print(f"load average {os.getloadavg()[0]:.1f} at the end", flush=True)


def _throughput_table(args: argparse.Namespace, trees: dict[str, Path]) -> None:
    w = args.workers
    kw = {"seeds": args.seeds, "iterations": args.iterations, "baseline_iterations": args.baseline_iterations}
    runs: dict[tuple[str, str], list[dict]] = {}
    configs = [("local x1", 1, "local", None), (f"local x{w}", w, "local", None), (f"ray x{w}", w, "ray", None),
               (f"local x1 max_cells={args.max_cells}", 1, "local", args.max_cells)]
    for rep in range(args.repeats):  # every other repeat in reverse order: the load drifts alike
        for label, workers, executor, mc in (configs if rep % 2 == 0 else configs[::-1]):
            for tree in args.throughput_trees.split(","):
                r = _measure(trees[tree], "throughput", workers=workers, executor=executor, max_cells=mc, **kw)
                runs.setdefault((tree, label), []).append(r)
                extra = f" (+{r['connect']:.1f} s Ray start-up, not counted)" if executor == "ray" else ""
                print(f"{tree} {label:>22}: {r['trials']} trials in {r['wall']:.1f} s = {r['trials'] / r['wall']:.2f} "
                      f"trials/s{extra} (load {os.getloadavg()[0]:.1f})", flush=True)
    # ratios within each repeat (its runs are minutes apart, not tens of minutes), then their median
    reps = {k: [r["trials"] / r["wall"] for r in rs] for k, rs in runs.items()}
    one, pool, ray_ = "local x1", f"local x{w}", f"ray x{w}"
    lru = f"local x1 max_cells={args.max_cells}"
    measured = args.throughput_trees.split(",")

    def ratio(a: tuple[str, str], b: tuple[str, str]) -> float:
        per = [x / y for x, y in zip(reps[a], reps[b], strict=True)]
        if len(per) > 1:
            print(f"  {a[0]} {a[1]} / {b[1]} per repeat: {', '.join(f'{v:.2f}' for v in per)}")
        return statistics.median(per)

    if args.repeats > 1:
        print(f"(ratios below: the median over {args.repeats} repeats of the ratio within each repeat)")
    if len(measured) == 2:
        print(f"\none worker, new / old: {ratio(('new', one), ('old', one)):.2f}x (target >= 2x)")
    for t in measured:
        sp_pool, sp_ray = ratio((t, pool), (t, one)), ratio((t, ray_), (t, one))
        over, kept = ratio((t, pool), (t, ray_)), ratio((t, lru), (t, one))
        print(f"{t}: {pool} {sp_pool:.2f}x of 1 worker; Ray {sp_ray:.2f}x "
              f"of 1 worker (target >= 1.8x), overhead against the pool {100 * (over - 1):+.1f}% "
              f"(target <= 5%); max_cells={args.max_cells}: {kept:.2f}x of every cell kept")
    csvs = {k: rs[0]["csv"] for k, rs in runs.items()}
    rows = {r["rows"] for rs in runs.values() for r in rs}
    same_bytes = all(r["csv"] == csvs[(t, one)] for t in measured for r in runs[(t, ray_)] + runs[(t, one)])
    print(f"trials.csv: every run's rows (sorted) equal: {len(rows) == 1}; Ray's bytes equal 1 "
          f"worker's: {same_bytes}"
          + (f"; new bytes equal old: {csvs[('new', one)] == csvs[('old', one)]}" if len(measured) == 2 else ""))


def _memory_table(args: argparse.Namespace, trees: dict[str, Path]) -> None:
    rounds = args.memory_rounds

    def show(n: int, label: str, m: dict) -> None:
        rate = f"; then {m['rate']:.2f} trials/s over {rounds} shuffled rounds" if rounds and m["rate"] == m["rate"] else ""
        print(f"RSS, {n} objects, {label}: peak {m['peak_mb']:.0f} MB, end {m['end_mb']:.0f} MB (start "
              f"{m['start_mb']:.0f} MB; first trials {m['seconds']:.1f} s{rate}) (load {os.getloadavg()[0]:.1f})",
              flush=True)

    for n in (15, 50):
        # the rates to compare run at the same time (the same load); the other probes give RSS only
        default, kept = _measure_all([(trees["new"], "memory", dict(n=n, max_cells=None, rounds=rounds, keep_contexts=k))
                                      for k in (False, True)])
        show(n, "new default", default)
        show(n, "new, every render context kept", kept)
        if rounds:
            print(f"  {n} objects: new default runs {default['rate'] / kept['rate']:.2f}x the rate of keeping every "
                  "render context (target >= 0.9x; both ran at the same time)", flush=True)
        labels = ("old default", f"old max_cells={args.max_cells}", f"new max_cells={args.max_cells}")
        jobs = [(trees["old"], "memory", dict(n=n, max_cells=None, rounds=0, keep_contexts=False)),
                (trees["old"], "memory", dict(n=n, max_cells=args.max_cells, rounds=0, keep_contexts=False)),
                (trees["new"], "memory", dict(n=n, max_cells=args.max_cells, rounds=0, keep_contexts=False))]
        for label, m in zip(labels, _measure_all(jobs), strict=True):
            show(n, label, m)


if __name__ == "__main__":
    main()
