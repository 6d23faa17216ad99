"""The cell as a Gymnasium environment: one episode is one grasping trial (a contextual bandit).

``reset`` places an object (drawn from the object set, or ``options={"object": name}``), renders
the top camera and runs vision; ``step(action)`` grasps, lifts and grades at the side camera:
``reward = grade / 100`` (the put-back of step 8 is simulated only with ``render_mode``, where
``render()`` can show it; no reward depends on it). With ``attempts=N`` a failed attempt (grade below
``success_grade``) is followed by another on the same object, placed again exactly where it lay.

Everything a trial does is :class:`grasp_cell.cell.control.Trial`'s ``observe`` / ``act`` through a
:class:`~grasp_cell.cell.control.CellWorld`; actions become grasps through the explicit policies
(:class:`~grasp_cell.grasping.policies.ExplicitParams`, :class:`~grasp_cell.grasping.policies.ExplicitPoints`),
so an unlocatable or unsafe grasp is an ordinary outcome (reward 0, ``info["reason"]``).

``info`` after a step: ``object``, ``grade``, ``success``, ``attempt``, the grasp's quality
``a1``/``a2`` [rad] and ``d9``, ``safe``, ``reason`` (None when the trial ran to the end),
``grading_reason``, ``min_height`` [m], ``f1_px``/``f1_m``/``f2``, ``p1_px``/``p2_px`` and the
policy ``path``; None where the trial did not get that far.

What decides the results is one value, :class:`EnvRunSpec` (the run's
:class:`~grasp_cell.experiments.spec.RunSpec`: objects, realism, the cell's physics, engine and
batch, success grade; and the trial's sections), checked by the run's own rules
(:data:`~grasp_cell.experiments.spec.EXCLUSIONS`); how the observation and action are presented
to a learner (normalised, resized, a channel axis) is Gymnasium wrappers
(:mod:`grasp_cell.env.wrappers`). :func:`~grasp_cell.env.wrappers.make_env`, ``gymnasium.make``'s entry point, builds
both from keyword arguments.

The cell (MuJoCo model, renderers, calibration) is built on the first ``reset``, never in
``__init__``: Gymnasium's ``AsyncVectorEnv`` builds one env in the parent to read its spaces, and
a renderer must not be inherited by forked workers (use ``vector_kwargs={"context": "spawn"}``).
"""

from __future__ import annotations

import copy
import functools
import math
import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any, SupportsFloat

import gymnasium
import numpy as np
from gymnasium import spaces

from grasp_cell._gl import claim_render_process
from grasp_cell.cell.camera.realism import RealismProfile, active, load_profile
from grasp_cell.cell.control import CellWorld, Trial
from grasp_cell.cell.engines.batch import BatchConfig, BatchWorld
from grasp_cell.cell.objects.lookup import get_object
from grasp_cell.cell.objects.sets import ObjectRef, load_object_set
from grasp_cell.cell.workcell import compile_cell
from grasp_cell.config import ENGINES, LearningConfig, StrategyConfig, TrialConfig, WorkcellConfig
from grasp_cell.errors import ConfigError
from grasp_cell.experiments.spec import EXCLUSIONS, Execution, RunSpec
from grasp_cell.grasping.simple import ExplicitParams, ExplicitPoints
from grasp_cell.trial import GraspPolicy, GraspProposal, Observation, TrialRecord, ask_policy

__all__ = ["ACTION_FIELDS", "ACTION_MODES", "OBSERVATION_MODES", "VECTOR_FIELDS", "EnvRunSpec", "GraspCellEnv",
           "check_action", "env_spec"]

#: the action's components, by action mode
ACTION_FIELDS = {"params": ("f1", "f2"), "points": ("x1", "y1", "x2", "y2")}
ACTION_MODES = tuple(ACTION_FIELDS)
#: the simulators an env can run on: MuJoCo's C library, or MuJoCo Warp (the [warp] extra)
OBSERVATION_MODES = ("dict", "vector")
#: the silhouette summary, in pixels of the top image (angle in rad, area in px^2)
VECTOR_FIELDS = ("center_x", "center_y", "axis_angle", "h1", "h2", "area")
_OPTIONS = ("object",)

