"""Heuristic strategies s1..s5 (sections 2.1, 3.5) choosing two boundary points of a silhouette.

Each strategy is a small plug-in with one method, :meth:`Strategy.draw`, making one attempt;
:meth:`Strategy.choose` repeats it up to ``StrategyConfig.max_tries`` times. A draw either gives a
:class:`Grasp` (two boundary indices whose internal normals are both defined, plus the location
parameters that produced it) or a :class:`Failure` with its reason.

Location parameters (Figure 8), shared with the learning subsystem through :func:`locate`:

* ``f1`` [px]: signed distance along the main axis (+X, ``sil.axis``) from the centre of mass to
  t1. Pixels in the image, so a stored f1 relocates on the same camera's images.
* ``f2`` [rad]: direction p1 -> p2 as the signed angle from the internal normal at p1, positive
  from +X toward +Y (Y = X rotated +90 deg in image (x, y)). f2 equals feature a1 up to the
  pixel grid.
* ``side``: p1 is found from t1 going along +Y (side = +1) or -Y (side = -1) to the boundary;
  ``StrategyConfig.p1_side`` fixes it ("+Y" by default) so that (f1, f2) alone locate a grasp.

Rays are vision's :func:`~grasp_cell.vision.ray_to_boundary`; normals vision's
:func:`~grasp_cell.vision.internal_normal`.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import TYPE_CHECKING, cast

import numpy as np

from grasp_cell import vision
from grasp_cell.config import StrategyConfig
from grasp_cell.errors import ConfigError
from grasp_cell.registry import Registry

if TYPE_CHECKING:
    from grasp_cell.vision import Silhouette


@dataclass(frozen=True)
class Grasp:
    """Two boundary points chosen on a silhouette."""

    i1: int  # index of p1 in sil.boundary
    i2: int  # index of p2 in sil.boundary
    f1: float = math.nan  # px along +X from the centre to t1 (NaN for s1, s2)
    f2: float = math.nan  # rad from the internal normal at p1 (NaN for s1)
    side: int = 1  # +1: p1 on the +Y side of the axis, -1: on the -Y side


@dataclass(frozen=True)
class Failure:
    """Why no grasp could be located."""

    reason: str


def rotate(v: np.ndarray, angle: float) -> np.ndarray:
    """``v`` turned by ``angle`` [rad] from +X toward +Y (image x, y)."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([c * v[0] - s * v[1], s * v[0] + c * v[1]])


def perpendicular(axis: np.ndarray) -> np.ndarray:
    """+Y of the object frame: the main axis turned by +90 deg."""
    return np.array([-axis[1], axis[0]])


def find_p1(sil: Silhouette, f1: float, side: int = 1) -> int | Failure:
    """Boundary index of p1: from the centre along +X by ``f1`` [px] to t1, then along side*Y."""
    t1 = np.asarray(sil.center, float) + f1 * np.asarray(sil.axis, float)
    col, row = int(round(t1[0])), int(round(t1[1]))
    h, w = sil.mask.shape
    if not (0 <= row < h and 0 <= col < w) or not sil.mask[row, col]:
        return Failure(f"t1 at f1 = {f1:.1f} px lies outside the silhouette")
    i1 = vision.ray_to_boundary(sil, t1, side * perpendicular(sil.axis))
    if i1 is None:
        return Failure("no boundary reached from t1 perpendicular to the axis")
    if vision.internal_normal(sil, i1) is None:
        return Failure("no internal normal at p1 (curvature too high)")
    return i1


def find_p2(sil: Silhouette, i1: int, f2: float) -> int | Failure:
    """Boundary index of p2: from p1 at angle ``f2`` [rad] from its internal normal."""
    n1 = vision.internal_normal(sil, i1)
    if n1 is None:
        return Failure("no internal normal at p1 (curvature too high)")
    p1 = sil.boundary[i1].astype(float)
    i2 = vision.ray_to_boundary(sil, p1, rotate(n1, f2))
    if i2 is None:
        return Failure(f"no boundary reached from p1 at f2 = {math.degrees(f2):.1f} deg")
    if vision.internal_normal(sil, i2) is None:
        return Failure("no internal normal at p2 (curvature too high)")
    return i2


