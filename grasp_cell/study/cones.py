"""Random generalized cones (section 2, Figure 3) and their synthetic top images.

A cone is a straight-axis solid whose circular cross-section (perpendicular to the axis) has a
radius r(s) varying smoothly along the axis, s in [0, L]. It lies on the table with its axis
horizontal, so the top camera sees the cross-section through the axis: the planar region
{ c0 + s*u + t*v : 0 <= s <= L, |t| <= r(s) } (u the axis direction in the image, v its
perpendicular). Everything here is in image pixels; ``ConeConfig.m_per_px`` gives metres.

The radius is a monotone cubic (PCHIP) through ``knots`` random radii, so it has no overshoot;
the ends are flat caps. Each cone gets a random orientation and a random position that keeps
it ``margin_px`` inside the image.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
from matplotlib.figure import Figure  # the object API: no pyplot state, no display backend
from scipy.interpolate import PchipInterpolator

from grasp_cell._io import figure_png
from grasp_cell.config import ConeConfig

#: Samples of the radius profile along the axis (also the polygon's resolution per side).
_PROFILE_SAMPLES = 200


@dataclass(frozen=True)
class Cone:
    """One random generalized cone and its top image."""

    index: int
    length_px: float
    s: np.ndarray  # (K,) positions along the axis [px], 0..length_px
    radius: np.ndarray  # (K,) radius at s [px]
    origin: np.ndarray  # (2,) image (x, y) of the axis point s = 0
    direction: np.ndarray  # (2,) unit image (x, y) of the axis, s increasing
    image: np.ndarray  # (H, W) uint8 grey: bright cone on a dark table

    @property
    def normal(self) -> np.ndarray:
        """Unit image vector perpendicular to the axis (the axis rotated by +90 deg)."""
        return np.array([-self.direction[1], self.direction[0]])

    def outline(self) -> np.ndarray:
        """(2K, 2) float polygon of the silhouette, counter-clockwise in (s, t)."""
        left = self.origin + np.outer(self.s, self.direction) + np.outer(self.radius, self.normal)
        right = self.origin + np.outer(self.s, self.direction) - np.outer(self.radius, self.normal)
        return np.vstack([right, left[::-1]])

    def volume_px3(self) -> float:
        """Volume of the solid of revolution [px^3] (trapezoidal rule on pi r^2)."""
        return float(np.trapezoid(np.pi * self.radius**2, self.s))

    def com_xy(self) -> np.ndarray:
        """Image (x, y) of the solid's centre of mass (on the axis, weighted by r^2)."""
        w = np.pi * self.radius**2
        s_c = float(np.trapezoid(w * self.s, self.s) / np.trapezoid(w, self.s))
        return self.origin + s_c * self.direction


def random_cone(index: int, rng: np.random.Generator, config: ConeConfig = ConeConfig()) -> Cone:
    """Draw one cone: length, radius knots, orientation and position from ``rng``."""
    length = float(rng.uniform(*config.length_px))
    knot_s = np.linspace(0.0, length, config.knots)
    knot_r = rng.uniform(*config.radius_px, size=config.knots)
    s = np.linspace(0.0, length, _PROFILE_SAMPLES)
    radius = PchipInterpolator(knot_s, knot_r)(s)
    theta = float(rng.uniform(0.0, np.pi))
    direction = np.array([np.cos(theta), np.sin(theta)])
    normal = np.array([-direction[1], direction[0]])
    # Bounding box of the outline relative to the axis midpoint, then a random placement.
    rel = np.vstack([np.outer(s - length / 2, direction) + np.outer(sign * radius, normal)
                     for sign in (1.0, -1.0)])
    h, w = config.image_shape
    lo = -rel.min(axis=0) + config.margin_px
    hi = np.array([w - 1, h - 1]) - rel.max(axis=0) - config.margin_px
    if np.any(hi < lo):
        # The image is too small for this draw: centre it (the config makes this rare).
        mid = np.array([w - 1, h - 1]) / 2.0
    else:
        mid = rng.uniform(lo, hi)
    origin = mid - direction * length / 2
    image = np.full((h, w), config.background_grey, np.uint8)
    cone = Cone(index, length, s, radius, origin, direction, image)
    poly = np.round(cone.outline() * 16).astype(np.int32)  # 4 fractional bits: sub-pixel outline
    cv2.fillPoly(image, [poly], int(config.object_grey), lineType=cv2.LINE_8, shift=4)
    return cone


def random_cones(n: int, rng: np.random.Generator, config: ConeConfig = ConeConfig()) -> list[Cone]:
    """The study's ``n`` cones (20 in the paper), drawn in order from ``rng``."""
    return [random_cone(i, rng, config) for i in range(n)]


def figure3(cones: list[Cone], path: str | Path, columns: int = 5) -> Path:
    """Write Figure 3 (the cones' silhouettes in a grid) as a PNG; returns its path."""
    rows = -(-len(cones) // columns)
    fig = Figure(figsize=(2.2 * columns, 1.8 * rows))
    axes = fig.subplots(rows, columns)
    for ax in np.atleast_1d(axes).ravel():
        ax.axis("off")
    for cone, ax in zip(cones, np.atleast_1d(axes).ravel()):
        ax.imshow(cone.image, cmap="gray", vmin=0, vmax=255)
        ax.set_title(f"cone {cone.index}", fontsize=8)
    fig.suptitle("Figure 3: random generalized cones used for simulations", fontsize=10)
    fig.tight_layout()
    # No software tag keeps the PNG byte-identical between runs.
    path = figure_png(fig, path, dpi=100, metadata={"Software": None})
    return path
