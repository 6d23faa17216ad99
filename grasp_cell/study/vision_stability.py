"""How stable vision and grading are under a realism profile (paper section 4.2: "the
most unstable feature was the direction of the main axis").

For each object and profile, over N seeded placements (the same placements under every profile:
realism draws from its own generator), one trial each:

- the centre of mass [mm]: the silhouette's centre mapped through the calibration at the
  silhouette's height against MuJoCo's centre of mass (``xipos``), in the object's frame (the
  mean is a bias: a silhouette's centre is not the 3-D centre of mass; the spread is instability);
- the main-axis direction [deg]: the silhouette's axis mapped to the table against the axis of
  least second moment of the object's true footprint (its convex pieces' hulls rasterised from
  MuJoCo's vertex positions, 0.25 mm cells);
- (a1, a2, d9) of one fixed physical grasp: two points fixed on the object (chosen once, on the
  first placement seen under the first profile, by the centred grasp f1 = 0, f2 = 0), carried
  with the object's true pose to each placement, projected into the image and snapped to the
  silhouette's boundary; the spread of their quality over placements is vision's instability;
- segmentation failures (vision saw no object, or the object touching the border);
- the side camera's grading error [mm]: the trial (that fixed grasp performed) measures the
  lowest point from the side images; MuJoCo's ``object_lowest_z`` over the same frames is the truth.

The most unstable feature is the one whose spread is the largest in units of the learner's
finest matching box (``LearningConfig.box_sizes[0]``: 3 deg for angles, 3 % for d9; the centre
of mass counts in % of h1, as d9 does).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from grasp_cell._io import csv_text, figure_png, write_atomic
from grasp_cell.cell.camera.realism import RealismProfile
from grasp_cell.cell.control import Trial
from grasp_cell.cell.objects import lookup as objects_mod
from grasp_cell.cell.objects.sets import ObjectRef
from grasp_cell.config import LearningConfig
from grasp_cell.errors import ConfigError
from grasp_cell.grasping.strategies import Grasp
from grasp_cell.progress import progress_bar
from grasp_cell.trial import GraspProposal

__all__ = ["FEATURES", "VisionStudyConfig", "footprint_axis", "run_vision_study", "summarise"]

#: the features whose spread is compared, with their unit and the learner's box they are scaled by
FEATURES = {"com": "% of h1", "axis": "deg", "a1": "deg", "a2": "deg", "d9": "%"}


@dataclass(frozen=True)
class VisionStudyConfig:
    """Sizes of the study."""

    placements: int = 10  #: seeded placements per object (the same under every profile)
    seed: int = 0
    footprint_cell_m: float = 0.00025  #: raster cell of the true footprint [m]


def _placement_seed(seed: int, i: int) -> int:
    return int(np.random.SeedSequence(seed, spawn_key=(0x715, i)).generate_state(1, np.uint64)[0])


def footprint_axis(trial: Trial, cell_m: float = 0.00025) -> tuple[np.ndarray, float, float]:
    """The object's true footprint seen from above: (centroid xy [m], main-axis angle [rad] in
    [0, pi), elongation sqrt(l1 / l2)), from its pieces' hulls at the current MuJoCo state."""
    import mujoco  # noqa: PLC0415

    m, d = trial.cell.model, trial.cell.data
    mujoco.mj_kinematics(m, d)
    polys = []
    for g in trial.cell.names.object_geoms:
        mesh = m.mesh(int(m.geom_dataid[g]))
        v = m.mesh_vert[mesh.vertadr[0]: mesh.vertadr[0] + mesh.vertnum[0]]
        w = v @ d.geom_xmat[g].reshape(3, 3).T + d.geom_xpos[g]
        polys.append(w[:, :2])
    allp = np.vstack(polys)
    lo = allp.min(axis=0) - 2 * cell_m
    size = np.ceil((allp.max(axis=0) - lo) / cell_m).astype(int) + 4
    img = np.zeros((size[1], size[0]), np.uint8)
    for p in polys:
        px = ((p - lo) / cell_m).astype(np.float32)
        hull = cv2.convexHull(px)
        cv2.fillConvexPoly(img, np.round(hull).astype(np.int32), 1)
    mo = cv2.moments(img, binaryImage=True)
    cx, cy = mo["m10"] / mo["m00"], mo["m01"] / mo["m00"]
    mu20, mu02, mu11 = mo["mu20"] / mo["m00"], mo["mu02"] / mo["m00"], mo["mu11"] / mo["m00"]
    angle = 0.5 * math.atan2(2 * mu11, mu20 - mu02) % math.pi
    common = math.sqrt(((mu20 - mu02) / 2) ** 2 + mu11**2)
    l1, l2 = (mu20 + mu02) / 2 + common, (mu20 + mu02) / 2 - common
    centre = lo + cell_m * np.array([cx, cy])
    return centre, angle, math.sqrt(l1 / max(l2, 1e-30))


