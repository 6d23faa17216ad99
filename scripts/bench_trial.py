"""Benchmark of one grasping trial end to end (a benchmark, not a timed test).

Runs ``--trials`` trials (seeds 0..N-1, strategy s5) on one object, each seed two ways:

1. plain: the wall time of each trial, best of ``--repeats`` (the median is the headline
   figure, target <= 0.5 s);
2. instrumented: the same seed again, right after (trials are deterministic, so the same
   physics steps and the same frames) with ``mujoco.mj_step`` and the renderer's ``update_scene``/``render``
   wrapped by timers, giving the bare physics and bare render time of each trial.

Breakdown per trial: physics (bare mj_step), renders (bare update_scene + render), vision (top
analysis + side grading), other (the rest: Python, kinematics, safety, calibration). Ratio =
plain wall / (bare mj_step + bare render) of the same trial (target <= 1.3).

    python scripts/bench_trial.py [--object o2] [--trials 20] [--repeats 2]
"""

from __future__ import annotations

import argparse
import statistics
import time

import grasp_cell.cell  # noqa: F401  (selects the OpenGL backend before mujoco is imported)
import mujoco

from grasp_cell.cell import control


class _Timers:
    """Wraps mj_step and the renderer's calls with perf_counter timers (instrumented pass only)."""

    def __init__(self) -> None:
        self.physics = self.render = 0.0
        self.steps = self.frames = 0
        self._saved: list[tuple[object, str, object]] = []

    def install(self, renderer_cls: type) -> None:
        step = mujoco.mj_step

        def timed_step(m, d, nstep=1):
            t = time.perf_counter()
            step(m, d, nstep)
            self.physics += time.perf_counter() - t
            self.steps += nstep

        self._saved.append((mujoco, "mj_step", step))
        mujoco.mj_step = timed_step
        for name in ("update_scene", "render"):
            orig = getattr(renderer_cls, name)

            def timed(obj, *a, _orig=orig, _name=name, **k):
                t = time.perf_counter()
                out = _orig(obj, *a, **k)
                self.render += time.perf_counter() - t
                self.frames += _name == "render"
                return out

            self._saved.append((renderer_cls, name, orig))
            setattr(renderer_cls, name, timed)

    def uninstall(self) -> None:
        for owner, name, orig in reversed(self._saved):
            setattr(owner, name, orig)
        self._saved.clear()

    def reset(self) -> None:
        self.physics = self.render = 0.0
        self.steps = self.frames = 0


def main() -> None:
    """Run the benchmark and print its measurements."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--object", default="o2", help="object name or mesh path (default o2)")
    parser.add_argument("--trials", type=int, default=20)
    parser.add_argument("--repeats", type=int, default=2, help="plain runs per seed (best taken)")
    args = parser.parse_args()

    with control.Trial(args.object) as trial:
        t = time.perf_counter()
        warm = trial.run(0)  # creates the renderers (EGL/OSMesa contexts): once per process
        print(f"first trial (renderer creation included): {time.perf_counter() - t:.3f} s")
        timers = _Timers()
        renderer_cls = type(next(iter(trial.cell._renderers.values())))
        plain, rows = [], []
        # Plain and instrumented runs of each seed alternate, so that the load of this shared
        # machine hits both alike; each plain wall is the best of --repeats runs.
        for seed in range(args.trials):
            runs = [trial.run(seed) for _ in range(args.repeats)]
            plain.append(min(runs, key=lambda r: r.wall_s))
            timers.install(renderer_cls)
            try:
                timers.reset()
                rec = trial.run(seed)
                rows.append((rec, timers.physics, timers.render, timers.steps, timers.frames))
            finally:
                timers.uninstall()
    del warm

    walls = [r.wall_s for r in plain]
    ran = sum(r.reason is None for r in plain)
    print(f"object {args.object}: {args.trials} trials, {ran} ran to the end "
          f"(the rest ended early: {sorted({r.reason.split(':')[0] for r in plain if r.reason})})")
    print(f"median wall per trial: {statistics.median(walls):.4f} s (min {min(walls):.4f}, max {max(walls):.4f})")
    phys = [p for _, p, _, _, _ in rows]
    rend = [r for _, _, r, _, _ in rows]
    vis = [rec.timings.get("vision", 0.0) + rec.timings.get("grade", 0.0) for rec, *_ in rows]
    other = [w - p - r - v for w, p, r, v in zip(walls, phys, rend, vis, strict=True)]
    med = statistics.median
    print("median breakdown [s]: physics {:.4f}  renders {:.4f}  vision {:.4f}  other {:.4f}".format(
        med(phys), med(rend), med(vis), med(other)))
    print(f"median steps per trial {med([s for *_, s, _ in rows]):.0f}, frames per trial "
          f"{med([f for *_, f in rows]):.0f}")
    ratios = [w / (p + r) for w, p, r in zip(walls, phys, rend, strict=True)]
    print(f"ratio wall / (bare mj_step + bare render): median {med(ratios):.3f} "
          f"(min {min(ratios):.3f}, max {max(ratios):.3f})")
    print(f"  wall / (bare mj_step + bare render + vision): median "
          f"{med([w / (p + r + v) for w, p, r, v in zip(walls, phys, rend, vis, strict=True)]):.3f}")
    full = [w / (p + r) for (rec, p, r, _, _), w in zip(rows, walls, strict=True) if rec.reason is None]
    if full:
        print(f"  on the trials that ran to the end only: median {med(full):.3f}; their median wall "
              f"{med([w for (rec, *_), w in zip(rows, walls, strict=True) if rec.reason is None]):.4f} s")


if __name__ == "__main__":
    main()
