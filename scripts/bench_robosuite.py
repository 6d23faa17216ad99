"""Benchmark against the field's default: robosuite's Lift beside our graded trial, in one run (a
benchmark, not a timed test).

robosuite pins its own MuJoCo, so it lives in a virtual environment of its own (never one of our
dependencies)::

    python -m venv /work/rsvenv
    /work/rsvenv/bin/pip install robosuite==1.5.2 mujoco==3.3.7   # robosuite 1.5.2 fails on MuJoCo 4

Two worker processes, one per environment, take turns episode by episode (so the load of a shared
machine hits both alike; ``--cpu N`` pins both to one core):

- robosuite: ``Lift`` with a Panda, camera-less (no on- or off-screen renderer, no camera
  observations), ``reset()`` then 150 ``step()`` of a zero action: the unit robosuite's papers and
  examples time. Its first episode JIT-compiles robosuite's numba kernels and is not counted.
- ours: one graded trial (``run_trial`` with strategy s5 on ``--object``, seeds 0.., the cell built
  and warm before the first): placement, top image and vision, the grasp, presentation, side
  frames and the grade.

It prints the median seconds of each and their ratio (robosuite episode / our trial; target >= 30x).

    python scripts/bench_robosuite.py [--robosuite-python /work/rsvenv/bin/python] [--episodes 5]
                                      [--object o2] [--cpu N]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: robosuite's episode: steps after a reset (its examples' horizon for a quick look)
STEPS = 150


def robosuite_worker() -> None:
    """Serve episodes on stdin (JSON lines), in robosuite's environment: reset + STEPS steps."""
    import numpy as np
    import robosuite as suite

    env = suite.make("Lift", robots="Panda", has_renderer=False, has_offscreen_renderer=False,
                     use_camera_obs=False)
    low, _ = env.action_spec
    action = np.zeros_like(low)

    def episode() -> float:
        t = time.perf_counter()
        env.reset()
        for _ in range(STEPS):
            env.step(action)
        return time.perf_counter() - t

    first = episode()  # numba's compilation, the first reset's model build
    import mujoco  # noqa: PLC0415
    print(json.dumps({"ready": first, "version": f"robosuite {suite.__version__}, MuJoCo {mujoco.__version__}"}),
          flush=True)
    for line in sys.stdin:
        if json.loads(line).get("quit"):
            break
        print(json.dumps({"wall": episode()}), flush=True)
    env.close()


def ours_worker(object_name: str) -> None:
    """Serve graded trials on stdin (JSON lines: a seed), with this tree's grasp_cell."""
    import mujoco
    import numpy as np

    import grasp_cell
    from grasp_cell.cell.control import CellWorld
    from grasp_cell.grasping.policies import make_policy
    from grasp_cell.trial import run_trial

    world = CellWorld()
    policy = make_policy("s5")

    def trial(seed: int) -> tuple[float, float, str | None]:
        t = time.perf_counter()
        record = run_trial(world, object_name, policy, np.random.default_rng(seed),
                           policy_rng=np.random.default_rng((seed, 1))).record
        return time.perf_counter() - t, float(record.grade), record.reason

    first = trial(10**6)[0]  # the cell's compilation and its renderers
    print(json.dumps({"ready": first, "version": f"grasp_cell {grasp_cell.__file__}, MuJoCo {mujoco.__version__}"}),
          flush=True)
    for line in sys.stdin:
        req = json.loads(line)
        if req.get("quit"):
            break
        wall, grade, reason = trial(int(req["seed"]))
        print(json.dumps({"wall": wall, "grade": grade, "reason": reason}), flush=True)
    world.close()


def _start(argv: list[str], cpu: int | None, env: dict[str, str]) -> tuple[subprocess.Popen, dict]:
    pin = [] if cpu is None else ["taskset", "-c", str(cpu)]
    p = subprocess.Popen([*pin, *argv], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, env=env)
    line = p.stdout.readline() if p.stdout is not None else ""
    if not line:
        raise SystemExit(f"{argv[0]}: the worker did not start (exit {p.wait()})")
    return p, json.loads(line)


