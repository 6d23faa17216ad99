"""One grasping trial in two halves, the seam between a world and a grasp policy.

A *world* is where grasps are tried: the MuJoCo cell (:class:`grasp_cell.cell.control.CellWorld`)
or the section 2 mechanical model (:class:`grasp_cell.study.world.MechanicalWorld`). A *policy*
(:mod:`grasp_cell.grasping.policies`) chooses grasps. One trial is::

    obs = world.observe(object_name, rng)        # place the object, top image, vision
    proposal = policy.propose(obs, policy_rng)   # two boundary points and why
    record = world.act(obs, proposal)            # safety, grasp, lift, grade, put back
    policy.update(obs, proposal, record)         # learn from the outcome

:func:`run_trial` is exactly that. An :class:`Observation` holds only what the robot may know:
the grey top image, its silhouette, the object's name and the world's grasp primitives
(:class:`GraspKit`: calibration scale, locating, quality, safety), nothing of the simulator's
hidden state.
"""

from __future__ import annotations

import json
import math
from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar, Protocol, TypedDict, runtime_checkable

import numpy as np

from grasp_cell._io import write_atomic
from grasp_cell.errors import ConfigError, MemoryFileError
from grasp_cell.grasping.kit import GraspKit, Quality

if TYPE_CHECKING:
    from grasp_cell.vision import Silhouette

__all__ = ["REPLAYS", "REPLAY_OBSERVATIONS", "REPLAY_OUTCOMES", "BatchWorld", "FrozenPolicy", "GraspKit",
           "GraspPolicy", "GraspProposal", "Learned", "Observation", "TrialRecord", "TrialResult", "World",
           "ask_policy", "check_policy", "complete_trial", "outcome_values", "run_trial"]

@dataclass(frozen=True, eq=False)
class Observation:
    """What the robot knows when it chooses a grasp: the top image and what vision made of it."""

    object: str
    image: np.ndarray  # (H, W) uint8 grey top image
    silhouette: Silhouette | None  # None: vision saw no object (``failure`` says why)
    kit: GraspKit
    calibration: Any = None  # the cell's TopCalibration (None in the mechanical model)
    failure: str | None = None


@dataclass(frozen=True)
class GraspProposal:
    """A policy's grasp: two boundary indices, the location parameters and the path that chose
    them. ``p1``/``p2`` None: nothing could be proposed (``reason`` says why, else
    "no grasp located (path)"). The learner's matching details ride along for the trial log."""

    path: str
    f1: float | None = None  # px along the main axis from the centre of mass to t1
    f2: float | None = None  # rad from the internal normal at p1
    p1: int | None = None  # index into silhouette.boundary
    p2: int | None = None
    quality: Quality | None = None
    matched_id: int | None = None  # the stored example matched in quality space
    match_box: float | None = None  # the box size it matched with (paper units)
    expected_grade: float | None = None
    source_id: int | None = None  # the stored grasp whose (f1, f2) were used (path "stored")
    candidates: int = 0  # heuristic candidates drawn
    reason: str | None = None

    @property
    def located(self) -> bool:
        """True when the proposal names two points."""
        return self.p1 is not None and self.p2 is not None

    def failure(self) -> str:
        """The trial's reason when nothing was located."""
        return self.reason or f"no grasp located ({self.path})"


