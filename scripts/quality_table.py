"""Physics in which the paper's quality parameters matter: grade against f1 and f2.

Runs full cell trials (top image, vision, calibration, grasp, side-camera grade) with explicit
location parameters on

* a heavy bar: 200 x 30 x 30 mm, 0.6 kg (>= 0.5 kg, about 20 cm);
* a light bar: the same shape, 40 g (<= 50 g);
* flat isosceles wedges (triangles in the top view, 30 mm thick, 0.1 kg: light, so that the
  torque of the off-centre grasp and the carry do not hide the effect) grasped across their
  two slanted sides: the sides' normals are the half-angle beta off the grasping line, so
  a1 = -a2 = beta; beyond the pads' friction angle (atan 1.0 = 45 deg) the squeeze pushes the
  wedge out of the jaws.

f1 sweeps along the bar's axis (f2 = 0); f2 sweeps the grasping line's angle from the normal at
p1 (f1 = 0) twice: as the cell runs it (Appendix B refuses what the 24 mm pads would sweep
through) and with the safety checks off (what the physics alone does). Each cell of the table is
the mean over ``--seeds`` placements (random yaw and position). Writes ``quality.csv`` and
``quality.md`` into ``--out``.

    python scripts/quality_table.py [--seeds 5] [--out out/quality] [--pad-friction MU]

``--pad-friction`` sets the pads' sliding friction on the compiled model through MjSpec
(``WorkcellConfig.pad_friction``; the torsion and rolling friction and the files stay as they are)
to show that the wedge's threshold follows the friction angle atan(MU).
"""

from __future__ import annotations

import argparse
import csv
import math
import statistics
from pathlib import Path

import grasp_cell.cell  # noqa: F401  (selects the OpenGL backend before mujoco is imported)

# isort: split
import mujoco
import numpy as np
import trimesh

from grasp_cell.cell import control
from grasp_cell.cell.camera import calibration
from grasp_cell.cell.objects import lookup as objects
from grasp_cell.cell.workcell import PAD_GEOMS
from grasp_cell.config import TrialConfig, WorkcellConfig
from grasp_cell.grasping.policies import ExplicitParams, ExplicitPoints
from grasp_cell.trial import TrialRecord

FIELDS = ("object", "mass_kg", "sweep", "value", "safety", "n", "mean_grade", "min_grade", "max_grade",
          "mean_sag_true_mm", "dropped", "not_performed", "mean_a1_deg", "mean_a2_deg", "reasons")


def bar(mass: float, length: float = 0.20, width: float = 0.03, height: float = 0.03) -> objects.ObjectSpec:
    """A rectangular bar lying on the table (object frame: z = 0 lowest, x-y origin at the centre)."""
    mesh = trimesh.creation.box(extents=(length, width, height))
    mesh.apply_translation((0, 0, height / 2))
    piece = (np.asarray(mesh.vertices), np.asarray(mesh.faces, dtype=np.int32))
    return objects.ObjectSpec(f"bar_{mass * 1e3:g}g", mass, (piece,), (0.92, 0.92, 0.90, 1.0),
                              f"bar {length * 1e3:g} x {width * 1e3:g} x {height * 1e3:g} mm")


def wedge(beta_deg: float, base: float = 0.08, thick: float = 0.03, mass: float = 0.1
          ) -> tuple[objects.ObjectSpec, float]:
    """A flat isosceles triangle (apex on +x, sides beta off the axis) and the x [m] to grasp at.

    The grasp is placed toward the apex far enough (pad half-width 12 mm + 5 mm) that the pads
    meet the slanted sides only, never the base corners.
    """
    b = math.radians(beta_deg)
    h = (base / 2) / math.tan(b)
    tri = np.array([[-h / 3, -base / 2], [-h / 3, base / 2], [2 * h / 3, 0.0]])  # centroid at 0
    verts = np.array([[x, y, z] for z in (0.0, thick) for x, y in tri])
    hull = trimesh.Trimesh(verts).convex_hull
    piece = (np.asarray(hull.vertices), np.asarray(hull.faces, dtype=np.int32))
    spec = objects.ObjectSpec(f"wedge_{beta_deg:g}deg", mass, (piece,), (0.92, 0.92, 0.90, 1.0), "wedge")
    return spec, -h / 3 + 0.017


def _row(name: str, mass: float, sweep: str, value: float, safety: bool, recs: list) -> dict:
    # the grade statistics are over the grasps that were performed (closing on nothing counts:
    # the object was squeezed out); refused / unlocatable grasps are counted in not_performed
    performed = [r for r in recs if r.reason is None]
    tried = performed + [r for r in recs if r.reason and "nothing in" in r.reason]
    deg = lambda vals: round(math.degrees(statistics.fmean(vals)), 1) if vals else None  # noqa: E731
    grades = [r.grade for r in tried] or [math.nan]
    sags = [r.sag_true * 1e3 for r in performed if r.sag_true is not None and r.held]
    return {
        "object": name, "mass_kg": mass, "sweep": sweep, "value": value, "safety": safety, "n": len(recs),
        "mean_grade": _r1(statistics.fmean(grades)), "min_grade": _r1(min(grades)),
        "max_grade": _r1(max(grades)),
        "mean_sag_true_mm": round(statistics.fmean(sags), 2) if sags else None,
        "dropped": sum(1 for r in performed if not r.held) + sum(1 for r in recs if r.reason and "nothing in" in r.reason),
        "not_performed": sum(1 for r in recs if r.reason and "nothing in" not in r.reason),
        "mean_a1_deg": deg([r.a1 for r in recs if r.a1 is not None]),
        "mean_a2_deg": deg([r.a2 for r in recs if r.a2 is not None]),
        "reasons": "; ".join(sorted({r.reason.split(":")[0] for r in recs if r.reason})),
    }


