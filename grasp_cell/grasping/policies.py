"""Grasp policies: one interface for s1..s5, explicit grasps and the paper's learner.

A policy gets an :class:`~grasp_cell.trial.Observation` and a ``numpy.random.Generator`` and
proposes a grasp (:class:`~grasp_cell.trial.GraspProposal`); after the trial it is told the
outcome and may learn from it. The same policies run in the MuJoCo cell and in the section 2
mechanical model: everything world-specific (image scale, gripper, safety) comes with the
observation's :class:`~grasp_cell.trial.GraspKit`.

Registry (:data:`POLICIES`, :func:`make_policy`): ``s1``..``s5`` (the heuristics of sections 2.1
and 3.5, redrawn while unsafe), ``f1f2`` and ``points`` (explicit grasps), ``learner`` (section
3.7: stored grasps, nearest-neighbour boxes, ranges, heuristic fallback) and ``heuristic`` (the
learner's heuristic path alone: the experiments' baseline). A researcher's own class is given by
import path, ``"mypkg.module:MyPolicy"``.
"""

from __future__ import annotations

import functools
import importlib
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from grasp_cell import learning
from grasp_cell.config import LearningConfig
from grasp_cell.errors import ConfigError
from grasp_cell.grasping import features, selection, strategies
from grasp_cell.grasping.designed import designed_policy
from grasp_cell.grasping.interface import GraspPolicy, outcome_values
from grasp_cell.trial import GraspProposal, Observation, TrialRecord

__all__ = [
    "DESIGNED", "POLICIES", "ExplicitParams", "ExplicitPoints", "GraspPolicy", "PaperLearner",
    "StrategyPolicy", "make_policy", "outcome_values", "policy_factory", "policy_names",
]


class StrategyPolicy(GraspPolicy):
    """A heuristic s1..s5, drawn again (``kit.strategy_draws`` times) while its grasp is unsafe,
    as the paper's control subsystem only performs grasps the open gripper can reach."""

    def __init__(self, strategy: str = "s5") -> None:
        if strategy not in strategies.STRATEGIES:
            raise ConfigError(f"strategy {strategy!r}: choose one of {', '.join(strategies.STRATEGIES)}")
        self.name = strategy

    def propose(self, obs: Observation, rng: np.random.Generator) -> GraspProposal:
        kit, sil = obs.kit, obs.silhouette
        strategy, last = kit.strategy(self.name), ""
        for _ in range(kit.strategy_draws):
            g = strategy.choose(sil, rng)
            if isinstance(g, strategies.Failure):
                last = f"no grasp located ({self.name}): {g.reason}"
                continue
            proposal = GraspProposal(path=self.name, f1=None if math.isnan(g.f1) else g.f1,
                                     f2=None if math.isnan(g.f2) else g.f2, p1=g.i1, p2=g.i2)
            if not kit.apply_safety:
                return proposal
            s = kit.safety_check(sil, g.i1, g.i2)
            if s.ok:
                return proposal
            last = f"unsafe grasp: {s.reason}"
        return GraspProposal(path=self.name, reason=f"no safe grasp in {kit.strategy_draws} "
                             f"{self.name} draws; last: {last}")


class ExplicitParams(GraspPolicy):
    """The grasp located by explicit location parameters: f1 [m] along the main axis from the
    centre of mass (on the mapping plane), f2 [rad] from the internal normal at p1 (Figure 8)."""

    name = "f1f2"

    def __init__(self, f1: float, f2: float) -> None:
        if not (math.isfinite(f1) and math.isfinite(f2)):
            raise ConfigError(f"--f1/--f2 must be finite numbers, got {f1 * 1e3:g} mm, "
                              f"{math.degrees(f2):g} deg")
        self.f1, self.f2 = float(f1), float(f2)

    def propose(self, obs: Observation, rng: np.random.Generator) -> GraspProposal:
        f1_px = self.f1 / obs.kit.m_per_px
        g = obs.kit.locate_grasp(obs.silhouette, f1_px, self.f2)
        if isinstance(g, strategies.Failure):
            return GraspProposal(path=self.name, reason=f"no grasp located (f1f2): {g.reason}")
        return GraspProposal(path=self.name, f1=f1_px, f2=self.f2, p1=g.i1, p2=g.i2)


class ExplicitPoints(GraspPolicy):
    """Two explicit top-image points (x, y) [px], each snapped to the nearest boundary pixel."""

    name = "points"

    def __init__(self, p1: tuple[float, float], p2: tuple[float, float]) -> None:
        values = [float(v) for v in (*p1, *p2)]
        if len(values) != 4 or not all(math.isfinite(v) for v in values):
            raise ConfigError(f"--points {','.join(f'{v:g}' for v in values)}: must be four finite "
                              "pixel coordinates")
        self.p1, self.p2 = (values[0], values[1]), (values[2], values[3])

    def propose(self, obs: Observation, rng: np.random.Generator) -> GraspProposal:
        sil = obs.silhouette
        pts = sil.boundary.astype(float)
        i1, i2 = (int(np.argmin(np.hypot(*(pts - np.asarray(p, float)).T))) for p in (self.p1, self.p2))
        if i1 == i2:
            return GraspProposal(path=self.name, reason="no grasp located (points): both points snap "
                                 "to the same boundary pixel")
        f = features.features(sil, i1, i2)
        f1 = float((pts[i1] - sil.center) @ sil.axis)  # t1: p1 projected on the main axis
        return GraspProposal(path=self.name, f1=f1, f2=f["a1"] if math.isfinite(f["a1"]) else None,
                             p1=i1, p2=i2)


