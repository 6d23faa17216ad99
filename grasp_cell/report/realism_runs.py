"""Experiments under two realism profiles side by side: gains with 95 % CIs, the
learned curves, the slope of the learned average over the first five iterations, and the claims
row of section 4.2 ("the system successfully tolerated instability of the vision subsystem").

Input: finished (or partly finished: only seeds whose learning session and baseline are both
complete count) experiment folders of :func:`grasp_cell.experiments.runner.run_experiment`, one
per profile, run with the same seeds (so the same placements).
"""

from __future__ import annotations

import json
import math
from collections import defaultdict
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from grasp_cell._io import figure_png, write_atomic
from grasp_cell.config import LearningConfig
from grasp_cell.errors import ConfigError
from grasp_cell.experiments.results import read_trials
from grasp_cell.experiments.summary import KIND_BASELINE, KIND_LEARN, ci95
from grasp_cell.report.claims import Claim, _claim, claims_markdown

__all__ = ["compare_profiles", "folder_claims", "per_seed", "profiles_table", "realism_claims", "vision_claims",
           "write_comparison", "write_vision"]

SLOPE_ITERATIONS = 5  #: the slope of the learned average over the first five iterations


def per_seed(rows: Sequence[dict[str, Any]], success_grade: float = LearningConfig().success_grade
             ) -> dict[int, dict[str, Any]]:
    """Per complete seed (first session): the learned average grade per iteration, the baseline's
    average and success, the last-five gains and the slope [grade per iteration] of the first five."""
    its: dict[int, dict[int, list[float]]] = defaultdict(lambda: defaultdict(list))
    base: dict[int, list[float]] = defaultdict(list)
    stored0: dict[int, list[bool]] = defaultdict(list)  # iteration 0: the trial used a stored grasp
    for r in rows:
        if r["session"] != 0:
            continue
        if r["kind"] == KIND_LEARN:
            its[r["seed_index"]][r["iteration"]].append(r["grade"])
            if r["iteration"] == 0:
                stored0[r["seed_index"]].append(r["path"] == "stored")
        elif r["kind"] == KIND_BASELINE:
            base[r["seed_index"]].append(r["grade"])
    n_obj = max((len(v) for s in its.values() for v in s.values()), default=0)
    out = {}
    for k in sorted(its):
        curve = [its[k][i] for i in sorted(its[k])]
        if not base.get(k) or any(len(c) < n_obj for c in curve):
            continue
        avg = [float(np.mean(c)) for c in curve]
        last = np.concatenate(curve[-5:])
        b = np.asarray(base[k])
        n = min(SLOPE_ITERATIONS, len(avg))
        slope = float(np.polyfit(np.arange(n), avg[:n], 1)[0]) if n >= 2 else math.nan
        out[k] = {"curve": avg,
                  "success_curve": [100.0 * float(np.mean(np.asarray(c) >= success_grade)) for c in curve],
                  "baseline": float(b.mean()), "baseline_success": 100.0 * float(np.mean(b >= success_grade)),
                  "grade_gain": float(last.mean() - b.mean()),
                  "success_gain": 100.0 * float(np.mean(last >= success_grade) - np.mean(b >= success_grade)),
                  "slope": slope, "first": avg[0], "last": avg[-1],
                  "stored_first": 100.0 * float(np.mean(stored0[k])) if stored0[k] else math.nan}
    return out


def _ci(values: Sequence[float]) -> dict[str, float]:
    m, c = ci95(list(values)) if len(values) else (math.nan, math.nan)
    return {"mean": m, "ci95": c, "n": len(values)}


def compare_profiles(runs: dict[str, Path]) -> dict[str, Any]:
    """Per profile (name -> experiment folder): the per-seed measures and their means with CIs;
    the paired (same seed) differences of each profile against the first."""
    seeds = {p: per_seed(read_trials(Path(d) / "trials.csv")) for p, d in runs.items()}
    result: dict[str, Any] = {"profiles": {}, "paired": {}}
    for p, s in seeds.items():
        keys = ("grade_gain", "success_gain", "slope", "baseline", "baseline_success", "first", "last",
                "stored_first")
        curves = np.array([v["curve"] for v in s.values()]) if s else np.zeros((0, 0))
        result["profiles"][p] = {
            "folder": str(runs[p]), "seeds": sorted(s),
            **{k: _ci([v[k] for v in s.values()]) for k in keys},
            "curve_mean": curves.mean(axis=0).tolist() if len(curves) else [],
            "curve_ci95": [ci95(list(curves[:, i]))[1] for i in range(curves.shape[1])] if len(curves) else [],
        }
    ref = next(iter(seeds))
    for p in list(seeds)[1:]:
        common = sorted(set(seeds[ref]) & set(seeds[p]))
        result["paired"][f"{p} - {ref}"] = {
            k: _ci([seeds[p][s][k] - seeds[ref][s][k] for s in common])
            for k in ("grade_gain", "success_gain", "slope", "baseline", "first", "last", "stored_first")}
    result["per_seed"] = {p: {str(k): v for k, v in s.items()} for p, s in seeds.items()}
    return result