def _r1(v: float) -> float | None:
    return None if math.isnan(v) else round(v, 1)


def bar_rows(mass: float, seeds: int) -> list[dict]:
    """The bar of ``mass`` [kg]: grade against f1 and f2 (with and without the safety checks)."""
    rows = []
    spec = bar(mass)
    with control.Trial(spec) as t:
        for f1_mm in (0, 10, 20, 30, 40, 50, 60, 70, 80):
            recs = [t.run(s, ExplicitParams(f1_mm / 1e3, 0.0)) for s in range(seeds)]
            rows.append(_row(spec.name, mass, "f1_mm", f1_mm, True, recs))
        for f2_deg in (0, 10, 20, 30, 40, 50):
            recs = [t.run(s, ExplicitParams(0.0, math.radians(f2_deg))) for s in range(seeds)]
            rows.append(_row(spec.name, mass, "f2_deg", f2_deg, True, recs))
    with control.Trial(spec, config=TrialConfig(apply_safety=False), calib=t.calib) as t:
        for f2_deg in (10, 20, 30, 40, 50):
            recs = [t.run(s, ExplicitParams(0.0, math.radians(f2_deg))) for s in range(seeds)]
            rows.append(_row(spec.name, mass, "f2_deg", f2_deg, False, recs))
    return rows


def wedge_trial(t: control.Trial, spec: objects.ObjectSpec, x_grasp: float, seed: int) -> TrialRecord:
    """One trial across the wedge's two slanted sides at ``x_grasp`` [m] (object frame).

    The placement is read from MuJoCo to aim the grasp: this measures the physics of the grasp,
    not the grasp choice. The two points are turned into top-image pixels through the
    calibration and snapped to the silhouette's boundary like any explicit points.
    """
    t.cell.reset(np.random.default_rng(seed))
    pos, q = t.cell.object_pose()
    yaw = 2 * math.atan2(q[3], q[0])
    ax, ay = np.array([math.cos(yaw), math.sin(yaw)]), np.array([-math.sin(yaw), math.cos(yaw)])
    third = float(-spec.vertices[:, 0].min())  # the base lies h/3 behind the centroid
    half = float(spec.vertices[:, 1].max()) * (1 - (x_grasp + third) / (3 * third)) - 0.002
    pts = [pos[:2] + x_grasp * ax + side * half * ay for side in (1, -1)]
    px = t.calib.robot_to_image(np.array(pts), t.map_height)
    return t.run(seed, ExplicitPoints(tuple(px[0]), tuple(px[1])))


def composed_cell(pad_friction: float) -> WorkcellConfig:
    """The cell with the pads' sliding friction set to ``pad_friction`` through MjSpec (the
    torsional and rolling friction stay those of assets/gripper.xml)."""
    spec = mujoco.MjSpec.from_file(str(WorkcellConfig().scene))
    _, torsion, roll = spec.geom(PAD_GEOMS[0]).friction
    return WorkcellConfig(pad_friction=(float(pad_friction), float(torsion), float(roll)))


def wedge_rows(seeds: int, cell: WorkcellConfig = WorkcellConfig(),
               betas: tuple[float, ...] = (20, 30, 40, 45, 50, 55, 60), label: str = "") -> list[dict]:
    """Wedges of half angle ``betas`` [deg]: grade against the angle between the jaw and the sides."""
    rows = []
    # the cameras are the same in a composed cell: keep the stored calibration
    calib = calibration.load_or_calibrate()
    for beta in betas:
        spec, x_grasp = wedge(beta)
        with control.Trial(spec, config=TrialConfig(apply_safety=False), cell_config=cell, calib=calib) as t:
            recs = [wedge_trial(t, spec, x_grasp, s) for s in range(seeds)]
        rows.append(_row(spec.name + label, spec.mass, "wedge_half_angle_deg", beta, False, recs))
    return rows


def markdown(rows: list[dict]) -> str:
    """The rows as a markdown table with a legend."""
    lines = ["# Grade against the quality parameters (cell trials, mean over seeds)", ""]
    cols = ("object", "sweep", "value", "safety", "mean_grade", "min_grade", "max_grade", "mean_sag_true_mm",
            "dropped", "not_performed", "mean_a1_deg", "mean_a2_deg")
    lines.append("| " + " | ".join(cols) + " |")
    lines.append("|" + "---|" * len(cols))
    for r in rows:
        lines.append("| " + " | ".join("" if r[c] is None else str(r[c]) for c in cols) + " |")
    lines += ["", "mean/min/max grade: over the grasps performed; "
              "dropped: held nothing at the side camera (fell, or squeezed out at closing); "
              "not_performed: refused before the grasp (safety) or could not be located / reached."]
    return "\n".join(lines) + "\n"


def main() -> None:
    """Run the sweeps and write quality.csv / quality.md."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--out", type=Path, default=Path("out/quality"))
    parser.add_argument("--pad-friction", type=float, metavar="MU",
                        help="also run the wedges in a composed cell with this pad friction")
    args = parser.parse_args()
    rows = bar_rows(0.6, args.seeds) + bar_rows(0.04, args.seeds) + wedge_rows(args.seeds)
    if args.pad_friction is not None:
        cell = composed_cell(args.pad_friction)
        rows += wedge_rows(args.seeds, cell, betas=(15, 20, 25, 30, 35, 40),
                           label=f" (pad mu {args.pad_friction:g})")
    args.out.mkdir(parents=True, exist_ok=True)
    with open(args.out / "quality.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=FIELDS)
        w.writeheader()
        w.writerows(rows)
    text = markdown(rows)
    (args.out / "quality.md").write_text(text)
    print(text)


if __name__ == "__main__":
    main()
