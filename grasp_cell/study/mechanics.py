"""Appendix A: grading a grasp with a mechanical model of the grasping operation.

The silhouette is taken as the cross-section through the axis of a generalized cone: at each
position X along the main axis the solid's cross-section is a disc whose diameter is the
silhouette's chord there ("circular cross-section in depth, perpendicular to the symmetry
axis"), of uniform density. With g vertical and the grasping line horizontal,

* no sliding: ``|a1| > mu`` or ``|a2| > mu``  ->  grade 0 (mu = friction angle [rad]);
* resistance = tau1 + tau2, tau_i = K*mu_s*F * cos(a_i)  (``k_mus_force`` [N m]);
* torque = |integral over V of r rho g dV| = M g |R| (R: signed horizontal distance from the
  solid's centre of mass to the grasping line, because the moment arm is linear in position);
* Diff = Best - min(Best, resistance - torque);  grade = 100 exp(-Diff / sigma).

What each parameter controls: ``k_mus_force`` the grip's strength against rotation (larger:
heavier or more off-centre grasps still hold); ``best`` the net torque needed for 100 (set at or
below 2*k_mus_force so a centred grasp with a1 = a2 = 0 grades 100); ``sigma`` how fast the grade
falls with the shortfall; ``mu`` which finger angles slide; ``density_kg_m3`` the weight scale.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from grasp_cell.config import MechanicsConfig


@dataclass(frozen=True)
class MassProperties:
    """The solid reconstructed from a silhouette."""

    mass_kg: float
    volume_m3: float
    com_xy: np.ndarray  # (2,) image (x, y) [px] of the solid's centre of mass (projected)


def _slices(mask: np.ndarray, center: np.ndarray, axis: np.ndarray):
    """Pixel coordinates, 1-px slice index along the axis, slice chord length and chord mid."""
    rows, cols = np.nonzero(mask)
    pts = np.stack([cols, rows], axis=1).astype(float)
    x = (pts - center) @ axis
    k = np.floor(x).astype(np.int64)
    k -= k.min()
    count = np.bincount(k).astype(float)  # px^2 per 1-px slice = chord length [px]
    safe = np.maximum(count, 1.0)
    mid = np.stack([np.bincount(k, pts[:, 0]), np.bincount(k, pts[:, 1])], axis=1) / safe[:, None]
    return pts, k, count, mid


def mass_properties(
    mask: np.ndarray, center: np.ndarray, axis: np.ndarray, m_per_px: float,
    config: MechanicsConfig = MechanicsConfig(),
) -> MassProperties:
    """Mass and centre of mass of the solid of revolution implied by ``mask``.

    ``center``/``axis``: the silhouette's centre [px] and unit main axis (slices are 1 px thick,
    perpendicular to it); ``m_per_px``: the image scale.
    """
    _, _, chord, mid = _slices(mask, np.asarray(center, float), np.asarray(axis, float))
    vol_px = np.pi * (chord / 2.0) ** 2  # px^3 per slice
    com = (vol_px[:, None] * mid).sum(axis=0) / vol_px.sum()
    volume = float(vol_px.sum()) * m_per_px**3
    return MassProperties(volume * config.density_kg_m3, volume, com)


def torque_volume_integral(
    mask: np.ndarray, center: np.ndarray, axis: np.ndarray, p1: np.ndarray, p2: np.ndarray,
    m_per_px: float, config: MechanicsConfig = MechanicsConfig(),
) -> float:
    """|integral r rho g dV| [N m] about the grasping line p1 p2, summed pixel by pixel.

    Each object pixel stands for the column of the solid below it, of depth 2 sqrt(r^2 - y^2)
    (r the slice radius, y the pixel's offset from the chord's middle). Slow; used to check the
    fast :func:`grade_grasps` path and in tests.
    """
    pts, k, chord, mid = _slices(mask, np.asarray(center, float), np.asarray(axis, float))
    r = chord[k] / 2.0
    ay = np.array([-axis[1], axis[0]])
    y = (pts - mid[k]) @ ay
    depth = 2.0 * np.sqrt(np.maximum(r**2 - y**2, 0.0))
    u = (np.asarray(p2, float) - p1) / np.linalg.norm(np.asarray(p2, float) - p1)
    arm = (pts - p1) @ np.array([-u[1], u[0]])  # signed distance to the line [px]
    moment_px4 = float((depth * arm).sum())
    return abs(moment_px4) * m_per_px**4 * config.density_kg_m3 * config.g


def rotation_torque(
    props: MassProperties, p1: np.ndarray, p2: np.ndarray, m_per_px: float,
    config: MechanicsConfig = MechanicsConfig(),
) -> np.ndarray:
    """M g |R| [N m] about the grasping lines p1 -> p2 ((n, 2) px); vectorised."""
    p1 = np.atleast_2d(np.asarray(p1, float))
    line = np.atleast_2d(np.asarray(p2, float)) - p1
    width = np.maximum(np.hypot(line[:, 0], line[:, 1]), 1e-12)
    rel = props.com_xy - p1
    arm_px = (line[:, 0] * rel[:, 1] - line[:, 1] * rel[:, 0]) / width
    return props.mass_kg * config.g * np.abs(arm_px) * m_per_px


def grade(
    a1: ArrayLike, a2: ArrayLike, torque: ArrayLike, config: MechanicsConfig = MechanicsConfig()
) -> np.ndarray:
    """Appendix A grade in [0, 100] from finger angles [rad] and rotation torque [N m]."""
    a1, a2, torque = np.broadcast_arrays(*(np.asarray(v, float) for v in (a1, a2, torque)))
    resistance = config.k_mus_force * (np.cos(a1) + np.cos(a2))
    diff = config.best - np.minimum(config.best, resistance - torque)
    g = 100.0 * np.exp(-diff / config.sigma)
    slides = (np.abs(a1) > config.mu) | (np.abs(a2) > config.mu) | np.isnan(a1) | np.isnan(a2)
    return np.where(slides, 0.0, g)


def grade_grasps(
    props: MassProperties, p1: np.ndarray, p2: np.ndarray, a1: np.ndarray, a2: np.ndarray,
    m_per_px: float, config: MechanicsConfig = MechanicsConfig(),
) -> np.ndarray:
    """Grades of a batch of grasps on one object (points (n, 2) px, angles (n,) rad)."""
    return grade(a1, a2, rotation_torque(props, p1, p2, m_per_px, config), config)