def realism_claims(result: dict[str, Any], experiment: str = "2") -> list[Claim]:
    """Section 4.2's claim under the realism profile (the second of ``result``): its gains against
    the targets (grade >= 10, success >= 20) and against the first profile (clean), same seeds."""
    names = list(result["profiles"])
    if len(names) < 2:
        return []
    ref, real = names[0], names[1]
    seeds = result["per_seed"]
    g = [v["grade_gain"] for v in seeds[real].values()]
    s = [v["success_gain"] for v in seeds[real].values()]
    common = sorted(set(seeds[ref]) & set(seeds[real]))
    d = [seeds[real][k]["grade_gain"] - seeds[ref][k]["grade_gain"] for k in common]
    pr, pc = result["profiles"][real], result["profiles"][ref]
    reason = (f"under {real} the heuristic baseline averages {pr['baseline']['mean']:.1f} "
              f"(clean {pc['baseline']['mean']:.1f}) and the learned last iterations "
              f"{pr['last']['mean']:.1f} (clean {pc['last']['mean']:.1f}); the learned average's slope over "
              f"the first {SLOPE_ITERATIONS} iterations is {pr['slope']['mean']:+.2f} +- {pr['slope']['ci95']:.2f} "
              f"per iteration ({ref}: {pc['slope']['mean']:+.2f} +- {pc['slope']['ci95']:.2f}); already in the "
              f"first iteration {pr['stored_first']['mean']:.0f} % of the trials re-use a grasp stored on another "
              f"object ({ref}: {pc['stored_first']['mean']:.0f} %), so the first iteration averages "
              f"{pr['first']['mean']:.1f} ({ref}: {pc['first']['mean']:.1f}) against a baseline of "
              f"{pr['baseline']['mean']:.1f}")
    where = f"Section 4.2 (Experiment {experiment}, realism {real})"
    return [
        _claim(where, "tolerated instability of the vision subsystem: grade gain over the baseline", 10.0, g,
               target=True, reason=reason, kind="grade"),
        _claim(where, "tolerated instability: success gain over the baseline [points]", 20.0, s,
               target=True, kind="share"),
        _claim(where, f"grade gain under {real} minus under {ref} (same seeds; tolerated: 0)", 0.0, d, kind="grade"),
    ]


def folder_claims(reproduce_folder: str | Path, realism_run: str | Path) -> list[Claim]:
    """Section 4.2's rows for ``grasp-cell claims DIR --realism-run RUN``: RUN (an Experiment 2
    folder run under a realism profile, same seeds) against DIR/experiment2 (clean)."""
    e2, run = Path(reproduce_folder) / "experiment2", Path(realism_run)
    if not (run / "trials.csv").exists() or not (e2 / "trials.csv").exists():
        raise ConfigError(f"--realism-run {run}: needs its trials.csv and {e2 / 'trials.csv'}")
    meta = json.loads((run / "run.json").read_text(encoding="utf-8")) if (run / "run.json").exists() else {}
    name = meta.get("realism", {}).get("name", run.name)
    return realism_claims(compare_profiles({"clean": e2, name: run}))


def _plot(path: Path, results: dict[str, dict[str, Any]]) -> None:
    import matplotlib  # noqa: PLC0415

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415

    fig, axes = plt.subplots(1, len(results), figsize=(6 * len(results), 4.6), squeeze=False, layout="constrained")
    for ax, (exp, res) in zip(axes[0], results.items()):
        for i, (p, r) in enumerate(res["profiles"].items()):
            m, c = np.asarray(r["curve_mean"]), np.asarray(r["curve_ci95"])
            if not len(m):
                continue
            x = np.arange(1, len(m) + 1)
            colour = f"C{i}"
            ax.plot(x, m, "o-", color=colour, label=f"{p}: learned ({r['grade_gain']['n']} seeds)")
            ax.fill_between(x, m - c, m + c, color=colour, alpha=0.2)
            ax.axhline(r["baseline"]["mean"], color=colour, ls="--", lw=1, label=f"{p}: heuristic baseline")
            ax.set_xticks(x)
        ax.set_xlabel("iteration")
        ax.set_ylabel("average grade")
        ax.set_title(f"Experiment {exp}: learned average grade, 95 % band")
    handles, names = axes[0, 0].get_legend_handles_labels()
    # below the axes: inside, it would cover the baselines or the bands
    fig.legend(handles, names, loc="outside lower center", ncols=2, fontsize=8)
    figure_png(fig, path)
    plt.close(fig)


