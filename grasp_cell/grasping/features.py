"""The 20 features of a grasp (section 2.2, Figure 4), from a silhouette and two boundary points.

Frame: origin at the centre of mass c of the silhouette, +X = ``sil.axis`` (the main axis, -X
toward the nearer edge, at distance h1), +Y = X rotated by +90 deg in image (x, y) coordinates,
i.e. Y = (-X_y, X_x). Points p1, p2 are boundary points, n1, n2 their unit internal normals.

Sign convention of every angle: ``ang(u -> v)`` is the signed angle in (-pi, pi] turning u onto v,
positive from +X toward +Y (``atan2(u x v, u . v)`` with ``u x v = u_x v_y - u_y v_x`` in image
coordinates). Distances are in image pixels unless marked [1] (normalised).

====  ====================================================================  ====  ============
name  definition                                                            unit  sign
====  ====================================================================  ====  ============
a1    ang(n1 -> p2 - p1): finger 1's line against its normal (paper)        rad   signed
a2    ang(n2 -> p1 - p2): finger 2's line against its normal (paper)        rad   signed
a3    ang(n1 -> c - p1): direction to the centre of mass from p1           rad   signed
a4    ang(+X -> n1): orientation of the normal at p1                        rad   signed
a5    ang(n1 -> -n2): how far the two normals are from opposite             rad   signed
a6    ang(+X -> p2 - p1) folded into (-pi/2, pi/2]: grasping line to axis   rad   signed
a7    ang(n2 -> c - p2): direction to the centre of mass from p2 (paper)   rad   signed
a8    ang(+X -> n2): orientation of the normal at p2                        rad   signed
d1    distance from c to the grasping line (paper); + when the line passes  px    signed
      on the +X side of c (-X side: -), for a line parallel to X + on +Y
d2    |p1 - c|                                                              px    >= 0
d3    |p2 - c|                                                              px    >= 0
d4    X coordinate of p1 (projection of p1 on the symmetry axis)            px    signed
d5    |Y| of p1: distance from p1 to the symmetry axis (paper)              px    >= 0
d6    |Y| of p2: distance from p2 to the symmetry axis                      px    >= 0
d7    X coordinate of the midpoint of p1 p2                                 px    signed
d8    X coordinate of p2 (projection of p2 on the symmetry axis) (paper)    px    signed
d9    d1 / h1 (paper; Table 2 shows it in percent)                          1     signed
d10   |p2 - p1|: the grasp width                                            px    >= 0
d11   d10 / (h1 + h2): width relative to the object's length                1     >= 0
d12   |m - c|, m the midpoint of p1 p2                                      px    >= 0
====  ====================================================================  ====  ============

An undefined internal normal (``None`` from vision, too much curvature) makes the features that
use it NaN.
"""

from __future__ import annotations

import numpy as np

from grasp_cell import vision
from grasp_cell.vision import Silhouette

FEATURE_NAMES: tuple[str, ...] = (
    "a1", "a2", "a3", "a4", "a5", "a6", "a7", "a8",
    "d1", "d2", "d3", "d4", "d5", "d6", "d7", "d8", "d9", "d10", "d11", "d12",
)  # fmt: skip
INDEX = {name: i for i, name in enumerate(FEATURE_NAMES)}


def signed_angle(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Signed angle (-pi, pi] from u to v, positive from +X toward +Y; arrays (..., 2)."""
    cross = u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]
    dot = (u * v).sum(axis=-1)
    return np.arctan2(cross, dot)


def compute(
    p1: np.ndarray,
    p2: np.ndarray,
    n1: np.ndarray,
    n2: np.ndarray,
    center: np.ndarray,
    axis: np.ndarray,
    h1: float,
    h2: float,
) -> np.ndarray:
    """All 20 features for a batch: points and normals (n, 2) image (x, y); returns (n, 20).

    ``center``/``axis``/``h1``/``h2`` describe the silhouette's frame (see module docstring).
    """
    p1, p2, n1, n2 = (np.atleast_2d(np.asarray(a, float)) for a in (p1, p2, n1, n2))
    c = np.asarray(center, float)
    ax = np.asarray(axis, float)
    ay = np.array([-ax[1], ax[0]])
    line = p2 - p1
    out = np.empty((len(p1), len(FEATURE_NAMES)))
    out[:, 0] = signed_angle(n1, line)
    out[:, 1] = signed_angle(n2, -line)
    out[:, 2] = signed_angle(n1, c - p1)
    out[:, 3] = signed_angle(np.broadcast_to(ax, n1.shape), n1)
    out[:, 4] = signed_angle(n1, -n2)
    a6 = signed_angle(np.broadcast_to(ax, line.shape), line)
    out[:, 5] = np.where(a6 > np.pi / 2, a6 - np.pi, np.where(a6 <= -np.pi / 2, a6 + np.pi, a6))
    out[:, 6] = signed_angle(n2, c - p2)
    out[:, 7] = signed_angle(np.broadcast_to(ax, n2.shape), n2)
    width = np.hypot(line[:, 0], line[:, 1])
    # Unit normal of the grasping line, oriented toward +X (toward +Y when the line is along X).
    ln = np.stack([-line[:, 1], line[:, 0]], axis=1) / np.maximum(width, 1e-12)[:, None]
    lx, ly = ln @ ax, ln @ ay
    flip = (lx < -1e-12) | ((np.abs(lx) <= 1e-12) & (ly < 0))
    ln[flip] *= -1.0
    out[:, 8] = ((p1 - c) * ln).sum(axis=1)
    out[:, 9] = np.hypot(*(p1 - c).T)
    out[:, 10] = np.hypot(*(p2 - c).T)
    out[:, 11] = (p1 - c) @ ax
    out[:, 12] = np.abs((p1 - c) @ ay)
    out[:, 13] = np.abs((p2 - c) @ ay)
    mid = (p1 + p2) / 2
    out[:, 14] = (mid - c) @ ax
    out[:, 15] = (p2 - c) @ ax
    out[:, 16] = out[:, 8] / h1
    out[:, 17] = width
    out[:, 18] = width / (h1 + h2)
    out[:, 19] = np.hypot(*(mid - c).T)
    return out


def boundary_normals(sil: Silhouette) -> np.ndarray:
    """(N, 2) internal normals of every boundary point (vision's), NaN where undefined."""

    normals = np.full((len(sil.boundary), 2), np.nan)
    for i in range(len(sil.boundary)):
        n = vision.internal_normal(sil, i)
        if n is not None:
            normals[i] = n
    return normals


def features(sil: Silhouette, i1: int, i2: int) -> dict[str, float]:
    """The 20 features of the grasp on boundary points ``i1``, ``i2`` of ``sil``, by name."""

    pts = sil.boundary.astype(float)
    normals = []
    for i in (i1, i2):
        n = vision.internal_normal(sil, i)
        normals.append(np.full(2, np.nan) if n is None else np.asarray(n, float))
    row = compute(pts[i1], pts[i2], normals[0], normals[1], sil.center, sil.axis, sil.h1, sil.h2)
    return dict(zip(FEATURE_NAMES, map(float, row[0])))