class PaperLearner(GraspPolicy):
    """Section 3.7: stored grasps tried first, then s5 candidates that match an example and lie in
    the learned ranges, then the plain s5 (:func:`grasp_cell.grasping.selection.select_grasp`).

    ``learn=False`` is the heuristic path alone (the experiments' baseline): it never stores a
    grasp. The memory is the policy's state, saved and loaded atomically (``memory.json``).
    """

    def __init__(self, config: LearningConfig = LearningConfig(), learn: bool = True) -> None:
        self.config = config
        self.learn = learn
        self.name = "learner" if learn else "heuristic"
        self.memory = learning.Memory(config=config)

    def propose(self, obs: Observation, rng: np.random.Generator) -> GraspProposal:
        kit, sil = obs.kit, obs.silhouette
        if self.learn:
            return selection.select_grasp(self.memory, sil, kit.locate, kit.quality, kit.propose_s5,
                                         rng, kit.feasible)
        return selection.heuristic_grasp(sil, kit.locate, kit.quality, kit.propose_s5, rng,
                                        max_tries=self.config.max_heuristic_tries,
                                        feasible=kit.feasible)

    def update(self, obs: Observation | None, proposal: GraspProposal, record: TrialRecord
               ) -> dict[str, Any]:
        """Record the trial in the memory (section 3.7.2); nothing without learning."""
        if not self.learn:
            return {}
        a1, a2, d9, f1, f2 = outcome_values(proposal, record)
        q = (a1, a2, d9)
        upd = self.memory.record(grade=float(record.grade), quality=None if None in q else q,
                                 f1=f1, f2=f2, matched_id=proposal.matched_id,
                                 match_box=None if proposal.match_box is None else float(proposal.match_box))
        return {"stored_example": upd.stored, "removed_example": upd.removed,
                "n_examples": len(self.memory.examples)}

    def state(self) -> dict[str, Any] | None:
        return self.memory.to_dict() if self.learn else None

    def save(self, path: str | Path) -> None:
        self.memory.save(path)

    def load(self, path: str | Path) -> None:
        self.memory = learning.Memory.load(path)


def _strategy_factory(name: str) -> Callable[..., GraspPolicy]:
    def make() -> GraspPolicy:
        return StrategyPolicy(name)
    make.__doc__ = f"Heuristic {name} (StrategyPolicy)."
    return make


#: Section 5.4's designed system and its ablations (:mod:`grasp_cell.grasping.designed`).
DESIGNED = ("designed", *(f"designed-no-{p}" for p in ("knowledge", "search", "memory", "recognition")))


#: Policies by name; each value builds a fresh policy (``learning`` goes to the learners).
POLICIES: dict[str, Callable[..., GraspPolicy]] = {
    **{name: _strategy_factory(name) for name in strategies.STRATEGIES},
    "f1f2": ExplicitParams,
    "points": ExplicitPoints,
    "learner": PaperLearner,
    "heuristic": lambda config=LearningConfig(): PaperLearner(config, learn=False),
    **{name: functools.partial(designed_policy, name) for name in DESIGNED},
}
#: Policies that take a LearningConfig.
_LEARNERS = ("learner", "heuristic", *DESIGNED)


def policy_names() -> tuple[str, ...]:
    """The registered names."""
    return tuple(POLICIES)


def _import_policy(spec: str) -> Callable[..., GraspPolicy]:
    module_name, _, attr = spec.partition(":")
    try:
        module = importlib.import_module(module_name)
    except ImportError as exc:
        raise ConfigError(f"policy {spec!r}: cannot import {module_name!r} ({exc})") from None
    target = getattr(module, attr, None) if attr else None
    if target is None or not callable(target):
        raise ConfigError(f"policy {spec!r}: {module_name!r} has no class or factory {attr!r}")
    return target


def policy_factory(name: str) -> Callable[..., Any]:
    """The class (or factory) of the policy ``name`` (registry name or ``module:Class``), without
    making one: a cheap check of a name before a run. Unknown names are a ConfigError."""
    if ":" in name:
        return _import_policy(name)
    if name in POLICIES:
        return POLICIES[name]
    raise ConfigError(f"policy {name!r}: choose one of {', '.join(POLICIES)}, or give a class "
                      "by import path (module:Class)")


def make_policy(name: str, *, learning_config: LearningConfig | None = None, **params: Any
                ) -> GraspPolicy:
    """A fresh policy by registry name or import path (``"pkg.module:Class"``).

    ``params`` go to the policy's constructor (``f1``/``f2`` for "f1f2", ``p1``/``p2`` for
    "points"); ``learning_config`` to the paper's learners. Unknown names are a ConfigError that
    lists the valid ones.
    """
    factory = policy_factory(name)
    if name in _LEARNERS and learning_config is not None:
        params = {**params, "config": learning_config}
    try:
        policy = factory(**params)
    except TypeError as exc:
        raise ConfigError(f"policy {name!r}: {exc}") from None
    if not callable(getattr(policy, "propose", None)) or not callable(getattr(policy, "update", None)):
        raise ConfigError(f"policy {name!r}: {type(policy).__name__} has no propose()/update() "
                          "(subclass grasp_cell.grasping.policies.GraspPolicy)")
    return policy