def _claim_renderer() -> None:
    if not claim_render_process():
        raise ConfigError("GraspCellEnv: this process was forked from one that renders the cell; "
                          "start vector workers with spawn: make_vec(..., vectorization_mode=\"async\", "
                          "vector_kwargs={\"context\": \"spawn\"})")


def _object_refs(objects: str | os.PathLike[str] | Sequence[str | ObjectRef]) -> tuple[ObjectRef, ...]:
    """An object set by name or TOML file, or a sequence of registry names / ObjectRefs."""
    if isinstance(objects, (str, os.PathLike)):
        return load_object_set(objects, option="GraspCellEnv objects=")
    if not isinstance(objects, (Sequence, set, frozenset)) or isinstance(objects, bytes):
        raise ConfigError(f"GraspCellEnv objects={objects!r}: give an object set's name, a TOML file or a "
                          "list of object names")
    bad = [o for o in objects if not isinstance(o, (str, os.PathLike, ObjectRef))]
    if bad:
        raise ConfigError(f"GraspCellEnv objects: {bad[0]!r} is not an object name, a mesh path or an ObjectRef")
    refs = tuple(o if isinstance(o, ObjectRef) else ObjectRef(str(o), str(o)) for o in objects)
    if not refs:
        raise ConfigError("GraspCellEnv objects: give at least one object")
    names = [r.name for r in refs]
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:  # reset draws an object uniformly: a name twice would be drawn twice as often
        raise ConfigError(f"GraspCellEnv objects: {', '.join(map(repr, twice))} given twice")
    for r in refs:
        get_object(r.source, mass=r.mass, scale=r.scale)  # a bad name fails here, not mid-run
    return refs


def check_action(action: Any, names: Sequence[str], space: spaces.Box) -> np.ndarray:
    """``action`` as float64 in ``space`` (components ``names``), or a ValueError naming the
    component that is not a finite number in the space."""
    try:
        raw = np.asarray(action)
    except (TypeError, ValueError):
        raw = np.asarray(None)
    # real numbers only: strings ('0'), booleans and complex numbers would all convert to floats
    if raw.dtype.kind not in "iuf":
        raise ValueError(f"GraspCellEnv action {action!r}: expected {len(names)} real numbers "
                         f"({', '.join(names)})")
    a = raw.astype(np.float64)
    if a.shape != (len(names),):
        raise ValueError(f"GraspCellEnv action: shape {a.shape}, expected ({len(names)},) "
                         f"({', '.join(names)})")
    low, high = space.low.astype(np.float64), space.high.astype(np.float64)
    for name, v, lo, hi in zip(names, a, low, high):
        if not (math.isfinite(v) and lo <= v <= hi):
            raise ValueError(f"GraspCellEnv action {name} = {v!r}: must be a finite number in "
                             f"[{lo:g}, {hi:g}]")
    return a


def sample_valid(rng: np.random.Generator, tries: int, space: spaces.Box,
                 valid: Callable[[np.ndarray], bool]) -> np.ndarray | None:
    """A uniform draw from ``space`` that ``valid`` accepts, or None after ``tries`` draws
    (``rng``: the caller's seeded generator; both checked, one-line errors)."""
    if not isinstance(rng, np.random.Generator):
        raise ConfigError(f"GraspCellEnv.sample_valid_action rng={rng!r}: give a numpy.random.Generator "
                          "(np.random.default_rng(seed))")
    if isinstance(tries, bool) or not isinstance(tries, (int, np.integer)) or tries < 1:
        raise ConfigError(f"GraspCellEnv.sample_valid_action tries={tries!r}: must be an integer >= 1")
    for _ in range(tries):
        a = rng.uniform(space.low, space.high).astype(np.float32)
        if valid(a):
            return a
    return None