def locate(sil: Silhouette, f1: float, f2: float, side: int = 1) -> Grasp | Failure:
    """Figure 8: the grasp located by (f1 [px], f2 [rad]) on ``sil``, p1 on the ``side`` of Y."""
    i1 = find_p1(sil, f1, side)
    if isinstance(i1, Failure):
        return i1
    i2 = find_p2(sil, i1, f2)
    if isinstance(i2, Failure):
        return i2
    return Grasp(i1, i2, float(f1), float(f2), side)


def angle_to_center(sil: Silhouette, i1: int) -> float:
    """Signed angle [rad] from the internal normal at p1 to the direction p1 -> centre."""
    n1 = cast(np.ndarray, vision.internal_normal(sil, i1))  # callers pass a p1 with a normal
    v = np.asarray(sil.center, float) - sil.boundary[i1]
    return math.atan2(n1[0] * v[1] - n1[1] * v[0], float(n1 @ v))


class Strategy(ABC):
    """A heuristic strategy: one random attempt at choosing two boundary points."""

    name: str = ""

    def __init__(self, config: StrategyConfig = StrategyConfig()) -> None:
        if config.p1_side not in ("+Y", "-Y", "random"):
            raise ConfigError(f"StrategyConfig.p1_side: {config.p1_side!r} is not +Y, -Y or random")
        self.config = config

    def side(self, rng: np.random.Generator) -> int:
        """+1 or -1: which side of the main axis p1 is taken on."""
        if self.config.p1_side == "random":
            return 1 if rng.random() < 0.5 else -1
        return 1 if self.config.p1_side == "+Y" else -1

    @abstractmethod
    def draw(self, sil: Silhouette, rng: np.random.Generator) -> Grasp | Failure:
        """One attempt; all randomness from ``rng``."""

    def choose(self, sil: Silhouette, rng: np.random.Generator) -> Grasp | Failure:
        """A grasp after at most ``max_tries`` attempts, else the last failure."""
        result: Grasp | Failure = Failure("max_tries is 0")
        for _ in range(self.config.max_tries):
            result = self.draw(sil, rng)
            if isinstance(result, Grasp):
                return result
        return result


class S1(Strategy):
    """s1: two boundary points, uniform on the boundary."""

    name = "s1"

    def draw(self, sil: Silhouette, rng: np.random.Generator) -> Grasp | Failure:
        i1, i2 = (int(i) for i in rng.choice(len(sil.boundary), size=2, replace=False))
        if vision.internal_normal(sil, i1) is None or vision.internal_normal(sil, i2) is None:
            return Failure("no internal normal at p1 or p2 (curvature too high)")
        return Grasp(i1, i2)


class S2(Strategy):
    """s2: p1 uniform on the boundary; f2 ~ N(0, s2_f2_sigma)."""

    name = "s2"

    def draw(self, sil: Silhouette, rng: np.random.Generator) -> Grasp | Failure:
        i1 = int(rng.integers(len(sil.boundary)))
        f2 = float(rng.normal(0.0, self.config.s2_f2_sigma))
        i2 = find_p2(sil, i1, f2)
        return i2 if isinstance(i2, Failure) else Grasp(i1, i2, math.nan, f2)


