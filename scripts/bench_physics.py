"""Accuracy against speed of the physics settings (a benchmark, not a timed test).

Every setting (a :class:`~grasp_cell.cell.profiles.PhysicsProfile`: time step, integrator,
solver iterations and tolerance, noslip, the object's contact margin) runs the same trials as
the ``default`` profile (the MJCF as written): Experiment 2's objects x ``--seeds`` seeds,
strategy s5, through ``run_trial`` as an experiment does. The settings take turns trial by trial
(one cell per object and setting, built before timing), so the load of a shared machine hits
them alike. Per setting:

- trials/s (the trials' own wall time) and its ratio to ``default``;
- agreement with ``default`` on the same trial: the share with the same held and the same
  success (grade >= 80) outcome, the same reason, and the quantiles of |grade difference|;
- the object's slip in the gripper during the side-camera hold: the object's position in the
  tool frame at the first and the last side frame (0.2 s apart), as a speed [um/s] (median and
  95th percentile over held trials); grading measures sag, so creep is an error of the grade.

A setting with >= 99 % outcome agreement and p95 grade difference <= 2 points ("eligible") may
become a named profile (``grasp_cell.config.PHYSICS_PROFILES``), never a silent default.

Outputs in ``--out``: ``trials.csv`` (one row per trial and setting; a rerun resumes from it),
``physics.csv`` and ``physics.md`` (the table).

    nice -n 10 python scripts/bench_physics.py --out /tmp/physics [--seeds 20] [--settings a,b,...]
                                             [--objects o1,o2,...] [--summarize DIR ...]
"""

from __future__ import annotations

import argparse
import csv
import math
import os
import statistics
import time
from pathlib import Path

import numpy as np

import grasp_cell.cell  # noqa: F401  (selects the OpenGL backend before mujoco is imported)
from grasp_cell.cell.control import CellWorld
from grasp_cell.cell.profiles import PHYSICS_PROFILES, PhysicsProfile
from grasp_cell.cell.workcell import Workcell
from grasp_cell.config import WorkcellConfig
from grasp_cell.experiments.registry import experiment_config
from grasp_cell.grasping.policies import make_policy
from grasp_cell.trial import run_trial

#: the settings measured, each against "default"
SETTINGS: dict[str, PhysicsProfile] = {p.name: p for p in (
    PhysicsProfile("default"),
    PhysicsProfile("dt3ms", timestep=0.003),
    PhysicsProfile("dt4ms", timestep=0.004),
    PhysicsProfile("dt5ms", timestep=0.005),
    PhysicsProfile("euler", integrator="euler"),
    PhysicsProfile("solver_lite", iterations=10, ls_iterations=10, tolerance=1e-5),
    PhysicsProfile("noslip3", noslip_iterations=3),
    PhysicsProfile("margin1mm", object_margin=0.001),
)}
SETTINGS.update({k: v for k, v in PHYSICS_PROFILES.items() if k not in SETTINGS})

FIELDS = ("setting", "object", "seed", "grade", "held", "success", "reason", "grading_reason", "wall_s",
          "slip_um_s", "slip_deg_s")
SUCCESS = 80.0


