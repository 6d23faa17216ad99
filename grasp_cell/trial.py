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

import functools
import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

from grasp_cell.config import SafetyConfig, StrategyConfig
from grasp_cell.errors import ConfigError
from grasp_cell.grasping import features, safety, strategies

if TYPE_CHECKING:
    from grasp_cell.vision import Silhouette

__all__ = ["GraspKit", "GraspProposal", "Observation", "Policy", "TrialRecord", "TrialResult", "World",
           "ask_policy", "run_trial"]

Quality = tuple[float, float, float]  # (a1 [rad], a2 [rad], d9 [fraction of h1])


@functools.lru_cache(maxsize=64)
def _strategy(name: str, config: StrategyConfig, sigma_length: float | None) -> strategies.Strategy:
    return strategies.get_strategy(name, config, sigma_length=sigma_length)


@dataclass(frozen=True)
class GraspKit:
    """The grasp primitives of a world, at its camera's scale and with its gripper.

    ``m_per_px`` is the top image's scale at the plane the grasp points are mapped through;
    ``safety`` is Appendix B with this world's gripper; ``apply_safety`` whether the world
    refuses unsafe grasps; ``strategy_draws`` how often a heuristic draws again while its grasp
    is unsafe; ``s5_sigma_length`` the cell's s5 spread of f1 (None: the study's s5).
    """

    m_per_px: float
    safety: SafetyConfig
    strategies: StrategyConfig = StrategyConfig()
    apply_safety: bool = True
    strategy_draws: int = 20
    s5_sigma_length: float | None = None

    @property
    def side(self) -> int:
        """+1 or -1: the side of the main axis p1 is located on (``StrategyConfig.p1_side``)."""
        return -1 if self.strategies.p1_side == "-Y" else 1

    def strategy(self, name: str) -> strategies.Strategy:
        """This world's heuristic ``name`` (s1..s5; s5 with the world's f1 spread)."""
        return _strategy(name, self.strategies, self.s5_sigma_length if name == "s5" else None)

    def locate_grasp(self, sil: Silhouette, f1: float, f2: float) -> strategies.Grasp | strategies.Failure:
        """Figure 8: the grasp located by (f1 [px], f2 [rad]), or why not."""
        if not (math.isfinite(f1) and math.isfinite(f2)):
            return strategies.Failure(f"f1 = {f1}, f2 = {f2} are not finite")
        return strategies.locate(sil, f1, f2, self.side)

    def locate(self, sil: Silhouette, f1: float, f2: float) -> tuple[int, int] | None:
        """Boundary indices located by (f1 [px], f2 [rad]), or None."""
        g = self.locate_grasp(sil, f1, f2)
        return None if isinstance(g, strategies.Failure) else (g.i1, g.i2)

    @staticmethod
    def quality(sil: Silhouette, i1: int, i2: int) -> Quality | None:
        """(a1 [rad], a2 [rad], d9) of the grasp on boundary indices i1, i2; None if undefined."""
        f = features.features(sil, i1, i2)
        q = (f["a1"], f["a2"], f["d9"])
        return q if all(math.isfinite(v) for v in q) else None

    def safety_check(self, sil: Silhouette, i1: int, i2: int) -> safety.SafetyResult:
        """Appendix B with this world's gripper."""
        pts = sil.boundary.astype(float)
        return safety.check(sil.mask, pts[i1], pts[i2], self.m_per_px, self.safety)

    def feasible(self, sil: Silhouette, i1: int, i2: int) -> bool:
        """True when the world would perform this grasp (safe, or safety not applied)."""
        return not self.apply_safety or self.safety_check(sil, i1, i2).ok

    def propose_s5(self, sil: Silhouette, rng: np.random.Generator) -> tuple[float, float] | None:
        """One draw of this world's s5: (f1 [px], f2 [rad]), or None when it located nothing."""
        g = self.strategy("s5").draw(sil, rng)
        return None if isinstance(g, strategies.Failure) else (g.f1, g.f2)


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
    """Where grasps are tried: observe a placed object, then act on one proposal."""

    def observe(self, object_name: str, rng: np.random.Generator) -> Observation: ...

    def act(self, obs: Observation, proposal: GraspProposal) -> TrialRecord: ...


class Policy(Protocol):
    """What :func:`run_trial` needs of a policy (:class:`grasp_cell.grasping.policies.GraspPolicy`)."""

    def propose(self, obs: Observation, rng: np.random.Generator) -> GraspProposal: ...

    def update(self, obs: Observation | None, proposal: GraspProposal, record: TrialRecord
               ) -> dict[str, Any]: ...


@dataclass(frozen=True)
class TrialResult:
    """One trial's proposal, record, and what the policy reported when it learned."""

    proposal: GraspProposal
    record: TrialRecord
    learned: dict[str, Any]


def ask_policy(policy: Policy, obs: Observation, rng: np.random.Generator) -> GraspProposal:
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


def run_trial(world: World, object_name: str, policy: Policy, rng: np.random.Generator,
              policy_rng: np.random.Generator | None = None) -> TrialResult:
    """Observe, ask the policy, act, tell the policy. ``rng`` places the object (and, without
    ``policy_rng``, also feeds the policy's draws, continuing the same stream)."""
    obs = world.observe(object_name, rng)
    proposal = ask_policy(policy, obs, rng if policy_rng is None else policy_rng)
    record = world.act(obs, proposal)
    learned = policy.update(obs, proposal, record)
    return TrialResult(proposal, record, learned)
