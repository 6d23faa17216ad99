"""Policies compared on one experiment with the same seeds and trial budget.

Each policy runs the experiment's learning sessions (no baseline) into ``out/<policy>/`` through
:func:`grasp_cell.experiments.runner.run_experiment`; every trial's placement comes from the same
trial seed whatever the policy, so the policies see the same objects in the same poses. Per seed:

* ``first5`` / ``last5``: mean grade and success rate [%] (grade >= ``success_grade``) of the first
  five iterations of the first session and the last five of the last session;
* ``trials_to_90``: the first trial (1-based, first session) at which the success rate over the
  last ``window`` trials (two iterations) reaches 90 %; censored at the session's length + 1
  where it never does.

The table gives mean and 95 % CI over seeds (Student t), the median trials-to-90 and how many seeds
reached it; the tests compare the first policy with each other on the per-seed last-five grade and
success (Welch's t, two-sided; Mann-Whitney U, two-sided). ``comparison.png`` shows the average
grade and the success rate per iteration with 95 % bands. Files: ``comparison.json``, ``.md``,
``.csv``, ``.png``.
"""

from __future__ import annotations

import json
import math
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure
from scipy import stats

from grasp_cell._io import csv_text, figure_png, write_atomic
from grasp_cell.config import ExperimentConfig, LearningConfig
from grasp_cell.errors import ConfigError
from grasp_cell.experiments.executors import Executor
from grasp_cell.experiments.results import read_trials
from grasp_cell.experiments.runner import run_experiment
from grasp_cell.experiments.spec import Execution, RunSpec
from grasp_cell.experiments.summary import KIND_LEARN, ci95, integer_xticks, mean_ci_text
from grasp_cell.grasping.policies import policy_factory

__all__ = [
    "ABLATION",
    "COMPARED",
    "compare_policies",
    "compare_runs",
    "comparison_markdown",
    "per_seed",
    "policy_stats",
    "reproduce_comparisons",
    "run_policies",
    "seed_curves",
    "tests_against",
    "trials_to_rate",
]

#: The issue's comparison: the designed system, the paper's learner, the s5 baseline.
COMPARED = ("designed", "learner", "heuristic")
#: The ablation of section 5.4's four parts.
ABLATION = (
    "designed",
    "designed-no-knowledge",
    "designed-no-search",
    "designed-no-memory",
    "designed-no-recognition",
)
MEASURES = ("first5_grade", "first5_success", "last5_grade", "last5_success")


def seed_curves(rows: Sequence[dict[str, Any]]) -> dict[int, list[list[float]]]:
    """Per seed: the learning trials' grades per iteration, sessions one after another."""
    by: dict[int, dict[tuple[int, int], list[tuple[int, float]]]] = {}
    for r in rows:
        if r["kind"] == KIND_LEARN:
            by.setdefault(r["seed_index"], {}).setdefault((r["session"], r["iteration"]), []).append(
                (r["position"], float(r["grade"]))
            )
    return {k: [[g for _, g in sorted(v[key])] for key in sorted(v)] for k, v in sorted(by.items())}


def trials_to_rate(grades: Sequence[float] | np.ndarray, success_grade: float, window: int, rate: float = 0.9) -> int:
    """First trial (1-based) at which the success rate over the last ``window`` trials reaches
    ``rate``; len(grades) + 1 when it never does."""
    ok = (np.asarray(grades, float) >= success_grade).astype(float)
    if window < 1 or len(ok) < window:
        return len(ok) + 1
    rolling = np.convolve(ok, np.ones(window) / window, mode="valid")
    hit = np.flatnonzero(rolling >= rate - 1e-12)
    return int(hit[0] + window) if len(hit) else len(ok) + 1


def per_seed(
    rows: Sequence[dict[str, Any]], experiment: ExperimentConfig, success_grade: float
) -> dict[str, list[float]]:
    """Each measure of the module doc, one value per seed."""
    out: dict[str, list[float]] = {m: [] for m in (*MEASURES, "trials_to_90", "first_session_trials")}
    first_n = experiment.iterations[0]
    window = 2 * len(experiment.objects)
    for its in seed_curves(rows).values():
        first, last = its[: min(5, first_n)], its[-5:]
        for name, part in (("first5", first), ("last5", last)):
            g = np.concatenate(part)
            out[f"{name}_grade"].append(float(g.mean()))
            out[f"{name}_success"].append(float(100.0 * np.mean(g >= success_grade)))
        session0 = np.concatenate(its[:first_n])
        out["trials_to_90"].append(float(trials_to_rate(session0, success_grade, window)))
        out["first_session_trials"].append(float(len(session0)))
    return out


