"""An experiment's measures: learning curves with 95% bands, last-five targets, Table 2, figures.

``summary.json`` holds, per session, the mean and 95% confidence half-width over seeds of the
average and minimal grade, the success rate and the stored examples at each iteration; the
heuristic baseline; and the last-five-iterations gain over the baseline. ``table2.csv``/``.md``
give the learned acceptable ranges beside the paper's; ``grades.png`` and
``success_examples.png`` are the paper's Figures 13/14 (Experiment 1) and 17/18 (Experiment 2).
"""

from __future__ import annotations

import math
from collections import defaultdict
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure  # the object API: no pyplot state, no display backend
from matplotlib.ticker import MaxNLocator
from scipy import stats

from grasp_cell._io import csv_text, figure_png, write_atomic
from grasp_cell.config import ExperimentConfig, LearningConfig
from grasp_cell.grasping.learner.memory import Memory

__all__ = ["GAIN_DEFINITION", "KIND_BASELINE", "KIND_LEARN", "PAPER_TABLE2", "SD_LABEL", "integer_xticks",
           "iteration_stats", "last5_gains", "mean_ci_text", "plot_figures", "sample_sd", "session_last5", "summarize",
           "table2_rows", "write_table2"]

#: The paper's Table 2 (learned in Experiment 2): (min, max) in degrees / percent.
PAPER_TABLE2 = {"a1": (-20.0, 17.0), "a2": (-12.0, 24.0), "d9": (-20.0, 14.0)}

KIND_LEARN = "learn"
KIND_BASELINE = "baseline"


def ci95(values: Sequence[float] | Sequence[np.floating]) -> tuple[float, float]:
    """Mean and the half-width of its 95% confidence interval (Student t; 0 for one value; nan
    and 0 for none)."""
    v = np.asarray(values, float)
    if len(v) == 0:
        return math.nan, 0.0
    if len(v) < 2:
        return float(v.mean()), 0.0
    return float(v.mean()), float(stats.t.ppf(0.975, len(v) - 1) * v.std(ddof=1)
                                  / math.sqrt(len(v)))


#: how every ± SD of the reports is computed (Table 2, report.md)
SD_LABEL = "± is the sample standard deviation over seeds (n - 1 in the denominator)"


def sample_sd(values: Sequence[float]) -> float:
    """The sample standard deviation (``ddof=1``); 0 for one value (no spread can be estimated)."""
    v = np.asarray(values, float)
    return float(v.std(ddof=1)) if len(v) > 1 else 0.0


def session_last5(rows: Sequence[dict[str, Any]], sessions: int, seeds: int, success_grade: float
                  ) -> list[dict[str, tuple[float, float]]]:
    """Per session: mean and 95 % CI half-width over seeds of the last five iterations' average
    and minimal grade and success rate [%] (the seed values ``summary.json``'s ``last5`` averages)."""
    st = iteration_stats(rows, success_grade)
    out = []
    for s in range(sessions):
        keys = [(k, KIND_LEARN, s) for k in range(seeds) if (k, KIND_LEARN, s) in st]
        out.append({m: ci95([float(np.mean([x[m] for x in st[key][-5:]])) for key in keys])
                    for m in ("average", "minimum", "success")} if keys else {})
    return out


def mean_ci_text(mean: float, half: float, n: int, nd: int = 1) -> str:
    """``mean ± half`` for a 95 % CI over ``n`` seeds; the mean alone for one seed (no interval
    can be estimated from one value, and ``± 0`` would read as certainty)."""
    return f"{mean:.{nd}f} ± {half:.{nd}f}" if n >= 2 else f"{mean:.{nd}f}"


def iteration_stats(rows: Sequence[dict[str, Any]], success_grade: float
                    ) -> dict[tuple[int, str, int], list[dict[str, float]]]:
    """Per unit, per iteration: average and minimal grade, success rate [%], examples."""
    groups: dict[tuple[int, str, int], dict[int, list[dict[str, Any]]]] = defaultdict(
        lambda: defaultdict(list))
    for r in rows:
        groups[(r["seed_index"], r["kind"], r["session"])][r["iteration"]].append(r)
    result = {}
    for key, its in groups.items():
        stats_ = []
        for it in sorted(its):
            rs = sorted(its[it], key=lambda r: r["position"])
            g = np.array([r["grade"] for r in rs])
            stats_.append({"average": float(g.mean()), "minimum": float(g.min()),
                           "success": float(100.0 * np.mean(g >= success_grade)),
                           "examples": float(rs[-1]["n_examples"])})
        result[key] = stats_
    return result