class _SlipMeter:
    """Wraps Workcell.image: the object's pose in the tool frame at each side frame of a trial
    (the trial's script asks for the side frames one by one; the first and the last give the slip)."""

    def __init__(self) -> None:
        self.poses: list[tuple[float, np.ndarray, np.ndarray]] = []
        self._orig = Workcell.image

    def install(self) -> None:
        meter = self

        def image(cell, camera, data=None):
            frame = meter._orig(cell, camera, data)
            if camera == "side":
                import mujoco

                d = cell.data if data is None else data
                body, site = cell.names.object_body, cell.names.tcp_site
                mujoco.mj_kinematics(cell.model, d)
                r = d.site_xmat[site].reshape(3, 3)
                meter.poses.append((float(d.time), r.T @ (d.xpos[body] - d.site_xpos[site]),
                                    r.T @ d.xmat[body].reshape(3, 3)))
            return frame

        Workcell.image = image  # type: ignore[method-assign]

    @property
    def last(self) -> tuple[float, float]:
        """Slip speed [um/s] and turn rate [deg/s] over the last trial's side frames."""
        if len(self.poses) < 2:
            return (math.nan, math.nan)
        (t0, p0, r0), (t1, p1, r1) = self.poses[0], self.poses[-1]
        dt = t1 - t0
        if dt <= 0:
            return (math.nan, math.nan)
        turn = math.degrees(math.acos(max(-1.0, min(1.0, (np.trace(r0.T @ r1) - 1) / 2))))
        return (1e6 * float(np.linalg.norm(p1 - p0)) / dt, turn / dt)


def _done(path: Path) -> set[tuple[str, str, int]]:
    if not path.exists():
        return set()
    with path.open(newline="") as f:
        return {(r["setting"], r["object"], int(r["seed"])) for r in csv.DictReader(f)}


def run(out: Path, settings: list[str], objects: list[str], seeds: int) -> None:
    """Run the missing trials into ``out/trials.csv``: seed by seed over every object, the
    settings in turn on each trial (so an interrupted run is balanced over the objects)."""
    from grasp_cell.cell.camera import rendering

    rendering.MAX_CONTEXTS = 10**6  # every cell keeps its render context: no rebuild in a timing
    out.mkdir(parents=True, exist_ok=True)
    path = out / "trials.csv"
    done = _done(path)
    new = not path.exists()
    meter = _SlipMeter()
    meter.install()
    policy = make_policy("s5")
    worlds = {s: CellWorld(cell_config=WorkcellConfig(physics=SETTINGS[s])) for s in settings}
    try:
        for world in worlds.values():  # build every cell and its render context before timing
            for name in objects:
                world.trial(name).cell.render("top")
        with path.open("a", newline="") as f:
            w = csv.DictWriter(f, FIELDS)
            if new:
                w.writeheader()
            for k in range(seeds):
                t, n = time.perf_counter(), 0
                for name in objects:
                    for s in settings:
                        if (s, name, k) in done:
                            continue
                        meter.poses.clear()
                        rec = run_trial(worlds[s], name, policy, np.random.default_rng(k),
                                        policy_rng=np.random.default_rng((k, 1))).record
                        slip = meter.last if rec.held else (math.nan, math.nan)
                        meter.poses.clear()
                        w.writerow({"setting": s, "object": name, "seed": k, "grade": rec.grade,
                                    "held": int(rec.held), "success": int(rec.grade >= SUCCESS),
                                    "reason": rec.reason or "", "grading_reason": rec.grading_reason,
                                    "wall_s": rec.wall_s, "slip_um_s": slip[0], "slip_deg_s": slip[1]})
                        n += 1
                    f.flush()
                print(f"seed {k + 1}/{seeds}: {n} trials in {time.perf_counter() - t:.0f} s "
                      f"(load {os.getloadavg()[0]:.1f})", flush=True)
    finally:
        for world in worlds.values():
            world.close()


def _q(values: list[float], q: float) -> float:
    if not values:
        return math.nan
    return float(np.quantile(np.asarray(values), q))