class _AxisStrategy(Strategy):
    """s3/s4: f1 ~ N(0, k*h1) along the axis, f2 ~ N(0, sigma) from the normal at p1."""

    f1_sigma_h1: float
    f2_sigma: float

    def f1_sigma(self, sil: Silhouette) -> float:
        """Standard deviation of f1 [px] on this silhouette: a fraction of h1."""
        return self.f1_sigma_h1 * sil.h1

    def f2_mean(self, sil: Silhouette, i1: int) -> float:
        """Mean of f2 [rad] for the point p1 (zero: centred on the internal normal)."""
        return 0.0

    def draw(self, sil: Silhouette, rng: np.random.Generator) -> Grasp | Failure:
        side = self.side(rng)
        f1 = float(rng.normal(0.0, self.f1_sigma(sil)))
        z = float(rng.normal())  # drawn before p1 is known so that every attempt uses 3 draws
        i1 = find_p1(sil, f1, side)
        if isinstance(i1, Failure):
            return i1
        f2 = self.f2_mean(sil, i1) + self.f2_sigma * z
        i2 = find_p2(sil, i1, f2)
        return i2 if isinstance(i2, Failure) else Grasp(i1, i2, f1, f2, side)


class S3(_AxisStrategy):
    """s3: f1 ~ N(0, s3_f1_sigma_h1 * h1), f2 ~ N(0, s3_f2_sigma)."""

    name = "s3"

    def __init__(self, config: StrategyConfig = StrategyConfig()) -> None:
        super().__init__(config)
        self.f1_sigma_h1, self.f2_sigma = config.s3_f1_sigma_h1, config.s3_f2_sigma


class S4(_AxisStrategy):
    """s4: as s3 with tighter distributions (s4_f1_sigma_h1, s4_f2_sigma)."""

    name = "s4"

    def __init__(self, config: StrategyConfig = StrategyConfig()) -> None:
        super().__init__(config)
        self.f1_sigma_h1, self.f2_sigma = config.s4_f1_sigma_h1, config.s4_f2_sigma


class S5(_AxisStrategy):
    """s5: as s4, with the mean of f2 shifted from the normal toward the centre of mass.

    mean f2 = clip(s5_bias * a3, -s5_bias_max, s5_bias_max), a3 the angle from the internal
    normal at p1 to the direction p1 -> centre.
    """

    name = "s5"

    def __init__(self, config: StrategyConfig = StrategyConfig()) -> None:
        super().__init__(config)
        self.f1_sigma_h1, self.f2_sigma = config.s5_f1_sigma_h1, config.s5_f2_sigma

    def f2_mean(self, sil: Silhouette, i1: int) -> float:
        """The shift toward the centre of mass [rad]."""
        shift = self.config.s5_bias * angle_to_center(sil, i1)
        return float(np.clip(shift, -self.config.s5_bias_max, self.config.s5_bias_max))


class CellS5(S5):
    """s5 as a person places grasps on a real object: f1 ~ N(0, sigma_length * (h1 + h2)).

    The study's s5 (StrategyConfig.s5_f1_sigma_h1, calibrated on the section 2 cones for Table 1)
    scales f1's spread by h1, the shorter side; on the cell's elongated, lopsided objects (hammer,
    dinosaur, doll: h2 up to ~2.5 h1) that keeps every grasp in the middle third of the short side.
    Here the spread is a fraction of the whole length; f2 is the study's s5 unchanged.
    """

    def __init__(self, config: StrategyConfig = StrategyConfig(), sigma_length: float = 0.25) -> None:
        super().__init__(config)
        self.sigma_length = float(sigma_length)

    def f1_sigma(self, sil: Silhouette) -> float:
        """f1's standard deviation [px]: sigma_length * (h1 + h2), the whole length."""
        return self.sigma_length * (sil.h1 + sil.h2)


#: The registry of heuristic strategies by name.
STRATEGIES: Registry[type[Strategy]] = Registry("strategy", {cls.name: cls for cls in (S1, S2, S3, S4, S5)})


def get_strategy(name: str, config: StrategyConfig = StrategyConfig(), *,
                 sigma_length: float | None = None) -> Strategy:
    """The strategy called ``name`` (s1..s5) with ``config``; for "s5", ``sigma_length`` gives
    the cell's spread of f1 over the whole length (:class:`CellS5`)."""
    if name == "s5" and sigma_length is not None:
        return CellS5(config, sigma_length)
    return STRATEGIES[name](config)
