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

The study (:func:`run_sensitivity`, ``grasp-cell sensitivity``) runs that for the constants the
paper's gripper leaves open (:data:`CONSTANTS`: pad friction, pad torsion, pad softness, grip
force, object mass scale), one at a time, two values around today's each (one ``sweep`` per
constant and experiment) beside today's cell (one plain run per experiment), at the same seeds
and trial seeds everywhere. Per claim it says which setting moves it toward the paper, and per
setting which claims it brings into agreement and which it moves out (:func:`study_verdicts`).
"""

from __future__ import annotations

import json
import math
import os
import time
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from grasp_cell._io import figure_png, write_atomic
from grasp_cell.config import ExperimentConfig, LearningConfig, StudyConfig
from grasp_cell.errors import ConfigError
from grasp_cell.experiments.executors import Executor
from grasp_cell.experiments.registry import EXPERIMENTS
from grasp_cell.experiments.results import read_trials
from grasp_cell.experiments.runner import check_params, run_experiment
from grasp_cell.experiments.spec import Execution, RunSpec
from grasp_cell.experiments.summary import KIND_BASELINE
from grasp_cell.experiments.sweep import PARAMETERS, current_values, run_sweep
from grasp_cell.report.claims import (
    AGREES,
    DIFFERS,
    Claim,
    _claim,
    _memories,
    _table2_claims,
    _table3_claims,
    experiment_claims,
)
from grasp_cell.study import tables as study

__all__ = ["CONSTANTS", "Constant", "SensitivityResult", "SensitivityStudy", "folder_claims", "quick_experiments",
           "read_study", "run_sensitivity",
           "sensitivity_markdown", "study_markdown", "study_verdicts", "sweep_claims", "write_sensitivity"]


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
    per = [folder_claims(sweep_dir / f"point{i:02d}", key, study_config) for i in range(len(points))]
    return SensitivityResult(points, per)


def _s5_in_the_cell(rows: list[dict[str, Any]], success_grade: float) -> list[Claim]:
    """Table 1's s5 row graded by the cell: the baseline's trials (s5 on the experiment's objects)."""
    base = [r for r in rows if r["kind"] == KIND_BASELINE]
    if not base:
        return []
    seeds = sorted({r["seed_index"] for r in base})
    grade = [float(np.mean([r["grade"] for r in base if r["seed_index"] == k])) for k in seeds]
    good = [100.0 * float(np.mean([r["grade"] >= success_grade for r in base if r["seed_index"] == k])) for k in seeds]
    where = "Table 1 (s5 graded by the cell)"
    return [_claim(where, "s5 mean grade", study.PAPER_TABLE1["s5"][0], grade, kind="grade"),
            _claim(where, "s5 grasps graded >= 80 [%]", study.PAPER_TABLE1["s5"][2], good, kind="share")]


def folder_claims(folder: Path, key: str, study_config: StudyConfig | None = None) -> list[Claim]:
    """The claims one finished run folder of experiment ``key`` decides: its gains, and for
    Experiment 2 Table 1's s5 row graded by the cell (its baseline), Table 2's ranges, the stored
    examples and Table 3 (its memories judging the study's s5 grasps, ``study_config``)."""
    if not (folder / "trials.csv").is_file():
        raise ConfigError(f"{folder}: no trials.csv (the run is unfinished; rerun it with the same --out)")
    claims = experiment_claims(folder, key)
    if key == "2":
        rows = read_trials(folder / "trials.csv")
        claims += _s5_in_the_cell(rows, LearningConfig().success_grade)
        claims += _table2_claims(folder, rows)
        claims += _table3_claims(_memories(folder), study_config or StudyConfig())
    return [replace(c, reason="") for c in claims]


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


# ---- the study over the cell's constants ------------------------------------------------------------


@dataclass(frozen=True)
class Constant:
    """One constant of the study: a sweep parameter, the two values around today's, and why the
    range is physically plausible."""

    name: str
    values: tuple[float, float]
    source: str


#: The constants the paper's gripper leaves open (section 3.4: "the fingers can be covered with
#: various pads to increase friction and compliance", a fixed force), each at two values around
#: today's (assets/README.md gives today's and how they were chosen).
CONSTANTS: tuple[Constant, ...] = (
    Constant("gripper.pad_friction", (0.7, 1.5),
             "rubber or foam pads on plastic, wood and stone: sliding coefficients from about 0.5 (hard "
             "rubber) to 1.5 and more (soft rubber); the paper names no pad"),
    Constant("gripper.pad_torsion", (0.004, 0.010),
             "a soft finger's spin resistance (2/3) mu a N for a uniformly pressed patch of radius a: "
             "a = 6-15 mm of the 24 mm pad at mu = 1 (a rounded object touches a small patch, a flat "
             "face most of the pad)"),
    Constant("gripper.pad_solref", (0.008, 0.016),
             "the pads' contact time constant: 0.004 s (2 timesteps) is the stiffest MuJoCo integrates, "
             "so only softer pads can be tried; 8-16 ms is a compliant foam-covered pad (a held object "
             "creeps about its speed change x the time constant)"),
    Constant("gripper.force", (6.0, 15.0),
             "a small pneumatic or spring jaw of the paper's kind: a few to tens of newtons per finger; "
             "6 N still lifts the 830 g stone (2 x 6 N x mu 1 / g = 1.2 kg)"),
    Constant("object.mass_scale", (0.5, 2.0),
             "the paper gives only the extremes (830 g stone, 30 g soda can); our other objects' masses "
             "are estimates from size and material, uncertain by about a factor of 2"),
)


@dataclass(frozen=True)
class SensitivityStudy:
    """The study's settings (today's first, then each constant's low and high) and, per
    experiment, the claims at every setting (same claims, same order)."""

    settings: list[tuple[str, float | None]]  # (constant, value); ("today", None) first
    today: dict[str, float]
    claims: dict[str, list[list[Claim]]]
    seeds: int
    wall_s: float


def _setting_label(setting: tuple[str, float | None], today: dict[str, float]) -> str:
    name, value = setting
    if value is None:
        return "today"
    return f"{name.split('.', 1)[1]} {value:g} (today {today[name]:g})"


def quick_experiments(keys: Sequence[str] = ("1", "2")) -> dict[str, ExperimentConfig]:
    """The experiments at a smoke test's sizes: 3 objects, short sessions, 2 baseline iterations."""
    out = {}
    for key in keys:
        cfg = EXPERIMENTS[key].config
        out[key] = replace(cfg, objects=cfg.objects[:3], iterations=tuple(3 for _ in cfg.iterations),
                           baseline_iterations=2)
    return out


def run_sensitivity(out: str | os.PathLike[str], *, seeds: int = 5, run_seed: int = 0,
                    experiments: Mapping[str, ExperimentConfig] | Sequence[str] = ("1", "2"),
                    constants: tuple[Constant, ...] = CONSTANTS, execution: Execution | None = None,
                    executor: Executor | None = None, study_config: StudyConfig | None = None) -> SensitivityStudy:
    """Run (or resume) the study into ``out``: per experiment (keys "1", "2", or a mapping of key
    to a resized :class:`~grasp_cell.config.ExperimentConfig`), today's cell (``out/expK/today``)
    and one ``sweep`` per constant over its two values (``out/expK/<constant>``), all at ``seeds``
    seeds from ``run_seed``; then write sensitivity.json/.md/.png into ``out`` and return it."""
    if seeds < 2:
        raise ConfigError(f"sensitivity: seeds ({seeds}) must be >= 2 (a claim's verdict needs an interval)")
    for key in experiments:
        if key not in ("1", "2"):
            raise ConfigError(f"sensitivity: experiment {key!r}: choose 1 or 2")
    configs = (dict(experiments) if isinstance(experiments, Mapping)
               else {k: EXPERIMENTS[k].config for k in experiments})
    if not configs:
        raise ConfigError("sensitivity: give experiment 1, 2 or both")
    for c in constants:
        p = PARAMETERS[c.name]
        if not p.physical:
            raise ConfigError(f"sensitivity: {c.name} is not a constant of the cell")
    execution = execution or Execution()
    out = Path(out)
    today = current_values()
    check_params(out, {"seeds": seeds, "run_seed": run_seed,
                       "experiments": {k: asdict(c) for k, c in configs.items()},
                       "constants": [[c.name, list(c.values)] for c in constants]}, "sensitivity-run.json",
                 "another sensitivity study")
    t0 = time.perf_counter()
    settings: list[tuple[str, float | None]] = [("today", None)]
    settings += [(c.name, v) for c in constants for v in c.values]
    claims: dict[str, list[list[Claim]]] = {}
    for key, cfg in configs.items():
        spec = RunSpec(cfg, seeds=seeds, run_seed=run_seed).check(execution)
        folder = out / f"exp{key}"
        run_experiment(spec, folder / "today", execution=execution, executor=executor, figures=False)
        per = [folder_claims(folder / "today", key, study_config)]
        for c in constants:
            run_sweep(spec, [(c.name, c.values)], folder / c.name, execution=execution, executor=executor)
            per += [folder_claims(folder / c.name / f"point{i:02d}", key, study_config) for i in range(len(c.values))]
        claims[key] = per
    # every run of the study into ``out`` (a resumed one adds what it ran): the study's wall time is their sum
    wall_file = out / "wall.json"
    walls = json.loads(wall_file.read_text(encoding="utf-8")) if wall_file.exists() else []
    walls.append({"wall_s": round(time.perf_counter() - t0, 1)})
    write_atomic(wall_file, json.dumps(walls, indent=1) + "\n")
    result = SensitivityStudy(settings, today, claims, seeds, round(sum(w["wall_s"] for w in walls), 1))
    write_study(result, out, constants)
    return result


def _distance(c: Claim) -> float:
    """How far the claim lies from the paper (a target: how far short of it)."""
    if not math.isfinite(c.mean):
        return math.nan
    return max(0.0, c.paper - c.mean) if c.target else abs(c.mean - c.paper)


def study_verdicts(result: SensitivityStudy) -> dict[str, Any]:
    """Per claim, the setting that moves it nearest the paper (and by how much, in margins); per
    setting, the claims it brings into agreement and those it moves out of agreement."""
    labels = [_setting_label(s, result.today) for s in result.settings]
    per_claim, per_setting = [], []
    for key, per in result.claims.items():
        for k, now in enumerate(per[0]):
            dist = [_distance(pc[k]) for pc in per]
            finite = [(d, i) for i, d in enumerate(dist) if math.isfinite(d)]
            best_d, best = min(finite) if finite else (math.nan, 0)
            moved = math.isfinite(dist[0]) and best != 0 and dist[0] - best_d > 0.0
            per_claim.append({
                "experiment": key, "claim": f"{now.where}: {now.what}", "paper": now.paper, "today": now.mean,
                "today_verdict": now.verdict, "best_setting": labels[best] if moved else "today",
                "best_value": per[best][k].mean, "best_verdict": per[best][k].verdict,
                "closer_by_margins": (dist[0] - best_d) / now.margin if moved and now.margin > 0 else 0.0,
            })
    for i, label in enumerate(labels[1:], start=1):
        into, out_of, differ_more, differ_less = [], [], [], []
        for per in result.claims.values():
            for k, now in enumerate(per[0]):
                then = per[i][k]
                name = f"{now.where}: {now.what}"
                if then.verdict == AGREES and now.verdict != AGREES:
                    into.append(name)
                if now.verdict == AGREES and then.verdict != AGREES:
                    out_of.append(name)
                if then.verdict == DIFFERS and now.verdict != DIFFERS:
                    differ_more.append(name)
                if now.verdict == DIFFERS and then.verdict != DIFFERS:
                    differ_less.append(name)
        per_setting.append({"setting": label, "into_agreement": into, "out_of_agreement": out_of,
                            "newly_differing": differ_more, "no_longer_differing": differ_less,
                            "pure_gain": bool(into or differ_less) and not out_of and not differ_more})
    return {"claims": per_claim, "settings": per_setting}


def study_markdown(result: SensitivityStudy, constants: tuple[Constant, ...] = CONSTANTS) -> str:
    """The study's report: the constants and their sources, claim x setting per experiment,
    and the verdicts."""
    labels = [_setting_label(s, result.today) for s in result.settings]
    lines = [f"# The claims' sensitivity to the cell's constants ({result.seeds} seeds; {result.wall_s:.0f} s)", "",
             "One constant at a time, two values around today's, every other constant at today's; the same "
             "seeds and trial seeds at every setting. Verdicts as in claims.md (the claim's margin, 95 % CI).", "",
             "| constant | today | values | why this range |", "|---|---|---|---|"]
    lines += [f"| {c.name} | {result.today[c.name]:g} | {', '.join(f'{v:g}' for v in c.values)} | {c.source} |"
              for c in constants]
    for key, per in result.claims.items():
        lines += ["", f"## Experiment {key}", "",
                  "| claim | paper | margin | " + " | ".join(labels) + " |", "|---|---|---|" + "---|" * len(labels)]
        for k, first in enumerate(per[0]):
            paper = f"≥ {first.paper:g}" if first.target else f"{first.paper:g}"
            lines.append(f"| {first.where}: {first.what} | {paper} | {'−' if first.target else '±'} "
                         f"{first.margin:.3g} | " + " | ".join(_cell(pc[k]) for pc in per) + " |")
    v = study_verdicts(result)
    lines += ["", "## Verdicts", "",
              "Per claim: the setting whose value lies nearest the paper's (a target: least short of it), and "
              "how much nearer than today's, in margins.", "",
              "| claim | paper | today | nearest the paper | there | nearer by [margins] |",
              "|---|---|---|---|---|---|"]
    for c in v["claims"]:  # a verdict is its own word (claims.AGREES = "agrees", ...)
        lines.append(f"| Exp {c['experiment']} · {c['claim']} | {c['paper']:g} | {c['today']:.3g} "
                     f"({c['today_verdict']}) | {c['best_setting']} | {c['best_value']:.3g} ({c['best_verdict']}) | "
                     f"{c['closer_by_margins']:.2f} |")

    def tally(i: int) -> str:
        cs = [pc for per in result.claims.values() for pc in per[i]]
        return f"{sum(c.verdict == AGREES for c in cs)} agree, {sum(c.verdict == DIFFERS for c in cs)} differ"

    lines += ["", f"Per setting, against today's verdicts (today: {tally(0)} of "
              f"{sum(len(per[0]) for per in result.claims.values())} claims):", ""]
    for i, s in enumerate(v["settings"], start=1):
        parts = [f"into agreement: {', '.join(s['into_agreement']) or 'none'}",
                 f"out of agreement: {', '.join(s['out_of_agreement']) or 'none'}",
                 f"no longer differing: {', '.join(s['no_longer_differing']) or 'none'}",
                 f"newly differing: {', '.join(s['newly_differing']) or 'none'}"]
        lines.append(f"- **{s['setting']}** ({tally(i)}){' (gains without a loss)' if s['pure_gain'] else ''}: "
                     + "; ".join(parts))
    gains = [s["setting"] for s in v["settings"] if s["pure_gain"]]
    lines += ["", ("Settings that bring claims toward agreement without moving any out: " + ", ".join(gains) + "."
                   if gains else "No single setting brings a claim into agreement (or out of differing) without "
                   "moving another out of agreement (or into differing).")]
    return "\n".join(lines)


def plot_study(result: SensitivityStudy, path: Path) -> Path:
    """One panel per claim: its value and 95 % CI at today's setting and at each constant's two
    values (grouped by constant), the paper's value and margin marked."""
    rows = [(key, k) for key, per in result.claims.items() for k in range(len(per[0]))]
    cols = min(4, len(rows))
    nrows = math.ceil(len(rows) / cols)
    fig = Figure(figsize=(3.4 * cols, 2.5 * nrows), layout="constrained")
    axes = fig.subplots(nrows, cols, squeeze=False)
    names = list(dict.fromkeys(n for n, v in result.settings if v is not None))
    short = [n.split(".", 1)[1].replace("pad_", "") for n in names]
    for j in range(nrows * cols):
        ax = axes[j // cols][j % cols]
        if j >= len(rows):
            ax.set_axis_off()
            continue
        key, k = rows[j]
        per = result.claims[key]
        c0 = per[0][k]
        ax.axhline(c0.paper, color="C3", lw=1)
        ax.errorbar([0], [c0.mean], yerr=[c0.ci], fmt="s", color="k", ms=4, capsize=2)
        for g, name in enumerate(names):
            idx = [i for i, (n, v) in enumerate(result.settings) if n == name]
            xs = [1 + g + d for d in (-0.15, 0.15)][:len(idx)]
            ax.errorbar(xs, [per[i][k].mean for i in idx], yerr=[per[i][k].ci for i in idx], fmt="o", ms=3,
                        capsize=2, color=f"C{g}")
        # the margin: around the paper's value, or (a target) everything above it minus the margin
        ylim = ax.get_ylim()
        top = max(ylim[1], c0.paper + c0.margin) if c0.target else c0.paper + c0.margin
        ax.axhspan(c0.paper - c0.margin, top, color="C3", alpha=0.1)
        ax.set_ylim(min(ylim[0], c0.paper - 1.2 * c0.margin), max(ylim[1], top if not c0.target else ylim[1]))
        ax.set_xticks(range(len(names) + 1), ["today", *short], rotation=35, fontsize=6)
        ax.tick_params(labelsize=6)
        ax.set_title(f"Exp {key}: {c0.what}"[:50], fontsize=7)
    fig.suptitle("Claims at today's cell (black) and at each constant's low (left) and high (right) value "
                 "(95 % CI; red: the paper's value and its margin, a target's margin shaded upward)", fontsize=9)
    return figure_png(fig, path, dpi=100)


def write_study(result: SensitivityStudy, out: Path, constants: tuple[Constant, ...] = CONSTANTS) -> None:
    """sensitivity.json, sensitivity.md and sensitivity.png of the study into ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    write_atomic(out / "sensitivity.md", study_markdown(result, constants) + "\n")
    write_atomic(out / "sensitivity.json", json.dumps({
        "seeds": result.seeds, "wall_s": result.wall_s, "today": result.today,
        "constants": [{"name": c.name, "values": list(c.values), "source": c.source} for c in constants],
        "settings": [list(s) for s in result.settings],
        "claims": {key: [[c.record() for c in pc] for pc in per] for key, per in result.claims.items()},
        "verdicts": study_verdicts(result)}, indent=1) + "\n")
    plot_study(result, out / "sensitivity.png")


def read_study(path: str | os.PathLike[str]) -> tuple[SensitivityStudy, tuple[Constant, ...]]:
    """A study and its constants back from its sensitivity.json (what :func:`write_study` wrote)."""
    path = Path(path)
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
        keep = {f for f in Claim.__dataclass_fields__}
        claims = {key: [[Claim(**{k: v for k, v in c.items() if k in keep}) for c in pc] for pc in per]
                  for key, per in data["claims"].items()}
        constants = tuple(Constant(c["name"], tuple(c["values"]), c["source"]) for c in data["constants"])
        settings = [(str(n), None if v is None else float(v)) for n, v in data["settings"]]
        study_ = SensitivityStudy(settings, data["today"], claims, int(data["seeds"]), float(data["wall_s"]))
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise ConfigError(f"{path}: not a sensitivity study's sensitivity.json ({exc})") from None
    return study_, constants
