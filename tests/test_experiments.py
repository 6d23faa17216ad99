"""Tests of grasp_cell.experiments.runner with the mechanical-model backend (section 2's simulation):
seeds, resume equals an uninterrupted run, workers do not change results, learning beats the
heuristic baseline, and the outputs are written."""

from __future__ import annotations

import csv
import json
from dataclasses import replace

import numpy as np
import pytest
from _runs import run as run_kw

from grasp_cell.config import ExperimentConfig
from grasp_cell.errors import ConfigError
from grasp_cell.experiments import units as U
from grasp_cell.experiments.registry import EXPERIMENTS, experiment_config
from grasp_cell.experiments.results import read_trials
from grasp_cell.grasping.learner.memory import Memory
from grasp_cell.grasping.policies import make_policy
from grasp_cell.study.world import MechanicalWorld
from grasp_cell.trial import run_trial

EXPERIMENT2 = EXPERIMENTS["2"].config

SMALL = ExperimentConfig(name="small", objects=("cone04", "cone02", "cone03", "cone00"),
                         iterations=(6, 4), baseline_iterations=3, random_order=True)


def run(out, **kw):
    kw.setdefault("progress", False)
    kw.setdefault("figures", False)
    return run_kw(SMALL, MechanicalWorld, out, **kw)