@dataclass(frozen=True)
class TrialRecord:
    """Everything one trial did. SI units (m, rad); ``to_json`` gives the CLI's mm / deg keys.

    ``f1`` is in the strategies' unit, pixels of the top image along the main axis; ``f1_m`` the
    same on the mapping plane. ``sag_true`` is MuJoCo's truth (optimal minus the true lowest
    point over the side frames), for checking the grading only. ``reason`` is None when the trial
    ran to the end (even if the object then fell: grade 0, ``grading_reason`` says why);
    otherwise it names the step that failed. The mechanical model fills the grasp fields only.
    """

    object: str
    seed: int | None
    grade: float = 0.0
    reason: str | None = None
    path: str = ""  # how the grasp was chosen: the policy's path
    p1_px: tuple[float, float] | None = None
    p2_px: tuple[float, float] | None = None
    f1: float | None = None  # px
    f2: float | None = None  # rad
    f1_m: float | None = None
    a1: float | None = None  # rad
    a2: float | None = None  # rad
    d9: float | None = None  # fraction of h1
    safe: bool | None = None
    safety_reason: str = ""
    x: float | None = None  # m
    y: float | None = None  # m
    theta: float | None = None  # rad
    gripper: str | None = None  # gripper state after closing
    held: bool = False  # the grading saw the object held at the side camera
    min_height: float | None = None  # m, from the side images
    optimal_height: float | None = None  # m
    sag_true: float | None = None  # m, MuJoCo truth
    grading_reason: str = ""
    put_back: bool | None = None  # the object was put down again (None: not attempted)
    moves: dict[str, tuple[bool, float]] = field(default_factory=dict)  # step: (reached, error [m])
    sim_s: float = 0.0  # simulated time of the trial after placing [s]
    renders: int = 0
    timings: dict[str, float] = field(default_factory=dict)  # wall [s] per step, in order
    wall_s: float = 0.0
    images: dict[str, Any] = field(default_factory=dict, compare=False, repr=False)

    def to_json(self, wall: bool = True) -> dict[str, Any]:
        """The CLI's JSON object; ``wall=False`` drops the wall times."""
        def r(v: float | None, k: float = 1.0, nd: int = 4) -> float | None:
            return None if v is None or not math.isfinite(v) else round(float(v) * k, nd)

        def pt(p: tuple[float, float] | None) -> list[float] | None:
            return None if p is None else [round(float(p[0]), 2), round(float(p[1]), 2)]

        deg = 180 / math.pi
        out: dict[str, Any] = {
            "object": self.object, "seed": self.seed,
            "p1_px": pt(self.p1_px), "p2_px": pt(self.p2_px),
            "f1_mm": r(self.f1_m, 1e3, 3), "f2_deg": r(self.f2, deg, 3),
            "a1_deg": r(self.a1, deg, 3), "a2_deg": r(self.a2, deg, 3),
            "d9": r(self.d9, 1.0, 5), "safe": self.safe, "grade": round(float(self.grade), 3),
            "min_height_mm": r(self.min_height, 1e3, 3),
            "optimal_height_mm": r(self.optimal_height, 1e3, 3),
            "sag_true_mm": r(self.sag_true, 1e3, 3), "reason": self.reason,
            "path": self.path, "f1_px": r(self.f1, 1.0, 3), "safety_reason": self.safety_reason,
            "x_m": r(self.x, 1.0, 6), "y_m": r(self.y, 1.0, 6), "theta_deg": r(self.theta, deg, 3),
            "gripper": self.gripper, "held": self.held, "grading_reason": self.grading_reason,
            "put_back": self.put_back, "sim_s": round(self.sim_s, 4), "renders": self.renders,
            "moves": {k: {"reached": ok, "error_mm": round(err * 1e3, 3)} for k, (ok, err) in self.moves.items()},
        }
        if wall:
            out["wall_s"] = round(self.wall_s, 4)
            out["timings_s"] = {k: round(v, 5) for k, v in self.timings.items()}
        return out


class World(Protocol):
    """Where grasps are tried: observe a placed object, then act on one proposal; ``close``
    frees what the world holds (the cell's renderers), once it is no longer needed."""

    def observe(self, object_name: str, rng: np.random.Generator) -> Observation: ...

    def act(self, obs: Observation, proposal: GraspProposal) -> TrialRecord: ...

    def close(self) -> None: ...


@runtime_checkable
class BatchWorld(Protocol):
    """A world that serves many trials per call (the warp engine): every pending observation in
    one call, every pending act in one call, results in the order asked."""

    def close(self) -> None: ...

    def observe_many(self, requests: Sequence[tuple[str, np.random.Generator]]) -> list[Observation]: ...

    def act_many(self, pairs: Sequence[tuple[Observation, GraspProposal]]) -> list[TrialRecord]: ...


def outcome_values(proposal: GraspProposal, record: TrialRecord
                   ) -> tuple[float | None, float | None, float | None, float | None, float | None]:
    """(a1, a2, d9, f1, f2) of a trial: the world's record, else what the policy proposed."""
    q = proposal.quality or (None, None, None)

    def fl(v: Any) -> float | None:
        return None if v is None else float(v)

    return (fl(record.a1 if record.a1 is not None else q[0]),
            fl(record.a2 if record.a2 is not None else q[1]),
            fl(record.d9 if record.d9 is not None else q[2]),
            fl(record.f1 if record.f1 is not None else proposal.f1),
            fl(record.f2 if record.f2 is not None else proposal.f2))


