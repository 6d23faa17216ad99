"""The generic bandit (grasp_cell.benchmarks.bandit) and its comparison with the paper's learner
(grasp_cell.benchmarks.bandit_baseline, ``grasp-cell bandit``, scripts/bandit_baseline.py)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("gymnasium")

from grasp_cell.benchmarks.bandit import KnnBandit, train_bandit
from grasp_cell.benchmarks.bandit_baseline import ARMS, compare_learners, comparison_config
from grasp_cell.config import BanditConfig
from grasp_cell.errors import ConfigError
from grasp_cell.experiments.results import read_trials
from grasp_cell.experiments.spec import Execution, RunSpec

ROOT = Path(__file__).resolve().parents[1]
LOW, HIGH = np.array([-1.0, -np.pi / 2]), np.array([1.0, np.pi / 2])


def test_knn_bandit_finds_the_rewarding_region():
    """On a synthetic bandit (reward 1 near f1 = 0.5 for context 0, near -0.5 for context 1) it
    learns both regions; a random policy gets ~0.15."""
    cfg = BanditConfig(warmup=20, epsilon=0.05)
    bandit, rng = KnnBandit(LOW, HIGH, cfg), np.random.default_rng(0)
    late = []
    for t in range(400):
        ctx = np.array([t % 2, 3.0 * (t % 2)], float)
        a = bandit.act(ctx, rng)
        assert a.dtype == np.float32 and np.all(a >= LOW.astype(np.float32)) and np.all(a <= HIGH.astype(np.float32))
        target = 0.5 if t % 2 == 0 else -0.5
        r = float(abs(a[0] - target) < 0.15)
        bandit.update(ctx, a, r)
        if t >= 300:
            late.append(r)
    assert bandit.n == 400 and np.mean(late) > 0.6


def test_knn_bandit_is_deterministic_and_checks_its_config():
    def run():
        b, rng = KnnBandit(LOW, HIGH), np.random.default_rng(1)
        out = []
        for t in range(30):
            a = b.act(np.array([t % 3, 1.0]), rng)
            b.update(np.array([t % 3, 1.0]), a, float(a[0] > 0))
            out.append(a)
        return np.array(out)
    assert np.array_equal(run(), run())
    with pytest.raises(ConfigError, match="epsilon"):
        KnnBandit(LOW, HIGH, BanditConfig(epsilon=2.0))


def test_tiny_comparison_by_the_script_resumes_and_uses_the_same_trials(tmp_path):
    out = subprocess.run([sys.executable, str(ROOT / "scripts" / "bandit_baseline.py"), "--iterations", "2",
                          "--object-indices", "0,9", "--seeds", "2", "--out", str(tmp_path), "--no-progress"],
                         capture_output=True, text=True, cwd=ROOT, timeout=600)
    assert out.returncode == 0, out.stderr
    assert "| generic k-NN bandit |" in out.stdout
    cfg = comparison_config("2", iterations=2, object_indices=[0, 9])
    summary = json.loads((tmp_path / "comparison.json").read_text())
    spec = RunSpec(cfg, seeds=2, baseline=False)
    res = compare_learners(spec, tmp_path, Execution(progress=False))  # all done: only the summary again
    assert summary == json.loads(json.dumps(res.summary))
    assert set(summary["arms"]) == set(ARMS) and summary["trials_per_seed"] == 4
    table = (tmp_path / "comparison.md").read_text()
    assert all(label in table for label in ARMS.values())
    assert (tmp_path / "comparison.png").stat().st_size > 10_000
    rows = {arm: read_trials(tmp_path / arm / "trials.csv") for arm in ARMS}
    key = [(r["seed_index"], r["iteration"], r["position"], r["object"], r["trial_seed"]) for r in rows["learner"]]
    for arm in ("s5", "knn"):  # same budget, object order and trial seeds in every arm
        assert sorted(key) == sorted((r["seed_index"], r["iteration"], r["position"], r["object"],
                                      r["trial_seed"]) for r in rows[arm])
    assert {r["path"] for r in rows["knn"]} == {"knn"}
    # resume: drop the bandit's last rows; the rerun recomputes and checks the kept ones
    csv = tmp_path / "knn" / "trials.csv"
    lines = csv.read_text().splitlines(keepends=True)
    csv.write_text("".join(lines[:-3]))
    train_bandit(spec, tmp_path / "knn", progress=False)
    assert csv.read_text() == "".join(lines)
    # a tampered log does not replay
    kept = lines[:-3]
    cells = kept[-1].split(",", 7)  # the unfinished unit (seed 1): seed_index, kind, session, iteration, position, object, grade, rest
    cells[6] = repr(float(cells[6]) + 1.0)
    kept[-1] = ",".join(cells)
    csv.write_text("".join(kept))
    with pytest.raises(ConfigError, match="does not replay"):
        train_bandit(spec, tmp_path / "knn", progress=False)


def test_cli_bandit_errors_are_one_line(tmp_path):
    out = subprocess.run([sys.executable, "-m", "grasp_cell", "bandit", "--object-indices", "0,x",
                          "--out", str(tmp_path)], capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert out.returncode == 2 and out.stderr.count("\n") == 1 and "--object-indices" in out.stderr


@pytest.mark.slow
def test_bandit_baseline_script_full_size(tmp_path):
    """The full comparison: Experiment 2's 15 objects x 15 iterations, 5 seeds (minutes)."""
    out = subprocess.run([sys.executable, str(ROOT / "scripts" / "bandit_baseline.py"), "--seeds", "5",
                          "--workers", "2", "--out", str(tmp_path), "--no-progress"],
                         capture_output=True, text=True, cwd=ROOT, timeout=3600)
    assert out.returncode == 0, out.stderr
    summary = json.loads((tmp_path / "comparison.json").read_text())
    assert summary["trials_per_seed"] == 225 and summary["seeds"] == 5


