"""Where an experiment's units run: the local process pool or a Ray cluster.

An :class:`Executor` runs :class:`~grasp_cell.experiments.runner.UnitJob` s and hands every
finished trial's row to the driver's ``take`` (which alone writes ``trials.csv``), returning each
unit's final policy state. Results do not depend on the executor: every trial's seeds are a
function of its coordinates (:func:`~grasp_cell.experiments.runner.trial_seed`).

- :class:`LocalExecutor`: today's spawn pool (``--workers N``); rows stream as trials end.
- ``RayExecutor`` (:mod:`grasp_cell.experiments.ray_executor`, imported only when chosen so that
  Ray stays an optional extra): one Ray task per unit, retried when its worker dies; a unit's rows
  reach the driver when it ends, in the order of the plan.
"""

from __future__ import annotations

import atexit
import importlib
import multiprocessing
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from typing import Any, Protocol

from grasp_cell.errors import ConfigError
from grasp_cell.experiments import EXECUTORS
from grasp_cell.experiments.runner import UnitJob, WorldFactory, run_jobs_locally

__all__ = ["EXECUTORS", "Executor", "LocalExecutor", "UnitStates", "make_executor"]


#: each unit's final policy state, by unit key (seed index, kind, session)
UnitStates = dict[tuple[int, str, int], dict[str, Any] | None]

RAY_MISSING = '--executor ray needs Ray: pip install -e ".[ray]"'


class Executor(Protocol):
    """Runs units of trials; see the module docstring."""

    def run(self, jobs: list[UnitJob], factory: WorldFactory, take: Callable[[dict[str, Any]], None],
            expected: Callable[[], bool]) -> UnitStates:
        """Run ``jobs``, every row to ``take``; ``expected()`` is True while rows are missing."""
        ...

    def map(self, fn: Callable[[Any], list[dict[str, Any]]], items: Sequence[Any],
            take: Callable[[dict[str, Any]], None], cleanup: Callable[[], None] | None = None) -> None:
        """Call ``fn`` (a picklable module-level function) on every item, each of its rows to
        ``take`` as items finish, in any order; ``cleanup`` frees a worker's resources at exit."""
        ...

    def __enter__(self) -> Executor:
        """Hold the executor's resources (a Ray connection) over several runs."""
        ...

    def describe(self) -> str:
        """Where the units ran, for a summary line: ``2 worker(s)``, ``Ray: 2 CPU(s)``."""
        ...

    def __exit__(self, *exc: object) -> None:
        """Release what :meth:`__enter__` took."""
        ...


@dataclass(frozen=True)
class LocalExecutor:
    """``workers`` spawned processes on this machine (1: in the driver's own process)."""

    workers: int = 1

    def run(self, jobs: list[UnitJob], factory: WorldFactory, take: Callable[[dict[str, Any]], None],
            expected: Callable[[], bool]) -> UnitStates:
        """Run ``jobs`` in the local pool (:func:`~grasp_cell.experiments.runner.run_jobs_locally`)."""
        return run_jobs_locally(jobs, factory, self.workers, take, expected)

    def map(self, fn: Callable[[Any], list[dict[str, Any]]], items: Sequence[Any],
            take: Callable[[dict[str, Any]], None], cleanup: Callable[[], None] | None = None) -> None:
        """``fn`` over ``items`` here (1 worker) or in a spawn pool (a forked renderer hangs)."""
        if self.workers == 1:
            try:
                for item in items:
                    for row in fn(item):
                        take(row)
            finally:
                if cleanup is not None:
                    cleanup()
            return
        ctx = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(max_workers=self.workers, mp_context=ctx, initializer=_at_exit,
                                 initargs=(cleanup,)) as pool:
            futures = [pool.submit(fn, item) for item in items]
            try:
                for fut in as_completed(futures):
                    for row in fut.result():
                        take(row)
            except BaseException:
                for f in futures:
                    f.cancel()
                raise

    def __enter__(self) -> LocalExecutor:
        """Nothing to hold: each run starts its own pool."""
        return self

    def describe(self) -> str:
        """``N worker(s)``."""
        return f"{self.workers} worker(s)"

    def __exit__(self, *exc: object) -> None:
        """Nothing to release."""


def _at_exit(cleanup: Callable[[], None] | None) -> None:
    # a pool worker's resources (renderers) live as long as the process: free them before it exits
    if cleanup is not None:
        atexit.register(cleanup)


def make_executor(name: str = "local", *, workers: int = 1, address: str | None = None) -> Executor:
    """The executor ``name``: ``local`` (``workers`` processes) or ``ray`` (``address``: join a
    cluster, ``auto`` or ``host:port``; None: start a local Ray instance with ``workers`` CPUs).
    Without Ray installed, ``ray`` is a one-line :class:`ConfigError` saying what to install."""
    if workers < 1:
        raise ConfigError(f"--workers {workers}: must be >= 1")
    if name == "local":
        if address is not None:
            raise ConfigError(f"--address {address}: only with --executor ray")
        return LocalExecutor(workers)
    if name == "ray":
        try:
            # imported by name so that the package never imports Ray unless it is asked for
            module = importlib.import_module("grasp_cell.experiments.ray_executor")
        except ModuleNotFoundError as exc:
            if exc.name is not None and exc.name.split(".")[0] == "ray":
                raise ConfigError(RAY_MISSING) from None
            raise
        return module.RayExecutor(workers=workers, address=address)
    raise ConfigError(f"--executor {name!r}: choose one of {', '.join(EXECUTORS)}")