def summarize(dirs: list[Path], out: Path) -> None:
    """physics.csv / physics.md from the trials of ``dirs``."""
    rows: dict[tuple[str, str, int], dict] = {}
    for d in dirs:
        with (d / "trials.csv").open(newline="") as f:
            for r in csv.DictReader(f):
                rows[(r["setting"], r["object"], int(r["seed"]))] = r
    base = {(o, k): r for (s, o, k), r in rows.items() if s == "default"}
    names = [s for s in SETTINGS if any(key[0] == s for key in rows)]
    table = []
    for s in names:
        pairs = [(r, base[(o, k)]) for (ss, o, k), r in rows.items() if ss == s and (o, k) in base]
        if not pairs:
            continue
        walls = [float(r["wall_s"]) for r, _ in pairs]
        rate = len(walls) / sum(walls)
        base_walls = [float(b["wall_s"]) for _, b in pairs]
        base_rate_pairs = len(base_walls) / sum(base_walls)
        same_out = [r["held"] == b["held"] and r["success"] == b["success"] for r, b in pairs]
        same_reason = [r["reason"] == b["reason"] for r, b in pairs]
        diffs = [abs(float(r["grade"]) - float(b["grade"])) for r, b in pairs]
        slips = [float(r["slip_um_s"]) for r, _ in pairs if r["held"] == "1" and r["slip_um_s"] not in ("", "nan")]
        turns = [float(r["slip_deg_s"]) for r, _ in pairs if r["held"] == "1" and r["slip_deg_s"] not in ("", "nan")]
        table.append({
            "setting": s, "changes": SETTINGS[s].describe(), "trials": len(pairs),
            "trials_per_s": round(rate, 3), "speed_vs_default": round(rate / base_rate_pairs, 3),
            "held_share": round(statistics.fmean(int(r["held"]) for r, _ in pairs), 4),
            "success_share": round(statistics.fmean(int(r["success"]) for r, _ in pairs), 4),
            "outcome_agreement": round(statistics.fmean(same_out), 4),
            "reason_agreement": round(statistics.fmean(same_reason), 4),
            "grade_diff_p50": round(_q(diffs, 0.5), 3), "grade_diff_p95": round(_q(diffs, 0.95), 3),
            "grade_diff_max": round(max(diffs), 3),
            "slip_um_s_p50": round(_q(slips, 0.5), 1), "slip_um_s_p95": round(_q(slips, 0.95), 1),
            "turn_deg_s_p50": round(_q(turns, 0.5), 3),
            "eligible": bool(statistics.fmean(same_out) >= 0.99 and _q(diffs, 0.95) <= 2.0),
        })
    out.mkdir(parents=True, exist_ok=True)
    with (out / "physics.csv").open("w", newline="") as f:
        w = csv.DictWriter(f, list(table[0]))
        w.writeheader()
        w.writerows(table)
    cols = list(table[0])
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    lines += ["| " + " | ".join(str(t[c]) for c in cols) + " |" for t in table]
    note = (f"\n{len(base)} default trials (Experiment 2's objects x seeds, strategy s5); speed_vs_default: "
            "trials/s against the default's on the same trials, the settings interleaved trial by trial "
            f"in one process; eligible: outcome agreement >= 99 % and p95 |grade difference| <= 2 points.\n")
    (out / "physics.md").write_text("\n".join(lines) + "\n" + note)
    print("\n".join(lines) + note)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--seeds", type=int, default=20, help="seeds per object (15 objects x 20 = 300 trials)")
    ap.add_argument("--settings", default=",".join(SETTINGS), help=f"comma-separated, of {', '.join(SETTINGS)}")
    ap.add_argument("--objects", default=None, help="comma-separated (default: Experiment 2's)")
    ap.add_argument("--summarize", type=Path, nargs="*", help="only write the table from these run folders")
    args = ap.parse_args()
    if args.summarize is not None:
        summarize(args.summarize or [args.out], args.out)
        return
    settings = args.settings.split(",")
    if "default" not in settings:
        settings.insert(0, "default")
    unknown = [s for s in settings if s not in SETTINGS]
    if unknown:
        raise SystemExit(f"--settings: unknown {', '.join(unknown)}; choose from {', '.join(SETTINGS)}")
    objects = args.objects.split(",") if args.objects else list(experiment_config("2").objects)
    print(f"machine: {os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.1f} at the start", flush=True)
    run(args.out, settings, objects, args.seeds)
    summarize([args.out], args.out)


if __name__ == "__main__":
    main()
