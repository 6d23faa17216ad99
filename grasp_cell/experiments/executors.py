"""Where an experiment's units run: the local process pool or a Ray cluster.

An :class:`Executor` runs :class:`~grasp_cell.experiments.units.UnitJob` s and hands every
finished trial's row to the driver's ``take`` as it arrives, in any order (the driver alone writes
``trials.csv``, in the plan's order: :class:`~grasp_cell.experiments.units.PlanOrder`), returning
each unit's final policy state.
Results do not depend on the executor: every trial's seeds are a function of its coordinates
(:func:`~grasp_cell.experiments.units.trial_seed`).

- :class:`LocalExecutor`: the spawn pool (``--workers N``); units are taken longest first
  (:func:`~grasp_cell.experiments.units.longest_first`), rows reach the driver as trials end.
- ``RayExecutor`` (:mod:`grasp_cell.experiments.ray_executor`, imported only when chosen so that
  Ray stays an optional extra): one Ray task per unit, retried when its worker dies; a unit's rows
  reach the driver when it ends; the tasks are submitted longest first.
"""

from __future__ import annotations

import atexit
import contextlib
import importlib
import multiprocessing
import os
import queue as queue_mod
import uuid
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, as_completed, wait
from typing import Any, Protocol

from grasp_cell._gl import DEFAULT_LP_THREADS
from grasp_cell.errors import ConfigError
from grasp_cell.experiments import EXECUTORS
from grasp_cell.experiments.units import (
    UnitJob,
    WorldFactory,
    close_world,
    longest_first,
    map_here,
    process_world,
    run_unit,
)
from grasp_cell.registry import Registry

__all__ = ["EXECUTORS", "WORKER_THREAD_VARS", "Executor", "LocalExecutor", "UnitStates", "make_executor",
           "map_here", "single_threaded_workers"]


#: each unit's final policy state, by unit key (seed index, kind, session)
UnitStates = dict[tuple[int, str, int], dict[str, Any] | None]

RAY_MISSING = '--executor ray needs Ray: pip install -e ".[ray]"'


class Executor(Protocol):
    """Runs units of trials; see the module docstring."""

    def run(self, jobs: list[UnitJob], factory: WorldFactory, take: Callable[[dict[str, Any]], None],
            expected: Callable[[], bool]) -> UnitStates:
        """Run ``jobs``, every row to ``take`` as it arrives (any order); ``expected()`` is True
        while rows are missing."""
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


