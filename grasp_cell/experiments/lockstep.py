"""Experiment units in lock-step on one batch world (``--engine warp --worlds N``).

A unit's trials depend on each other (the policy learns after each one), so a batch runs N
*units* side by side: one thread per unit runs :func:`~grasp_cell.experiments.runner.run_unit`
unchanged against a proxy world whose ``observe`` / ``act`` wait until every running unit has
asked; the driver thread then serves all requests in one round (the world's ``act_many`` and
``observe_many``, one batch call per object) and lets the units go on. Only the driver thread
touches the world (Warp, OpenGL contexts). Policies run in the units' threads, one unit at a time
between rounds in effect (the GIL; they are cheap beside the physics).

Results do not depend on the number of worlds through the seeds (each trial's generators are
functions of its coordinates); the physics of a world is its own (:mod:`grasp_cell.cell.engines.batch`).
"""

from __future__ import annotations

import queue
import threading
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from grasp_cell.errors import ConfigError
from grasp_cell.experiments.units import UnitJob, WorldFactory, close_world, map_here, run_unit
from grasp_cell.trial import BatchWorld, GraspProposal, Observation, TrialRecord

__all__ = ["LockstepExecutor"]


@dataclass
class _Request:
    kind: str  # "observe" | "act"
    args: tuple[Any, ...]
    done: bool = False
    result: Any = None
    error: BaseException | None = None


@dataclass
class _Rounds:
    """The meeting point of the unit threads and the driver."""

    cv: threading.Condition = field(default_factory=threading.Condition)
    active: int = 0  # threads running a unit
    pending: list[_Request] = field(default_factory=list)

    def call(self, kind: str, *args: Any) -> Any:
        req = _Request(kind, args)
        with self.cv:
            self.pending.append(req)
            self.cv.notify_all()
            while not req.done:
                self.cv.wait()
        if req.error is not None:
            raise req.error
        return req.result


class _UnitWorld:
    """The world one unit's thread sees: each call waits for the next round."""

    def __init__(self, rounds: _Rounds) -> None:
        self.rounds = rounds

    def observe(self, object_name: str, rng: np.random.Generator) -> Observation:
        return self.rounds.call("observe", object_name, rng)

    def act(self, obs: Observation, proposal: GraspProposal) -> TrialRecord:
        return self.rounds.call("act", obs, proposal)

    def close(self) -> None:
        """Nothing: the driver closes the batch world."""


def _serve(world: Any, reqs: Sequence[_Request]) -> None:
    """One round: every act first (it frees the worlds its observations hold), then every observe."""
    acts = [r for r in reqs if r.kind == "act"]
    obs = [r for r in reqs if r.kind == "observe"]
    for batch, call in ((acts, world.act_many), (obs, world.observe_many)):
        if not batch:
            continue
        try:
            results = call([r.args for r in batch])
            for r, res in zip(batch, results, strict=True):
                r.result = res
        except BaseException as exc:  # noqa: BLE001 - handed to the units' threads, which raise it
            for r in batch:
                r.error = exc


@dataclass(frozen=True)
class LockstepExecutor:
    """Up to ``worlds`` units at once on one batch world (``factory()`` must give a
    :class:`~grasp_cell.trial.BatchWorld`, e.g. :class:`grasp_cell.cell.engines.batch.BatchWorld`)."""

    worlds: int

    def run(self, jobs: list[UnitJob], factory: WorldFactory, take: Callable[[dict[str, Any]], None],
            expected: Callable[[], bool]) -> dict[tuple[int, str, int], dict[str, Any] | None]:
        """Run ``jobs``, every finished trial's row to ``take``; each unit's final policy state."""
        if self.worlds < 1:
            raise ConfigError(f"--worlds {self.worlds}: must be >= 1")
        world = factory()
        if not isinstance(world, BatchWorld):
            close_world(world)
            raise ConfigError("lock-step units need a batch world (--engine warp)")
        rounds = _Rounds()
        todo: queue.Queue[UnitJob] = queue.Queue()
        for j in jobs:
            todo.put(j)
        states: dict[tuple[int, str, int], dict[str, Any] | None] = {}
        errors: list[BaseException] = []
        take_lock = threading.Lock()  # the units' threads hand rows to one driver

        def unit_take(row: dict[str, Any]) -> None:
            with take_lock:
                take(row)

        def unit_thread() -> None:
            proxy = _UnitWorld(rounds)
            while not errors:
                try:
                    job = todo.get_nowait()
                except queue.Empty:
                    return
                with rounds.cv:
                    rounds.active += 1
                try:
                    states[job.unit.key] = run_unit(job, proxy, unit_take)
                except BaseException as exc:  # noqa: BLE001 - re-raised by the driver
                    errors.append(exc)
                finally:
                    with rounds.cv:
                        rounds.active -= 1
                        rounds.cv.notify_all()

        threads = [threading.Thread(target=unit_thread, daemon=True, name=f"unit-{i}")
                   for i in range(min(self.worlds, len(jobs)))]
        for t in threads:
            t.start()
        try:
            while True:
                with rounds.cv:
                    while not (rounds.pending and len(rounds.pending) >= rounds.active) and (
                            any(t.is_alive() for t in threads) and not (rounds.active == 0 and todo.empty())):
                        rounds.cv.wait(timeout=0.5)
                    reqs, rounds.pending = rounds.pending, []
                if not reqs:
                    if not any(t.is_alive() for t in threads) or (rounds.active == 0 and todo.empty()):
                        break
                    continue
                _serve(world, reqs)
                with rounds.cv:
                    for r in reqs:
                        r.done = True
                    rounds.cv.notify_all()
            for t in threads:
                t.join()
        finally:
            close_world(world)
        if errors:
            raise errors[0]
        return states

    def map(self, fn: Callable[[Any], list[dict[str, Any]]], items: Sequence[Any],
            take: Callable[[dict[str, Any]], None], cleanup: Callable[[], None] | None = None) -> None:
        """Not a batch operation: ``fn`` over ``items`` in this process."""
        map_here(fn, items, take, cleanup)

    def __enter__(self) -> LockstepExecutor:
        """Nothing to hold: each run builds its batch world."""
        return self

    def describe(self) -> str:
        """``N world(s) in lock-step``."""
        return f"{self.worlds} world(s) in lock-step"

    def __exit__(self, *exc: object) -> None:
        """Nothing to release."""
