"""The Ray executor (``--executor ray``): one Ray task per unit of an experiment.

Imported only when Ray is asked for (:func:`grasp_cell.experiments.executors.make_executor`), so
Ray stays an optional extra. Each task runs one unit (:func:`~grasp_cell.experiments.units.run_unit`)
and returns its rows and the policy's final state; a Ray worker process keeps the world it built
(one compiled cell per object, bounded by ``CellWorld(max_cells=...)``) for the next units of the
same run. A task whose worker dies is retried by Ray (``max_retries``); it reruns the unit from
the rows the driver had when it was submitted, so the retried result is the same. The driver
writes a unit's rows when that unit and every unit planned before it are done: ``trials.csv``
then has the same bytes as a one-worker local run, whatever the number of Ray workers.

On a cluster (``--address``) every node needs the same grasp_cell installed (and its OpenGL
backend); a local instance's workers inherit the driver's environment (``PYTHONPATH``,
``MUJOCO_GL``, the one-thread render settings of
:func:`grasp_cell.experiments.executors.single_threaded_workers`).
"""

from __future__ import annotations

import atexit
import uuid
from collections.abc import Callable, Sequence
from typing import Any

import ray

from grasp_cell.errors import ConfigError, GraspCellError
from grasp_cell.experiments.units import UnitJob, WorldFactory, process_world, run_unit

__all__ = ["RayExecutor"]

@ray.remote(num_cpus=1)
def _run_unit_task(token: str, factory: WorldFactory, job: UnitJob) -> tuple[list[dict[str, Any]], Any]:
    rows: list[dict[str, Any]] = []
    state = run_unit(job, process_world(token, factory), rows.append)
    return rows, state


@ray.remote(num_cpus=1)
def _map_task(fn: Callable[[Any], list[dict[str, Any]]], item: Any,
              cleanup: Callable[[], None] | None) -> list[dict[str, Any]]:
    if cleanup is not None and not _CLEANUPS.get(cleanup):
        _CLEANUPS[cleanup] = True
        atexit.register(cleanup)  # the worker's resources (renderers) go when it exits
    return fn(item)


#: the cleanups this worker process registered (one registration each)
_CLEANUPS: dict[Any, bool] = {}


def _result(ref: Any) -> Any:
    """A task's result; a user error raised in the task is raised again as itself (one line),
    not as Ray's wrapper with the worker's traceback."""
    try:
        return ray.get(ref)
    except ray.exceptions.RayTaskError as exc:
        if isinstance(exc.cause, GraspCellError):
            raise exc.cause from None
        raise


class RayExecutor:
    """Units as Ray tasks, on a private local Ray instance of ``workers`` CPUs (``address`` None:
    started for this run even when another Ray instance runs on the machine) or on the cluster at
    ``address`` (``auto`` or ``host:port``). An instance the caller already
    connected (``ray.is_initialized()``) is used as it is and left running; ``with executor:``
    keeps one connection over several runs."""

    def __init__(self, workers: int = 1, address: str | None = None, max_retries: int = 3) -> None:
        self.workers, self.address, self.max_retries = workers, address, max_retries
        self._started = False

    def __enter__(self) -> RayExecutor:
        """Connect once for several runs (a sweep's grid points); :meth:`__exit__` disconnects."""
        self._started = self._connect()
        return self

    def __exit__(self, *exc: object) -> None:
        if getattr(self, "_started", False):
            ray.shutdown()
            self._started = False

    def _connect(self) -> bool:
        """Start or join Ray unless connected already; True when this call connected."""
        if ray.is_initialized():
            return False
        try:
            # No --address: a private local instance ("local"), never the cluster that
            # RAY_ADDRESS or the last `ray start` on this machine points at (Ray's default).
            ray.init(address=self.address or "local", num_cpus=None if self.address else self.workers,
                     include_dashboard=False, log_to_driver=False)
        except (ConnectionError, TimeoutError) as exc:  # an address with no cluster behind it
            first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
            raise ConfigError(f"--address {self.address}: cannot join a Ray cluster ({first})") from None
        return True

    def run(self, jobs: list[UnitJob], factory: WorldFactory, take: Callable[[dict[str, Any]], None],
            expected: Callable[[], bool]) -> dict[tuple[int, str, int], Any]:
        """Run ``jobs`` as tasks; each unit's rows go to ``take`` in plan order (module doc)."""
        started = self._connect()
        pending: dict[Any, int] = {}
        try:
            factory_ref = ray.put(factory)
            token = uuid.uuid4().hex
            task = _run_unit_task.options(max_retries=self.max_retries)
            pending = {task.remote(token, factory_ref, job): i for i, job in enumerate(jobs)}
            return self._collect(jobs, pending, take)
        finally:
            for ref in pending:  # on an error or Ctrl-C: resume redoes the units not written
                ray.cancel(ref, force=True)
            if started:
                ray.shutdown()

    def map(self, fn: Callable[[Any], list[dict[str, Any]]], items: Sequence[Any],
            take: Callable[[dict[str, Any]], None], cleanup: Callable[[], None] | None = None) -> None:
        """``fn`` over ``items`` as Ray tasks (retried when a worker dies); rows to ``take`` as
        tasks finish."""
        started = self._connect()
        pending: list[Any] = []
        try:
            fn_ref, cleanup_ref = ray.put(fn), ray.put(cleanup)
            task = _map_task.options(max_retries=self.max_retries)
            pending = [task.remote(fn_ref, item, cleanup_ref) for item in items]
            while pending:
                ready, pending = ray.wait(pending, num_returns=1)
                for row in _result(ready[0]):
                    take(row)
        finally:
            for ref in pending:
                ray.cancel(ref, force=True)
            if started:
                ray.shutdown()

    @staticmethod
    def _collect(jobs: list[UnitJob], pending: dict[Any, int],
                 take: Callable[[dict[str, Any]], None]) -> dict[tuple[int, str, int], Any]:
        """Wait for the tasks; release finished units to ``take`` in plan order."""
        states: dict[tuple[int, str, int], Any] = {}
        finished: dict[int, tuple[list[dict[str, Any]], Any]] = {}
        released = 0
        while pending:
            ready, _ = ray.wait(list(pending), num_returns=1)
            for ref in ready:
                finished[pending.pop(ref)] = _result(ref)
            while released in finished:
                rows, state = finished.pop(released)
                for row in rows:
                    take(row)
                states[jobs[released].unit.key] = state
                released += 1
        return states
