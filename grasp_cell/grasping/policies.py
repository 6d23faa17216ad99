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
import inspect
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from grasp_cell.grasping.learner import memory as learning
from grasp_cell.config import DesignedConfig, LearningConfig, StudyConfig
from grasp_cell.errors import ConfigError
from grasp_cell.registry import Registry
from grasp_cell.grasping import strategies
from grasp_cell.grasping.learner import selection
from grasp_cell.grasping.designed import DesignedPolicy, designed_parts
from grasp_cell.grasping.simple import ExplicitParams, ExplicitPoints, StrategyPolicy
from grasp_cell.study.knowledge import embedded_ranges
from grasp_cell.trial import GraspPolicy, GraspProposal, Learned, Observation, TrialRecord, check_policy, outcome_values

__all__ = [
    "DESIGNED", "POLICIES", "ExplicitParams", "ExplicitPoints", "GraspPolicy", "PaperLearner", "PolicyEntry",
    "StrategyPolicy", "designed_policy", "make_policy", "outcome_values", "policy_names",
]


class PaperLearner(GraspPolicy):
    """Section 3.7: stored grasps tried first, then s5 candidates that match an example and lie in
    the learned ranges, then the plain s5 (:func:`grasp_cell.grasping.learner.selection.select_grasp`).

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
               ) -> Learned:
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

    def set_state(self, state: dict[str, Any], source: str = "state") -> None:
        self.memory = learning.Memory.from_dict(state, source)

    def memory_of(self, state: dict[str, Any], source: str = "state") -> learning.Memory | None:
        return learning.Memory.from_dict(state, source) if self.learn else None

    def load(self, path: str | Path) -> None:
        """Read a memory file (:meth:`grasp_cell.grasping.learner.memory.Memory.load`: validated field by field)."""
        self.memory = learning.Memory.load(path)


def _strategy_factory(name: str) -> Callable[..., GraspPolicy]:
    def make() -> GraspPolicy:
        return StrategyPolicy(name)
    make.__doc__ = f"Heuristic {name} (StrategyPolicy)."
    return make


def designed_policy(variant: str = "designed", config: LearningConfig = LearningConfig()) -> DesignedPolicy:
    """Section 5.4's designed system ``variant`` (:func:`~grasp_cell.grasping.designed.designed_parts`),
    its embedded knowledge derived from the default section 2 study."""
    parts = designed_parts(variant)
    design = DesignedConfig()
    embedded = embedded_ranges(StudyConfig(), config, design.coverage) if parts["knowledge"] else None
    return DesignedPolicy(config, **parts, design=design, embedded=embedded)


#: Section 5.4's designed system and its ablations (:mod:`grasp_cell.grasping.designed`).
DESIGNED = ("designed", *(f"designed-no-{p}" for p in ("knowledge", "search", "memory", "recognition")))


@dataclass(frozen=True)
class PolicyEntry:
    """A named policy: ``factory(**params)`` builds a fresh one; ``learning``: it takes the run's
    :class:`~grasp_cell.config.LearningConfig` (as ``config``)."""

    factory: Callable[..., GraspPolicy]
    learning: bool = False


#: Policies by name.
POLICIES: Registry[PolicyEntry] = Registry("policy", {
    **{name: PolicyEntry(_strategy_factory(name)) for name in strategies.STRATEGIES},
    "f1f2": PolicyEntry(ExplicitParams),
    "points": PolicyEntry(ExplicitPoints),
    "learner": PolicyEntry(PaperLearner, learning=True),
    "heuristic": PolicyEntry(lambda config=LearningConfig(): PaperLearner(config, learn=False), learning=True),
    **{name: PolicyEntry(functools.partial(designed_policy, name), learning=True) for name in DESIGNED},
}, hint=", or give a class by import path (module:Class)")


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


def make_policy(name: str, *, learning_config: LearningConfig | None = None, **params: Any
                ) -> GraspPolicy:
    """A fresh policy by registry name or import path (``"pkg.module:Class"``), checked against
    the contract (:func:`grasp_cell.trial.check_policy`).

    ``params`` go to the policy's constructor (``f1``/``f2`` for "f1f2", ``p1``/``p2`` for
    "points"); ``learning_config`` to the policies that learn by the paper's rules. Unknown
    names, and parameters the constructor does not take, are a ConfigError.
    """
    if ":" in name:
        factory = _import_policy(name)
    else:
        entry = POLICIES[name]
        factory = entry.factory
        if entry.learning and learning_config is not None:
            params = {**params, "config": learning_config}
    try:
        inspect.signature(factory).bind(**params)
    except TypeError as exc:
        raise ConfigError(f"policy {name!r}: {exc}") from None
    except ValueError:  # a callable without a signature (a builtin): let the call decide
        pass
    return check_policy(factory(**params), name)
