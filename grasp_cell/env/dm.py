"""The same environment as a ``dm_env.Environment`` (DeepMind's interface; dm_env comes with dm_control).

:class:`DmGraspCell` wraps a :class:`~grasp_cell.env.gym.GraspCellEnv`: ``reset()`` is a FIRST
time step, a grasp a LAST one (discount 0) when the episode ends, a MID one (discount 1) while
``attempts`` remain. The Gymnasium ``info`` of the latest step is :attr:`DmGraspCell.info`.
Seeding follows the wrapped env: ``seed`` seeds the first ``reset``, later episodes continue its
stream, so a run is reproduced by its seed.
"""

from __future__ import annotations

from typing import Any, cast

import dm_env
import gymnasium
import numpy as np
from dm_env import specs
from gymnasium import spaces

from grasp_cell.env.gym import ACTION_FIELDS, GraspCellEnv
from grasp_cell.env.wrappers import make_env

__all__ = ["DmGraspCell"]


def _box_spec(box: spaces.Box, name: str) -> specs.BoundedArray:
    return specs.BoundedArray(shape=box.shape, dtype=box.dtype, minimum=box.low, maximum=box.high, name=name)


class DmGraspCell(dm_env.Environment):
    """``dm_env`` view of :class:`GraspCellEnv` (``env``, wrapped or not, or one built from
    ``env_kwargs``: :func:`~grasp_cell.env.wrappers.make_env`'s keyword arguments)."""

    def __init__(self, env: gymnasium.Env[Any, Any] | None = None, seed: int | None = None,
                 **env_kwargs: Any) -> None:
        self.env = env if env is not None else make_env(**env_kwargs)
        self._seed = seed
        self._seeded = False
        self._needs_reset = True
        self.info: dict[str, Any] = {}

    def reset(self) -> dm_env.TimeStep:
        """Place an object: a FIRST time step with its observation."""
        obs, self.info = self.env.reset(seed=None if self._seeded else self._seed)
        self._seeded = True
        self._needs_reset = False
        return dm_env.restart(obs)

    def step(self, action: Any) -> dm_env.TimeStep:
        """One grasp (after a LAST step, dm_env's convention: a new episode instead)."""
        if self._needs_reset:
            return self.reset()
        obs, reward, terminated, truncated, self.info = self.env.step(action)
        reward = np.float64(reward)
        if terminated:
            self._needs_reset = True
            return dm_env.termination(reward, obs)
        if truncated:
            self._needs_reset = True
            return dm_env.truncation(reward, obs)
        return dm_env.transition(reward, obs)

    def observation_spec(self) -> Any:
        space = self.env.observation_space
        if isinstance(space, spaces.Dict):
            return {k: _box_spec(cast(spaces.Box, v), k) for k, v in space.spaces.items()}
        return _box_spec(cast(spaces.Box, space), "vector")  # the observation spaces are Boxes

    def action_spec(self) -> specs.BoundedArray:
        cell = cast(GraspCellEnv, self.env.unwrapped)
        return _box_spec(cast(spaces.Box, self.env.action_space), "_".join(ACTION_FIELDS[cell.action_mode]))

    def reward_spec(self) -> specs.BoundedArray:
        return specs.BoundedArray(shape=(), dtype=np.float64, minimum=0.0, maximum=1.0, name="reward")

    def discount_spec(self) -> specs.BoundedArray:
        return specs.BoundedArray(shape=(), dtype=np.float64, minimum=0.0, maximum=1.0, name="discount")

    def close(self) -> None:
        """Close the wrapped environment (its renderers)."""
        self.env.close()