def profiles_table(result: dict[str, Any]) -> list[str]:
    """One experiment's profiles side by side (:func:`compare_profiles`) as Markdown table lines."""
    lines = ["| profile | seeds | baseline | learned, first it. | learned, last it. | "
             "grade gain | success gain [points] | slope, first 5 it. [grade/it.] | stored grasps in it. 1 [%] |",
             "|---|---|---|---|---|---|---|---|---|"]
    for p, v in result["profiles"].items():
        f = lambda key, nd=1: f"{v[key]['mean']:.{nd}f} ± {v[key]['ci95']:.{nd}f}"  # noqa: E731, B023 (called in this iteration)
        lines.append(f"| {p} | {v['grade_gain']['n']} | {f('baseline')} | {f('first')} | {f('last')} | "
                     f"{f('grade_gain')} | {f('success_gain')} | {f('slope', 2)} | {f('stored_first', 0)} |")
    for name, d in result["paired"].items():
        lines.append(f"| {name} (paired) | {d['grade_gain']['n']} | {d['baseline']['mean']:+.1f} ± "
                     f"{d['baseline']['ci95']:.1f} | {d['first']['mean']:+.1f} ± {d['first']['ci95']:.1f} | "
                     f"{d['last']['mean']:+.1f} ± {d['last']['ci95']:.1f} | "
                     f"{d['grade_gain']['mean']:+.1f} ± {d['grade_gain']['ci95']:.1f} | "
                     f"{d['success_gain']['mean']:+.1f} ± {d['success_gain']['ci95']:.1f} | "
                     f"{d['slope']['mean']:+.2f} ± {d['slope']['ci95']:.2f} | "
                     f"{d['stored_first']['mean']:+.0f} ± {d['stored_first']['ci95']:.0f} |")
    return lines


def write_comparison(out: str | Path, experiments: dict[str, dict[str, Path]]) -> dict[str, Any]:
    """``experiments``: key ("1", "2") -> {profile: folder}. Writes realism_runs.json/.md/.png."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    results = {k: compare_profiles(v) for k, v in experiments.items()}
    claims = [c for k, r in results.items() for c in realism_claims(r, k)]
    lines = ["# Experiments under realism profiles", ""]
    for k, r in results.items():
        lines += [f"## Experiment {k}", "", *profiles_table(r), ""]
    lines += ["## Claims", "", claims_markdown(claims)]
    write_atomic(out / "realism_runs.md", "\n".join(lines) + "\n")
    write_atomic(out / "realism_runs.json", json.dumps(
        {"experiments": results, "claims": [c.record() for c in claims]}, indent=1) + "\n")
    _plot(out / "realism_runs.png", results)
    return {"experiments": results, "claims": claims}


#: The files of ``reproduce``'s vision part, in its folder (``vision/``).
VISION_FILES = ("vision.json", "vision.md", "vision.png")


def write_vision(out: str | Path, runs: dict[str, Path], sizes: str) -> dict[str, Any]:
    """``reproduce``'s vision part: Experiment 2 on the clean cell (the first of ``runs``) and under a
    realism profile (the second), same seeds and sizes (``sizes``, in words), side by side:
    vision.json (the runs' folders relative to the reproduce folder, ``out``'s parent, and the
    comparison), vision.md (the table and figure, for report.md) and vision.png."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    result = compare_profiles(runs)
    root = out.parent.resolve()
    names = list(runs)
    rel = {p: Path(d).resolve().relative_to(root).as_posix() for p, d in runs.items()}
    write_atomic(out / "vision.json", json.dumps({"runs": rel, "sizes": sizes, "comparison": result},
                                                  indent=1) + "\n")
    _plot(out / "vision.png", {"2": result})
    lines = [f"Section 4.2's \"the system successfully tolerated instability of the vision subsystem\": "
             f"Experiment 2 on the {names[0]} cell (`{rel[names[0]]}/`) and under the `{names[1]}` realism "
             f"profile (`{rel[names[1]]}/`; its sensor, lighting, appearance and lens: the Realism page), "
             f"at the same seeds and sizes ({sizes}), so every trial's placement is the same in both and "
             "the differences are paired by seed. The claims rows are in the claims below.", "",
             f"![Experiment 2 under {names[1]} beside {names[0]}: learned average grade, 95 % band]"
             f"({out.name}/vision.png)", "", *profiles_table(result), "",
             "Mean ± 95 % CI over seeds (first session); gains: the last five iterations minus the "
             "seed's heuristic baseline."]
    write_atomic(out / "vision.md", "\n".join(lines) + "\n")
    return result


def vision_claims(reproduce_folder: str | Path) -> list[Claim]:
    """Section 4.2's rows from a reproduce folder's vision part (``vision/vision.json``,
    :func:`write_vision`), recomputed from the runs' trials; none where the part did not run."""
    root = Path(reproduce_folder)
    path = root / "vision" / "vision.json"
    if not path.exists():
        return []
    runs = {p: root / d for p, d in json.loads(path.read_text(encoding="utf-8"))["runs"].items()}
    if not all((d / "trials.csv").exists() for d in runs.values()):
        return []
    return realism_claims(compare_profiles(runs))
