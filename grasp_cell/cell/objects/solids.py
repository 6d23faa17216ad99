"""Solids of the cell's objects: :class:`ObjectSpec` (convex pieces in the object frame) and
the geometry that puts a solid in that frame (centre of mass, resting face, top-view outlines).

The *object frame*: the object in its resting pose on the table, z = 0 at its lowest vertex, x-y
origin at its centre of mass. The centre of mass is the volume-weighted mean of the pieces'
centres, i.e. uniform density over the pieces: exactly what MuJoCo computes for geoms of one
density, so the frame's origin is the simulated body's centre of mass.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np
import trimesh
from scipy.spatial.transform import Rotation

from grasp_cell.errors import ConfigError

#: a convex piece: vertices (n, 3) float64 [m] and faces (k, 3) int32
Piece = tuple[np.ndarray, np.ndarray]


@dataclass(frozen=True, eq=False)
class ObjectSpec:
    """One object, ready to be composed into the cell.

    ``pieces`` are convex meshes ``(vertices (n, 3) float64 [m], faces (k, 3) int32)`` in the
    object frame (see the module docstring); arrays are read-only.
    """

    name: str
    mass: float  # [kg]
    pieces: tuple[Piece, ...]
    rgba: tuple[float, float, float, float]
    description: str = ""

    @property
    def vertices(self) -> np.ndarray:
        """All pieces' vertices stacked, (N, 3) [m]."""
        return np.concatenate([v for v, _ in self.pieces])

    @property
    def extents(self) -> np.ndarray:
        """Axis-aligned size (x, y, z) [m] in the object frame."""
        v = self.vertices
        return v.max(axis=0) - v.min(axis=0)

    @property
    def volume(self) -> float:
        """Sum of the pieces' volumes [m^3] (what MuJoCo integrates)."""
        return float(sum(piece_volume(v, f) for v, f in self.pieces))


# ------------------------------------------------------------------------------------------------
# geometry helpers


def hull(points: np.ndarray) -> Piece:
    """Convex hull of ``points`` as a watertight, outward-wound piece."""
    h = trimesh.convex.convex_hull(np.asarray(points, dtype=np.float64))
    return np.ascontiguousarray(h.vertices, dtype=np.float64), np.ascontiguousarray(h.faces, dtype=np.int32)


def piece_mesh(piece: Piece) -> trimesh.Trimesh:
    return trimesh.Trimesh(piece[0], piece[1], process=False)


def piece_volume(v: np.ndarray, f: np.ndarray) -> float:
    return float(trimesh.Trimesh(v, f, process=False).volume)


def centre_of_mass(pieces: Sequence[Piece]) -> tuple[np.ndarray, float]:
    """Volume-weighted centre [m] and total volume [m^3] of the pieces (uniform density)."""
    vols, coms = [], []
    for p in pieces:
        m = piece_mesh(p)
        vols.append(m.volume)
        coms.append(m.center_mass)
    w = np.asarray(vols)
    return (np.asarray(coms) * w[:, None]).sum(axis=0) / w.sum(), float(w.sum())


def transform(pieces: Sequence[Piece], rot: np.ndarray, shift: np.ndarray) -> list[Piece]:
    return [(v @ rot.T + shift, f) for v, f in pieces]


def to_object_frame(pieces: Sequence[Piece], rot: np.ndarray | None = None) -> list[Piece]:
    """Rotate the pieces (rot maps the source frame to the resting pose), then move the origin to
    the centre of mass in x-y and to the lowest vertex in z."""
    rot = np.eye(3) if rot is None else rot
    rotated = transform(pieces, rot, np.zeros(3))
    com, _ = centre_of_mass(rotated)
    zmin = min(float(v[:, 2].min()) for v, _ in rotated)
    return transform(rotated, np.eye(3), -np.array([com[0], com[1], zmin]))


def freeze(pieces: Sequence[Piece]) -> tuple[Piece, ...]:
    out = []
    for v, f in pieces:
        v = np.array(v, dtype=np.float64)
        f = np.array(f, dtype=np.int32)
        v.setflags(write=False)
        f.setflags(write=False)
        out.append((v, f))
    return tuple(out)


def footprints(pieces: Sequence[Piece]) -> list[np.ndarray]:
    """Each piece's convex outline seen from above, (m, 2) float32 in millimetres: OpenCV's
    polygon routines use absolute tolerances that swallow metre-scale details."""
    return [cv2.convexHull((v[:, :2] * 1e3).astype(np.float32)).reshape(-1, 2) for v, _ in pieces]



def resting_rotation(points: np.ndarray, com: np.ndarray, min_tip_rad: float) -> np.ndarray:
    """Rotation putting the solid (hull of ``points``, centre ``com``) on a stable face.

    Candidate faces are the hull's planar facets. A facet is stable when the centre of mass
    projects inside it; its tipping angle is atan(distance of that projection to the facet's edge
    / height of the centre of mass). Among facets tipping at ``min_tip_rad`` or more, take the one
    with the lowest centre of mass (the most probable rest of a dropped object); if none, the
    facet hardest to tip. Then yaw the footprint's long side onto x.
    """
    solid = trimesh.convex.convex_hull(points)
    size = float(np.ptp(solid.vertices, axis=0).max())
    normals = np.round(solid.face_normals, 4)
    _, first = np.unique(normals, axis=0, return_index=True)
    best_key, best_normal = None, None
    for n in solid.face_normals[np.sort(first)]:
        proj = solid.vertices @ n
        top = proj.max()
        height = top - com @ n
        support = solid.vertices[proj >= top - 1e-6 * size]
        if len(support) < 3:
            continue
        e1 = np.cross(n, [1.0, 0.0, 0.0] if abs(n[0]) < 0.9 else [0.0, 1.0, 0.0])
        e1 /= np.linalg.norm(e1)
        e2 = np.cross(n, e1)
        # millimetres for OpenCV (see footprints)
        poly = cv2.convexHull((support @ np.c_[e1, e2] * 1e3).astype(np.float32))
        inside = 1e-3 * cv2.pointPolygonTest(poly, (float(com @ e1) * 1e3, float(com @ e2) * 1e3), True)
        tip = math.atan2(inside, height)
        key = (0, height, -tip) if tip >= min_tip_rad else (1, -tip, height)
        if best_key is None or key < best_key:
            best_key, best_normal = key, n
    if best_normal is None:
        raise ValueError("no resting face found")
    # the chosen outward normal becomes -z (pointing into the table)
    rot, _ = Rotation.align_vectors([[0.0, 0.0, -1.0]], [best_normal])
    r = rot.as_matrix()
    # yaw: the long side of the footprint's smallest enclosing rectangle along x (mm for OpenCV)
    corners = cv2.boxPoints(cv2.minAreaRect(((solid.vertices @ r.T)[:, :2] * 1e3).astype(np.float32)))
    edges = [corners[1] - corners[0], corners[2] - corners[1]]
    major = max(edges, key=lambda e: float(np.hypot(*e)))
    yaw = Rotation.from_euler("z", -math.atan2(float(major[1]), float(major[0]))).as_matrix()
    return yaw @ r


def check_mass_scale(mass: float | None, scale: float | None) -> None:
    """Raise ConfigError unless ``mass`` [kg] and ``scale`` are None or finite numbers > 0."""
    for field_name, value, unit in (("mass", mass, " kg"), ("scale", scale, "")):
        if value is None:
            continue
        try:
            ok = math.isfinite(float(value)) and float(value) > 0.0
        except (TypeError, ValueError):
            ok = False
        if not ok:
            raise ConfigError(f"--{field_name} must be a finite number > 0{unit}, got {value!r}")