def sorted_rows(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return rows[0], sorted(rows[1:])


def test_trial_seeds_depend_on_coordinates_only():
    s = U.trial_seed(0, 0, "learn", 1, 2, 3)
    assert s == U.trial_seed(0, 0, "learn", 1, 2, 3)
    others = {U.trial_seed(0, 0, "learn", 1, 2, 4), U.trial_seed(0, 1, "learn", 1, 2, 3),
              U.trial_seed(1, 0, "learn", 1, 2, 3), U.trial_seed(0, 0, "baseline", 1, 2, 3)}
    assert s not in others and len(others) == 4
    fixed = replace(SMALL, random_order=False)
    assert U.object_order(fixed, 0, 0, "learn", 0, 5) == [0, 1, 2, 3]
    orders = {tuple(U.object_order(EXPERIMENT2, 0, 0, "learn", 0, it)) for it in range(5)}
    assert len(orders) == 5 and all(sorted(o) == list(range(15)) for o in orders)
    assert U.object_order(EXPERIMENT2, 0, 0, "learn", 0, 3) == U.object_order(
        EXPERIMENT2, 0, 0, "learn", 0, 3)


def test_paper_orders():
    assert EXPERIMENTS["1"].config.objects == ("o5", "o3", "o4", "o1", "o2")
    assert experiment_config("1", "mechanical").objects == ("cone04", "cone02", "cone03", "cone00",
                                                    "cone01")
    with pytest.raises(ConfigError, match="choose one of 1, 2"):
        experiment_config("3", "mechanical")


def test_replay_rebuilds_the_memory(tmp_path):
    run(tmp_path / "a")
    rows = [x for x in read_trials(tmp_path / "a" / "trials.csv")
            if x["kind"] == "learn" and x["session"] == 1]
    mem = U.replay(sorted(rows, key=lambda x: (x["iteration"], x["position"])), Memory().config)
    assert mem.to_dict() == Memory.load(tmp_path / "a" / "memory.json").to_dict()
    bad = dict(rows[0], n_examples=rows[0]["n_examples"] + 1)
    with pytest.raises(ConfigError, match="does not replay"):
        U.replay([bad], Memory().config)


class _Interrupting:
    """A factory whose backend stops the run (as Ctrl-C would) after ``n`` trials."""

    def __init__(self, n):
        self.n = n

    def __call__(self):
        backend = MechanicalWorld()
        inner, left = backend.act, [self.n]

        def act(*a, **k):
            if left[0] == 0:
                raise KeyboardInterrupt
            left[0] -= 1
            return inner(*a, **k)

        backend.act = act
        return backend


def test_resume_equals_uninterrupted(tmp_path):
    full = run(tmp_path / "full")
    with pytest.raises(KeyboardInterrupt):
        run_kw(SMALL, _Interrupting(17), tmp_path / "cut", progress=False,
                         figures=False)
    # A torn last line, as a kill during a write would leave.
    with open(tmp_path / "cut" / "trials.csv", "a") as f:
        f.write("0,learn,0,4,1,cone0")
    assert len(read_trials(tmp_path / "cut" / "trials.csv")) == 17
    resumed = run(tmp_path / "cut")
    assert resumed.trials == full.trials - 17
    assert sorted_rows(tmp_path / "cut" / "trials.csv") == sorted_rows(
        tmp_path / "full" / "trials.csv")
    assert resumed.summary == full.summary
    for name in ("memory.json", "table2.csv"):
        assert (tmp_path / "cut" / name).read_text() == (tmp_path / "full" / name).read_text()
    again = run(tmp_path / "cut")  # a finished run resumes to itself, running nothing
    assert again.trials == 0 and again.summary == full.summary


def test_other_parameters_refuse_to_resume(tmp_path):
    run(tmp_path / "a", seeds=1)
    with pytest.raises(ConfigError, match=r"run.json: .* other parameters \(seeds\)"):
        run(tmp_path / "a", seeds=2)


def test_workers_do_not_change_results(tmp_path):
    one = run(tmp_path / "w1", seeds=2, workers=1)
    two = run(tmp_path / "w2", seeds=2, workers=2)
    assert one.summary == two.summary
    assert sorted_rows(tmp_path / "w1" / "trials.csv") == sorted_rows(
        tmp_path / "w2" / "trials.csv")
    assert (tmp_path / "w1" / "memory.json").read_text() == (
        tmp_path / "w2" / "memory.json").read_text()


def test_learning_beats_the_heuristic_and_writes_outputs(tmp_path):
    exp = replace(experiment_config("1", "mechanical"), iterations=(12,), baseline_iterations=4)
    r = run_kw(exp, MechanicalWorld, tmp_path, progress=False, seeds=2)
    s = r.summary
    assert s["gain_last5"]["average"]["mean"] >= 10
    assert s["gain_last5"]["success"]["mean"] >= 20
    assert s["paths"].get("stored", 0) > s["paths"].get("heuristic-fallback", 0)
    ex = s["sessions"][0]["curves"]["examples"]["mean"]
    assert ex[-1] > ex[0]
    for name in ("trials.csv", "summary.json", "memory.json", "table2.csv", "table2.md",
                 "grades.png", "success_examples.png", "run.json"):
        assert (tmp_path / name).stat().st_size > 0
    assert (tmp_path / "grades.png").read_bytes()[:4] == b"\x89PNG"
    md = (tmp_path / "table2.md").read_text()
    assert "| a1 | deg |" in md and "| -20 | 17 |" in md
    with open(tmp_path / "trials.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 5 * (12 + 4) * 2
    assert {r["path"] for r in rows if r["kind"] == "baseline"} <= {"heuristic", "none"}
    assert json.loads((tmp_path / "summary.json").read_text())["seeds"] == 2
    mem = Memory.load(tmp_path / "memory.json")
    assert len(mem.examples) == s["final_examples"][0]


def test_mechanical_world_trial_is_deterministic():
    w = MechanicalWorld()

    def trial():
        return run_trial(w, "cone03", make_policy("heuristic"), np.random.default_rng(9),
                         policy_rng=np.random.default_rng(5)).record

    a, c = trial(), trial()
    assert a == c and 0 <= a.grade <= 100
    with pytest.raises(ConfigError, match="'nope': the mechanical model has cone00"):
        w.observe("nope", np.random.default_rng(9))


def test_resume_refuses_a_gap_in_a_unit(tmp_path):
    run(tmp_path / "a")
    path = tmp_path / "a" / "trials.csv"
    lines = path.read_text().splitlines(keepends=True)
    path.write_text("".join(lines[:3] + lines[4:10]))  # drop the third trial
    with pytest.raises(ConfigError, match="not the first ones of the unit"):
        run(tmp_path / "a")
    path.write_text("".join(lines[:3]) + "0,learn\n")
    with pytest.raises(ConfigError, match="line 4 has"):
        run(tmp_path / "a")
