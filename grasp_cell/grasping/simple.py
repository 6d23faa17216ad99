"""The policies that do not learn: the heuristics s1..s5 (sections 2.1 and 3.5) and explicit
grasps, by location parameters or by two image points."""

from __future__ import annotations

import math

import numpy as np

from grasp_cell.errors import ConfigError
from grasp_cell.grasping import features, strategies
from grasp_cell.trial import GraspPolicy, GraspProposal, Observation

__all__ = ["ExplicitParams", "ExplicitPoints", "StrategyPolicy"]


class StrategyPolicy(GraspPolicy):
    """A heuristic s1..s5, drawn again (``kit.strategy_draws`` times) while its grasp is unsafe,
    as the paper's control subsystem only performs grasps the open gripper can reach."""

    def __init__(self, strategy: str = "s5") -> None:
        strategies.STRATEGIES[strategy]  # an unknown name lists the valid ones
        self.name = strategy

    def propose(self, obs: Observation, rng: np.random.Generator) -> GraspProposal:
        kit, sil = obs.kit, obs.silhouette
        assert sil is not None  # policies are asked only for an observation with a silhouette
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
        assert obs.silhouette is not None  # policies are asked only for an observation with a silhouette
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
        assert sil is not None  # policies are asked only for an observation with a silhouette
        pts = sil.boundary.astype(float)
        i1, i2 = (int(np.argmin(np.hypot(*(pts - np.asarray(p, float)).T))) for p in (self.p1, self.p2))
        if i1 == i2:
            return GraspProposal(path=self.name, reason="no grasp located (points): both points snap "
                                 "to the same boundary pixel")
        f = features.features(sil, i1, i2)
        f1 = float((pts[i1] - sil.center) @ sil.axis)  # t1: p1 projected on the main axis
        return GraspProposal(path=self.name, f1=f1, f2=f["a1"] if math.isfinite(f["a1"]) else None,
                             p1=i1, p2=i2)
