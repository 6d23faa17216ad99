"""The registry of grasp policies by name (:data:`POLICIES`, :func:`make_policy`).

Every policy keeps one contract, :class:`grasp_cell.trial.GraspPolicy`; :func:`make_policy`
builds a fresh one by name or import path and checks it against the contract. The names:
``s1``..``s5`` (the heuristics of sections 2.1 and 3.5, redrawn while unsafe) and ``f1f2`` /
``points`` (explicit grasps), :mod:`grasp_cell.grasping.simple`; ``learner`` (section 3.7) and
``heuristic`` (the learner's heuristic path alone: the experiments' baseline),
:mod:`grasp_cell.grasping.learner`; ``designed`` and its ablations ``designed-no-PART`` (section
5.4), :mod:`grasp_cell.grasping.designed`, given the embedded knowledge of the section 2 study
(:mod:`grasp_cell.study.knowledge`; so this registry sits above the worlds); ``knn``, the generic
k-NN contextual bandit of the env (:mod:`grasp_cell.benchmarks.bandit`). A researcher's own
class is given by import path, ``"mypkg.module:MyPolicy"``.
"""

from __future__ import annotations

import functools
import importlib
import inspect
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from grasp_cell.config import BanditConfig, DesignedConfig, LearningConfig, StudyConfig
from grasp_cell.errors import ConfigError
from grasp_cell.grasping import strategies
from grasp_cell.grasping.designed import DesignedPolicy, designed_parts
from grasp_cell.grasping.learner.policy import PaperLearner
from grasp_cell.grasping.simple import ExplicitParams, ExplicitPoints, StrategyPolicy
from grasp_cell.registry import Registry
from grasp_cell.study.knowledge import embedded_ranges
from grasp_cell.trial import GraspPolicy, check_policy, outcome_values

__all__ = [
    "ALIASES", "DESIGNED", "POLICIES", "ExplicitParams", "ExplicitPoints", "GraspPolicy", "PaperLearner", "PolicyEntry",
    "StrategyPolicy", "designed_policy", "make_policy", "outcome_values", "policy_factory", "policy_names",
]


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


#: Registry names of policies that live above this registry (they use the env), by import path:
#: made as a researcher's ``module:Class`` is, so the registry imports nothing above it.
ALIASES = {"knn": "grasp_cell.benchmarks.bandit:KnnBanditPolicy"}


def knn_bandit_policy(config: BanditConfig = BanditConfig()) -> GraspPolicy:
    """The generic k-NN contextual bandit (:class:`grasp_cell.benchmarks.bandit.KnnBanditPolicy`,
    by its import path), which knows nothing of the paper."""
    factory: Callable[..., GraspPolicy] = _import_policy(ALIASES["knn"])
    return factory(config)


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
    "knn": PolicyEntry(knn_bandit_policy),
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


def policy_factory(name: str) -> Callable[..., Any]:
    """The class (or factory) of the policy ``name`` (registry name or ``module:Class``), without
    making one: a cheap check of a name before a run. Unknown names are a ConfigError."""
    if ":" in name:
        return _import_policy(name)
    return POLICIES[name].factory  # an unknown name: the registry's one-line ConfigError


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
