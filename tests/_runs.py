"""A run from the keywords tests use: the :class:`RunSpec` fields and the :class:`Execution`
fields split, then :func:`run_experiment` (the same call a command makes)."""

from __future__ import annotations

from dataclasses import fields
from typing import Any

from grasp_cell.experiments.runner import RunResult, run_experiment
from grasp_cell.experiments.spec import Execution, RunSpec

_SPEC = {f.name for f in fields(RunSpec)}
_EXECUTION = {f.name for f in fields(Execution)}


def split(**kw: Any) -> tuple[dict[str, Any], dict[str, Any], dict[str, Any]]:
    """(spec fields, execution fields, the rest) of ``kw``."""
    spec = {k: v for k, v in kw.items() if k in _SPEC}
    execution = {k: v for k, v in kw.items() if k in _EXECUTION}
    rest = {k: v for k, v in kw.items() if k not in _SPEC | _EXECUTION}
    return spec, execution, rest


def run(experiment: Any, factory: Any, out: Any, **kw: Any) -> RunResult:
    """``run_experiment`` of ``experiment`` on ``factory``'s world into ``out``; ``kw``: RunSpec
    and Execution fields (``progress`` off unless given), ``executor``, ``figures``."""
    kw.setdefault("progress", False)
    executor = kw.pop("executor", None)  # an Executor object, not Execution's name of one
    if "objects" in kw:
        kw["objects"] = tuple(kw["objects"])
    spec, execution, rest = split(**kw)
    return run_experiment(RunSpec(experiment, **spec), out, execution=Execution(**execution), executor=executor,
                          factory=factory, **rest)


class PoolBatchWorld:
    """A stand-in batch world (:class:`grasp_cell.trial.BatchWorld`) without Warp: one world of
    ``make()`` per pending trial, served in turn; ``calls`` logs each call's kind and size."""

    def __init__(self, make: Any, calls: list[tuple[str, int]] | None = None) -> None:
        self.make, self.calls = make, calls if calls is not None else []
        self.free: list[Any] = []
        self.owner: dict[int, Any] = {}

    def observe_many(self, requests: Any) -> list[Any]:
        self.calls.append(("observe", len(requests)))
        out = []
        for name, rng in requests:
            w = self.free.pop() if self.free else self.make()
            out.append(w.observe(name, rng))
            self.owner[id(out[-1])] = w
        return out

    def act_many(self, pairs: Any) -> list[Any]:
        self.calls.append(("act", len(pairs)))
        out = []
        for obs, prop in pairs:
            w = self.owner.pop(id(obs))
            out.append(w.act(obs, prop))
            self.free.append(w)
        return out

    def close(self) -> None:
        for w in [*self.free, *self.owner.values()]:
            w.close()
