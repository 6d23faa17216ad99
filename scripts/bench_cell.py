"""Benchmark of the workcell (a benchmark, not a timed test).

Prints: physics steps/s of the cell with an object; ms per top and per side render; the ratio of
a move's wall time to bare ``mj_step`` for the same number of steps (target <= 1.2).

    python scripts/bench_cell.py [--object box] [--repeats 5]
"""

from __future__ import annotations

import argparse
import math
import time

import grasp_cell.cell  # noqa: F401  (selects the OpenGL backend before mujoco is imported)

# isort: split
import mujoco
import numpy as np
from mujoco import rollout

from grasp_cell.cell.action import Arm
from grasp_cell.cell.workcell import Workcell


def main() -> None:
    """Run the benchmark and print its measurements."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--object", default="box", help="object name or mesh path (default box)")
    parser.add_argument("--repeats", type=int, default=9)
    args = parser.parse_args()

    from grasp_cell.cell.objects.lookup import get_object

    obj = get_object(args.object)
    with Workcell(obj) as cell:
        m, d = cell.model, cell.data
        rng = np.random.default_rng(0)

        # physics steps/s: arm still at home, object resting (contacts active).
        cell.reset(rng)
        n = 5000
        t = time.perf_counter()
        mujoco.mj_step(m, d, n)
        steps_per_s = n / (time.perf_counter() - t)
        print(f"physics: {steps_per_s:,.0f} steps/s with object {obj.name!r} ({len(obj.pieces)} pieces)")

        for camera, render in (("top", cell.render_top), ("side", cell.render_side)):
            render()  # first call creates the renderer
            t = time.perf_counter()
            for _ in range(20):
                render()
            print(f"render {camera}: {(time.perf_counter() - t) / 20 * 1e3:.1f} ms per frame")

        # move vs bare mj_step for the same number of steps from the same state. Two baselines:
        # (a) the same controls replayed in C (mujoco.rollout): the same physics, no Python;
        # (b) plain mj_step with the arm at rest (fewer solver iterations than a moving arm).
        g = cell.geometry
        x, y = g.work_area_center
        spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
        scratch = mujoco.MjData(m)
        ratios_same, ratios_rest = [], []
        for _ in range(args.repeats):
            cell.reset(rng)
            start = mujoco.MjData(m)
            mujoco.mj_copyData(start, m, d)
            state = np.zeros(mujoco.mj_stateSize(m, spec))
            mujoco.mj_getState(m, d, state, spec)
            log: list[np.ndarray] = []
            mujoco.set_mjcb_control(lambda _m, _d: log.append(_d.ctrl.copy()))
            try:
                Arm(cell).approach(x + 0.05, y - 0.05, 0.7)  # records the controls of each step
            finally:
                mujoco.set_mjcb_control(None)
            controls = np.array(log)[None]
            mujoco.mj_copyData(d, m, start)
            result = Arm(cell).approach(x + 0.05, y - 0.05, 0.7)  # the timed move
            nstep = controls.shape[1]
            t = time.perf_counter()
            rollout.rollout(m, scratch, state, controls)
            same = time.perf_counter() - t
            mujoco.mj_copyData(d, m, start)
            t = time.perf_counter()
            for _ in range(nstep):
                mujoco.mj_step(m, d)
            rest = time.perf_counter() - t
            ratios_same.append(result.wall_s / same)
            ratios_rest.append(result.wall_s / rest)
            print(
                f"move: {result.sim_s:.3f} s sim, {nstep} steps, wall {result.wall_s * 1e3:.2f} ms; "
                f"same controls in C {same * 1e3:.2f} ms (ratio {ratios_same[-1]:.3f}); "
                f"arm at rest {rest * 1e3:.2f} ms (ratio {ratios_rest[-1]:.3f})"
            )
        print(
            f"move/mj_step wall ratio: median {float(np.median(ratios_same)):.3f} against the same "
            f"controls, {float(np.median(ratios_rest)):.3f} against the arm at rest (target <= 1.2)"
        )

        # a whole trial's motions, for scale (wall time, no vision).
        cell.reset(rng)
        arm = Arm(cell)
        pos, quat = cell.object_pose()
        theta = 2 * math.atan2(quat[3], quat[0]) + math.pi / 2
        t = time.perf_counter()
        arm.approach(pos[0], pos[1], theta)
        arm.descend()
        arm.close()
        arm.lift()
        arm.present()
        arm.put_back(pos[0], pos[1], theta)
        arm.retreat()
        print(f"trial motions: {d.time:.2f} s sim, {(time.perf_counter() - t) * 1e3:.0f} ms wall")


if __name__ == "__main__":
    main()