class LocalExecutor:
    """``workers`` spawned processes on this machine (1: in the driver's own process).

    While it is entered (``with executor:``) one pool serves every run: a command that makes
    several runs (reproduce's parts, a comparison's policies, a sweep's points) spawns its workers
    once, and each worker keeps the world of the run it served last. Outside ``with``, a run makes
    a pool of its own."""

    def __init__(self, workers: int = 1) -> None:
        self.workers = workers
        self._pool: ProcessPoolExecutor | None = None
        self._rows: Any = None
        self._held = 0

    def __repr__(self) -> str:
        return f"LocalExecutor(workers={self.workers})"

    def run(self, jobs: list[UnitJob], factory: WorldFactory, take: Callable[[dict[str, Any]], None],
            expected: Callable[[], bool]) -> UnitStates:
        """Every job's final policy state; rows go to ``take`` as trials end."""
        states: UnitStates = {}
        if self.workers == 1:
            world = factory()
            try:
                for job in jobs:
                    states[job.unit.key] = run_unit(job, world, take)
            finally:
                close_world(world)
            return states
        if self._pool is None:  # not entered: a pool for this run only
            with self:
                return self.run(jobs, factory, take, expected)
        pool, rows_q = self._pool, self._rows
        token = uuid.uuid4().hex
        # the pool starts them in the order submitted: the longest first (the driver writes the plan's order)
        pending = {pool.submit(_unit_worker_run, token, factory, j) for j in longest_first(jobs)}
        try:
            while pending:
                _drain(rows_q, take, timeout=0.2)
                finished, pending = wait(pending, timeout=0, return_when=FIRST_COMPLETED)
                for fut in finished:
                    key, state = fut.result()
                    states[key] = state
            # Rows put just before a worker returned may still be in the pipe.
            while expected():
                if not _drain(rows_q, take, timeout=5.0):
                    break
        except BaseException:
            # On an error or Ctrl-C do not wait for the queued units (resume redoes them), and
            # never hand this run's late rows to the next one: the pool and its queue go.
            for fut in pending:
                fut.cancel()
            self._close_pool()
            raise
        return states

    def _close_pool(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
        self._pool = self._rows = None

    def map(self, fn: Callable[[Any], list[dict[str, Any]]], items: Sequence[Any],
            take: Callable[[dict[str, Any]], None], cleanup: Callable[[], None] | None = None) -> None:
        """``fn`` over ``items`` here (1 worker) or in a spawn pool (a forked renderer hangs)."""
        if self.workers == 1:
            map_here(fn, items, take, cleanup)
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
        """Start the worker pool (more than one worker) that the runs until :meth:`__exit__` share."""
        self._held += 1
        if self.workers > 1 and self._pool is None:
            ctx = multiprocessing.get_context("spawn")  # a renderer in a forked process hangs
            self._rows = ctx.Queue()
            self._pool = ProcessPoolExecutor(max_workers=self.workers, mp_context=ctx,
                                             initializer=_unit_worker_init, initargs=(self._rows,))
        return self

    def describe(self) -> str:
        """``N worker(s)``."""
        return f"{self.workers} worker(s)"

    def __exit__(self, *exc: object) -> None:
        """Stop the pool when the outermost ``with`` ends (its workers close their worlds)."""
        self._held -= 1
        if self._held <= 0:
            self._held = 0
            self._close_pool()


#: the row queue of this pool worker process (set by its initializer)
_ROWS: dict[str, Any] = {}


def _unit_worker_init(rows: Any) -> None:
    _ROWS["queue"] = rows


def _unit_worker_run(token: str, factory: WorldFactory, job: UnitJob
                     ) -> tuple[tuple[int, str, int], dict[str, Any] | None]:
    # one world (one set of renderers) per worker process for the whole run
    state = run_unit(job, process_world(token, factory), _ROWS["queue"].put)
    return job.unit.key, state


def _drain(q: Any, take: Callable[[dict[str, Any]], None], timeout: float) -> bool:
    """Write every queued row; False when nothing arrived within ``timeout``."""
    got = False
    try:
        row = q.get(timeout=timeout)
        while True:
            take(row)
            got = True
            row = q.get_nowait()
    except queue_mod.Empty:
        return got


def _at_exit(cleanup: Callable[[], None] | None) -> None:
    # a pool worker's resources (renderers) live as long as the process: free them before it exits
    if cleanup is not None:
        atexit.register(cleanup)


def _local(workers: int, address: str | None) -> Executor:
    if address is not None:
        raise ConfigError(f"--address {address}: only with --executor ray")
    return LocalExecutor(workers)


def _ray(workers: int, address: str | None) -> Executor:
    try:
        # imported by name so that the package never imports Ray unless it is asked for
        module = importlib.import_module("grasp_cell.experiments.ray_executor")
    except ModuleNotFoundError as exc:
        if exc.name is not None and exc.name.split(".")[0] == "ray":
            raise ConfigError(RAY_MISSING) from None
        raise
    return module.RayExecutor(workers=workers, address=address)


def _lockstep(workers: int, address: str | None) -> Executor:
    if address is not None:
        raise ConfigError(f"--address {address}: only with --executor ray")
    from grasp_cell.experiments.lockstep import LockstepExecutor  # noqa: PLC0415 (lockstep imports this module)

    return LockstepExecutor(workers)


#: the builder of each executor of :data:`~grasp_cell.experiments.EXECUTORS`
_BUILDERS: Registry[Callable[[int, str | None], Executor]] = Registry(
    EXECUTORS.what, {"local": _local, "ray": _ray, "lockstep": _lockstep})


def make_executor(name: str = "local", *, workers: int = 1, address: str | None = None) -> Executor:
    """The executor ``name``: ``local`` (``workers`` processes), ``ray`` (``address``: join a
    cluster, ``auto`` or ``host:port``; None: start a local Ray instance with ``workers`` CPUs) or
    ``lockstep`` (``workers`` units side by side on one batch world: the warp engine).
    Without Ray installed, ``ray`` is a one-line :class:`ConfigError` saying what to install."""
    if workers < 1:
        raise ConfigError(f"--workers {workers}: must be >= 1")
    return _BUILDERS[name](workers, address)


#: Thread pools each worker process should keep to one thread: Mesa's llvmpipe renders with a
#: thread per CPU (EGL/OSMesa here), and BLAS likewise, so N workers would oversubscribe the
#: cores. Measured on the 2-core machine: --workers 2 took 39.5 s with llvmpipe's default
#: threads against 31.9 s with one (Experiment 1, one seed; --workers 1: 52 s either way).
#: llvmpipe gets 0, no rasteriser thread at all (the frame is drawn in the calling thread), as in
#: every process that imports :mod:`grasp_cell.cell` (:mod:`grasp_cell._gl`).
WORKER_THREAD_VARS = ("LP_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS",
                      "MKL_NUM_THREADS")
_WORKER_THREADS = {"LP_NUM_THREADS": DEFAULT_LP_THREADS}  # the others: "1"


@contextlib.contextmanager
def single_threaded_workers(workers: int) -> Iterator[None]:
    """While spawning more than one worker, give them one BLAS thread each and no rasteriser
    thread (a value the user set wins); the environment is restored afterwards."""
    if workers <= 1:
        yield
        return
    saved = {k: os.environ.get(k) for k in WORKER_THREAD_VARS}
    for k in WORKER_THREAD_VARS:
        os.environ.setdefault(k, _WORKER_THREADS.get(k, "1"))
    try:
        yield
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
