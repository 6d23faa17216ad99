"""How :class:`~grasp_cell.env.gym.GraspCellEnv` presents itself to a learner: Gymnasium wrappers.

The env gives the cell's own units (the grey top image at the camera's resolution, the
silhouette's vector in pixels and radians, actions in f1 / f2 [rad] or pixels); these wrappers
change only the presentation, never a result:

- :class:`NormalizeVector`: the observation's vector in [-1, 1] (from its space's bounds);
- :class:`NormalizeAction`: every action component in [-1, 1] (:meth:`NormalizeAction.to_native`
  gives the env's units), with the env's valid-action helpers in the same units;
- :class:`ResizeImage`: the image resized to (H, W) by area averaging (no aliasing of the
  silhouette's edge);
- :class:`ChannelAxis`: the image as (H, W, 1) for CNN policies.

:func:`present` applies them in that order, as ``gymnasium.make``'s ``normalize``,
``image_size`` and ``channel_axis`` do (:func:`make_env`, its entry point, which builds the env
and these wrappers from keyword arguments)::

    env = ChannelAxis(ResizeImage(NormalizeVector(GraspCellEnv()), (96, 128)))
"""

from __future__ import annotations

from typing import Any, cast

import cv2
import gymnasium
import numpy as np
from gymnasium import spaces

from grasp_cell.env.gym import ACTION_FIELDS, GraspCellEnv, check_action, env_spec, sample_valid
from grasp_cell.errors import ConfigError

__all__ = ["ChannelAxis", "NormalizeAction", "NormalizeVector", "ResizeImage", "action_through", "make_env",
           "observation_through", "present", "present_arguments"]


def _image_space(env: gymnasium.Env, wrapper: str) -> spaces.Box:
    """The image's Box of ``env``'s Dict observation space (a ConfigError without one)."""
    space = env.observation_space
    if not isinstance(space, spaces.Dict) or not isinstance(space.spaces.get("image"), spaces.Box):
        raise ConfigError(f"{wrapper}: the env has no image (use observation='dict')")
    return cast(spaces.Box, space.spaces["image"])


def _vector_box(space: spaces.Space[Any]) -> spaces.Box:
    box = space.spaces["vector"] if isinstance(space, spaces.Dict) else space
    if not isinstance(box, spaces.Box):
        raise ConfigError("NormalizeVector: the env has no vector Box")
    return box


class NormalizeVector(gymnasium.ObservationWrapper[Any, Any, Any]):
    """The observation's vector (the whole observation with ``observation="vector"``) mapped
    from its space's bounds to [-1, 1]."""

    def __init__(self, env: gymnasium.Env[Any, Any]) -> None:
        super().__init__(env)
        native = _vector_box(env.observation_space)
        self._low, self._high = native.low, native.high
        unit = spaces.Box(-1.0, 1.0, native.shape, np.float32)
        space = env.observation_space
        self.observation_space = (spaces.Dict({**space.spaces, "vector": unit}) if isinstance(space, spaces.Dict)
                                  else unit)

    def _scale(self, vec: np.ndarray) -> np.ndarray:
        lo, hi = self._low, self._high
        return np.clip(2.0 * (vec - lo) / (hi - lo) - 1.0, -1.0, 1.0).astype(np.float32)

    def observation(self, observation: Any) -> Any:
        """The observation with its vector in [-1, 1]."""
        if isinstance(observation, dict):
            return {**observation, "vector": self._scale(observation["vector"])}
        return self._scale(observation)


class ResizeImage(gymnasium.ObservationWrapper[Any, Any, Any]):
    """The image resized to ``size`` = (height, width) [px], by area averaging."""

    def __init__(self, env: gymnasium.Env[Any, Any], size: tuple[int, int]) -> None:
        super().__init__(env)
        image = _image_space(env, "ResizeImage")
        if (not isinstance(size, (tuple, list)) or len(size) != 2
                or not all(isinstance(v, (int, np.integer)) and not isinstance(v, bool) and v >= 8 for v in size)):
            raise ConfigError(f"ResizeImage size={size!r}: give (height, width), integers >= 8")
        self.size = (int(size[0]), int(size[1]))
        shape = self.size + tuple(image.shape[2:])
        self.observation_space = spaces.Dict({**env.observation_space.spaces,  # type: ignore[attr-defined]
                                              "image": spaces.Box(0, 255, shape, np.uint8)})

    def observation(self, observation: Any) -> Any:
        """The observation with its image resized."""
        image = cv2.resize(observation["image"], (self.size[1], self.size[0]), interpolation=cv2.INTER_AREA)
        return {**observation, "image": image}


