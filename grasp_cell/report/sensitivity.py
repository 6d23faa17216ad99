"""The claims the learning and the grading decide, at every point of a ``grasp-cell sweep``.

A sweep (:mod:`grasp_cell.experiments.sweep`) runs one experiment at each point of a grid of the
cell's constants (the pads' friction and torsion, the grip force) or the learner's parameters, each
point a complete experiment folder (``pointNN/``: trials.csv, memories). Here every point's folder
is read as a reproduce folder's experiment is by :mod:`grasp_cell.report.claims`: the experiment's
gains over its baseline, and for Experiment 2 Table 2's learned ranges, the stored examples and
Table 3's rows (the point's memories judging the study's s5 grasps). Each claim at each point has
its mean, 95 % CI, margin and verdict; per claim, the point nearest the paper's value, and per
point, how many claims agree and differ.

Files (``write_sensitivity``): ``sensitivity.json``, ``sensitivity.md`` (claim x point) and
``sensitivity.png`` (one panel per claim: the value with its CI at each point, the paper's value
and its margin marked).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

from matplotlib.figure import Figure

from grasp_cell._io import figure_png, write_atomic
from grasp_cell.config import StudyConfig
from grasp_cell.errors import ConfigError
from grasp_cell.experiments.results import read_trials
from grasp_cell.report.claims import (
    AGREES,
    DIFFERS,
    Claim,
    _memories,
    _table2_claims,
    _table3_claims,
    experiment_claims,
)

__all__ = ["SensitivityResult", "sensitivity_markdown", "sweep_claims", "write_sensitivity"]


@dataclass(frozen=True)
class SensitivityResult:
    """The sweep's grid points and, per point, its claims (the same claims in the same order)."""

    points: list[dict[str, float]]
    claims: list[list[Claim]]


def sweep_claims(sweep_dir: str | Path, key: str = "2", study_config: StudyConfig | None = None) -> SensitivityResult:
    """Every point's claims of a finished sweep of experiment ``key`` (``sweep.json``, ``pointNN/``);
    Table 2, the stored examples and Table 3 for Experiment 2 only, Table 3 at ``study_config``'s
    grasps (None: the paper's 20 cones x 100)."""
    sweep_dir = Path(sweep_dir)
    path = sweep_dir / "sweep.json"
    if not path.is_file():
        raise ConfigError(f"{sweep_dir}: no sweep.json (give a grasp-cell sweep --out folder)")
    points = json.loads(path.read_text(encoding="utf-8"))["grid"]
    study_config = study_config or StudyConfig()
    per: list[list[Claim]] = []
    for i in range(len(points)):
        folder = sweep_dir / f"point{i:02d}"
        if not (folder / "trials.csv").is_file():
            raise ConfigError(f"{folder}: no trials.csv (the sweep is unfinished; rerun it with the same --out)")
        claims = experiment_claims(folder, key)
        if key == "2":
            claims += _table2_claims(folder, read_trials(folder / "trials.csv"))
            claims += _table3_claims(_memories(folder), study_config)
        per.append([Claim(c.where, c.what, c.paper, c.mean, c.ci, c.n, c.target, "", c.kind) for c in claims])
    return SensitivityResult(points, per)


def _label(point: dict[str, float]) -> str:
    return ", ".join(f"{k}={v:g}" for k, v in point.items())


def _cell(c: Claim) -> str:
    if not math.isfinite(c.mean):
        return "–"
    verdict = {AGREES: "agrees", DIFFERS: "**differs**"}.get(c.verdict, "inconclusive")
    return f"{c.mean:.3g} ± {c.ci:.2g} ({verdict if c.n >= 2 else 'one seed'})"


def sensitivity_markdown(result: SensitivityResult) -> str:
    """Claim x point: value ± 95 % CI (verdict); per claim the point nearest the paper; per point
    the claims that agree and differ."""
    points, per = result.points, result.claims
    lines = ["| claim | paper | margin | " + " | ".join(f"point {i}: {_label(p)}" for i, p in enumerate(points))
             + " | nearest the paper |", "|---|---|---|" + "---|" * (len(points) + 1)]
    for k, first in enumerate(per[0]):
        row = [pc[k] for pc in per]
        dist = [abs(c.mean - c.paper) if not c.target else max(0.0, c.paper - c.mean) for c in row]
        finite = [d for d in dist if math.isfinite(d)]
        near = ", ".join(str(i) for i, d in enumerate(dist) if finite and d == min(finite)) if finite else "–"
        paper = f"≥ {first.paper:g}" if first.target else f"{first.paper:g}"
        lines.append(f"| {first.where}: {first.what} | {paper} | {'−' if first.target else '±'} {first.margin:.3g} | "
                     + " | ".join(_cell(c) for c in row) + f" | {near} |")
    tally = "; ".join(f"point {i}: {sum(c.verdict == AGREES for c in pc)} agree, "
                      f"{sum(c.verdict == DIFFERS for c in pc)} differ" for i, pc in enumerate(per))
    lines += ["", f"Of {len(per[0])} claims, {tally}. Nearest the paper: the point whose mean lies closest to "
              "the paper's value (a target: the least short of it). Margins and verdicts as in claims.md."]
    return "\n".join(lines)


def plot_sensitivity(result: SensitivityResult, path: Path) -> Path:
    """One panel per claim: its value and 95 % CI at each point, the paper's value and margin."""
    per = result.claims
    n = len(per[0])
    cols = min(4, n)
    rows = math.ceil(n / cols)
    fig = Figure(figsize=(3.2 * cols, 2.4 * rows), layout="constrained")
    axes = fig.subplots(rows, cols, squeeze=False)
    x = list(range(len(per)))
    for k in range(rows * cols):
        ax = axes[k // cols][k % cols]
        if k >= n:
            ax.set_axis_off()
            continue
        row = [pc[k] for pc in per]
        c0 = row[0]
        ax.errorbar(x, [c.mean for c in row], yerr=[c.ci for c in row], fmt="o", ms=3, capsize=2)
        ax.axhline(c0.paper, color="C3", lw=1)
        high = math.inf if c0.target else c0.paper + c0.margin
        ax.axhspan(c0.paper - c0.margin, high if math.isfinite(high) else ax.get_ylim()[1], color="C3", alpha=0.1)
        ax.set_title(f"{c0.where}: {c0.what}"[:48], fontsize=7)
        ax.set_xticks(x)
        ax.tick_params(labelsize=7)
        ax.set_xlabel("grid point", fontsize=7)
    fig.suptitle("Claims at each sweep point (95 % CI; red: the paper's value and margin)", fontsize=9)
    return figure_png(fig, path, dpi=100)


def write_sensitivity(sweep_dir: str | Path, out: str | Path | None = None, key: str = "2",
                      study_config: StudyConfig | None = None) -> SensitivityResult:
    """sensitivity.json/.md/.png for a finished sweep into ``out`` (None: the sweep's folder)."""
    result = sweep_claims(sweep_dir, key, study_config)
    out = Path(out) if out is not None else Path(sweep_dir)
    out.mkdir(parents=True, exist_ok=True)
    legend = "\n".join(f"- point {i}: {_label(p)}" for i, p in enumerate(result.points))
    write_atomic(out / "sensitivity.md", f"# Claims over the sweep of Experiment {key}\n\n{legend}\n\n"
                 + sensitivity_markdown(result) + "\n")
    write_atomic(out / "sensitivity.json", json.dumps(
        {"points": result.points, "claims": [[c.record() for c in pc] for pc in result.claims]}, indent=1) + "\n")
    plot_sensitivity(result, out / "sensitivity.png")
    return result
