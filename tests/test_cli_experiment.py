"""Tests of ``grasp-cell experiment 1|2`` and scripts/experiment{1,2}.py, on the mechanical
backend with tiny sizes: options reach the run, the run resumes, errors are one line."""

from __future__ import annotations

import csv
import os
import pickle
import subprocess
import sys
from pathlib import Path

import pytest

from grasp_cell.cli import build_parser, main
from grasp_cell.cli._args import parse_iterations
from grasp_cell.errors import ConfigError
from grasp_cell.experiments import registry
from grasp_cell.experiments.registry import EXPERIMENTS
from grasp_cell.experiments.worlds import world_factory

EXPERIMENT1, EXPERIMENT2 = EXPERIMENTS["1"].config, EXPERIMENTS["2"].config

ROOT = Path(__file__).resolve().parents[1]


def tiny(out: Path, number: str = "1", *extra: str) -> list[str]:
    return ["experiment", number, "--backend", "mechanical", "--iterations", "3",
            "--baseline-iterations", "2", "--out", str(out), "--no-progress", *extra]


def rows(path: Path) -> list[dict[str, str]]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def test_parser_defaults_are_the_papers():
    args = build_parser().parse_args(["experiment", "1"])
    got = (args.number, args.backend, args.seeds, args.seed, args.workers)
    assert got == ("1", "cell", 1, 0, None)  # --workers: every core, resolved when the command runs
    assert args.sessions is None and args.iterations is None and args.out is None
    cfg = registry.experiment_config("1", "cell")
    assert cfg == EXPERIMENT1
    assert registry.experiment_config("2", "cell") == EXPERIMENT2
    with pytest.raises(SystemExit):
        build_parser().parse_args(["experiment", "3"])
    with pytest.raises(SystemExit):
        build_parser().parse_args(["experiment", "1", "--workers", "0"])


def test_sessions_and_iterations():
    cfg = registry.experiment_config("1", "mechanical", sessions=2)
    assert cfg.iterations == (20, 20) and cfg.objects[0] == "cone04"
    assert registry.experiment_config("1", "cell", sessions=4).iterations == (20, 20, 25, 25)
    assert registry.experiment_config("1", "cell", sessions=3, iterations=[7]).iterations == (7, 7, 7)
    assert registry.experiment_config("1", "cell", iterations=[7]).iterations == (7, 7, 7)
    assert registry.experiment_config("2", "cell", sessions=2, iterations=[4, 5]).iterations == (4, 5)
    assert registry.experiment_config("2", "cell", baseline_iterations=0).baseline_iterations == 0
    sub = registry.experiment_config("2", "mechanical", object_indices=[0, 9])
    assert sub.objects == ("cone00", "cone09") and sub.random_order
    assert registry.experiment_config("2", "cell", object_indices=[9]).objects == ("soda_can",)
    assert parse_iterations("20,20,25") == (20, 20, 25)


@pytest.mark.parametrize("call, message", [
    (lambda: registry.experiment_config("1", "cell", sessions=3, iterations=[20, 20]),
     "2 values for --sessions 3"),
    (lambda: registry.experiment_config("1", "cell", sessions=0), "--sessions 0"),
    (lambda: registry.experiment_config("1", "cell", baseline_iterations=-1), "--baseline-iterations"),
    (lambda: registry.experiment_config("2", "cell", object_indices=[15]), "0..14"),
    (lambda: registry.experiment_config("1", "gpu"), "choose one of cell, mechanical"),
    (lambda: registry.experiment_config("4", "cell"), "choose one of 1, 2"),
    (lambda: registry.experiment_config("2", "cell", iterations=[4, 5]), "give --sessions 2"),
    (lambda: parse_iterations("20,x"), "comma-separated integers"),
    (lambda: parse_iterations("20,0"), ">= 1 iteration"),
])
def test_bad_sizes_are_one_line_errors(call, message):
    with pytest.raises(ConfigError, match=message.replace("+", r"\+")) as exc:
        call()
    assert "\n" not in str(exc.value)


