"""Tests of grasp_cell.experiments.executors: the local executor is today's pool, ``--executor ray``
without Ray is a one-line error, and (with Ray installed) a local Ray instance of 2 CPUs gives the
local executor's bytes, also when a worker dies mid-unit and when a killed driver resumes."""

from __future__ import annotations

import functools
import os
import subprocess
import sys
from dataclasses import replace

import pytest
from _ray_helpers import foreign_ray_cluster
from _runs import run as run_kw

from grasp_cell.config import ExperimentConfig, LearningConfig
from grasp_cell.errors import ConfigError
from grasp_cell.experiments.executors import RAY_MISSING, LocalExecutor, make_executor
from grasp_cell.experiments.registry import experiment_config
from grasp_cell.experiments.units import UnitJob, longest_first, plan_units
from grasp_cell.study.world import MechanicalWorld

try:
    import ray
except ImportError:  # the [ray] extra is not installed
    ray = None

needs_ray = pytest.mark.skipif(ray is None, reason='Ray is not installed (pip install -e ".[ray]")')

#: a tiny Experiment 1 on the mechanical model: 2 seeds x (2 sessions + baseline) = 6 units
TINY = replace(experiment_config("1", "mechanical"), iterations=(4, 3), baseline_iterations=2)
OUTPUTS = ("trials.csv", "summary.json", "memory.json", "table2.csv")


def run(exp: ExperimentConfig, out, executor=None, world=MechanicalWorld, seeds=2):
    return run_kw(exp, world, out, seeds=seeds, progress=False, figures=False,
                            executor=executor)


def same_bytes(a, b, names=OUTPUTS):
    for name in names:
        assert (a / name).read_bytes() == (b / name).read_bytes(), name


@pytest.fixture(scope="module")
def local_tiny(tmp_path_factory):
    out = tmp_path_factory.mktemp("local")
    run(TINY, out)
    return out


#: TINY's units in its plan's order, and longest first (most trials; ties in plan order)
PLAN = [(0, "learn", 0), (0, "learn", 1), (1, "learn", 0), (1, "learn", 1), (0, "baseline", 0), (1, "baseline", 0)]
LONGEST_FIRST = [(0, "learn", 0), (1, "learn", 0), (0, "learn", 1), (1, "learn", 1), (0, "baseline", 0),
                 (1, "baseline", 0)]


def test_local_executor_is_the_pool(tmp_path, local_tiny, monkeypatch):
    # LocalExecutor(2) must run its units in a pool of 2 spawned workers (not in the driver),
    # hand them over longest first, and give the bytes of the in-process run: comparing
    # LocalExecutor(1) with the default would compare one code path with itself
    from grasp_cell.experiments import executors

    seen, submitted = [], []

    class SpyPool(executors.ProcessPoolExecutor):
        def __init__(self, *args, **kwargs):
            seen.append(kwargs.get("max_workers"))
            super().__init__(*args, **kwargs)

        def submit(self, fn, /, *args, **kwargs):
            submitted.append(args[-1].unit.key)  # the UnitJob
            return super().submit(fn, *args, **kwargs)

    monkeypatch.setattr(executors, "ProcessPoolExecutor", SpyPool)
    run(TINY, tmp_path, LocalExecutor(2))
    assert seen == [2]
    assert submitted == LONGEST_FIRST
    # rows arrive as trials end, in any order, and are written in the plan's order
    same_bytes(local_tiny, tmp_path)
    rows = (tmp_path / "trials.csv").read_text().splitlines()
    assert {r.split(",")[0] for r in rows[1:]} == {"0", "1"}, "both seeds ran"


def test_units_are_taken_longest_first():
    exp = replace(TINY, iterations=(4, 3), baseline_iterations=5)
    jobs = [UnitJob(u, exp, 0, LearningConfig(), ()) for u in plan_units(exp, 2)]
    assert [j.unit.key for j in jobs] == PLAN
    sizes = {j.unit.key: j.trials_left for j in jobs}
    assert sizes[(0, "learn", 0)] == 4 * len(exp.objects)
    order = [j.unit.key for j in longest_first(jobs)]
    assert order == [(0, "baseline", 0), (1, "baseline", 0), (0, "learn", 0), (1, "learn", 0), (0, "learn", 1),
                     (1, "learn", 1)]
    # a resumed unit counts the trials it has left: 1 of its 5 iterations done, 4 left (ties: plan order)
    row = {"iteration": 0, "position": 0}
    done = replace(jobs[4], done=(row,) * len(exp.objects))
    resumed = [j.unit.key for j in longest_first([*jobs[:4], done, jobs[5]])]
    assert resumed[0] == (1, "baseline", 0) and resumed.index((0, "baseline", 0)) == 3