def policy_stats(values: dict[str, list[float]]) -> dict[str, Any]:
    """Mean and 95 % CI of each measure; median trials-to-90 and the seeds that reached it."""
    res: dict[str, Any] = {m: dict(zip(("mean", "ci95"), ci95(values[m]))) for m in MEASURES}
    t90 = np.asarray(values["trials_to_90"])
    reached = t90 <= np.asarray(values["first_session_trials"])
    res["trials_to_90"] = {
        "median": float(np.median(t90)),
        "reached": int(reached.sum()),
        "seeds": len(t90),
        "censored_at": float(values["first_session_trials"][0]) + 1,
    }
    return res


def stat_text(value: float, spec: str = ".3g") -> str:
    """A test statistic or p-value as printed: "undefined" where the test is undefined on the
    data (NaN), never a number that reads as a result."""
    return "undefined" if not math.isfinite(value) else format(value, spec)


def tests_against(a: Sequence[float] | np.ndarray, b: Sequence[float] | np.ndarray) -> dict[str, float]:
    """Welch's t and Mann-Whitney U (both two-sided) of a against b; NaN where a test is
    undefined: < 2 values each, or (Welch) no variance in either sample."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    if len(a) < 2 or len(b) < 2:
        return {
            "welch_t": math.nan,
            "welch_p": math.nan,
            "mannwhitney_u": math.nan,
            "mannwhitney_p": math.nan,
        }
    with warnings.catch_warnings():
        # nearly equal samples (every seed at 100 % success) make scipy warn about precision
        warnings.simplefilter("ignore", RuntimeWarning)
        w = stats.ttest_ind(a, b, equal_var=False)
    same = np.ptp(np.concatenate([a, b])) == 0
    u = (math.nan, 1.0) if same else tuple(stats.mannwhitneyu(a, b, alternative="two-sided"))
    t, p = (0.0, 1.0) if same else (float(w.statistic), float(w.pvalue))
    if not same and np.ptp(a) == 0 and np.ptp(b) == 0:
        # no variance in either sample: Welch's t is undefined (scipy gives t = inf, p = 0)
        t, p = math.nan, math.nan
    return {"welch_t": t, "welch_p": p, "mannwhitney_u": float(u[0]), "mannwhitney_p": float(u[1])}


def run_policies(
    spec: RunSpec,
    out: str | Path,
    policies: Sequence[str],
    *,
    execution: Execution | None = None,
    executor: Executor | None = None,
) -> tuple[dict[str, list[dict[str, Any]]], int]:
    """Run (or resume) each policy's learning sessions of ``spec``'s experiment into
    ``out/<policy>/``: the rows by policy and the number of trials run now. Every name is checked
    (known, given once) before the first trial."""
    twice = sorted({p for p in policies if list(policies).count(p) > 1})
    if twice:
        raise ConfigError(f"policies: {', '.join(map(repr, twice))} given twice (each policy is compared once)")
    for p in policies:
        policy_factory(p)  # an unknown name fails now, not after the policies before it have run
    if spec.experiment is None:
        raise ConfigError("run_policies: the spec has no experiment (RunSpec.experiment)")
    out, ran = Path(out), 0
    for p in policies:
        cfg = replace(spec.experiment, policy=p, baseline_iterations=0)
        ran += run_experiment(spec.replace(experiment=cfg, baseline=False), out / p, execution=execution,
                              executor=executor, figures=False).trials
    return {p: read_trials(out / p / "trials.csv") for p in policies}, ran


def compare_policies(
    spec: RunSpec,
    out: str | Path,
    policies: Sequence[str] = COMPARED,
    *,
    title: str = "",
    execution: Execution | None = None,
    executor: Executor | None = None,
) -> dict[str, Any]:
    """Run (or resume) every policy on ``spec``'s experiment (:func:`run_policies`) and write the
    comparison into ``out``."""
    runs, ran = run_policies(spec, out, policies, execution=execution, executor=executor)
    assert spec.experiment is not None  # run_policies refused a spec without one
    result = compare_runs(runs, spec.experiment, out, learning=spec.learning, backend_name=spec.backend,
                          run_seed=spec.run_seed, title=title)
    return {**result, "trials_run_now": ran}


def compare_runs(
    runs: Mapping[str, Sequence[dict[str, Any]]],
    experiment: ExperimentConfig,
    out: str | Path,
    *,
    learning: LearningConfig | None = None,
    backend_name: str = "",
    run_seed: int = 0,
    title: str = "",
) -> dict[str, Any]:
    """The comparison of finished runs (trials.csv rows by policy, the first compared with each
    other): comparison.json/.md/.csv/.png in ``out``. Runs of :func:`run_experiment` with the same
    run seed saw the same placements; their learning rows are used, a baseline's are not."""
    learning = learning or LearningConfig()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    policies = list(runs)
    values = {p: per_seed(rows, experiment, learning.success_grade) for p, rows in runs.items()}
    curves = {p: seed_curves(rows) for p, rows in runs.items()}
    ref = policies[0]
    result = {
        "experiment": experiment.name,
        "backend": backend_name,
        "seeds": min(len(v["last5_grade"]) for v in values.values()),
        "run_seed": run_seed,
        "objects": list(experiment.objects),
        "iterations": list(experiment.iterations),
        "title": title or f"{experiment.name}: {', '.join(policies)}",
        "policies": {p: policy_stats(values[p]) for p in policies},
        "per_seed": values,
        "tests": {
            f"{ref} vs {p}": {
                m: tests_against(values[ref][m], values[p][m]) for m in ("last5_grade", "last5_success")
            }
            for p in policies[1:]
        },
    }
    write_atomic(out / "comparison.json", json.dumps(result, indent=1) + "\n")
    write_atomic(
        out / "comparison.csv",
        csv_text(
            [
                ["policy", "seed", *MEASURES, "trials_to_90"],
                *(
                    [p, k, *(f"{values[p][m][k]:.4f}" for m in (*MEASURES, "trials_to_90"))]
                    for p in policies
                    for k in range(len(values[p]["last5_grade"]))
                ),
            ]
        ),
    )
    write_atomic(out / "comparison.md", comparison_markdown(result) + "\n")
    plot_comparison(curves, experiment, result, out / "comparison.png", learning.success_grade)
    return result