def _ask(p: subprocess.Popen, req: dict) -> dict:
    assert p.stdin is not None and p.stdout is not None
    p.stdin.write(json.dumps(req) + "\n")
    p.stdin.flush()
    return json.loads(p.stdout.readline())


def main() -> None:
    """Run the benchmark and print its measurements."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robosuite-python", default="/work/rsvenv/bin/python",
                    help="the Python of robosuite's own virtual environment")
    ap.add_argument("--episodes", type=int, default=5, help="robosuite episodes timed (after the first)")
    ap.add_argument("--trials", type=int, default=3, help="our graded trials per robosuite episode")
    ap.add_argument("--object", default="o2", help="our trial's object (default o2)")
    ap.add_argument("--cpu", type=int, help="pin both workers to this CPU (taskset)")
    ap.add_argument("--worker", choices=("robosuite", "ours"), help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.worker == "robosuite":
        robosuite_worker()
        return
    if args.worker == "ours":
        ours_worker(args.object)
        return
    if not Path(args.robosuite_python).exists():
        raise SystemExit(f"--robosuite-python {args.robosuite_python}: not found (see this script's docstring)")
    print(f"machine: {os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.1f} at the start "
          "(other processes share the CPUs: compare the ratio of this run)", flush=True)
    script = str(Path(__file__).resolve())
    rs_env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    rs, rs_hello = _start([args.robosuite_python, script, "--worker", "robosuite"], args.cpu, rs_env)
    ours, ours_hello = _start([sys.executable, script, "--worker", "ours", "--object", args.object], args.cpu,
                              dict(os.environ, PYTHONPATH=str(ROOT)))
    print(f"robosuite: {rs_hello['version']} (first episode, compilation included: {rs_hello['ready']:.1f} s)")
    print(f"ours: {ours_hello['version']} (first trial, cell build included: {ours_hello['ready']:.1f} s)",
          flush=True)
    rs_walls: list[float] = []
    our_walls: list[float] = []
    seed = 0
    for e in range(args.episodes):
        order = ("rs", "ours") if e % 2 == 0 else ("ours", "rs")  # who goes first alternates
        for who in order:
            if who == "rs":
                rs_walls.append(_ask(rs, {})["wall"])
            else:
                for _ in range(args.trials):
                    our_walls.append(_ask(ours, {"seed": seed})["wall"])
                    seed += 1
        ours_now = ", ".join(f"{w:.3f}" for w in our_walls[-args.trials:])
        print(f"episode {e + 1}: robosuite {rs_walls[-1]:.3f} s, our trials {ours_now} s "
              f"(load {os.getloadavg()[0]:.1f})", flush=True)
    for p in (rs, ours):
        assert p.stdin is not None
        p.stdin.write(json.dumps({"quit": True}) + "\n")
        p.stdin.close()
        p.wait()
    med = statistics.median
    rs_med, our_med = med(rs_walls), med(our_walls)
    pinned = "" if args.cpu is None else f", both pinned to CPU {args.cpu}"
    print(f"\nrobosuite Lift, camera-less reset + {STEPS} steps: median {rs_med:.3f} s over {len(rs_walls)} episodes "
          f"(min {min(rs_walls):.3f}, max {max(rs_walls):.3f}){pinned}")
    print(f"our graded trial (s5 on {args.object}): median {our_med:.4f} s over {len(our_walls)} trials "
          f"(min {min(our_walls):.4f}, max {max(our_walls):.4f})")
    print(f"ratio robosuite episode / our graded trial: {rs_med / our_med:.1f}x (target >= 30x)")
    print(f"load average {os.getloadavg()[0]:.1f} at the end", flush=True)


if __name__ == "__main__":
    main()