def test_experiment_runs_and_resumes(tmp_path, capsys):
    out = tmp_path / "e1"
    assert main(tiny(out, "1", "--sessions", "2", "--seed", "3")) == 0
    text = capsys.readouterr().out
    assert "session 2 (3 iterations), last 3" in text and "heuristic baseline" in text
    assert "40 trial(s) run now, 40 in all" in text  # (3 + 3 + 2) iterations x 5 cones
    got = rows(out / "trials.csv")
    assert len(got) == 40
    assert {r["object"] for r in got} == set(registry.experiment_config("1", "mechanical").objects)
    assert {r["session"] for r in got if r["kind"] == "learn"} == {"0", "1"}
    assert {r["kind"] for r in got} == {"learn", "baseline"}
    for name in ("summary.json", "memory.json", "table2.md", "grades.png",
                 "success_examples.png", "run.json"):
        assert (out / name).stat().st_size > 0, name
    first = (out / "trials.csv").read_bytes()
    # Same command again: nothing is rerun, the file is untouched.
    assert main(tiny(out, "1", "--sessions", "2", "--seed", "3")) == 0
    assert "0 trial(s) run now, 40 in all" in capsys.readouterr().out
    assert (out / "trials.csv").read_bytes() == first
    # Other parameters into the same folder: refused with a one-line error, exit 2.
    assert main(tiny(out, "1", "--sessions", "2", "--seed", "4")) == 2
    err = capsys.readouterr().err.strip()
    assert "run.json" in err and "run_seed" in err and "use another --out" in err
    assert len(err.splitlines()) == 1


def test_experiment2_workers_give_the_same_rows(tmp_path, capsys):
    base = ["--seeds", "2", "--iterations", "2", "--baseline-iterations", "1"]
    one, two = tmp_path / "w1", tmp_path / "w2"
    for out, w in ((one, "1"), (two, "2")):
        assert main(["experiment", "2", "--backend", "mechanical", "--out", str(out),
                     "--no-progress", "--workers", w, *base]) == 0
    capsys.readouterr()
    def key(r):
        return (r["seed_index"], r["kind"], r["session"], r["iteration"], r["position"])

    a, b = sorted(rows(one / "trials.csv"), key=key), sorted(rows(two / "trials.csv"), key=key)
    assert len(a) == (2 + 1) * 15 * 2 and a == b


def test_world_factories_pickle():
    # Worker processes are spawned: the factory travels by pickle.
    assert pickle.loads(pickle.dumps(world_factory("mechanical"))) is world_factory("mechanical")
    f = world_factory("cell")
    assert pickle.loads(pickle.dumps(f)) is f
    assert callable(getattr(f, "observe", None)) and callable(getattr(f, "act", None))


@pytest.mark.parametrize("number", ["1", "2"])
def test_scripts_are_thin_wrappers(tmp_path, number):
    script = ROOT / "scripts" / f"experiment{number}.py"
    out = tmp_path / f"s{number}"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    run = subprocess.run([sys.executable, str(script), "--backend", "mechanical",
                          "--iterations", "1", "--baseline-iterations", "1", "--out", str(out),
                          "--no-progress"], capture_output=True, text=True, env=env, timeout=120)
    assert run.returncode == 0, run.stderr
    n_obj = len((EXPERIMENT1 if number == "1" else EXPERIMENT2).objects)
    sessions = len((EXPERIMENT1 if number == "1" else EXPERIMENT2).iterations)
    assert len(rows(out / "trials.csv")) == (sessions + 1) * n_obj
    assert "heuristic baseline" in run.stdout
    bad = subprocess.run([sys.executable, str(script), "--iterations", "x", "--out",
                          str(out / "bad")], capture_output=True, text=True, env=env, timeout=60)
    assert bad.returncode == 2 and "comma-separated integers" in bad.stderr
    assert "Traceback" not in bad.stderr
