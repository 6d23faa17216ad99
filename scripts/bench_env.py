"""Benchmark of the Gymnasium environment (a benchmark, not a timed test).

1. one env: episodes of ``reset(seed=i)`` + ``step(action)`` on one object, steps/s and the
   median wall time per episode;
2. the same seeds as direct cell trials (``Trial.observe`` + ``ExplicitParams`` + ``Trial.act``),
   interleaved with (1) seed by seed so that load on the machine hits both alike; ratio of
   median env episode to median direct trial (target <= 1.05);
3. two async envs (``make_vec``, spawn workers, same-step autoreset so every step is a grasp):
   steps/s over both, and its ratio to (1) (target >= 1.7 on two cores).

The async workers render with one thread each; the one env of (1) renders with as many llvmpipe
threads as Mesa picks (all cores). Run with ``LP_NUM_THREADS=1`` for the per-process scaling
(measured 2026-12-16, idle 2-core VM: 1.89x; 1.41x against the multi-threaded single env).

    [LP_NUM_THREADS=1] python scripts/bench_env.py [--object o2] [--steps 40] [--observation dict|vector]
"""

from __future__ import annotations

import argparse
import statistics
import time

import gymnasium
import numpy as np

import grasp_cell.env
from grasp_cell.cell.control import Trial
from grasp_cell.env import ENV_ID, GraspCellEnv
from grasp_cell.env.gym import env_spec
from grasp_cell.experiments.executors import single_threaded_workers
from grasp_cell.grasping.policies import ExplicitParams
from grasp_cell.trial import ask_policy

ACTION = np.array([0.0, 0.0], np.float32)  # mid-way along the main axis, along the normal: a grasp


def _direct(trial: Trial, seed: int) -> float:
    t = time.perf_counter()
    obs = trial.observe(np.random.default_rng(seed))
    sil = obs.silhouette
    f1_px = float(ACTION[0]) * (sil.h1 if ACTION[0] < 0 else sil.h2)
    rng = np.random.default_rng(seed)
    trial.act(obs, ask_policy(ExplicitParams(f1_px * obs.kit.m_per_px, float(ACTION[1])), obs, rng))
    return time.perf_counter() - t


def _episode(env: GraspCellEnv, seed: int) -> float:
    t = time.perf_counter()
    env.reset(seed=seed)
    env.step(ACTION)
    return time.perf_counter() - t


def bench_single(obj: str, steps: int, observation: str) -> tuple[list[float], list[float]]:
    """Per-seed wall times [s] of env episodes and of direct trials, interleaved."""
    env = GraspCellEnv(env_spec([obj]), observation=observation)
    trial = Trial(obj)
    try:
        for s in range(3):  # warm up: compile, calibration, renderers
            _episode(env, 10_000 + s)
            _direct(trial, 10_000 + s)
        env_t, direct_t = [], []
        for s in range(steps):
            if s % 2:
                direct_t.append(_direct(trial, s))
                env_t.append(_episode(env, s))
            else:
                env_t.append(_episode(env, s))
                direct_t.append(_direct(trial, s))
    finally:
        env.close()
        trial.close()
    return env_t, direct_t


def bench_async(obj: str, steps: int, observation: str) -> float:
    """Steps/s over two spawned async envs (each step of each env is one grasp)."""
    gymnasium.register_envs(grasp_cell.env)
    # one render thread per worker (Mesa's llvmpipe would otherwise give each worker all cores)
    with single_threaded_workers(2):
        venv = gymnasium.make_vec(ENV_ID, num_envs=2, vectorization_mode="async",
                                  vector_kwargs={"context": "spawn",
                                                 "autoreset_mode": gymnasium.vector.AutoresetMode.SAME_STEP},
                                  objects=[obj], observation=observation)
    actions = np.repeat(ACTION[None], 2, axis=0)
    try:
        venv.reset(seed=[20_000, 20_001])
        for _ in range(3):
            venv.step(actions)
        t = time.perf_counter()
        for _ in range(steps):
            venv.step(actions)
        wall = time.perf_counter() - t
    finally:
        venv.close()
    return 2 * steps / wall


def main() -> None:
    """Run the benchmark and print its measurements."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--object", default="o2", help="object name (default o2)")
    parser.add_argument("--steps", type=int, default=40, help="episodes per measurement (default 40)")
    parser.add_argument("--observation", choices=("dict", "vector"), default="dict")
    args = parser.parse_args()
    env_t, direct_t = bench_single(args.object, args.steps, args.observation)
    one = len(env_t) / sum(env_t)
    ratio = statistics.median(env_t) / statistics.median(direct_t)
    paired = statistics.median(e / d for e, d in zip(env_t, direct_t))
    print(f"object {args.object}, {args.steps} episodes, observation {args.observation}")
    print(f"one env:        {one:6.2f} steps/s, median episode {1e3 * statistics.median(env_t):.1f} ms")
    print(f"direct trial:   {len(direct_t) / sum(direct_t):6.2f} trials/s, median {1e3 * statistics.median(direct_t):.1f} ms")
    print(f"env / direct:   {ratio:.3f} (median episode / median trial; target <= 1.05); "
          f"median of the per-seed ratios {paired:.3f}")
    two = bench_async(args.object, args.steps, args.observation)
    print(f"2 async envs:   {two:6.2f} steps/s; / one env: {two / one:.2f}x (target >= 1.7x)")


if __name__ == "__main__":  # spawned workers re-import this file without running it
    main()