def test_bad_executor_options():
    with pytest.raises(ConfigError, match="--executor 'dask'"):
        make_executor("dask")
    with pytest.raises(ConfigError, match="--address auto: only with --executor ray"):
        make_executor("local", address="auto")
    with pytest.raises(ConfigError, match="--workers 0"):
        make_executor("ray", workers=0)


def test_missing_ray_is_one_line(monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray now fails as if not installed
    monkeypatch.delitem(sys.modules, "grasp_cell.experiments.ray_executor", raising=False)
    with pytest.raises(ConfigError) as exc:
        make_executor("ray", workers=2)
    assert str(exc.value) == RAY_MISSING and "\n" not in RAY_MISSING


def test_cli_missing_ray(monkeypatch, capsys, tmp_path):
    from grasp_cell.cli import main

    monkeypatch.setitem(sys.modules, "ray", None)
    monkeypatch.delitem(sys.modules, "grasp_cell.experiments.ray_executor", raising=False)
    code = main(["experiment", "1", "--backend", "mechanical", "--executor", "ray",
                 "--out", str(tmp_path / "x"), "--no-progress"])
    assert code == 2
    assert capsys.readouterr().err.strip() == f"grasp-cell experiment 1: error: {RAY_MISSING}"
    assert not (tmp_path / "x" / "trials.csv").exists()


# ---- with Ray ---------------------------------------------------------------------------------


class DyingWorld:
    """The mechanical model in a process that crashes (``os._exit``, as a killed worker does)
    after its first trial, once per marker file: the first process to get there creates it."""

    def __init__(self, marker: str) -> None:
        self.world, self.marker, self.trials = MechanicalWorld(), marker, 0

    def observe(self, object_name, rng):
        return self.world.observe(object_name, rng)

    def close(self):
        self.world.close()

    def act(self, obs, proposal):
        record = self.world.act(obs, proposal)
        self.trials += 1
        if self.trials == 1:
            try:
                open(self.marker, "x").close()
            except FileExistsError:
                return record
            os._exit(1)  # a crash, not an exception: Ray sees the worker die and retries
        return record


@pytest.fixture(scope="module")
def ray_instance(tmp_path_factory):
    """One private local Ray instance of 2 CPUs for the module, started while a foreign one (1 CPU)
    runs on the machine and ``RAY_ADDRESS`` names it; its workers unpickle this module's
    DyingWorld by value (they cannot import the tests)."""
    if ray is None:
        pytest.skip('Ray is not installed (pip install -e ".[ray]")')
    mp = pytest.MonkeyPatch()
    with foreign_ray_cluster(cpus=1) as foreign:
        mp.setenv("RAY_ADDRESS", foreign)
        ray.cloudpickle.register_pickle_by_value(sys.modules[__name__])
        ray.init(address="local", num_cpus=2, include_dashboard=False, log_to_driver=False)
        try:
            assert ray.cluster_resources()["CPU"] == 2  # ours, not the foreign 1-CPU cluster
            yield tmp_path_factory.mktemp("kill") / "killed"
        finally:
            ray.shutdown()
            ray.cloudpickle.unregister_pickle_by_value(sys.modules[__name__])
            mp.undo()


@needs_ray
def test_ray_equals_local_bytes(tmp_path, local_tiny, ray_instance, monkeypatch):
    from grasp_cell.experiments import ray_executor

    submitted = []
    task = ray_executor._run_unit_task

    class SpyTask:  # records the order the units' tasks are submitted in
        def options(self, **kw):
            options = task.options(**kw)

            class Submit:
                @staticmethod
                def remote(token, factory, job):
                    submitted.append(job.unit.key)
                    return options.remote(token, factory, job)

            return Submit

    monkeypatch.setattr(ray_executor, "_run_unit_task", SpyTask())
    run(TINY, tmp_path, make_executor("ray", workers=2))
    assert submitted == LONGEST_FIRST
    same_bytes(local_tiny, tmp_path)
    assert ray.is_initialized()  # an instance the caller started is left running


@needs_ray
def test_killed_worker_is_retried(tmp_path, local_tiny, ray_instance):
    run(TINY, tmp_path, make_executor("ray", workers=2), world=functools.partial(DyingWorld, str(ray_instance)))
    assert ray_instance.exists(), "no worker was killed"
    same_bytes(local_tiny, tmp_path)


@needs_ray
def test_killed_driver_resumes_on_ray(tmp_path, local_tiny, ray_instance):
    lines = (local_tiny / "trials.csv").read_bytes().splitlines(keepends=True)
    tmp_path.mkdir(exist_ok=True)
    (tmp_path / "run.json").write_bytes((local_tiny / "run.json").read_bytes())
    # what a driver killed during its 24th write leaves: 23 rows and a torn line
    (tmp_path / "trials.csv").write_bytes(b"".join(lines[:24]) + lines[24][:9])
    res = run(TINY, tmp_path, make_executor("ray", workers=2))
    assert res.trials == len(lines) - 24
    same_bytes(local_tiny, tmp_path)


@needs_ray
def test_ray_cell_run_equals_local(tmp_path, ray_instance):
    from grasp_cell.cell.control import CellWorld

    exp = ExperimentConfig(name="tiny-cell", objects=("o1", "o3"), iterations=(2,),
                           baseline_iterations=1, random_order=True)
    run(exp, tmp_path / "local", world=CellWorld, seeds=1)
    run(exp, tmp_path / "ray", make_executor("ray", workers=2), world=CellWorld, seeds=1)
    same_bytes(tmp_path / "local", tmp_path / "ray", ("trials.csv", "summary.json", "memory.json"))


@needs_ray
def test_ray_sweep_equals_local(tmp_path, ray_instance):
    from grasp_cell.experiments.spec import Execution, RunSpec
    from grasp_cell.experiments.sweep import run_sweep

    sets = [("learning.store_grade", (90.0, 95.0)), ("learning.portion_trials", (5.0, 10.0))]
    exp = replace(TINY, iterations=(3,), baseline_iterations=1)
    spec = RunSpec(exp, world="mechanical", seeds=2)
    run_sweep(spec, sets, tmp_path / "local", execution=Execution(progress=False))
    run_sweep(spec, sets, tmp_path / "ray", execution=Execution(progress=False),
              executor=make_executor("ray", workers=2))
    same_bytes(tmp_path / "local", tmp_path / "ray", ("sweep.csv", "sweep.md"))
    for p in range(4):
        same_bytes(tmp_path / "local" / f"point{p:02d}", tmp_path / "ray" / f"point{p:02d}",
                   ("trials.csv", "summary.json"))


def test_ray_is_imported_only_when_chosen():

    code = ("import sys, grasp_cell.cli, grasp_cell.experiments.sweep, grasp_cell.report.reproduce; "
            "grasp_cell.cli.build_parser(); print('ray' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


@needs_ray
def test_user_error_in_a_task_is_one_line(tmp_path, ray_instance):
    from grasp_cell.cell.control import CellWorld

    exp = ExperimentConfig(name="bad", objects=("no_such_object",), iterations=(1,), baseline_iterations=0,
                           random_order=False)
    with pytest.raises(ConfigError, match="unknown object 'no_such_object'") as exc:
        run(exp, tmp_path, make_executor("ray", workers=2), world=CellWorld, seeds=1)
    assert type(exc.value) is ConfigError and "\n" not in str(exc.value)


@needs_ray
def test_physics_study_on_ray_equals_local(tmp_path, ray_instance):
    from grasp_cell.benchmarks import physics
    from grasp_cell.cell.objects.sets import refs_for_names
    from grasp_cell.config import PhysicsStudyConfig
    from grasp_cell.experiments.spec import Execution, RunSpec

    refs = refs_for_names(["o2", "soda_can"])
    cfg = PhysicsStudyConfig(grasps=2, table1_grasps=0, strategies=("s5",), chunk=1)
    quiet, spec = Execution(progress=False), RunSpec(objects=refs)
    local = physics.run_physics(spec, tmp_path / "local", cfg, quiet)
    on_ray = physics.run_physics(spec, tmp_path / "ray", cfg, quiet, executor=make_executor("ray", workers=2))
    assert on_ray.ran == local.ran == 4
    assert physics.read_grasps(on_ray.grasps_csv) == physics.read_grasps(local.grasps_csv)
