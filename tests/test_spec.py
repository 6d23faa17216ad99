"""Tests of grasp_cell.experiments.spec: a run as one value, checked once, with the same one-line
error for a bad combination from every command."""

from __future__ import annotations

import json
from dataclasses import replace

import pytest

from grasp_cell.cli import main
from grasp_cell.config import BatchConfig, WorkcellConfig
from grasp_cell.errors import ConfigError
from grasp_cell.experiments.registry import experiment_config
from grasp_cell.experiments.runner import run_experiment
from grasp_cell.experiments.spec import EXCLUSIONS, Execution, RunSpec, available_cores

EXP = replace(experiment_config("1", "mechanical"), iterations=(2,), baseline_iterations=1)


def _paper():
    from grasp_cell.cell.camera.realism import load_profile

    return load_profile("paper")


#: one (spec, execution) per exclusion, in the table's order, that holds both of its settings
CASES = [
    (RunSpec(EXP, world="mechanical", engine="warp"), Execution()),
    (RunSpec(experiment_config("1"), engine="warp", realism="paper"), Execution()),
    (RunSpec(experiment_config("1"), engine="warp"), Execution(max_cells=2)),
    (RunSpec(experiment_config("1"), engine="warp"), Execution(workers=2)),
    (RunSpec(experiment_config("1")), Execution(executor="lockstep")),
    (RunSpec(experiment_config("1"), batch=BatchConfig(worlds=4)), Execution()),
    (RunSpec(EXP, world="mechanical", realism="paper"), Execution()),
    (RunSpec(EXP, world="mechanical"), Execution(max_cells=3)),
    (RunSpec(EXP, world="mechanical", cell=WorkcellConfig(grip_force=5.0)), Execution()),
    (RunSpec(EXP, world="mechanical"), Execution(address="127.0.0.1:1")),
]


def _real(spec: RunSpec) -> RunSpec:
    return spec.replace(realism=_paper()) if spec.realism == "paper" else spec


def test_every_exclusion_is_refused_with_its_one_line():
    assert len(CASES) == len(EXCLUSIONS)
    for (spec, execution), rule in zip(CASES, EXCLUSIONS, strict=True):
        with pytest.raises(ConfigError) as exc:
            _real(spec).check(execution)
        assert str(exc.value) == f"{rule.first} with {rule.second}: {rule.why}"
        assert "\n" not in str(exc.value)
    # the same settings one at a time combine with the defaults
    RunSpec(experiment_config("1"), engine="warp").check()
    RunSpec(experiment_config("1"), realism=_paper()).check(Execution(workers=2, max_cells=2))
    RunSpec(EXP, world="mechanical").check(Execution(workers=2, executor="ray"))


def test_clean_realism_is_no_realism_and_bad_values_are_one_line():
    from grasp_cell.cell.camera.realism import load_profile

    assert RunSpec(EXP, world="mechanical", realism=load_profile("clean")).check().realism is None
    with pytest.raises(ConfigError, match="--seeds 0"):
        RunSpec(EXP, seeds=0).check()
    with pytest.raises(ConfigError, match="--backend 'gpu'"):
        RunSpec(EXP, world="gpu").check()
    with pytest.raises(ConfigError, match="--executor 'dask'"):
        RunSpec(EXP).check(Execution(executor="dask"))
    with pytest.raises(ConfigError, match="--max-cells 0"):
        RunSpec(EXP).check(Execution(max_cells=0))


@pytest.mark.parametrize("command", [
    ["experiment", "1"],
    ["compare", "1"],
    ["generalize", "--train", "experiment2", "--test", "held-out-cones"],
    ["reproduce"],
    ["sweep", "--set", "learning.store_grade=90,95"],
])
def test_every_command_refuses_a_combination_with_the_same_line(command, tmp_path, capsys):
    out = tmp_path / "out"
    code = main([*command, "--backend", "mechanical", "--realism", "paper", "--out", str(out), "--no-progress"])
    err = capsys.readouterr().err.strip().splitlines()
    rule = next(r for r in EXCLUSIONS if (r.first, r.second) == ("--backend mechanical", "--realism"))
    assert code == 2 and len(err) == 1 and err[0].endswith(f"{rule.first} with {rule.second}: {rule.why}")
    assert not out.exists()  # refused before anything was written


def test_warp_options_without_the_warp_engine_are_refused(tmp_path, capsys):
    for flag in (["--worlds", "4"], ["--device", "cuda"], ["--renderer", "mujoco"]):
        code = main(["experiment", "1", *flag, "--out", str(tmp_path / "x"), "--no-progress"])
        assert code == 2 and "--engine mujoco with --worlds / --device / --renderer" in capsys.readouterr().err


def test_run_json_is_the_spec_and_a_resume_with_another_is_refused(tmp_path):
    spec = RunSpec(EXP, world="mechanical", seeds=2, run_seed=3)
    run_experiment(spec, tmp_path, execution=Execution(progress=False), figures=False)
    written = json.loads((tmp_path / "run.json").read_text())
    assert {k: written[k] for k in ("seeds", "run_seed", "baseline", "backend")} == {
        "seeds": 2, "run_seed": 3, "baseline": True, "backend": "mechanical"}
    assert written == json.loads(json.dumps(spec.params(written["objects"])))
    # how it runs is not part of it: more workers resume the same run
    again = run_experiment(spec, tmp_path, execution=Execution(workers=2, progress=False), figures=False)
    assert again.trials == 0
    with pytest.raises(ConfigError, match=r"holds a run with other parameters \(run_seed\)"):
        run_experiment(spec.replace(run_seed=4), tmp_path, execution=Execution(progress=False))


def test_backend_label_names_engine_and_variant():
    assert RunSpec(EXP).backend == "cell"
    assert RunSpec(EXP, engine="warp").backend == "cell+warp"
    assert RunSpec(EXP, variant="gripper.force=3").backend == "cell[gripper.force=3]"


def test_workers_default_to_every_core(tmp_path, capsys):
    from grasp_cell.cli import _executor, build_parser

    args = build_parser().parse_args(["experiment", "1"])
    assert args.workers is None and _executor.execution_from_args(args).workers == available_cores()
    args = build_parser().parse_args(["experiment", "1", "--engine", "warp"])
    assert _executor.execution_from_args(args).workers == 1