class ChannelAxis(gymnasium.ObservationWrapper[Any, Any, Any]):
    """The grey image as (H, W, 1): a channel axis for CNN policies."""

    def __init__(self, env: gymnasium.Env[Any, Any]) -> None:
        super().__init__(env)
        image = _image_space(env, "ChannelAxis")
        if len(image.shape) != 2:
            raise ConfigError(f"ChannelAxis: the image is already {image.shape}, not (H, W)")
        self.observation_space = spaces.Dict({**env.observation_space.spaces,  # type: ignore[attr-defined]
                                              "image": spaces.Box(0, 255, (*image.shape, 1), np.uint8)})

    def observation(self, observation: Any) -> Any:
        """The observation with its image as (H, W, 1)."""
        return {**observation, "image": observation["image"][:, :, None]}


class NormalizeAction(gymnasium.ActionWrapper[Any, Any, Any]):
    """Every action component in [-1, 1]; :attr:`native_action_space` is the env's own
    (f1 in [-1, 1] and f2 [rad], or pixels). The valid-action helpers of
    :class:`~grasp_cell.env.gym.GraspCellEnv` (:meth:`action_valid`, :meth:`sample_valid_action`,
    :meth:`action_grid`, :meth:`action_mask`) work in the normalised units."""

    def __init__(self, env: gymnasium.Env[Any, Any]) -> None:
        super().__init__(env)
        if not isinstance(env.unwrapped, GraspCellEnv):
            raise ConfigError("NormalizeAction: wrap a GraspCellEnv")
        self.cell_env: GraspCellEnv = env.unwrapped
        #: the action in the env's own units (f1 in [-1, 1], f2 [rad]; or pixels)
        self.native_action_space: spaces.Box = self.cell_env.action_space
        n = len(self._names)
        self._unit = spaces.Box(-np.ones(n, np.float32), np.ones(n, np.float32), dtype=np.float32)
        self.action_space = self._unit

    @property
    def _names(self) -> tuple[str, ...]:
        return ACTION_FIELDS[self.cell_env.action_mode]

    def to_native(self, action: Any) -> np.ndarray:
        """A normalised action ([-1, 1] per component) in the env's own units."""
        lo = self.native_action_space.low.astype(np.float64)
        hi = self.native_action_space.high.astype(np.float64)
        return lo + (np.asarray(action, np.float64) + 1.0) * 0.5 * (hi - lo)

    def from_native(self, action: Any) -> np.ndarray:
        """The inverse of :meth:`to_native`."""
        lo = self.native_action_space.low.astype(np.float64)
        hi = self.native_action_space.high.astype(np.float64)
        return 2.0 * (np.asarray(action, np.float64) - lo) / (hi - lo) - 1.0

    def action(self, action: Any) -> np.ndarray:
        """The env's action for a normalised one (a ValueError outside [-1, 1])."""
        return self.to_native(check_action(action, self._names, self._unit))

    def action_valid(self, action: Any) -> bool:
        """:meth:`GraspCellEnv.action_valid` of a normalised action."""
        return self.cell_env.action_valid(self.action(action))

    def sample_valid_action(self, rng: np.random.Generator, tries: int = 200) -> np.ndarray | None:
        """A uniform draw from the normalised action space that :meth:`action_valid` accepts,
        or None after ``tries`` draws (the same checks as the env's)."""
        return sample_valid(rng, tries, self._unit, self.action_valid)

    def action_grid(self, n: int = 9) -> np.ndarray:
        """The env's :meth:`~GraspCellEnv.action_grid` over the normalised space (f1 slowest)."""
        self.cell_env.action_grid(n)  # the env's checks of the action mode and n
        lo, hi = self._unit.low, self._unit.high
        f1, f2 = np.meshgrid(np.linspace(lo[0], hi[0], n), np.linspace(lo[1], hi[1], n), indexing="ij")
        return np.stack([f1.ravel(), f2.ravel()], axis=1).astype(np.float32)

    def action_mask(self, n: int = 9) -> np.ndarray:
        """(n*n,) bool: which actions of :meth:`action_grid` are valid on the current observation."""
        return np.array([self.action_valid(a) for a in self.action_grid(n)], bool)


def _chain(env: gymnasium.Env[Any, Any]) -> list[gymnasium.Wrapper[Any, Any, Any, Any]]:
    """``env``'s wrappers, outermost first."""
    out = []
    while isinstance(env, gymnasium.Wrapper):
        out.append(env)
        env = env.env
    return out