def comparison_markdown(result: dict[str, Any]) -> str:
    """The comparison's table and tests as Markdown."""

    def cell(s: dict[str, float], nd: int = 1) -> str:
        return mean_ci_text(s["mean"], s["ci95"], result["seeds"], nd)

    lines = [
        f"**{result['title']}** ({result['backend'] or 'world'} backend, {result['seeds']} seed(s), "
        f"iterations {','.join(map(str, result['iterations']))} of {len(result['objects'])} objects)",
        "",
        "| policy | first 5: grade | first 5: success % | last 5: grade | last 5: success % | "
        "trials to 90 % success (median; seeds reaching it) |",
        "|---|---|---|---|---|---|",
    ]
    for p, s in result["policies"].items():
        t = s["trials_to_90"]
        lines.append(
            f"| {p} | {cell(s['first5_grade'])} | {cell(s['first5_success'])} | {cell(s['last5_grade'])} | "
            f"{cell(s['last5_success'])} | {t['median']:.0f} ({t['reached']}/{t['seeds']}) |"
        )
    lines += [
        "",
        "| test (last 5 iterations) | measure | Welch t | p | Mann-Whitney U | p |",
        "|---|---|---|---|---|---|",
    ]
    for name, by in result["tests"].items():
        for m, t in by.items():
            lines.append(
                f"| {name} | {m.replace('last5_', '')} | {stat_text(t['welch_t'], '.2f')} | "
                f"{stat_text(t['welch_p'])} | {stat_text(t['mannwhitney_u'], '.1f')} | "
                f"{stat_text(t['mannwhitney_p'])} |"
            )
    lines += [
        "",
        "Mean ± 95 % CI over seeds. Trials to 90 %: the first trial of the first session at which "
        "the success rate over the last two iterations' trials reaches 90 % (never: the session's "
        "length + 1). Tests are two-sided, per-seed values.",
    ]
    return "\n".join(lines)


