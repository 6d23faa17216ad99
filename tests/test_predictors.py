"""The grasp-quality predictor benchmark (grasp_cell.benchmarks.predictors)."""

from __future__ import annotations

import csv
import math
import shutil
from pathlib import Path

import numpy as np
import pytest

from grasp_cell.benchmarks import physics
from grasp_cell.benchmarks import predictors as pr
from grasp_cell.config import QualityConfig
from grasp_cell.errors import ConfigError
from grasp_cell.grasping.learner.memory import Memory
from grasp_cell.study.compare import judge

FIXTURE = Path(__file__).parent / "fixtures" / "physics_study"
MEMORY = Path(__file__).parent / "fixtures" / "golden" / "cell_exp1" / "memory.json"


def test_auc_and_spearman_extremes():
    rng = np.random.default_rng(0)
    grade = rng.uniform(0, 100, 200)
    perfect = pr.evaluate(grade, grade, 80.0, rng, 50, 0.1)
    assert perfect.auc == pytest.approx(1.0) and perfect.spearman == pytest.approx(1.0)
    assert perfect.top_precision == pytest.approx(1.0)
    worst = pr.evaluate(-grade, grade, 80.0, rng, 50, 0.1)
    assert worst.auc == pytest.approx(0.0) and worst.top_precision == 0.0
    noise = pr.evaluate(rng.normal(size=200), grade, 80.0, rng, 200, 0.1)
    assert noise.auc_ci[0] <= noise.auc <= noise.auc_ci[1]
    assert noise.spearman_ci[0] <= noise.spearman <= noise.spearman_ci[1]
    assert 0.3 < noise.auc < 0.7


def test_top_precision_shares_ties_at_the_cut():
    score = np.array([1.0, 1.0, 1.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    success = np.array([1, 0, 1, 0, 1, 1, 1, 1, 1, 1], bool)
    # top 20 % = 2 of the 4 tied grasps: expected success rate of the tie, 1/2
    assert pr.top_precision(score, success, 0.2) == pytest.approx(0.5)
    assert pr.top_precision(np.arange(10.0), np.arange(10) >= 8, 0.2) == 1.0


def test_knn_cv_never_predicts_a_grasp_from_itself():
    rng = np.random.default_rng(1)
    x = rng.normal(size=(60, 3)) * 100  # far apart: each point's nearest neighbour is another
    y = np.arange(60.0)
    pred = pr.knn_cv(x, y, 1, 5, np.random.default_rng(2))
    assert np.all(pred != y)
    dense = np.random.default_rng(3).uniform(-1, 1, (400, 3))
    pred = pr.knn_cv(dense, dense[:, 0], 5, 10, np.random.default_rng(4))
    assert np.corrcoef(pred, dense[:, 0])[0, 1] > 0.9


def test_learned_scores_follow_the_papers_judgement():
    memory = Memory.load(MEMORY)
    rows = pr.scored_rows(physics.read_grasps(FIXTURE / "grasps.csv"))
    q = np.array([[r["a1"], r["a2"], r["d9"]] for r in rows])
    s = pr.learned_scores(memory, q)
    prior = np.mean([e.average for e in memory.examples])
    for qi, si in zip(q, s):
        j = judge(memory, tuple(qi))
        want = 0.0 if not j.acceptable else (prior if j.learned_grade is None else j.learned_grade)
        assert si == pytest.approx(want)
    far = pr.learned_scores(memory, np.array([[1.5, -1.5, 3.0]]))  # far outside any range
    assert far[0] == 0.0


def test_scored_rows_keep_tried_grasps_only():
    rows = physics.read_grasps(FIXTURE / "grasps.csv")
    kept = pr.scored_rows(rows)
    assert 0 < len(kept) < len(rows)
    assert all(r["a1"] is not None and not (r["reason"] or "").startswith("unsafe") for r in kept)


def test_run_predictors_on_fixture(tmp_path):
    shutil.copy(FIXTURE / "grasps.csv", tmp_path / "grasps.csv")
    shutil.copy(FIXTURE / "run.json", tmp_path / "run.json")
    metrics = pr.run_predictors(tmp_path / "grasps.csv", tmp_path / "out", MEMORY,
                                QualityConfig(bootstrap=30))
    assert set(metrics) == {"all", "light", "heavy"}
    assert set(metrics["all"]) == set(pr.PREDICTORS)
    n = metrics["all"]["epsilon"].n
    assert metrics["light"]["epsilon"].n + metrics["heavy"]["epsilon"].n == n
    for m in metrics["all"].values():
        assert math.isnan(m.auc) or 0.0 <= m.auc <= 1.0
    for name in ("predictors.csv", "predictors.md", "scores.csv", "roc.png"):
        assert (tmp_path / "out" / name).stat().st_size > 0
    with (tmp_path / "out" / "scores.csv").open(newline="") as f:
        scores = list(csv.DictReader(f))
    assert len(scores) == n
    fc = {float(r["force_closure"]) for r in scores}
    assert fc <= {0.0, 1.0}
    # where the contacts are in force closure epsilon is positive, and only there
    assert all((float(r["epsilon"]) > 0) == (float(r["force_closure"]) == 1.0) for r in scores)


def test_run_predictors_needs_run_json(tmp_path):
    shutil.copy(FIXTURE / "grasps.csv", tmp_path / "grasps.csv")
    with pytest.raises(ConfigError, match="run.json"):
        pr.run_predictors(tmp_path / "grasps.csv", tmp_path / "out")
