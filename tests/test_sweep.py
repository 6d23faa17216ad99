"""Tests of grasp_cell.experiments.sweep and ``grasp-cell sweep``: the names and ranges are checked
before any trial, --list shows the compiled cell's values, a 2 x 2 sweep writes its files and
resumes to itself, and the physical parameters reach the compiled model through MjSpec."""

from __future__ import annotations

import csv
from dataclasses import replace

import pytest

from grasp_cell.cell.workcell import CellGeometry, CellNames, compose
from grasp_cell.cli import main
from grasp_cell.config import WorkcellConfig
from grasp_cell.errors import ConfigError, SceneError
from grasp_cell.experiments import sweep as S
from grasp_cell.experiments.registry import experiment_config
from grasp_cell.experiments.spec import Execution, RunSpec

QUIET = Execution(progress=False)

TINY = replace(experiment_config("1", "mechanical"), iterations=(4,), baseline_iterations=2)
SETS = [("learning.store_grade", (90.0, 95.0)), ("learning.max_heuristic_tries", (5.0, 20.0))]


@pytest.mark.parametrize("text, message", [
    ("gripper.grip=3", r"--set gripper.grip: unknown parameter; grasp-cell sweep --list"),
    ("gripper.force=100", r"--set gripper.force=100: outside the sane range \[1, 64\] N"),
    ("gripper.pad_torsion=-0.001", r"outside the sane range \[0, 0.03\] m"),
    ("gripper.force=ten", r"'ten' is not a number"),
    ("gripper.force", r"expected NAME=V1\[,V2...\]"),
    ("learning.max_heuristic_tries=2.5", r"must be an integer"),
    ("gripper.force=5,5", r"a value is given twice"),
])
def test_bad_values_are_one_line_errors(text, message):
    with pytest.raises(ConfigError, match=message):
        S.parse_set(text)


def test_grid_and_backend_checks():
    assert S.grid(SETS, "mechanical") == [
        {"learning.store_grade": a, "learning.max_heuristic_tries": b}
        for a in (90.0, 95.0) for b in (5.0, 20.0)]
    with pytest.raises(ConfigError, match="a parameter of the MuJoCo cell; use --backend cell"):
        S.grid([("gripper.force", (5.0,))], "mechanical")
    with pytest.raises(ConfigError, match="set twice"):
        S.grid([SETS[0], SETS[0]], "mechanical")


def test_physical_parameters_reach_the_compiled_model():
    cell, learning = S.configs({"gripper.pad_torsion": 0.004, "gripper.force": 5.0})
    model = compose(None, cell.scene, cell.pad_friction, cell.grip_force)
    geometry = CellGeometry.read(model, CellNames.resolve(model))
    assert geometry.grip_force == pytest.approx(5.0)
    now = S.current_values()
    assert model.geom("gripper_pad_right").friction.tolist() == pytest.approx(
        [now["gripper.pad_friction"], 0.004, model.geom("gripper_pad_right").friction[2]])
    assert S.current_values(cell)["gripper.force"] == pytest.approx(5.0)
    assert now["gripper.force"] == pytest.approx(10.0) and now["gripper.pad_torsion"] == 0.007
    _, learning = S.configs({"learning.max_heuristic_tries": 7.0})
    assert learning.max_heuristic_tries == 7 and isinstance(learning.max_heuristic_tries, int)
    with pytest.raises(SceneError, match="grip_force -1"):
        compose(None, WorkcellConfig().scene, grip_force=-1.0)


def test_two_by_two_sweep_writes_and_resumes(tmp_path):
    res = S.run_sweep(RunSpec(TINY, world="mechanical", seeds=2), SETS, tmp_path, execution=QUIET)
    assert len(res.rows) == 8 and res.trials == 4 * 2 * (4 + 2) * len(TINY.objects)
    with open(tmp_path / "sweep.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert [(r["point"], r["seed"]) for r in rows] == [(str(p), str(k)) for p in range(4) for k in range(2)]
    for r in rows:
        assert float(r["gain_grade"]) == pytest.approx(float(r["learned_grade"]) - float(r["baseline_grade"]))
    md = (tmp_path / "sweep.md").read_text()
    assert md.count("\n| ") == 5 and "±" in md  # header + 4 grid points
    assert (tmp_path / "sweep.png").read_bytes()[:4] == b"\x89PNG"
    csv_before = (tmp_path / "sweep.csv").read_bytes()
    again = S.run_sweep(RunSpec(TINY, world="mechanical", seeds=2), SETS, tmp_path, execution=QUIET)
    assert again.trials == 0 and (tmp_path / "sweep.csv").read_bytes() == csv_before
    with pytest.raises(ConfigError, match="sweep.json: .* another sweep \\(seeds\\)"):
        S.run_sweep(RunSpec(TINY, world="mechanical", seeds=3), SETS, tmp_path, execution=QUIET)


def test_learning_parameter_changes_what_is_learned(tmp_path):
    sets = [("learning.store_grade", (50.0, 100.0))]
    res = S.run_sweep(RunSpec(TINY, world="mechanical", seeds=1), sets, tmp_path, execution=QUIET)
    low, high = res.rows
    assert low["examples"] > high["examples"]
    # one seed: no interval can be estimated; "± 0" would read as certainty
    md = (tmp_path / "sweep.md").read_text()
    assert "±" not in md.split("| point |", 1)[1] and "no confidence interval" in md


def test_a_grip_too_weak_for_an_object_is_refused_before_any_trial(tmp_path):
    exp = replace(experiment_config("2"), objects=("soda_can", "o1"))
    with pytest.raises(ConfigError, match=r"--set gripper.force=2: object 'o1': mass 0.45 kg is more "
                       r"than the gripper can lift: 0.41 kg \(2 pads x 2 N x friction 1 / g\)$"):
        S.run_sweep(RunSpec(exp), [("gripper.force", (10.0, 2.0))], tmp_path, execution=QUIET)
    assert not (tmp_path / "point00").exists()


def test_cli_list_and_errors(capsys, tmp_path):
    assert main(["sweep", "--list"]) == 0
    out = capsys.readouterr().out
    line = next(x for x in out.splitlines() if x.startswith("gripper.pad_torsion"))
    assert line.split()[1:3] == ["m", "0.007"]
    assert main(["sweep", "--set", "gripper.nope=1", "--out", str(tmp_path / "s")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("grasp-cell sweep: error: --set gripper.nope: unknown") and err.count("\n") == 1
    assert not (tmp_path / "s").exists()  # refused before anything was written


def test_cli_sweep_runs(capsys, tmp_path):
    code = main(["sweep", "--experiment", "1", "--backend", "mechanical", "--set",
                 "learning.store_grade=90,95", "--seeds", "2", "--iterations", "3",
                 "--baseline-iterations", "1", "--out", str(tmp_path), "--no-progress"])
    assert code == 0
    assert "| 1 | 95 |" in capsys.readouterr().out


@pytest.mark.slow
def test_cell_sweep_of_the_grip_force(tmp_path):
    exp = replace(experiment_config("2"), objects=("o1", "soda_can"), iterations=(2,), baseline_iterations=1)
    res = S.run_sweep(RunSpec(exp), [("gripper.force", (3.0, 10.0))], tmp_path, execution=QUIET)
    assert res.trials == 2 * 3 * 2
    run = (tmp_path / "point00" / "run.json").read_text()
    assert '"backend": "cell[gripper.force=3]"' in run  # the physics are part of what resumes
    weak, strong = res.rows
    assert weak["baseline_grade"] <= strong["baseline_grade"]