#: How a resumed run retells a logged trial to a fresh policy (:attr:`GraspPolicy.replay`).
REPLAY_OUTCOMES, REPLAY_OBSERVATIONS = "outcomes", "observations"
REPLAYS = (REPLAY_OUTCOMES, REPLAY_OBSERVATIONS)


class Learned(TypedDict, total=False):
    """What :meth:`GraspPolicy.update` reports for the trial log (every key optional)."""

    stored_example: int | None  # id of the example the trial stored
    removed_example: int | None  # id of the example it removed
    n_examples: int  # examples held after the trial (0: none); a resumed run checks it


class GraspPolicy(ABC):
    """The contract of every grasp policy: the paper's heuristics and learner, section 5.4's
    design, a researcher's own class (``"mypkg.module:MyPolicy"``).

    A policy **must** implement :meth:`propose`, drawing every random number from the ``rng``
    it is given. It **may** implement:

    - :meth:`update` to learn from a trial's outcome; it returns :class:`Learned` (the trial
      log's ``stored_example``, ``removed_example`` and ``n_examples``);
    - :meth:`state` / :meth:`set_state` to hand its learned state over as JSON-able data (a
      worker returns it to the driver; :meth:`save` / :meth:`load` write and read it as JSON,
      atomically);
    - :meth:`memory_of` when that state holds section 3.7's memory of stored grasps (the run
      writes it as ``memory.json`` and builds Table 2 from it).

    Class attributes: ``name`` (the trial log's path prefix and the error messages' name) and
    ``replay``: how a resumed run retells the logged trials to a fresh policy, through
    :meth:`update` with ``obs=None`` (``"outcomes"``, the default) or with the observation
    rebuilt from the trial's seed (``"observations"``, for a policy that learns from what it
    saw). :func:`check_policy` checks all of this when a policy is made.
    """

    name: str = ""
    replay: ClassVar[str] = REPLAY_OUTCOMES

    @abstractmethod
    def propose(self, obs: Observation, rng: np.random.Generator) -> GraspProposal:
        """A grasp on ``obs`` (``p1``/``p2`` None and a ``reason`` when there is none)."""

    def update(self, obs: Observation | None, proposal: GraspProposal, record: TrialRecord
               ) -> Learned:
        """Learn from one trial (``obs`` None while a resumed run replays, see ``replay``);
        the default learns nothing."""
        return {}

    def state(self) -> dict[str, Any] | None:
        """The learned state as JSON-able data (None: nothing learned)."""
        return None

    def set_state(self, state: dict[str, Any], source: str = "state") -> None:
        """Take over a :meth:`state` (``source`` names it in errors); the default has none."""
        raise ConfigError(f"{source}: policy {self.name!r} has no state to load")

    def memory_of(self, state: dict[str, Any], source: str = "state") -> Any | None:
        """Section 3.7's memory (:class:`grasp_cell.grasping.learner.memory.Memory`) in a :meth:`state` of
        this policy, if it keeps one; else None."""
        return None

    def n_examples(self) -> int:
        """Stored examples the policy holds now (the trial log's ``n_examples``; 0: it keeps none)."""
        return 0

    def frozen(self) -> GraspPolicy:
        """This policy with its memory frozen: it proposes as it does now and learns nothing."""
        return FrozenPolicy(self)

    def save(self, path: str | Path) -> None:
        """Write :meth:`state` as JSON atomically."""
        state = self.state()
        if state is None:
            raise ConfigError(f"policy {self.name!r} has no state to save")
        write_atomic(path, json.dumps(state, indent=1) + "\n")

    def load(self, path: str | Path) -> None:
        """Read a state written by :meth:`save` (:meth:`set_state`)."""
        try:
            data = json.loads(Path(path).read_text(encoding="utf-8"))
        except (OSError, ValueError, RecursionError) as exc:
            raise MemoryFileError(f"{path}: cannot read the policy's state ({exc})") from None
        if not isinstance(data, dict):
            raise MemoryFileError(f"{path}: not a policy state file (expected a JSON object)")
        self.set_state(data, str(path))


class FrozenPolicy(GraspPolicy):
    """A policy whose memory does not change (:meth:`GraspPolicy.frozen`): it proposes as
    ``inner`` does and learns nothing; ``n_examples`` (what it started with) goes to the trial log."""

    def __init__(self, inner: GraspPolicy) -> None:
        self.inner, self._n = inner, int(inner.n_examples())
        self.name = f"{inner.name} (frozen)"
        self.replay = inner.replay  # type: ignore[misc]

    def propose(self, obs: Observation, rng: np.random.Generator) -> GraspProposal:
        return self.inner.propose(obs, rng)

    def update(self, obs: Observation | None, proposal: GraspProposal, record: TrialRecord) -> Learned:
        return {"n_examples": self._n}

    def n_examples(self) -> int:
        return self._n

    def state(self) -> dict[str, Any] | None:
        return self.inner.state()


