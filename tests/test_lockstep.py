"""Tests of grasp_cell.experiments.lockstep: units in lock-step on a batch world give the local
executor's bytes, really batch (several units per call), and refuse a world that cannot batch."""

from __future__ import annotations

from dataclasses import replace

import pytest
from _runs import PoolBatchWorld
from _runs import run as run_kw

from grasp_cell.errors import ConfigError
from grasp_cell.experiments.lockstep import LockstepExecutor
from grasp_cell.experiments.registry import experiment_config
from grasp_cell.study.world import MechanicalWorld

#: 2 seeds x (2 sessions + baseline) = 6 units of unequal length
TINY = replace(experiment_config("1", "mechanical"), iterations=(4, 3), baseline_iterations=2)
OUTPUTS = ("trials.csv", "summary.json", "memory.json", "table2.csv")
CALLS: list[tuple[str, int]] = []


class BatchedMechanical(PoolBatchWorld):
    """The batch world's calls on one mechanical model per pending trial, logging the batch sizes."""

    def __init__(self):
        super().__init__(MechanicalWorld, CALLS)


def run(out, executor=None, world=MechanicalWorld):
    return run_kw(TINY, world, out, seeds=2, progress=False, figures=False, executor=executor)


@pytest.mark.parametrize("worlds", [1, 4, 8])
def test_lockstep_gives_the_local_bytes(tmp_path, worlds):
    run(tmp_path / "local")
    CALLS.clear()
    res = run(tmp_path / "lock", LockstepExecutor(worlds), BatchedMechanical)
    for name in OUTPUTS:
        assert (tmp_path / "local" / name).read_bytes() == (tmp_path / "lock" / name).read_bytes(), name
    assert res.trials == (2 * (4 + 3 + 2)) * len(TINY.objects)
    sizes = [n for _, n in CALLS]
    assert max(sizes) == min(worlds, 6)  # units really share calls
    assert sum(n for k, n in CALLS if k == "act") == res.trials


def test_lockstep_needs_a_batch_world(tmp_path):
    with pytest.raises(ConfigError, match="batch world"):
        run(tmp_path, LockstepExecutor(2), MechanicalWorld)
    with pytest.raises(ConfigError, match="--worlds 0"):
        run(tmp_path / "b", LockstepExecutor(0), BatchedMechanical)


class Failing(BatchedMechanical):
    def act_many(self, pairs):
        raise ConfigError("broken world")


def test_lockstep_error_reaches_the_driver(tmp_path):
    with pytest.raises(ConfigError, match="broken world"):
        run(tmp_path, LockstepExecutor(3), Failing)
