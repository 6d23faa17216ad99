"""Policy comparison: per-seed measures on fixture rows, the tests, and one tiny run of
every compared policy at 10 seeds on the mechanical model (the 10-seed code path)."""

from __future__ import annotations

import json
import math
from dataclasses import replace

import pytest

from grasp_cell.cli import main
from grasp_cell.config import ExperimentConfig
from grasp_cell.experiments.registry import experiment_config
from grasp_cell.experiments.results import read_trials
from grasp_cell.experiments.spec import Execution, RunSpec
from grasp_cell.report import comparison as C

EXP = ExperimentConfig(
    name="fixture", objects=("a", "b", "c"), iterations=(6,), baseline_iterations=0, random_order=False
)


def rows_for(grades_by_seed):
    """trials.csv-like rows: grades_by_seed[k][iteration] lists one grade per object."""
    out = []
    for k, its in enumerate(grades_by_seed):
        for it, gs in enumerate(its):
            for pos, g in enumerate(gs):
                out.append(
                    {
                        "seed_index": k,
                        "kind": "learn",
                        "session": 0,
                        "iteration": it,
                        "position": pos,
                        "object": EXP.objects[pos],
                        "grade": g,
                    }
                )
    return out


def test_trials_to_rate():
    assert C.trials_to_rate([0] * 10 + [100] * 20, 80, 10) == 19  # 9 of the last 10 succeed at trial 19
    assert C.trials_to_rate([100] * 10, 80, 10) == 10
    assert C.trials_to_rate([0, 100] * 10, 80, 10) == 21  # never: censored at length + 1
    assert C.trials_to_rate([100] * 3, 80, 10) == 4


def test_per_seed_measures_on_fixture_rows():
    seed0 = [[0, 50, 100]] * 5 + [[100, 100, 100]]  # first 5: mean 50, 1/3 succeed; last 5 ...
    seed1 = [[100, 100, 100]] * 6
    v = C.per_seed(rows_for([seed0, seed1]), EXP, 80.0)
    assert v["first5_grade"] == [50.0, 100.0]
    assert v["first5_success"] == pytest.approx([100 / 3, 100.0])
    assert v["last5_grade"] == pytest.approx([(4 * 50 + 100) / 5, 100.0])
    assert v["trials_to_90"] == [19.0, 6.0]  # window = two iterations = 6 trials; seed 0 never
    s = C.policy_stats(v)
    assert s["trials_to_90"] == {"median": 12.5, "reached": 1, "seeds": 2, "censored_at": 19.0}
    assert s["first5_grade"]["mean"] == 75.0 and s["first5_grade"]["ci95"] > 0


def test_tests_against():
    same = C.tests_against([90, 90, 90], [90, 90, 90])
    assert same["welch_p"] == 1.0 and same["mannwhitney_p"] == 1.0
    diff = C.tests_against([95, 96, 97, 98, 99], [60, 61, 62, 63, 64])
    assert diff["welch_p"] < 1e-4 and diff["welch_t"] > 0 and diff["mannwhitney_p"] < 0.05
    assert math.isnan(C.tests_against([1.0], [2.0, 3.0])["welch_p"])


def test_compare_policies_at_ten_seeds_tiny(tmp_path):
    cfg = experiment_config("2", "mechanical", iterations=[2], object_indices=[0, 5])
    res = C.compare_policies(RunSpec(cfg, world="mechanical", seeds=10), tmp_path, C.COMPARED,
                             execution=Execution(progress=False))
    assert set(res["policies"]) == set(C.COMPARED) and res["seeds"] == 10
    assert all(len(res["per_seed"][p]["last5_grade"]) == 10 for p in C.COMPARED)
    assert set(res["tests"]) == {"designed vs learner", "designed vs heuristic"}
    for name in ("comparison.json", "comparison.md", "comparison.csv", "comparison.png"):
        assert (tmp_path / name).stat().st_size > 0
    assert json.loads((tmp_path / "comparison.json").read_text())["policies"] == res["policies"]
    # every policy saw the same placements: the trial seeds agree row for row
    seeds = [[r["trial_seed"] for r in read_trials(tmp_path / p / "trials.csv")] for p in C.COMPARED]
    assert seeds[0] == seeds[1] == seeds[2]


def test_compare_cli(tmp_path, capsys):
    assert (
        main(
            [
                "compare",
                "2",
                "--ablation",
                "--seeds",
                "2",
                "--iterations",
                "1",
                "--no-progress",
                "--out",
                str(tmp_path),
            ]
        )
        == 0
    )
    out = capsys.readouterr().out
    assert all(f"| {p} |" in out for p in C.ABLATION)
    assert main(["compare", "2", "--policies", "designed", "--out", str(tmp_path / "x")]) == 2


def _curves(policies: list[str], seeds: int = 4, iterations: int = 6, objects: int = 3) -> dict:
    """Synthetic grasp grades: every policy near 95-100, a little apart."""
    import numpy as np

    rng = np.random.default_rng(0)
    return {p: {k: [list(np.clip(95 + i * 0.5 + rng.normal(0, 2, objects), 0, 100)) for _ in range(iterations)]
                for k in range(seeds)} for i, p in enumerate(policies)}


def test_the_comparison_figure_shows_close_curves_apart(tmp_path, monkeypatch):
    """Five curves near 95-100 on a 0-100 axis lie on top of each other: the lower panels give
    each policy minus the first, paired by seed, on an axis of their own; no text is cut off, the
    legend covers no data, the trial axis has whole numbers."""
    from _figure_checks import capture, clipped_texts, legends_over_axes, non_integer_ticks

    figs = capture(monkeypatch, C)
    exp = experiment_config("2", "mechanical", iterations=[6])
    policies = ["designed", "designed-no-knowledge", "designed-no-search", "designed-no-memory", "designed-no-recognition"]
    result = {"title": "Experiment 2: ablation of the designed policy's four parts", "seeds": 4}
    C.plot_comparison(_curves(policies), replace(exp, objects=exp.objects[:3]), result, tmp_path / "c.png", 80.0)
    (fig,) = figs
    assert (tmp_path / "c.png").stat().st_size > 0
    assert clipped_texts(fig) == [] and legends_over_axes(fig) == [] and non_integer_ticks(fig) == []
    diffs = [ax for ax in fig.axes if ax.get_ylabel().startswith("minus designed")]
    assert len(diffs) == 2
    lo, hi = diffs[0].get_ylim()
    assert hi - lo < 20  # zoomed to the differences, not 0-100
    assert len(diffs[0].get_lines()) == len(policies)  # the reference's zero line and four differences