def check_policy(policy: Any, name: str) -> GraspPolicy:
    """``policy`` if it keeps the :class:`GraspPolicy` contract, else a one-line ConfigError
    naming ``name`` (a registry name or an import path)."""
    if not isinstance(policy, GraspPolicy):
        raise ConfigError(f"policy {name!r}: {type(policy).__name__} is not a GraspPolicy "
                          "(subclass grasp_cell.trial.GraspPolicy and implement propose)")
    if policy.replay not in REPLAYS:
        raise ConfigError(f"policy {name!r}: replay = {policy.replay!r}: choose one of {', '.join(REPLAYS)}")
    if not isinstance(policy.name, str):
        raise ConfigError(f"policy {name!r}: its name must be a string, got {type(policy.name).__name__}")
    return policy


@dataclass(frozen=True)
class TrialResult:
    """One trial's proposal, record, and what the policy reported when it learned."""

    proposal: GraspProposal
    record: TrialRecord
    learned: Learned


def ask_policy(policy: GraspPolicy, obs: Observation, rng: np.random.Generator) -> GraspProposal:
    """The policy's proposal on ``obs``, checked (:func:`check_proposal`); where vision saw
    nothing there is nothing to ask."""
    if obs.silhouette is None:
        return GraspProposal(path="none", reason=obs.failure)
    return check_proposal(policy, policy.propose(obs, rng), len(obs.silhouette.boundary))


def _policy_name(policy: Any) -> str:
    return getattr(policy, "name", "") or type(policy).__name__


def check_proposal(policy: Any, proposal: Any, n_boundary: int) -> GraspProposal:
    """``proposal`` if it is a :class:`GraspProposal` whose ``p1``/``p2`` are both None or both
    indices into the boundary's ``n_boundary`` points; otherwise a one-line :class:`ConfigError`
    naming the policy and the value (a NaN, a float, a negative index that Python would wrap
    to a real pixel, an index past the end)."""
    name = _policy_name(policy)
    if not isinstance(proposal, GraspProposal):
        raise ConfigError(f"policy {name!r}: propose() returned {proposal!r}, not a GraspProposal")
    if (proposal.p1 is None) != (proposal.p2 is None):
        raise ConfigError(f"policy {name!r}: p1 = {proposal.p1!r} and p2 = {proposal.p2!r}: give both "
                          "boundary indices or neither (with a reason)")
    for key in ("p1", "p2"):
        value = getattr(proposal, key)
        if value is None:
            continue
        if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
            raise ConfigError(f"policy {name!r}: {key} = {value!r} is not an integer index into the "
                              f"object's boundary (0..{n_boundary - 1})")
        if not 0 <= int(value) < n_boundary:
            raise ConfigError(f"policy {name!r}: {key} = {int(value)} is outside the object's boundary "
                              f"(0..{n_boundary - 1})")
    return proposal


def run_trial(world: World, object_name: str, policy: GraspPolicy, rng: np.random.Generator,
              policy_rng: np.random.Generator | None = None) -> TrialResult:
    """Observe, ask the policy, act, tell the policy. ``rng`` places the object (and, without
    ``policy_rng``, also feeds the policy's draws, continuing the same stream)."""
    obs = world.observe(object_name, rng)
    return complete_trial(obs, policy, rng if policy_rng is None else policy_rng, world.act)


def complete_trial(obs: Observation, policy: GraspPolicy, policy_rng: np.random.Generator,
                   act: Callable[[Observation, GraspProposal], TrialRecord], *,
                   before_act: Callable[[Observation, GraspProposal], None] | None = None) -> TrialResult:
    """The rest of a trial once ``obs`` is taken: ask the policy, ``act``, tell the policy; the one
    loop every trial runs through (:func:`run_trial`, the cell's ``Trial.run``, the physics
    study). ``before_act`` sees the proposal while the world is still as observed."""
    proposal = ask_policy(policy, obs, policy_rng)
    if before_act is not None:
        before_act(obs, proposal)
    record = act(obs, proposal)
    learned = policy.update(obs, proposal, record)
    return TrialResult(proposal, record, learned)