def observation_through(env: gymnasium.Env[Any, Any], observation: Any) -> Any:
    """The unwrapped env's ``observation`` as ``env`` (its observation wrappers, innermost first)
    shows it."""
    for w in reversed(_chain(env)):
        if isinstance(w, gymnasium.ObservationWrapper):
            observation = w.observation(observation)
    return observation


def action_through(env: gymnasium.Env[Any, Any], action: Any) -> Any:
    """An action given to ``env`` as the unwrapped env gets it (its action wrappers, outermost
    first)."""
    for w in _chain(env):
        if isinstance(w, gymnasium.ActionWrapper):
            action = w.action(action)
    return action


def present(env: gymnasium.Env[Any, Any], normalize: bool = False, channel_axis: bool = False,
            image_size: tuple[int, int] | None = None) -> gymnasium.Env[Any, Any]:
    """``env`` wrapped as ``normalize``, ``image_size`` and ``channel_axis`` ask (the image
    wrappers only where the observation has an image)."""
    if normalize:
        env = NormalizeVector(env)
    has_image = isinstance(env.observation_space, spaces.Dict)
    if image_size is not None and has_image:
        env = ResizeImage(env, image_size)
    if channel_axis and has_image:
        env = ChannelAxis(env)
    if normalize:
        env = NormalizeAction(env)
    return env


#: make_env's keyword arguments that build the spec (env_spec) and the presentation wrappers
_SPEC_KWARGS = ("objects", "realism", "engine", "batch", "success_grade", "config", "strategy_config")
_WRAPPER_KWARGS = ("normalize", "channel_axis", "image_size")


def make_env(**kwargs: Any) -> gymnasium.Env:
    """``gymnasium.make``'s entry point: the env from keyword arguments. Those of :func:`~grasp_cell.env.gym.env_spec`
    (``objects``, ``realism``, ``engine``, ``batch``, ``success_grade``, ``config``,
    ``strategy_config``) build its :class:`~grasp_cell.env.gym.EnvRunSpec` (or give ``spec=``); ``action``,
    ``observation``, ``attempts``, ``render_mode``, ``max_cells`` go to :class:`~grasp_cell.env.gym.GraspCellEnv`;
    ``normalize=True`` (vector and actions in [-1, 1]), ``channel_axis=True`` (image (H, W, 1))
    and ``image_size=(H, W)`` (area-averaged resize) wrap it (:func:`present`).

    A function, not the class: ``make`` reads a class's ``metadata`` and wraps a ``render_mode``
    it does not declare (``"human"`` becomes ``rgb_array`` under ``HumanRendering``, which fails
    at ``reset`` without pygame); through this the env itself refuses every mode but
    :attr:`~grasp_cell.env.gym.GraspCellEnv.metadata` at construction. ``"rgb_array_list"`` is Gymnasium's
    collection of ``rgb_array`` frames."""
    spec_kw = {k: kwargs.pop(k) for k in _SPEC_KWARGS if k in kwargs}
    shown = {k: kwargs.pop(k) for k in _WRAPPER_KWARGS if k in kwargs}
    if "spec" in kwargs and spec_kw:
        raise ConfigError(f"GraspCellEnv spec= with {', '.join(spec_kw)}=: give the spec or its arguments")
    collect = kwargs.get("render_mode") == "rgb_array_list"
    if collect:
        kwargs["render_mode"] = "rgb_array"
    present_args = present_arguments(**shown)  # checked before the env is built
    env: gymnasium.Env = GraspCellEnv(kwargs.pop("spec", None) or env_spec(**spec_kw), **kwargs)
    env = present(env, *present_args)
    if collect:
        from gymnasium.wrappers import RenderCollection  # noqa: PLC0415

        return RenderCollection(env)
    return env


def present_arguments(normalize: bool = False, channel_axis: bool = False,
                      image_size: tuple[int, int] | None = None) -> tuple[bool, bool, tuple[int, int] | None]:
    """make_env's presentation arguments, checked (one-line errors naming them)."""
    for flag, switch in (("normalize", normalize), ("channel_axis", channel_axis)):
        if not isinstance(switch, (bool, np.bool_)):  # bool("no") is True
            raise ConfigError(f"GraspCellEnv {flag}={switch!r}: must be True or False")
    if image_size is not None and (not isinstance(image_size, (tuple, list)) or len(image_size) != 2 or not all(
            isinstance(v, (int, np.integer)) and not isinstance(v, bool) and v >= 8 for v in image_size)):
        raise ConfigError(f"GraspCellEnv image_size={image_size!r}: give (height, width), integers >= 8")
    return bool(normalize), bool(channel_axis), None if image_size is None else (int(image_size[0]),
                                                                                 int(image_size[1]))
