"""The paper's learner against a generic one, in the same physics (``grasp-cell bandit``).

Three arms on one experiment's objects, each a learning session per seed with the same trial
budget, the same object order and the same trial seeds (so every arm sees each object placed in
the same spot): the paper's learner (section 3.7) and the plain s5 heuristic through the
experiments runner, and :class:`~grasp_cell.benchmarks.bandit.KnnBandit` through the Gymnasium
environment. Outputs in ``out``: one folder per arm (``learner/``, ``s5/``, ``knn/``: the runner's
files, resumable), ``comparison.png`` (average grade and success rate against trials, mean and
95% band over seeds), ``comparison.md`` and ``comparison.json`` (the last five iterations' mean
grade and success rate per arm, with 95% intervals over seeds).
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from grasp_cell._io import figure_png, write_atomic
from grasp_cell.benchmarks.bandit import train_bandit
from grasp_cell.cell.objects.sets import ObjectRef
from grasp_cell.config import BanditConfig, ExperimentConfig
from grasp_cell.errors import ConfigError
from grasp_cell.experiments.registry import experiment_config
from grasp_cell.experiments.results import read_trials
from grasp_cell.experiments.runner import run_experiment
from grasp_cell.experiments.spec import Execution, RunSpec
from grasp_cell.experiments.summary import KIND_LEARN, ci95, iteration_stats

__all__ = ["ARMS", "Comparison", "comparison_config", "compare_learners", "comparison_table"]

#: arm folder -> label in the figure and table
ARMS = {"learner": "paper's learner (section 3.7)", "s5": "s5 heuristic", "knn": "generic k-NN bandit"}
_LAST = 5  # the last iterations averaged in the table, as the experiments' targets


@dataclass(frozen=True)
class Comparison:
    """Where the comparison was written, and its numbers (``comparison.json``)."""

    out: Path
    summary: dict[str, Any]


def comparison_config(key: str = "2", iterations: int | None = None,
                      object_indices: Sequence[int] | None = None,
                      objects: Sequence[ObjectRef] | None = None) -> ExperimentConfig:
    """Experiment ``key`` (its first session) on the cell, with ``iterations`` and objects."""
    cfg = experiment_config(key, "cell", sessions=1, iterations=None if iterations is None else [iterations],
                            baseline_iterations=0, object_indices=object_indices,
                            objects=None if objects is None else [r.name for r in objects])
    return replace(cfg, policy="learner")


def _arm_stats(rows: Sequence[dict[str, Any]], seeds: int, iterations: int,
               success_grade: float) -> dict[str, Any]:
    """Curves (mean, 95% half-width per iteration) and the last-five figures of one arm."""
    st = iteration_stats([r for r in rows if r["kind"] == KIND_LEARN], success_grade)
    keys = [(k, KIND_LEARN, 0) for k in range(seeds)]
    missing = [k for k in keys if k not in st or len(st[k]) != iterations]
    if missing:
        raise ConfigError(f"comparison: seed(s) {[k[0] for k in missing]} have not run {iterations} iterations")
    out: dict[str, Any] = {"curves": {}, "last5": {}}
    for m in ("average", "success"):
        per_it = [ci95([st[k][i][m] for k in keys]) for i in range(iterations)]
        out["curves"][m] = {"mean": [c[0] for c in per_it], "ci95": [c[1] for c in per_it]}
        mean, half = ci95([float(np.mean([x[m] for x in st[k][-_LAST:]])) for k in keys])
        out["last5"][m] = {"mean": mean, "ci95": half}
    out["trials_per_seed"] = iterations * len({r["object"] for r in rows})
    return out


def comparison_table(summary: dict[str, Any]) -> str:
    """The Markdown table of ``comparison.json``."""
    n = summary["iterations"]
    lines = [f"Experiment {summary['experiment']} objects ({summary['objects']} objects), {summary['seeds']} "
             f"seed(s), {n} iterations ({summary['trials_per_seed']} trials per seed and arm), run seed "
             f"{summary['run_seed']}; last {min(_LAST, n)} iterations, mean ± 95% interval over seeds.",
             "", "| learner | mean grade | success rate (grade ≥ "
             f"{summary['success_grade']:g}) [%] |", "|---|---|---|"]
    for arm, label in ARMS.items():
        s = summary["arms"][arm]["last5"]
        lines.append(f"| {label} | {s['average']['mean']:.1f} ± {s['average']['ci95']:.1f} | "
                     f"{s['success']['mean']:.1f} ± {s['success']['ci95']:.1f} |")
    return "\n".join(lines) + "\n"


def _plot(summary: dict[str, Any], out: Path) -> Path:
    n_obj = summary["objects"]
    fig = Figure(figsize=(11, 4))
    for ax, m, title in zip(fig.subplots(1, 2), ("average", "success"),
                            ("average grade", f"success rate (grade ≥ {summary['success_grade']:g}) [%]")):
        for arm, label in ARMS.items():
            c = summary["arms"][arm]["curves"][m]
            mean, half = np.array(c["mean"]), np.array(c["ci95"])
            x = n_obj * (np.arange(len(mean)) + 1)
            line, = ax.plot(x, mean, marker="o", ms=3, label=label)
            # grades and rates live in [0, 100]; a normal band would spill past them
            ax.fill_between(x, np.clip(mean - half, 0, 100), np.clip(mean + half, 0, 100),
                            color=line.get_color(), alpha=0.2)
        ax.set_xlabel("trials")
        ax.set_ylabel(title)
        ax.set_ylim(0, 105)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle(f"{summary['experiment']}: paper's learner, s5 and a generic bandit "
                 f"(mean and 95% band over {summary['seeds']} seed(s))")
    fig.tight_layout()
    return figure_png(fig, out / "comparison.png", dpi=110)


def compare_learners(spec: RunSpec, out: str | Path, execution: Execution | None = None, *,
                     bandit: BanditConfig = BanditConfig()) -> Comparison:
    """Run (or resume) the three arms on the run ``spec`` describes (its experiment one session,
    :func:`comparison_config`; seeds, run seed, objects, realism, learning) and write the
    comparison; ``execution``: where the paper's learner and s5 run (the bandit runs here)."""
    experiment = spec.experiment
    if experiment is None or len(experiment.iterations) != 1:
        raise ConfigError("comparison: give a one-session experiment (comparison_config)")
    execution = execution or Execution(workers=1)
    spec = spec.replace(baseline=False).check(execution)
    out = Path(out)
    seeds, run_seed, learning = spec.seeds, spec.run_seed, spec.learning
    # connected (to Ray) once for both arms
    with spec.make_executor(execution) as executor:
        for arm in ("learner", "s5"):
            run_experiment(spec.replace(experiment=replace(experiment, policy=arm)), out / arm,
                           execution=execution, executor=executor, figures=False)
    train_bandit(spec, out / "knn", config=bandit, progress=execution.progress)
    from_csv = {arm: read_trials(out / arm / "trials.csv") for arm in ARMS}
    n = experiment.iterations[0]
    summary: dict[str, Any] = {
        "experiment": experiment.name, "objects": len(experiment.objects), "seeds": seeds,
        "run_seed": run_seed, "iterations": n, "trials_per_seed": n * len(experiment.objects),
        "success_grade": learning.success_grade, "bandit": asdict(bandit),
        "arms": {arm: _arm_stats(rows, seeds, n, learning.success_grade) for arm, rows in from_csv.items()},
    }
    write_atomic(out / "comparison.json", json.dumps(summary, indent=1) + "\n")
    write_atomic(out / "comparison.md", comparison_table(summary))
    _plot(summary, out)
    return Comparison(out, summary)