def _yaw_pos(trial: Trial) -> tuple[np.ndarray, float]:
    pos, quat = trial.cell.object_pose()
    w, x, y, z = quat
    return pos[:2].copy(), math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))


def _rot(yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s], [s, c]])


def _angle_diff(a: float, b: float) -> float:
    """a - b folded into [-pi/2, pi/2) (axes are directions modulo pi)."""
    return (a - b + math.pi / 2) % math.pi - math.pi / 2


def measure(trial: Trial, seed: int, grasp_obj: np.ndarray | None, cell_m: float
            ) -> tuple[dict[str, Any], np.ndarray | None]:
    """One placement: the row of measurements and the fixed grasp in the object frame (made here
    when ``grasp_obj`` is None and vision saw the object)."""
    obs = trial.observe(seed)
    pos, yaw = _yaw_pos(trial)
    true_c, true_axis, elong = footprint_axis(trial, cell_m)
    com = trial.cell.data.xipos[trial.cell.names.object_body][:2].copy()
    row: dict[str, Any] = {"seed": seed, "elongation": elong, "segmented": obs.silhouette is not None,
                           "failure": obs.failure or ""}
    sil, calib, z = obs.silhouette, trial.calib, trial.map_height
    if sil is None:
        trial.act(obs, GraspProposal(path="fixed", reason=obs.failure))
        return row, grasp_obj
    c = calib.image_to_robot(sil.center[None], z)[0]
    tip = calib.image_to_robot((sil.center + 20.0 * sil.axis)[None], z)[0]
    meas_axis = math.atan2(tip[1] - c[1], tip[0] - c[0]) % math.pi
    h1_m = sil.h1 * trial.m_per_px
    # in the object's frame: a constant offset there (the silhouette's centre is not the 3-D
    # centre of mass) is a bias; what moves from placement to placement is the instability
    err = (c - com) @ _rot(yaw)
    row.update(com_du_mm=1e3 * err[0], com_dv_mm=1e3 * err[1], com_err_mm=1e3 * float(np.hypot(*err)),
               h1_mm=1e3 * h1_m,
               axis_err_deg=math.degrees(_angle_diff(meas_axis, true_axis)),
               footprint_err_mm=1e3 * float(np.hypot(*(c - true_c))), n_objects=sil.n_objects)
    if grasp_obj is None:
        g = trial.kit.locate_grasp(sil, 0.0, 0.0)
        if isinstance(g, Grasp):
            pts = calib.image_to_robot(sil.boundary[[g.i1, g.i2]].astype(float), z)
            grasp_obj = (pts - pos) @ _rot(yaw)  # object frame: R^T (p - pos)
    proposal = GraspProposal(path="fixed", reason="no fixed grasp located")
    if grasp_obj is not None:
        world = pos + grasp_obj @ _rot(yaw).T
        px = calib.robot_to_image(world, z)
        b = sil.boundary.astype(float)
        i1, i2 = (int(np.argmin(np.sum((b - p) ** 2, axis=1))) for p in px)
        row["snap_px"] = float(max(np.min(np.hypot(*(b - p).T)) for p in px))
        q = trial.kit.quality(sil, i1, i2)
        if q is not None:
            row.update(a1_deg=math.degrees(q[0]), a2_deg=math.degrees(q[1]), d9_pct=100 * q[2])
        if i1 != i2:
            proposal = GraspProposal(path="fixed", p1=i1, p2=i2)
    rec = trial.act(obs, proposal)
    row.update(grade=rec.grade, reason=rec.reason or "", held=rec.held)
    if rec.held and rec.min_height is not None and rec.sag_true is not None:
        assert rec.optimal_height is not None  # measured whenever the object was held
        true_low = rec.optimal_height - rec.sag_true
        row["grading_err_mm"] = 1e3 * (rec.min_height - true_low)
    return row, grasp_obj


