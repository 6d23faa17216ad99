"""A world's grasp primitives at its camera's scale and with its gripper (:class:`GraspKit`).

The kit wraps the grasping modules (:mod:`.strategies`: Figure 8's locating and s1..s5,
:mod:`.features`: the quality parameters, :mod:`.safety`: Appendix B) with one world's
parameters, so that a policy asks its observation's kit and never needs to know the world.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from grasp_cell.config import SafetyConfig, StrategyConfig
from grasp_cell.grasping import features, safety, strategies

if TYPE_CHECKING:
    from grasp_cell.grasping.safety import SafetyResult
    from grasp_cell.grasping.strategies import Failure, Grasp, Strategy
    from grasp_cell.vision import Silhouette

__all__ = ["GraspKit", "Quality"]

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

    def strategy(self, name: str) -> Strategy:
        """This world's heuristic ``name`` (s1..s5; s5 with the world's f1 spread)."""
        return _strategy(name, self.strategies, self.s5_sigma_length if name == "s5" else None)

    def locate_grasp(self, sil: Silhouette, f1: float, f2: float) -> Grasp | Failure:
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

    def safety_check(self, sil: Silhouette, i1: int, i2: int) -> SafetyResult:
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
