"""Benchmark of grasping trials end to end, this tree beside a baseline commit (a
benchmark, not a timed test).

Two worker processes, one on this tree and one on the baseline (default commit 2ca7e30, unpacked
with ``git archive``), each hold a ``CellWorld`` over the same objects (default: Experiment 2's
15) and run the same trials (``run_trial`` with strategy s5, seeds 0..N-1 on every object, as an
experiment does). They take turns trial by trial (which tree goes first alternates), so the load
of a shared machine hits both alike; the figures are ratios measured in one run. Each trial runs
twice on each tree:

1. plain: trials/s (wall time of the trials; the cells are built and warm before the first);
2. instrumented: the same trial again with ``mujoco.mj_step``, ``mjv_updateScene``,
   ``mjr_render`` and ``mjr_readPixels`` wrapped by timers (both trees call them by module
   attribute): the bare physics and render time per trial, the physics steps and frames.

Breakdown per trial: physics (bare mj_step), renders, vision (top analysis + side grading, the
trial's own timings), other (the rest: Python, kinematics, safety, calibration), and each tree's
wall over its floor (physics + renders), beside the targets (>= 20 graded trials/s on one core,
wall/floor <= 1.10, vision + other <= 4.5 ms). The grade and reason of every trial must be the
same on both trees (printed).

    python scripts/bench_trial.py [--objects exp2|NAME,NAME] [--seeds 2] [--rounds 3]
                                  [--baseline 2ca7e30 | --baseline-tree DIR] [--cpu N]

With ``--realism NAME|FILE.toml`` it runs instead, on this tree alone, the same seeds on two cells of
``--object``, the plain one and one under the profile, interleaved seed by seed (best of
``--repeats`` each), and prints both medians per trial, the median of the per-seed ratios (seeds
that ran to the end on both) and the time of the profile's post-process (sensor, lens) per trial:

    python scripts/bench_trial.py --realism paper [--object o2] [--trials 20] [--repeats 2]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: the trial-at-its-floor targets: graded trials/s on one pinned core, wall over the floor (the
#: physics steps and the frames), and vision + the Python around the physics per trial [s]
TARGET_RATE, TARGET_OVER_FLOOR, TARGET_OVERHEAD_S = 20.0, 1.10, 0.0045


# ---- the worker (runs on either tree: only APIs both have) ---------------------------------------

class _Timers:
    """Wraps MuJoCo's step and render entry points with perf_counter timers."""

    def __init__(self, mujoco) -> None:
        self.mujoco = mujoco
        self.physics = self.render = 0.0
        self.steps = self.frames = 0
        self._saved: list[tuple[str, object]] = []

    def install(self) -> None:
        mj = self.mujoco
        step = mj.mj_step

        def timed_step(m, d, nstep=1):
            t = time.perf_counter()
            step(m, d, nstep)
            self.physics += time.perf_counter() - t
            self.steps += nstep

        self._saved.append(("mj_step", step))
        mj.mj_step = timed_step
        for name in ("mjv_updateScene", "mjr_render", "mjr_readPixels"):
            orig = getattr(mj, name)

            def timed(*a, _orig=orig, _name=name, **k):
                t = time.perf_counter()
                out = _orig(*a, **k)
                self.render += time.perf_counter() - t
                self.frames += _name == "mjr_render"
                return out

            self._saved.append((name, orig))
            setattr(mj, name, timed)

    def uninstall(self) -> None:
        for name, orig in reversed(self._saved):
            setattr(self.mujoco, name, orig)
        self._saved.clear()


def worker(objects: list[str]) -> None:
    """Serve "run" requests on stdin (JSON lines) with this tree's grasp_cell; answers on stdout."""
    import mujoco
    import numpy as np

    import grasp_cell.cell
    from grasp_cell.cell.control import CellWorld
    from grasp_cell.grasping.policies import make_policy
    from grasp_cell.trial import run_trial

    world = CellWorld()
    policy = make_policy("s5")

    def one(name: str, seed: int):
        return run_trial(world, name, policy, np.random.default_rng(seed),
                         policy_rng=np.random.default_rng((seed, 1))).record

    t = time.perf_counter()
    for name in objects:  # build every cell and its render context before timing
        one(name, 10**6)
    out = sys.stdout
    print(json.dumps({"ready": time.perf_counter() - t, "file": grasp_cell.__file__}), file=out, flush=True)
    timers = _Timers(mujoco)
    for line in sys.stdin:
        req = json.loads(line)
        if req.get("quit"):
            break
        trials = [tuple(t) for t in req["trials"]]
        t = time.perf_counter()
        plain = [one(n, s) for n, s in trials]
        wall = time.perf_counter() - t
        rows = []
        timers.install()
        try:
            for n, s in trials:
                timers.physics = timers.render = 0.0
                timers.steps = timers.frames = 0
                t = time.perf_counter()
                rec = one(n, s)
                rows.append({"wall": time.perf_counter() - t, "physics": timers.physics,
                             "render": timers.render, "steps": timers.steps, "frames": timers.frames,
                             "vision": rec.timings.get("vision", 0.0) + rec.timings.get("grade", 0.0)})
        finally:
            timers.uninstall()
        print(json.dumps({"wall": wall, "n": len(trials), "rows": rows,
                          "walls": [r.wall_s for r in plain],
                          "results": [[r.object, r.seed, r.grade, r.reason] for r in plain]}), file=out, flush=True)
    world.close()