def _std(v: Sequence[float | None]) -> float:
    finite = [x for x in v if x is not None and math.isfinite(x)]
    return float(np.std(finite, ddof=1)) if len(finite) > 1 else math.nan


def _mean(v: Sequence[float | None]) -> float:
    finite = [x for x in v if x is not None and math.isfinite(x)]
    return float(np.mean(finite)) if finite else math.nan


def summarise(rows: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per (profile, object): failures, errors (mean) and spreads (std over placements)."""
    out = []
    keys = list(dict.fromkeys((r["profile"], r["object"]) for r in rows))
    order = {p: i for i, p in enumerate(dict.fromkeys(r["profile"] for r in rows))}
    keys.sort(key=lambda k: order[k[0]])
    for prof, obj in keys:
        rs = [r for r in rows if r["profile"] == prof and r["object"] == obj]
        g = lambda k: [r.get(k) for r in rs]  # noqa: E731, B023 (called in this iteration)
        out.append({
            "profile": prof, "object": obj, "placements": len(rs),
            "segmentation_failures": sum(not r["segmented"] for r in rs),
            "elongation": _mean(g("elongation")),
            "com_err_mean_mm": _mean(g("com_err_mm")),
            "com_spread_mm": math.hypot(_std(g("com_du_mm")), _std(g("com_dv_mm"))),
            "com_spread_pct_h1": (math.hypot(_std(g("com_du_mm")), _std(g("com_dv_mm")))
                                  / _mean(g("h1_mm")) * 100),
            "axis_err_mean_deg": _mean([abs(v) for v in g("axis_err_deg") if v is not None]),
            "axis_spread_deg": _std(g("axis_err_deg")),
            "a1_spread_deg": _std(g("a1_deg")), "a2_spread_deg": _std(g("a2_deg")),
            "d9_spread_pct": _std(g("d9_pct")),
            "grading_err_mean_mm": _mean(g("grading_err_mm")),
            "grading_err_spread_mm": _std(g("grading_err_mm")),
            "held": sum(bool(r.get("held")) for r in rs),
        })
    return out


def instability(summary: Sequence[dict[str, Any]], box: float) -> dict[str, dict[str, float]]:
    """Per profile: each feature's spread (median over objects) in units of the learner's box."""
    cols = {"com": "com_spread_pct_h1", "axis": "axis_spread_deg", "a1": "a1_spread_deg",
            "a2": "a2_spread_deg", "d9": "d9_spread_pct"}
    out: dict[str, dict[str, float]] = {}
    for prof in dict.fromkeys(s["profile"] for s in summary):
        ss = [s for s in summary if s["profile"] == prof]
        out[prof] = {f: float(np.nanmedian([s[c] for s in ss])) / box if ss else math.nan for f, c in cols.items()}
    return out


def _fmt(v: Any) -> str:
    if isinstance(v, float):
        return "" if not math.isfinite(v) else f"{v:.3g}" if abs(v) < 1000 else f"{v:.0f}"
    return str(v)


def write_outputs(out: Path, rows: list[dict[str, Any]], summary: list[dict[str, Any]],
                  ranks: dict[str, dict[str, float]]) -> dict[str, Path]:
    """placements.csv, vision_stability.csv/.md and vision_stability.png in ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    cols = sorted({k for r in rows for k in r}, key=lambda k: (k not in ("profile", "object", "seed"), k))
    write_atomic(out / "placements.csv", csv_text([cols, *([_fmt(r.get(c, "")) for c in cols] for r in rows)]))
    scols = list(summary[0])
    write_atomic(out / "vision_stability.csv", csv_text([scols, *([_fmt(s[c]) for c in scols] for s in summary)]))
    lines = ["# Vision and grading stability under the realism profiles", "",
             "Spread = standard deviation over the placements (the instability); error = mean against "
             "MuJoCo's truth. com: silhouette centre vs centre of mass; axis: main-axis direction vs the "
             "true footprint's; a1/a2/d9: one fixed physical grasp; grading: side-camera lowest point vs "
             "object_lowest_z.", "",
             "| profile | object | n | seg. fail | elong. | com err [mm] | com spread [mm] | axis err [deg] | "
             "axis spread [deg] | a1 spread [deg] | a2 spread [deg] | d9 spread [%] | grading err [mm] | "
             "grading spread [mm] |", "|" + "---|" * 14]
    for s in summary:
        lines.append("| " + " | ".join(_fmt(s[c]) for c in (
            "profile", "object", "placements", "segmentation_failures", "elongation", "com_err_mean_mm",
            "com_spread_mm", "axis_err_mean_deg", "axis_spread_deg", "a1_spread_deg", "a2_spread_deg",
            "d9_spread_pct", "grading_err_mean_mm", "grading_err_spread_mm")) + " |")
    lines += ["", "## The most unstable feature", "",
              "Median over objects of each feature's spread, in units of the learner's finest matching box "
              "(3 deg for angles, 3 % for d9 and for the centre of mass in % of h1):", "",
              "| profile | " + " | ".join(FEATURES) + " | most unstable |", "|" + "---|" * (len(FEATURES) + 2)]
    for prof, r in ranks.items():
        top = max(r, key=lambda f: -1 if not math.isfinite(r[f]) else r[f])
        lines.append(f"| {prof} | " + " | ".join(_fmt(r[f]) for f in FEATURES) + f" | {top} |")
    write_atomic(out / "vision_stability.md", "\n".join(lines) + "\n")
    png = out / "vision_stability.png"
    _plot(png, summary)
    return {"csv": out / "vision_stability.csv", "md": out / "vision_stability.md", "png": png,
            "placements": out / "placements.csv"}


def _plot(path: Path, summary: list[dict[str, Any]]) -> None:
    import matplotlib  # noqa: PLC0415

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415

    panels = [("com_spread_mm", "centre of mass spread [mm]"), ("axis_spread_deg", "main axis spread [deg]"),
              ("a1_spread_deg", "a1 spread [deg]"), ("a2_spread_deg", "a2 spread [deg]"),
              ("d9_spread_pct", "d9 spread [%]"), ("grading_err_spread_mm", "grading error spread [mm]")]
    profiles = list(dict.fromkeys(s["profile"] for s in summary))
    objs = list(dict.fromkeys(s["object"] for s in summary))
    fig, axes = plt.subplots(2, 3, figsize=(14, 7))
    width = 0.8 / max(len(profiles), 1)
    for ax, (col, title) in zip(axes.flat, panels):
        for k, prof in enumerate(profiles):
            vals = [next((s[col] for s in summary if s["profile"] == prof and s["object"] == o), math.nan)
                    for o in objs]
            ax.bar(np.arange(len(objs)) + k * width, vals, width, label=prof)
        ax.set_title(title, fontsize=10)
        ax.set_xticks(np.arange(len(objs)) + 0.4 - width / 2, objs, rotation=60, fontsize=7)
    axes.flat[0].legend(fontsize=8)
    fig.suptitle("Vision and grading stability over seeded placements, by realism profile")
    fig.tight_layout()
    figure_png(fig, path)
    plt.close(fig)


def run_vision_study(objects: Sequence[ObjectRef], profiles: Sequence[RealismProfile], out: str | Path,
                     config: VisionStudyConfig = VisionStudyConfig(), progress: bool = True) -> dict[str, Any]:
    """Measure every object under every profile; write the outputs; the summary and ranking."""
    if config.placements < 2:
        raise ConfigError(f"--placements {config.placements}: need at least 2 for a spread")
    if not objects or not profiles:
        raise ConfigError("study vision: no objects or no profiles")
    out = Path(out)
    rows: list[dict[str, Any]] = []
    bar = progress_bar(len(objects) * len(profiles) * config.placements, "vision study", enabled=progress,
                       unit="placement")
    try:
        for ref in objects:
            obj = objects_mod.get_object(ref.source, mass=ref.mass, scale=ref.scale)
            grasp_obj = None
            for prof in profiles:
                with Trial(obj, realism=prof) as trial:
                    for i in range(config.placements):
                        row, grasp_obj = measure(trial, _placement_seed(config.seed, i), grasp_obj,
                                                 config.footprint_cell_m)
                        rows.append({"profile": prof.name, "object": ref.name, **row})
                        bar.update(1)
    finally:
        bar.close()
    summary = summarise(rows)
    ranks = instability(summary, LearningConfig().box_sizes[0])
    paths = write_outputs(out, rows, summary, ranks)
    return {"rows": rows, "summary": summary, "instability": ranks, "paths": paths}
