"""Byte-identity with the fixtures the pre-refactor code wrote (tests/fixtures/make_golden.py).

A refactor changes no result: the same commands with the same seeds must write the same
trials.csv, memory.json, summaries and tables, and the same trial JSON (wall times aside).
"""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest

from grasp_cell.cli import main
from grasp_cell.experiments.registry import experiment_config
from grasp_cell.experiments.runner import run_experiment
from grasp_cell.experiments.worlds import world_factory

ROOT = Path(__file__).resolve().parents[1]
GOLDEN = ROOT / "tests" / "fixtures" / "golden"

def _golden_commands():
    """The commands that wrote the fixtures, from the script that wrote them (one list, not two)."""
    spec = importlib.util.spec_from_file_location("make_golden", ROOT / "tests" / "fixtures" / "make_golden.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.RUNS, module.TRIALS


RUNS, TRIALS = _golden_commands()


def assert_same_files(expected: Path, got: Path) -> None:
    names = sorted(p.name for p in expected.iterdir())
    assert names, expected
    for name in names:
        assert (got / name).read_bytes() == (expected / name).read_bytes(), f"{got / name} differs"


@pytest.mark.parametrize(("name", "args"), RUNS, ids=[r[0] for r in RUNS])
def test_runs_are_byte_identical(tmp_path, capsys, name, args):
    assert main([*args, "--out", str(tmp_path)]) == 0
    assert_same_files(GOLDEN / name, tmp_path)


@pytest.mark.parametrize(("fname", "args"), TRIALS, ids=[t[0] for t in TRIALS])
def test_cell_trials_are_identical(capsys, fname, args):
    status = main(["trial", *args, "--json"])
    assert status in (0, 1)
    out = json.loads(capsys.readouterr().out)
    out.pop("wall_s")
    out.pop("timings_s")
    assert json.dumps(out, indent=1, sort_keys=True) + "\n" == (GOLDEN / fname).read_text()


def test_cell_experiment_is_byte_identical(tmp_path):
    cfg = experiment_config("1", "cell", sessions=1, iterations=(2,), baseline_iterations=1,
                            object_indices=(0, 3))
    run_experiment(cfg, world_factory("cell"), tmp_path, seeds=1, run_seed=7, progress=False, figures=False)
    assert_same_files(GOLDEN / "cell_exp1", tmp_path)


def test_table3_is_byte_identical(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(ROOT)  # table3.md names the memory file by the path given
    memory = "tests/fixtures/golden/mech_exp2/memory.json"
    assert main(["study", "compare", "--memory", memory, "--out", str(tmp_path)]) == 0
    assert_same_files(GOLDEN / "study_compare", tmp_path)