# ---- the driver -----------------------------------------------------------------------------------

def _tree(args: argparse.Namespace, tmp: str) -> Path:
    if args.baseline_tree:
        return Path(args.baseline_tree)
    dest = Path(tmp) / args.baseline
    dest.mkdir()
    archive = subprocess.run(["git", "-C", str(ROOT), "archive", args.baseline], check=True, capture_output=True)
    subprocess.run(["tar", "-x", "-C", str(dest)], input=archive.stdout, check=True)
    return dest


def _start(tree: Path, objects: list[str], cpu: int | None) -> tuple[subprocess.Popen, dict]:
    env = dict(os.environ, PYTHONPATH=str(tree))
    pin = [] if cpu is None else ["taskset", "-c", str(cpu)]
    p = subprocess.Popen([*pin, sys.executable, str(Path(__file__).resolve()), "--worker", ",".join(objects)],
                         stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, env=env, cwd=str(tree))
    return p, json.loads(p.stdout.readline())


def main() -> None:
    """Run the benchmark and print its measurements."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--objects", default="exp2", help="exp2 (Experiment 2's 15 objects) or NAME,NAME,...")
    ap.add_argument("--seeds", type=int, default=2, help="seeds per object and round")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--baseline", default="2ca7e30", help="git revision to compare with (git archive)")
    ap.add_argument("--baseline-tree", help="an unpacked tree to compare with instead of --baseline")
    ap.add_argument("--cpu", type=int, help="pin both workers to this CPU (taskset): one core, literally")
    ap.add_argument("--realism", metavar="NAME|FILE.toml", default=None,
                    help="instead: the plain cell against this realism profile, interleaved (this tree)")
    ap.add_argument("--object", default="o2", help="with --realism: the object (default o2)")
    ap.add_argument("--trials", type=int, default=20, help="with --realism: seeds (default 20)")
    ap.add_argument("--repeats", type=int, default=2, help="with --realism: runs per seed, best taken")
    ap.add_argument("--worker", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.realism is not None:
        compare_realism(args)
        return
    if args.worker is not None:
        worker(args.worker.split(","))
        return
    if args.objects == "exp2":
        sys.path.insert(0, str(ROOT))
        from grasp_cell.experiments.registry import experiment_config
        objects = list(experiment_config("2").objects)
    else:
        objects = args.objects.split(",")
    print(f"machine: {os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.1f} at the start")
    with tempfile.TemporaryDirectory() as tmp:
        trees = {"new": ROOT, "old": _tree(args, tmp)}
        procs = {}
        for label, tree in trees.items():
            procs[label], hello = _start(tree, objects, args.cpu)
            print(f"{label}: {hello['file']} (cells built in {hello['ready']:.1f} s)", flush=True)
        res: dict[str, list[dict]] = {"new": [], "old": []}
        for r in range(args.rounds):
            seeds = list(range(r * args.seeds, (r + 1) * args.seeds))
            trials = [(n, s) for s in seeds for n in objects]
            for i, trial in enumerate(trials):
                for label in (("old", "new") if (r * len(trials) + i) % 2 == 0 else ("new", "old")):
                    p = procs[label]
                    p.stdin.write(json.dumps({"trials": [trial]}) + "\n")
                    p.stdin.flush()
                    res[label].append(json.loads(p.stdout.readline()))
            k = len(trials)
            rate = {lb: sum(x["n"] for x in v[-k:]) / sum(x["wall"] for x in v[-k:]) for lb, v in res.items()}
            print(f"round {r + 1}: old {rate['old']:.2f} trials/s, new {rate['new']:.2f} trials/s: "
                  f"{rate['new'] / rate['old']:.2f}x (load {os.getloadavg()[0]:.1f})", flush=True)
        for p in procs.values():
            p.stdin.write(json.dumps({"quit": True}) + "\n")
            p.stdin.close()
            p.wait()
    med = statistics.median
    pinned = "" if args.cpu is None else f", both pinned to CPU {args.cpu}"
    print(f"\n{len(objects)} objects x {args.seeds} seeds x {args.rounds} rounds, strategy s5, one process each{pinned}")
    rate = {k: sum(x["n"] for x in v) / sum(x["wall"] for x in v) for k, v in res.items()}
    print(f"trials/s: old {rate['old']:.2f}, new {rate['new']:.2f}: {rate['new'] / rate['old']:.2f}x "
          f"(target: >= {TARGET_RATE:g} graded trials/s on one core)")
    print("per trial (medians)      wall     physics  renders  vision   other    steps  frames  wall/floor")
    for label in ("old", "new"):
        rows = [row for x in res[label] for row in x["rows"]]
        walls = [w for x in res[label] for w in x["walls"]]
        other = [r["wall"] - r["physics"] - r["render"] - r["vision"] for r in rows]
        # the floor: the physics steps and the frames that enter the result
        floor = med([r["physics"] for r in rows]) + med([r["render"] for r in rows])
        print(f"{label:<22} {med(walls):8.4f} {med([r['physics'] for r in rows]):8.4f} "
              f"{med([r['render'] for r in rows]):8.4f} {med([r['vision'] for r in rows]):8.4f} "
              f"{med(other):8.4f} {med([r['steps'] for r in rows]):8.0f} {med([r['frames'] for r in rows]):6.0f}"
              f"  {med(walls) / floor:10.3f}")
        print(f"{'':<22} mean wall {statistics.fmean(walls):.4f} s; totals: physics "
              f"{sum(r['physics'] for r in rows):.1f} s, renders {sum(r['render'] for r in rows):.1f} s, vision "
              f"{sum(r['vision'] for r in rows):.1f} s, other {sum(other):.1f} s over {len(rows)} instrumented trials")
    print(f"targets: wall/floor <= {TARGET_OVER_FLOOR:g}; vision + other <= {1e3 * TARGET_OVERHEAD_S:g} ms a trial")
    same = [x["results"] for x in res["old"]] == [x["results"] for x in res["new"]]
    n = sum(x["n"] for x in res["new"])
    print(f"grades and reasons identical on both trees: {same} ({n} trials)")
    print(f"load average {os.getloadavg()[0]:.1f} at the end (other processes share the CPUs)")


def compare_realism(args: argparse.Namespace) -> None:
    """Plain against ``--realism``, seed by seed in one process (the load hits both alike)."""
    sys.path.insert(0, str(ROOT))
    import grasp_cell.cell  # noqa: F401, PLC0415  (selects the OpenGL backend before mujoco is imported)
    from grasp_cell.cell import control
    from grasp_cell.cell.camera import realism, scene  # noqa: PLC0415

    profile = realism.load_profile(args.realism)
    post = [0.0]
    frame = scene.SceneRealism.frame

    def timed_frame(self, camera, image):
        t = time.perf_counter()
        out = frame(self, camera, image)
        post[0] += time.perf_counter() - t
        return out

    scene.SceneRealism.frame = timed_frame
    with control.Trial(args.object) as plain_t, control.Trial(args.object, realism=profile) as real_t:
        plain_t.run(0), real_t.run(0)  # renderer creation, calibration
        plain, real, posts = [], [], []
        for seed in range(args.trials):
            plain.append(min((plain_t.run(seed) for _ in range(args.repeats)), key=lambda r: r.wall_s))
            best = None
            for _ in range(args.repeats):
                post[0] = 0.0
                r = real_t.run(seed)
                if best is None or r.wall_s < best[0].wall_s:
                    best = (r, post[0])
            real.append(best[0])
            posts.append(best[1])
    scene.SceneRealism.frame = frame
    med = statistics.median
    pw, rw = [r.wall_s for r in plain], [r.wall_s for r in real]
    print(f"object {args.object}, {args.trials} seeds, profile {profile.name}")
    print(f"median wall per trial: plain {med(pw):.4f} s, {profile.name} {med(rw):.4f} s, "
          f"ratio of medians {med(rw) / med(pw):.3f}")
    both = [b.wall_s / a.wall_s for a, b in zip(plain, real, strict=True) if a.reason is None and b.reason is None]
    if both:
        print(f"per-seed ratio {profile.name} / plain on the {len(both)} seeds that ran to the end on both: "
              f"median {med(both):.3f} (min {min(both):.3f}, max {max(both):.3f})")
    print(f"post-process (sensor, lens) per trial: median {1e3 * med(posts):.1f} ms "
          f"({100 * med(posts) / med(pw):.1f} % of the plain trial)")


if __name__ == "__main__":
    main()