@functools.lru_cache(maxsize=4)
def _top_resolution(config: WorkcellConfig) -> tuple[int, int]:
    """(width, height) of the top camera, read from the scene (no renderer is made; once per
    process and config: every env of a vector shares it)."""
    model = compile_cell(None, config)
    w, h = model.cam_resolution[model.camera("top").id]
    return int(w), int(h)


@dataclass(frozen=True)
class EnvRunSpec:
    """What decides an env's results: the run's :class:`~grasp_cell.experiments.spec.RunSpec` and
    the trial's own sections.

    From ``run``: ``objects`` (empty: the ``experiment``'s names, else the ``experiment2`` set),
    ``realism``, ``cell`` (the cell's physics), ``engine`` and ``batch``, and
    ``learning.success_grade`` (a success ends an episode); the protocol's sizes, seeds and
    baseline are an experiment's and unused here (the env's user is the policy, seeded by
    ``reset``). ``trial`` and ``strategy`` are the env's own: a :class:`RunSpec` has no such
    sections (every experiment runs the default trial, and its ``run.json`` stays as it is), so
    they sit beside it rather than in it. Build one from the env's keyword arguments with
    :func:`env_spec`."""

    run: RunSpec = field(default_factory=RunSpec)
    trial: TrialConfig = field(default_factory=TrialConfig)
    strategy: StrategyConfig = field(default_factory=StrategyConfig)


def env_spec(objects: str | os.PathLike[str] | Sequence[str | ObjectRef] = "experiment2", *,
             realism: str | os.PathLike[str] | RealismProfile | None = None, engine: str = "mujoco",
             batch: BatchConfig | None = None, success_grade: float = LearningConfig().success_grade,
             config: TrialConfig = TrialConfig(), strategy_config: StrategyConfig = StrategyConfig()) -> EnvRunSpec:
    """The :class:`EnvRunSpec` of the env's keyword arguments (each bad value a one-line
    :class:`~grasp_cell.errors.ConfigError` naming the argument): ``objects`` an object set's name
    or TOML file, or registry names / :class:`~grasp_cell.cell.objects.sets.ObjectRef` s;
    ``realism`` a profile name, TOML file or :class:`~grasp_cell.cell.camera.realism.RealismProfile`;
    ``engine``/``batch`` the simulator (:data:`~grasp_cell.config.ENGINES`); ``success_grade`` the
    grade that ends an episode; ``config``/``strategy_config`` the trial's sections."""
    if (isinstance(success_grade, bool) or not isinstance(success_grade, (int, float, np.number))
            or not 0.0 < float(success_grade) <= 100.0):  # NaN fails the comparison too
        raise ConfigError(f"GraspCellEnv success_grade={success_grade!r}: must be a grade in (0, 100]")
    if engine not in ENGINES:
        raise ConfigError(f"GraspCellEnv engine={engine!r}: choose one of {', '.join(ENGINES)}")
    if batch is not None and not isinstance(batch, BatchConfig):
        raise ConfigError(f"GraspCellEnv batch={batch!r}: give a grasp_cell.cell.engines.batch.BatchConfig")
    refs = _object_refs(objects)
    # a profile name or TOML file (grasp_cell.cell.camera.realism), checked now: clean by default
    profile = active(load_profile(realism, "GraspCellEnv realism="))
    learning = replace(LearningConfig(), success_grade=float(success_grade))
    run = RunSpec(learning=learning, objects=refs, realism=profile, engine=engine,
                  batch=(batch or BatchConfig(worlds=1)) if engine == "warp" else batch)
    return EnvRunSpec(run, config, strategy_config)


#: the env's argument for each setting of the warp engine's exclusions (its errors name them)
_ARGUMENTS = {"--realism": "realism", "--max-cells": "max_cells", "--worlds / --device / --renderer": "batch"}