def _knn_spec(iterations: int = 4) -> RunSpec:
    from dataclasses import replace  # noqa: PLC0415

    from grasp_cell.experiments.registry import EXPERIMENTS  # noqa: PLC0415

    cfg = replace(EXPERIMENTS["2"].config, objects=EXPERIMENTS["2"].config.objects[:4], iterations=(iterations,),
                  baseline_iterations=0, policy="knn")
    return RunSpec(cfg, seeds=1, baseline=False)


def test_the_knn_policy_run_by_the_runner_makes_train_bandits_trials_and_resumes_exactly(tmp_path):
    """The registry's ``knn`` (KnnBanditPolicy) under the runner gives train_bandit's grades and
    actions trial by trial, past the warm-up (so the learned state matters); a run cut inside the
    unit resumes to the same bytes (the retold trials' actions drawn again from their seeds)."""
    from grasp_cell.experiments.runner import run_experiment  # noqa: PLC0415

    spec = _knn_spec()
    bandit_rows = train_bandit(spec, tmp_path / "b", progress=False)
    run_experiment(spec, tmp_path / "r", execution=Execution(progress=False), figures=False)
    csv = tmp_path / "r" / "trials.csv"
    rows = read_trials(csv)
    assert len(rows) == len(bandit_rows) == 16 > BanditConfig().warmup
    for a, b in zip(bandit_rows, rows, strict=True):
        assert (a["object"], a["trial_seed"], a["grade"], a["f1"], a["f2_rad"], a["reason"]) == \
               (b["object"], b["trial_seed"], b["grade"], b["f1"], b["f2_rad"], b["reason"])
    assert {r["path"] for r in rows} == {"knn"} and [r["n_examples"] for r in rows] == list(range(1, 17))
    whole = csv.read_text()
    lines = whole.splitlines(keepends=True)
    csv.write_text("".join(lines[:-4]))  # cut after the warm-up: the resumed bandit must have learned
    for extra in ("memory.json", "summary.json"):
        (tmp_path / "r" / extra).unlink(missing_ok=True)
    run_experiment(spec, tmp_path / "r", execution=Execution(progress=False), figures=False)
    assert csv.read_text() == whole


def test_the_knn_policy_state_round_trips_and_refuses_a_foreign_state():
    from grasp_cell.grasping.policies import make_policy  # noqa: PLC0415

    p = make_policy("knn")
    p.bandit.update(np.arange(6.0), np.array([0.5, -0.25], np.float32), 0.75)
    q = make_policy("knn")
    q.set_state(json.loads(json.dumps(p.state())), "seed 0's state")
    assert q.n_examples() == 1 and q.bandit.rewards == [0.75]
    assert np.array_equal(q.bandit.contexts[0], np.arange(6.0)) and q.bandit.actions[0].tolist() == [0.5, -0.25]
    with pytest.raises(ConfigError, match="seed 0's state: not a k-NN bandit state"):
        q.set_state({"format": "grasp_cell.memory"}, "seed 0's state")
    with pytest.raises(ConfigError, match="as many"):
        q.set_state({**p.state(), "rewards": []}, "s")