#: how the experiments' gains are defined, for every table that shows them (report.md, claims.md)
GAIN_DEFINITION = ("gain: each session's last 5 iterations minus its seed's heuristic baseline, "
                   "sessions and seeds pooled (n = seeds x sessions)")


def last5_gains(stats: dict[tuple[int, str, int], list[dict[str, float]]], seeds: int, sessions: int
                ) -> dict[str, list[float]]:
    """The targets' gains (:data:`GAIN_DEFINITION`): per seed and session, the mean average grade
    and success rate [%] of the session's last five iterations minus the seed's baseline mean;
    ``stats`` from :func:`iteration_stats`."""
    gains: dict[str, list[float]] = {"average": [], "success": []}
    for k in range(seeds):
        if (k, KIND_BASELINE, 0) not in stats:
            continue
        b = {m: np.mean([x[m] for x in stats[(k, KIND_BASELINE, 0)]]) for m in gains}
        for s in range(sessions):
            if (k, KIND_LEARN, s) not in stats:
                continue
            for m in gains:
                gains[m].append(float(np.mean([x[m] for x in stats[(k, KIND_LEARN, s)][-5:]]) - b[m]))
    return gains


def summarize(rows: Sequence[dict[str, Any]], experiment: ExperimentConfig, seeds: int,
              finals: Sequence[Memory], learning: LearningConfig) -> dict[str, Any]:
    """summary.json: curves (mean and 95% band over seeds), baseline, last-five targets."""
    st = iteration_stats(rows, learning.success_grade)
    measures = ("average", "minimum", "success", "examples")
    sessions = []
    for s, n in enumerate(experiment.iterations):
        curves = {}
        for m in measures:
            per_it = [[st[(k, KIND_LEARN, s)][i][m] for k in range(seeds)] for i in range(n)]
            ci = [ci95(v) for v in per_it]
            curves[m] = {"mean": [c[0] for c in ci], "ci95": [c[1] for c in ci]}
        last5 = {m: ci95([np.mean([x[m] for x in st[(k, KIND_LEARN, s)][-5:]])
                           for k in range(seeds)])[0] for m in ("average", "minimum", "success")}
        sessions.append({"session": s, "iterations": n, "curves": curves, "last5": last5})
    result: dict[str, Any] = {"experiment": experiment.name, "objects": list(experiment.objects),
                              "seeds": seeds, "trials": len(rows), "sessions": sessions}
    base_keys = [(k, KIND_BASELINE, 0) for k in range(seeds) if (k, KIND_BASELINE, 0) in st]
    if base_keys:
        base = {m: ci95([np.mean([x[m] for x in st[key]]) for key in base_keys])
                for m in ("average", "minimum", "success")}
        result["baseline"] = {m: {"mean": v[0], "ci95": v[1]} for m, v in base.items()}
        gains = last5_gains(st, seeds, len(experiment.iterations))
        result["gain_last5"] = {m: {"mean": ci95(v)[0], "ci95": ci95(v)[1], "min": min(v)}
                                for m, v in gains.items()}
    paths: dict[str, int] = defaultdict(int)
    for r in rows:
        if r["kind"] == KIND_LEARN:
            paths[r["path"]] += 1
    result["paths"] = dict(sorted(paths.items()))
    result["final_examples"] = [len(m.examples) for m in finals]
    result["final_ranges"] = [_ranges_paper_units(m) for m in finals]
    return result


def _ranges_paper_units(memory: Memory) -> dict[str, list[float]]:
    r = memory.ranges()
    scale = (180.0 / math.pi, 180.0 / math.pi, 100.0)  # deg, deg, percent
    return {name: [r.low[i] * scale[i], r.high[i] * scale[i]]
            for i, name in enumerate(("a1", "a2", "d9"))}


def table2_rows(finals: Sequence[Memory]) -> list[dict[str, Any]]:
    """Learned ranges (mean over the seeds' final memories, and their sample SD, n - 1: the
    convention of every SD the reports print) beside the paper's Table 2."""
    ranges = [_ranges_paper_units(m) for m in finals]
    rows = []
    for name, (pmin, pmax) in PAPER_TABLE2.items():
        lo = [r[name][0] for r in ranges]
        hi = [r[name][1] for r in ranges]
        rows.append({"feature": name, "unit": "deg" if name != "d9" else "%",
                     "min": float(np.mean(lo)), "min_sd": sample_sd(lo),
                     "max": float(np.mean(hi)), "max_sd": sample_sd(hi),
                     "paper_min": pmin, "paper_max": pmax,
                     "examples": float(np.mean([len(m.examples) for m in finals])),
                     "good_trials": float(np.mean([m.n_good for m in finals]))})
    return rows