def _check_exclusions(spec: EnvRunSpec, max_cells: int | None) -> RunSpec:
    """The run's checks (:meth:`RunSpec.check`, :data:`~grasp_cell.experiments.spec.EXCLUSIONS`):
    the combinations come from the run's rules, the errors name the env's arguments; the spec
    with clean realism as None."""
    run, execution = spec.run.replace(realism=active(spec.run.realism)), Execution(max_cells=max_cells)
    for rule in EXCLUSIONS:
        if not rule.applies(run, execution):
            continue
        if rule.first == "--engine mujoco" and rule.second in _ARGUMENTS:
            raise ConfigError(f"GraspCellEnv {_ARGUMENTS[rule.second]}=: only with engine='warp'")
        if rule.first == "--engine warp" and rule.second in _ARGUMENTS:
            name = _ARGUMENTS[rule.second]
            value = run.realism.name if name == "realism" and run.realism is not None else max_cells
            raise ConfigError(f"GraspCellEnv {name}={value!r}: not with engine='warp' (use engine='mujoco')")
        raise ConfigError(f"GraspCellEnv: {rule.first} with {rule.second}: {rule.why}")
    return run.check(execution)


class GraspCellEnv(gymnasium.Env):
    """The MuJoCo cell, one grasp per step (see the module docstring).

    ``spec``: what decides the results (:class:`EnvRunSpec`, or a
    :class:`~grasp_cell.experiments.spec.RunSpec` with the default trial; None: the
    ``experiment2`` objects, clean cell); :func:`env_spec` builds one from keyword arguments, and
    :func:`~grasp_cell.env.wrappers.make_env` (``gymnasium.make``'s entry point) takes them all.
    ``action="params"``: (f1, f2), f1 in [-1, 1] along the main axis from the centre of mass,
    normalised by the silhouette's extent on that side (-1: the h1 end, +1: the h2 end), f2 [rad]
    in [-pi/2, pi/2] from the internal normal at p1 (Figure 8). ``action="points"``: (x1, y1, x2,
    y2) top-image pixels, each snapped to the nearest boundary pixel. ``observation="dict"``:
    {"image": the grey top image, "vector": :data:`VECTOR_FIELDS`}; ``"vector"``: only the vector.
    ``attempts``: grasps per episode; ``render_mode="rgb_array"``: :meth:`render` shows the cell;
    ``max_cells``: compiled cells kept (how it runs, never a result; cell engine only).
    The spec's ``realism`` gives noisy cameras, varied lights and colours; its ``engine="warp"``
    runs the trials on MuJoCo Warp (``batch``: a :class:`~grasp_cell.cell.engines.batch.BatchConfig`,
    default one world on Warp's CPU device; the ``[warp]`` extra), the same observations and
    records as the C path within the agreement of ``scripts/warp_agreement.py``; not with
    ``render_mode``, ``realism`` or ``max_cells``.

    For learners, the presentation is Gymnasium wrappers (:mod:`grasp_cell.env.wrappers`):
    :class:`~grasp_cell.env.wrappers.NormalizeVector` and
    :class:`~grasp_cell.env.wrappers.NormalizeAction` map the vector and every action component
    to [-1, 1], :class:`~grasp_cell.env.wrappers.ResizeImage` and
    :class:`~grasp_cell.env.wrappers.ChannelAxis` give a resized (H, W, 1) image for CNN policies.
    Most uniformly drawn actions name a grasp the cell refuses (unlocatable, or the open gripper
    would hit the object): :meth:`action_valid` checks one without running physics,
    :meth:`sample_valid_action` draws a valid one, :meth:`action_mask` masks an n x n grid of
    (f1, f2) actions (:meth:`action_grid`).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": TrialConfig().video_fps}
    action_space: spaces.Box  # a Box in every action mode

    def __init__(self, spec: EnvRunSpec | RunSpec | None = None, *, action: str = "params",
                 observation: str = "dict", attempts: int = 1, render_mode: str | None = None,
                 max_cells: int | None = None) -> None:
        value: object  # the arguments checked below, of several types
        for field_name, value, valid in (("action", action, ACTION_MODES),
                                         ("observation", observation, OBSERVATION_MODES),
                                         ("render_mode", render_mode, (None, *self.metadata["render_modes"]))):
            if value not in valid:
                raise ConfigError(f"GraspCellEnv {field_name}={value!r}: choose one of {', '.join(map(str, valid))}")
        if isinstance(attempts, bool) or not isinstance(attempts, (int, np.integer)) or attempts < 1:
            raise ConfigError(f"GraspCellEnv attempts={attempts!r}: must be an integer >= 1")
        if max_cells is not None and (isinstance(max_cells, bool) or not isinstance(max_cells, (int, np.integer))
                                      or max_cells < 1):
            raise ConfigError(f"GraspCellEnv max_cells={max_cells!r}: must be an integer >= 1 (or None: all)")
        if spec is None:
            spec = env_spec()
        elif isinstance(spec, RunSpec):
            spec = EnvRunSpec(spec)
        elif not isinstance(spec, EnvRunSpec):
            raise ConfigError(f"GraspCellEnv spec={spec!r}: give a grasp_cell.env.gym.EnvRunSpec or a RunSpec")
        if spec.run.world != "cell":
            raise ConfigError(f"GraspCellEnv world={spec.run.world!r}: the env runs the cell (world='cell')")
        grade = spec.run.learning.success_grade
        if not 0.0 < float(grade) <= 100.0:
            raise ConfigError(f"GraspCellEnv success_grade={grade!r}: must be a grade in (0, 100]")
        if spec.run.engine == "warp" and render_mode is not None:
            # the warp engine batches the cell's trial script: no overview frames
            raise ConfigError(f"GraspCellEnv render_mode={render_mode!r}: not with engine='warp' (use engine='mujoco')")
        run = _check_exclusions(spec, max_cells)
        if not run.objects:
            run = run.replace(objects=_object_refs("experiment2" if run.experiment is None
                                                   else list(run.experiment.objects)))
        #: what decides this env's results (clean realism as None; the objects resolved)
        self.run_spec = EnvRunSpec(run, spec.trial, spec.strategy)
        self.engine, self._batch = run.engine, run.batch or BatchConfig(worlds=1)
        self.refs = run.objects
        self.object_names = tuple(r.name for r in self.refs)
        self.action_mode, self.observation_mode = action, observation
        self.attempts, self.success_grade = int(attempts), float(grade)
        self.render_mode = render_mode
        self.realism = run.realism
        self._max_cells = max_cells
        w, h = _top_resolution(run.cell or WorkcellConfig())
        vec = spaces.Box(low=np.zeros(6, np.float32),
                         high=np.array([w - 1, h - 1, math.pi, math.hypot(w, h), math.hypot(w, h), w * h],
                                       np.float32), dtype=np.float32)
        self._vector_space = vec
        self.observation_space = vec if observation == "vector" else spaces.Dict(
            {"image": spaces.Box(0, 255, (h, w), np.uint8), "vector": vec})
        if action == "params":
            self.action_space = spaces.Box(np.array([-1.0, -math.pi / 2], np.float32),
                                           np.array([1.0, math.pi / 2], np.float32), dtype=np.float32)
        else:
            self.action_space = spaces.Box(np.zeros(4, np.float32),
                                           np.array([w - 1, h - 1, w - 1, h - 1], np.float32), dtype=np.float32)
        self._world: CellWorld | BatchWorld | None = None
        self._obs: Observation | None = None
        self._object: str | None = None
        self._place_state: Mapping[str, Any] | None = None
        self._attempt = 0

    # ---- Gymnasium API --------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[Any, dict[str, Any]]:
        """Place an object and observe it. ``seed`` fixes the object drawn, its placement and
        every draw of the episode; ``options={"object": name}`` fixes the object (then the
        placement is the one a trial seeded with ``seed`` gets, as in the experiments)."""
        super().reset(seed=seed)
        if options is not None and not isinstance(options, dict):
            raise ValueError(f"GraspCellEnv.reset options={options!r}: give a dict (e.g. {{'object': name}}) or None")
        options = dict(options or {})
        unknown = sorted(set(options) - set(_OPTIONS))
        if unknown:
            raise ValueError(f"GraspCellEnv.reset options: unknown key(s) {', '.join(unknown)} "
                             f"(use {', '.join(_OPTIONS)})")
        name = options.get("object")
        if name is None:
            name = self.object_names[int(self.np_random.integers(len(self.object_names)))]
        elif name not in self.object_names:
            raise ValueError(f"GraspCellEnv.reset options['object']={name!r}: not in this env's objects "
                             f"({', '.join(self.object_names)})")
        self._object, self._attempt = str(name), 0
        # the placement's generator state, so that a further attempt puts the object back exactly
        self._place_state = copy.deepcopy(self.np_random.bit_generator.state)
        self._obs = self._world_now().observe(self._object, self.np_random)
        return self.observation_of(self._obs), {"object": self._object, "attempt": 0}

    def step(self, action: Any) -> tuple[Any, SupportsFloat, bool, bool, dict[str, Any]]:
        """One grasp: reward = grade / 100. Terminated when the grasp succeeded (grade >=
        ``success_grade``) or the episode's last attempt is used."""
        if self._obs is None:
            raise gymnasium.error.ResetNeeded("GraspCellEnv.step: call reset() first (the episode ended)")
        values = self.native_action(action)
        proposal = ask_policy(self.policy_for(values, self._obs), self._obs, self.np_random)
        record = self._world_now().act(self._obs, proposal)
        self._attempt += 1
        info = self._info(record, proposal)
        done = info["success"] or self._attempt >= self.attempts
        if done:  # the final observation is the last one seen: nothing new is rendered
            obs_out = self.observation_of(self._obs)
            self._obs = None
        else:
            assert self._object is not None and self._place_state is not None  # set by reset()
            gen = np.random.Generator(np.random.PCG64())
            gen.bit_generator.state = copy.deepcopy(self._place_state)
            self._obs = self._world_now().observe(self._object, gen)
            obs_out = self.observation_of(self._obs)
        return obs_out, float(record.grade) / 100.0, bool(done), False, info

    def render(self) -> np.ndarray | None:
        """The overview camera's RGB frame of the cell as it is now (``render_mode="rgb_array"``), lit for
        a person to see the grasp (:meth:`~grasp_cell.cell.workcell.Workcell.render_lit`; the
        cameras the trial uses keep the scene's light)."""
        if self.render_mode is None:
            return None
        if self._object is None:
            raise gymnasium.error.ResetNeeded("GraspCellEnv.render: call reset() first")
        trial = self._world_now().trial(self._object)
        assert isinstance(trial, Trial)  # render_mode is refused with engine='warp'
        return trial.cell.render_lit("overview")

    def close(self) -> None:
        """Free the cells' renderers."""
        if self._world is not None:
            self._world.close()
            self._world = None
        self._obs = None
        super().close()

    # ---- helpers --------------------------------------------------------------------------------
    def _world_now(self) -> CellWorld | BatchWorld:
        if self._world is None:
            _claim_renderer()
            spec, run = self.run_spec, self.run_spec.run
            cell = run.cell or WorkcellConfig()
            if self.engine == "warp":  # one episode at a time: a batch of one world per call
                self._world = BatchWorld(spec.trial, spec.strategy, objects=self.refs, cell_config=cell,
                                         batch=self._batch)
                return self._world
            # step 8 (put back, retreat) only where render() can show it
            self._world = CellWorld(spec.trial, spec.strategy, objects=self.refs, max_cells=self._max_cells,
                                    cell_config=cell, realism=run.realism, put_back=self.render_mode is not None)
        return self._world

    def native_action(self, action: Any) -> np.ndarray:
        """The action as float64, or a ValueError naming the field that is out of the space."""
        return check_action(action, ACTION_FIELDS[self.action_mode], self.action_space)

    # ---- valid actions (the cell refuses most random grasps as unlocatable or unsafe) ----------
    def action_valid(self, action: Any) -> bool:
        """Whether the grasp ``action`` names on the current observation would be performed:
        two boundary points located (Figure 8) and the open gripper clear of the object
        (Appendix B), the checks ``step`` makes before the arm moves. No physics runs."""
        if self._obs is None:
            raise gymnasium.error.ResetNeeded("GraspCellEnv.action_valid: call reset() first")
        obs, sil = self._obs, self._obs.silhouette
        if sil is None:
            return False
        proposal = ask_policy(self.policy_for(self.native_action(action), obs), obs, np.random.default_rng(0))
        if proposal.p1 is None or proposal.p2 is None:  # not located
            return False
        return obs.kit.feasible(sil, int(proposal.p1), int(proposal.p2))

    def sample_valid_action(self, rng: np.random.Generator, tries: int = 200) -> np.ndarray | None:
        """A uniform draw from the action space (``rng``: the caller's seeded generator) that
        :meth:`action_valid` accepts, or None after ``tries`` draws."""
        return sample_valid(rng, tries, self.action_space, self.action_valid)

    def action_grid(self, n: int = 9) -> np.ndarray:
        """``action="params"`` only: the (n*n, 2) actions of an n x n grid over the action space
        (f1 slowest), in the space's own units: the actions :meth:`action_mask` masks."""
        if self.action_mode != "params":
            raise ConfigError("GraspCellEnv.action_grid: only with action='params' (points: use sample_valid_action)")
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or not 1 <= n <= 1000:
            raise ConfigError(f"GraspCellEnv.action_grid n={n!r}: must be an integer from 1 to 1000 (n x n actions)")
        lo, hi = self.action_space.low, self.action_space.high
        f1, f2 = np.meshgrid(np.linspace(lo[0], hi[0], n), np.linspace(lo[1], hi[1], n), indexing="ij")
        return np.stack([f1.ravel(), f2.ravel()], axis=1).astype(np.float32)

    def action_mask(self, n: int = 9) -> np.ndarray:
        """(n*n,) bool: which actions of :meth:`action_grid` are valid on the current observation."""
        return np.array([self.action_valid(a) for a in self.action_grid(n)], bool)

    def policy_for(self, a: np.ndarray, obs: Observation) -> GraspPolicy:
        """The explicit policy that proposes the grasp the (native) action ``a`` names on ``obs``."""
        if self.action_mode == "points":
            return ExplicitPoints((a[0], a[1]), (a[2], a[3]))
        sil = obs.silhouette
        if sil is None:  # ask_policy will not ask: vision saw nothing
            return ExplicitParams(0.0, float(a[1]))
        f1_px = a[0] * (sil.h1 if a[0] < 0 else sil.h2)
        return ExplicitParams(f1_px * obs.kit.m_per_px, float(a[1]))

    def observation_of(self, obs: Observation) -> Any:
        """The env's observation (this env's own, before any wrapper) of a trial's ``obs``."""
        s = obs.silhouette
        vec = (np.zeros(6, np.float32) if s is None else
               np.array([s.center[0], s.center[1], s.axis_angle, s.h1, s.h2, s.area_px], np.float32))
        # float32 rounding may nudge a value just past the space's bound
        vec = np.clip(vec, self._vector_space.low, self._vector_space.high)
        if self.observation_mode == "vector":
            return vec
        # a fresh image every call: callers keep observations (the final one repeats the last seen)
        return {"image": obs.image.copy(), "vector": vec}

    def _info(self, record: TrialRecord, proposal: GraspProposal) -> dict[str, Any]:
        return {
            "object": record.object, "attempt": self._attempt, "grade": float(record.grade),
            "success": bool(record.grade >= self.success_grade),
            "a1": record.a1, "a2": record.a2, "d9": record.d9, "safe": record.safe,
            "reason": record.reason if record.reason is not None else proposal.reason,
            "grading_reason": record.grading_reason, "min_height": record.min_height,
            "f1_px": record.f1, "f1_m": record.f1_m, "f2": record.f2, "p1_px": record.p1_px, "p2_px": record.p2_px,
            "path": record.path or proposal.path,
        }
