"""Every run command against the axes a user turns: the executor and the number of workers (results
must not depend on them: 1 local worker, 2, Ray), realism and the kind of object set (each must run
to the end). Small sizes: the mechanical model for the executor axis, a tiny cell run for realism x
object set. The warp engine's path to the end of its command: tests/test_batch.py."""

from __future__ import annotations

from pathlib import Path

import pytest

from grasp_cell.cli import main

#: (name, arguments) of each run command at small sizes on the mechanical model
MECHANICAL = [
    ("experiment", ["experiment", "1", "--backend", "mechanical", "--sessions", "2", "--iterations", "3",
                    "--baseline-iterations", "1", "--seeds", "2"]),
    ("compare", ["compare", "1", "--backend", "mechanical", "--iterations", "3", "--seeds", "2",
                 "--policies", "learner,heuristic"]),
    ("sweep", ["sweep", "--experiment", "1", "--backend", "mechanical", "--iterations", "3",
               "--baseline-iterations", "1", "--seeds", "2", "--set", "learning.store_grade=90,95"]),
    ("generalize", ["generalize", "--backend", "mechanical", "--train", "cone00,cone01", "--test", "cone15",
                    "--train-iterations", "2", "--test-iterations", "1", "--seeds", "2", "--policies", "learner"]),
]


def _result_files(out: Path) -> dict[str, bytes]:
    """Every trials.csv and table of a run folder (not run.json/reproduce.json: they record how it
    ran, and timings)."""
    keep = {"trials.csv", "summary.json", "memory.json", "table2.csv", "sweep.csv", "comparison.csv",
            "generalize.csv", "generalize.json"}
    return {str(p.relative_to(out)): p.read_bytes() for p in sorted(out.rglob("*")) if p.name in keep}


@pytest.mark.parametrize(("name", "args"), MECHANICAL, ids=[m[0] for m in MECHANICAL])
def test_one_worker_and_two_give_the_same_bytes(name, args, tmp_path, capsys):
    outs = {}
    for workers in ("1", "2"):
        out = tmp_path / f"w{workers}"
        assert main([*args, "--workers", workers, "--out", str(out), "--no-progress"]) == 0, capsys.readouterr().err
        outs[workers] = _result_files(out)
    assert outs["1"] and outs["1"] == outs["2"], name


#: (name, arguments) of the commands that run on the cell only, at the smallest sizes
CELL_ONLY = [
    ("study-physics", ["study", "physics", "--objects", "experiment1", "--grasps", "4", "--table1-grasps", "1"]),
    ("bandit", ["bandit", "--experiment", "1", "--iterations", "1", "--seeds", "2", "--object-indices", "0"]),
]


@pytest.mark.slow
@pytest.mark.parametrize(("name", "args"), CELL_ONLY, ids=[m[0] for m in CELL_ONLY])
def test_cell_only_commands_give_the_same_bytes_on_one_worker_and_two(name, args, tmp_path, capsys):
    outs = {}
    for workers in ("1", "2"):
        out = tmp_path / f"w{workers}"
        assert main([*args, "--workers", workers, "--out", str(out), "--no-progress"]) == 0, capsys.readouterr().err
        outs[workers] = {str(p.relative_to(out)): p.read_bytes() for p in sorted(out.rglob("*.csv"))}
    assert outs["1"] and outs["1"] == outs["2"], name


@pytest.fixture(scope="module")
def ray_local():
    """One private local Ray instance (2 CPUs) for the module; the commands' Ray executor uses an
    instance its caller started."""
    ray = pytest.importorskip("ray", reason='Ray is not installed (pip install -e ".[ray]")')
    ray.init(address="local", num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        yield ray
    finally:
        ray.shutdown()


@pytest.mark.slow
@pytest.mark.parametrize(("name", "args"), MECHANICAL, ids=[m[0] for m in MECHANICAL])
def test_ray_gives_one_local_workers_bytes(name, args, tmp_path, capsys, ray_local):
    outs = {}
    for how in (["--workers", "1"], ["--executor", "ray", "--workers", "2"]):
        out = tmp_path / how[-1]
        assert main([*args, *how, "--out", str(out), "--no-progress"]) == 0, capsys.readouterr().err
        outs[how[1]] = _result_files(out)
    assert outs["1"] and outs["1"] == outs["ray"], name


def _toml_set(tmp_path: Path) -> Path:
    """An object-set file of a registry object and a mesh of one's own (a 50 x 40 x 30 mm brick)."""
    import trimesh  # noqa: PLC0415

    trimesh.creation.box(extents=(0.05, 0.04, 0.03)).export(tmp_path / "brick.stl")
    path = tmp_path / "two.toml"
    path.write_text('[[objects]]\nname = "o2"\n\n[[objects]]\nmesh = "brick.stl"\nmass = 0.1\n', encoding="utf-8")
    return path


def _cell_runs(objects: str) -> dict[str, list[str]]:
    return {
        "experiment": ["experiment", "2", "--objects", objects, "--iterations", "1", "--baseline-iterations", "1"],
        "compare": ["compare", "2", "--iterations", "1", "--policies", "learner,s5", "--backend", "cell"],
        "generalize": ["generalize", "--train", objects, "--test", "random-test", "--test-objects", "1",
                       "--train-iterations", "1", "--test-iterations", "1", "--seeds", "1", "--policies", "learner"],
    }


@pytest.mark.slow
@pytest.mark.parametrize("realism", ["clean", "paper"])
@pytest.mark.parametrize("objects", ["registry", "toml"])
@pytest.mark.parametrize("command", ["experiment", "generalize"])
def test_cell_commands_run_under_each_profile_and_set(command, realism, objects, tmp_path, capsys):
    given = "basic" if objects == "registry" else str(_toml_set(tmp_path))
    argv = [*_cell_runs(given)[command], "--realism", realism, "--seeds", "1", "--out", str(tmp_path / "o"),
            "--no-progress"]
    assert main(argv) == 0, capsys.readouterr().err
    assert list((tmp_path / "o").rglob("trials.csv"))


@pytest.mark.slow
@pytest.mark.smoke
def test_a_cell_comparison_under_the_paper_profile_runs_to_the_end(tmp_path, capsys):
    argv = [*_cell_runs("basic")["compare"], "--realism", "paper", "--seeds", "1", "--out", str(tmp_path / "c"),
            "--no-progress"]
    assert main(argv) == 0, capsys.readouterr().err
    assert (tmp_path / "c" / "comparison.md").is_file()
