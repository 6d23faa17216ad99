"""A function of the Gymnasium env's observation as a grasp policy, so an agent trained through
:class:`~grasp_cell.env.gym.GraspCellEnv` is scored by the same runs as every other policy
(``grasp-cell benchmark``, :func:`grasp_cell.report.benchmark.benchmark_env`).

:class:`ObservationPolicy` turns each trial's :class:`~grasp_cell.trial.Observation` into the
observation the env would have given (its ``observation``, ``normalize``, ``image_size`` and
``channel_axis`` settings), calls the function, checks the action against the env's action space
and proposes the grasp the env's ``step`` would have made of it (the explicit policies). It learns
nothing here: the function is scored as it is.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, cast

import numpy as np

from grasp_cell.env.gym import GraspCellEnv
from grasp_cell.env.wrappers import action_through, make_env, observation_through
from grasp_cell.errors import ConfigError
from grasp_cell.trial import GraspPolicy, GraspProposal, Observation

__all__ = ["ObservationPolicy"]


class ObservationPolicy(GraspPolicy):
    """``act(env_observation) -> action`` as a :class:`~grasp_cell.trial.GraspPolicy`;
    ``env_kwargs`` are :class:`~grasp_cell.env.gym.GraspCellEnv`'s observation and action settings
    (``action``, ``observation``, ``normalize``, ``image_size``, ``channel_axis``). No cell is
    built: the env only converts observations and actions."""

    name = "env"

    def __init__(self, act: Callable[[Any], Any], **env_kwargs: Any) -> None:
        if not callable(act):
            raise ConfigError(f"ObservationPolicy: act={act!r} is not callable (a function of the env's observation)")
        bad = sorted(set(env_kwargs) - {"action", "observation", "normalize", "image_size", "channel_axis"})
        if bad:
            raise ConfigError(f"ObservationPolicy: {', '.join(bad)}: not an observation or action setting of the env")
        self.act = act
        self.env = make_env(**env_kwargs)  # the env as a learner sees it: its wrappers included

    def propose(self, obs: Observation, rng: np.random.Generator) -> GraspProposal:
        """The grasp the env's ``step`` makes of ``act``'s action on ``obs``."""
        base = cast(GraspCellEnv, self.env.unwrapped)
        action = self.act(observation_through(self.env, base.observation_of(obs)))
        try:
            native = base.native_action(action_through(self.env, action))
        except ValueError as exc:
            raise ConfigError(f"ObservationPolicy: {exc}") from None
        return base.policy_for(native, obs).propose(obs, rng)