def write_table2(finals: Sequence[Memory], out: Path) -> list[dict[str, Any]]:
    """table2.csv and table2.md in ``out``."""
    rows = table2_rows(finals)
    write_atomic(out / "table2.csv", csv_text([list(rows[0]), *([r[k] for k in rows[0]] for r in rows)]))
    lines = ["| feature | unit | ours min | ours max | paper min | paper max |",
             "|---|---|---|---|---|---|"]
    sd = len(finals) > 1
    for r in rows:
        lo = f"{r['min']:.1f}" + (f" ± {r['min_sd']:.1f}" if sd else "")
        hi = f"{r['max']:.1f}" + (f" ± {r['max_sd']:.1f}" if sd else "")
        lines.append(f"| {r['feature']} | {r['unit']} | {lo} | {hi} | {r['paper_min']:g} | "
                     f"{r['paper_max']:g} |")
    lines += ["", f"Ours: {rows[0]['examples']:.1f} stored examples after "
              f"{rows[0]['good_trials']:.1f} good trials (mean over {len(finals)} seed(s)); "
              "paper: 52 examples after 199 good trials (Experiment 2)."
              + (f" {SD_LABEL}." if sd else "")]
    write_atomic(out / "table2.md", "\n".join(lines) + "\n")
    return rows


def integer_xticks(ax: Any, x: Sequence[float], most: int = 12) -> None:
    """Whole-number ticks on an axis of iterations or trials: at the points themselves when
    there are few (one or two iterations get 1 and 2, not 1.0, 1.2, ... 2.0), else whole numbers
    chosen by matplotlib."""
    x = sorted({int(round(v)) for v in x})
    if 0 < len(x) <= most:
        ax.set_xticks(x)
        if len(x) == 1:
            ax.set_xlim(x[0] - 1, x[0] + 1)
    else:
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))


def plot_figures(summary: dict[str, Any], experiment: ExperimentConfig, out: Path
                 ) -> list[Path]:
    """grades.png (Figures 13/17) and success_examples.png (Figures 14/18)."""
    n_obj = len(experiment.objects)
    titles = {"average": "average grade", "minimum": "minimal grade",
              "success": "success rate (grade ≥ 80) [%]", "examples": "stored examples"}
    paths = []
    for fname, pair in (("grades.png", ("average", "minimum")),
                        ("success_examples.png", ("success", "examples"))):
        # constrained layout keeps every title and label inside the figure; the legend sits below
        # the axes, so it covers no curve
        fig = Figure(figsize=(11, 4.6), layout="constrained")
        axes = fig.subplots(1, 2)
        for ax, m in zip(axes, pair):
            for s in summary["sessions"]:
                x = n_obj * (np.arange(s["iterations"]) + 1)
                mean = np.array(s["curves"][m]["mean"])
                ci = np.array(s["curves"][m]["ci95"])
                line, = ax.plot(x, mean, marker="o", ms=3, label=f"session {s['session'] + 1}")
                if np.any(ci > 0):
                    # grades and rates live in [0, 100]; a normal band would spill past them
                    lo, hi = (0.0, 100.0) if m != "examples" else (0.0, np.inf)
                    ax.fill_between(x, np.clip(mean - ci, lo, hi), np.clip(mean + ci, lo, hi),
                                    color=line.get_color(), alpha=0.2)
            if m in summary.get("baseline", {}):
                b = summary["baseline"][m]
                ax.axhline(b["mean"], color="k", ls="--", label="heuristic baseline")
                if b["ci95"] > 0:
                    ax.axhspan(b["mean"] - b["ci95"], b["mean"] + b["ci95"], color="k",
                               alpha=0.08)
            ax.set_xlabel("trials")
            integer_xticks(ax, [n_obj * (i + 1) for i in range(max(s["iterations"] for s in summary["sessions"]))])
            ax.set_ylabel(titles[m])
            if m != "examples":
                ax.set_ylim(0, 105)
            ax.grid(alpha=0.3)
        handles, labels = axes[0].get_legend_handles_labels()
        fig.legend(handles, labels, loc="outside lower center", ncols=len(labels), fontsize=8)
        band = " (mean and 95% band over seeds)" if summary["seeds"] > 1 else ""
        fig.suptitle(f"{experiment.name}{band}")
        p = out / fname
        figure_png(fig, p, dpi=110)
        paths.append(p)
    return paths