def plot_comparison(
    curves: dict[str, dict[int, list[list[float]]]],
    experiment: ExperimentConfig,
    result: dict[str, Any],
    path: Path,
    success_grade: float,
) -> Path:
    """Average grade and success rate per iteration, mean and 95 % band over seeds, per policy
    (top row); below, each policy minus the first one, paired by seed (same trials), with its
    95 % CI, on an axis of its own: curves that lie on top of each other above are told apart."""
    # constrained layout keeps every text inside the figure; the legend sits below the axes
    fig = Figure(figsize=(11, 7.5), layout="constrained")
    axes = fig.subplots(2, 2, sharex=True)
    n_obj = len(experiment.objects)
    policies = list(curves)
    ref = policies[0] if policies else ""
    per_policy: dict[str, tuple[np.ndarray, np.ndarray, list[int]]] = {}
    for p, by_seed in curves.items():
        per = np.array([[np.mean(it) for it in its] for its in by_seed.values()])
        succ = np.array(
            [[100.0 * np.mean(np.asarray(it) >= success_grade) for it in its] for its in by_seed.values()]
        )
        per_policy[p] = (per, succ, list(by_seed))
    xs: list[float] = []
    for i, (p, (per, succ, seeds)) in enumerate(per_policy.items()):
        color = f"C{i}"
        x = n_obj * (np.arange(per.shape[1]) + 1)
        xs = list(x) if len(x) > len(xs) else xs
        for col, data in enumerate((per, succ)):
            ax = axes[0, col]
            mean = data.mean(axis=0)
            half = np.array([ci95(c)[1] for c in data.T])
            ax.plot(x, mean, marker="o", ms=3, label=p, color=color)
            ax.fill_between(x, np.clip(mean - half, 0, 100), np.clip(mean + half, 0, 100), color=color, alpha=0.15)
            # paired by seed: the same trials for every policy
            ref_data: np.ndarray = per_policy[ref][0] if col == 0 else per_policy[ref][1]
            common = [k for k in seeds if k in per_policy[ref][2]]
            n = min(data.shape[1], ref_data.shape[1])
            if p == ref or not common or n == 0:
                axes[1, col].axhline(0.0, color=color, lw=1.2)
                continue
            rows = [seeds.index(k) for k in common]
            ref_rows = [per_policy[ref][2].index(k) for k in common]
            diff = data[rows, :n] - ref_data[ref_rows, :n]
            dmean = diff.mean(axis=0)
            dhalf = np.array([ci95(c)[1] for c in diff.T])
            axes[1, col].plot(x[:n], dmean, marker="o", ms=3, color=color)
            axes[1, col].fill_between(x[:n], dmean - dhalf, dmean + dhalf, color=color, alpha=0.15)
    for col, label in enumerate(("average grade", f"success rate (grade ≥ {success_grade:g}) [%]")):
        axes[0, col].set_ylabel(label)
        axes[0, col].set_ylim(0, 105)
        axes[1, col].set_ylabel(f"minus {ref} [points]")
        axes[1, col].set_xlabel("trials (sessions one after another)")
        for ax in axes[:, col]:
            ax.grid(alpha=0.3)
            integer_xticks(ax, xs)
    handles, names = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, names, loc="outside lower center", ncols=min(len(names), 6), fontsize=8)
    fig.suptitle(f"{result['title']} (mean and 95% band over {result['seeds']} seed(s))", fontsize=10)
    return figure_png(fig, path, dpi=110)


def policies_for(key: str, ablation_key: str | None = "2") -> list[str]:
    """The policies ``reproduce`` runs on experiment ``key``: :data:`COMPARED`, and on
    ``ablation_key`` the rest of the :data:`ABLATION` (its "designed" is the comparison's)."""
    return list(COMPARED) + ([p for p in ABLATION if p not in COMPARED] if key == ablation_key else [])


def reproduce_comparisons(
    out: str | Path,
    experiments: dict[str, ExperimentConfig],
    spec: RunSpec,
    *,
    execution: Execution | None = None,
    executor: Executor | None = None,
    ablation_key: str | None = "2",
) -> tuple[list[tuple[str, Path]], int]:
    """``reproduce``'s comparison part: :data:`COMPARED` on every experiment, the :data:`ABLATION`
    on ``ablation_key``, each run as ``spec`` (its world, seeds, run seed) says; (title,
    comparison.md) of each, for the report, and the trials run now."""
    out = Path(out)
    done, ran = [], 0
    for key, cfg in experiments.items():
        d = out / f"experiment{key}"
        wanted = policies_for(key, ablation_key)
        # one run per policy: the ablation's "designed" is the comparison's
        runs, n = run_policies(spec.replace(experiment=cfg), d, wanted, execution=execution, executor=executor)
        ran += n
        compare_runs(
            {p: runs[p] for p in COMPARED},
            cfg,
            d,
            backend_name=spec.backend,
            run_seed=spec.run_seed,
            title=f"Experiment {key}: the designed policy (section 5.4), the paper's learner, s5",
        )
        done.append((f"Comparison, Experiment {key}", d / "comparison.md"))
        if key == ablation_key:
            compare_runs(
                {p: runs[p] for p in ABLATION},
                cfg,
                d / "ablation",
                backend_name=spec.backend,
                run_seed=spec.run_seed,
                title=f"Experiment {key}: ablation of the designed policy's four parts",
            )
            done.append((f"Ablation, Experiment {key}", d / "ablation" / "comparison.md"))
    return done, ran
