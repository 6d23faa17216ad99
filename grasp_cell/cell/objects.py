"""Objects of the cell: ObjectSpec, the named registry (box, cylinder, the paper's objects) and
meshes from files (STL / OBJ / PLY) with their convex decomposition cached on disk.

Every object is a set of convex pieces (MuJoCo collides each mesh geom as its convex hull) in the
*object frame*: the object in its resting pose on the table, z = 0 at its lowest vertex, x-y
origin at its centre of mass. The centre of mass is the volume-weighted mean of the pieces'
centres, i.e. uniform density over the pieces: exactly what MuJoCo computes for geoms of one
density, so the frame's origin is the simulated body's centre of mass.

The procedural objects are unions of convex primitives (no decomposition); see docs/objects.md
for their sizes, masses and how each rests.
"""

from __future__ import annotations

import hashlib
import io
import json
import math
import os
import zipfile
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, replace
from functools import lru_cache
from pathlib import Path

import cv2
import numpy as np
import trimesh
from scipy.spatial.transform import Rotation

from grasp_cell._io import write_atomic
from grasp_cell.cell.meshfile import check_arrays, check_mesh_file
from grasp_cell.config import ObjectsConfig
from grasp_cell.errors import ConfigError, MeshError

__all__ = [
    "ObjectSpec",
    "OBJECT_SETS",
    "MESH_EXTENSIONS",
    "object_names",
    "get_object",
    "load_mesh",
    "check_fits",
    "grasp_width",
    "summary",
    "cache_dir",
]

Piece = tuple[np.ndarray, np.ndarray]

MESH_EXTENSIONS = (".stl", ".obj", ".ply")
#: bump when the decomposition output format or pipeline changes (part of the cache key)
_CACHE_VERSION = 1
#: a mesh with fewer edges shared by exactly two faces than this fraction is a triangle soup
_MIN_SHARED_EDGE_FRACTION = 0.5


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
        return float(sum(_piece_volume(v, f) for v, f in self.pieces))


# ------------------------------------------------------------------------------------------------
# geometry helpers


def _hull(points: np.ndarray) -> Piece:
    """Convex hull of ``points`` as a watertight, outward-wound piece."""
    h = trimesh.convex.convex_hull(np.asarray(points, dtype=np.float64))
    return np.ascontiguousarray(h.vertices, dtype=np.float64), np.ascontiguousarray(h.faces, dtype=np.int32)


def _piece_mesh(piece: Piece) -> trimesh.Trimesh:
    return trimesh.Trimesh(piece[0], piece[1], process=False)


def _piece_volume(v: np.ndarray, f: np.ndarray) -> float:
    return float(trimesh.Trimesh(v, f, process=False).volume)


def _centre_of_mass(pieces: Sequence[Piece]) -> tuple[np.ndarray, float]:
    """Volume-weighted centre [m] and total volume [m^3] of the pieces (uniform density)."""
    vols, coms = [], []
    for p in pieces:
        m = _piece_mesh(p)
        vols.append(m.volume)
        coms.append(m.center_mass)
    w = np.asarray(vols)
    return (np.asarray(coms) * w[:, None]).sum(axis=0) / w.sum(), float(w.sum())


def _transform(pieces: Sequence[Piece], rot: np.ndarray, shift: np.ndarray) -> list[Piece]:
    return [(v @ rot.T + shift, f) for v, f in pieces]


def _to_object_frame(pieces: Sequence[Piece], rot: np.ndarray | None = None) -> list[Piece]:
    """Rotate the pieces (rot maps the source frame to the resting pose), then move the origin to
    the centre of mass in x-y and to the lowest vertex in z."""
    rot = np.eye(3) if rot is None else rot
    rotated = _transform(pieces, rot, np.zeros(3))
    com, _ = _centre_of_mass(rotated)
    zmin = min(float(v[:, 2].min()) for v, _ in rotated)
    return _transform(rotated, np.eye(3), -np.array([com[0], com[1], zmin]))


def _freeze(pieces: Sequence[Piece]) -> tuple[Piece, ...]:
    out = []
    for v, f in pieces:
        v = np.array(v, dtype=np.float64)
        f = np.array(f, dtype=np.int32)
        v.setflags(write=False)
        f.setflags(write=False)
        out.append((v, f))
    return tuple(out)


def _footprints(pieces: Sequence[Piece]) -> list[np.ndarray]:
    """Each piece's convex outline seen from above, (m, 2) float32 in millimetres: OpenCV's
    polygon routines use absolute tolerances that swallow metre-scale details."""
    return [cv2.convexHull((v[:, :2] * 1e3).astype(np.float32)).reshape(-1, 2) for v, _ in pieces]


def grasp_width(spec: ObjectSpec, finger_width_m: float, n_directions: int = 90) -> tuple[float, float]:
    """Narrowest jaw span [m] over grasps through the centre of mass, and its direction [rad].

    A parallel-jaw grasp closing along direction u with fingers ``finger_width_m`` wide touches
    only the strip of the object within half a finger width of the grasp line; its span is that
    strip's extent along u. The grasp line goes through the centre of mass (the x-y origin),
    where the paper's heuristic grasps, so a plate cannot "fit" by its corner.
    """
    outlines = _footprints(spec.pieces)
    half = finger_width_m * 1e3 / 2.0
    reach = float(np.abs(spec.vertices[:, :2]).max()) * 2e3 + 10.0
    best = (math.inf, 0.0)
    for angle in np.linspace(0.0, math.pi, n_directions, endpoint=False):
        u = np.array([math.cos(angle), math.sin(angle)])
        n = np.array([-u[1], u[0]])
        strip = np.array([-reach * u - half * n, reach * u - half * n, reach * u + half * n, -reach * u + half * n],
                         dtype=np.float32)
        lo, hi = math.inf, -math.inf
        for outline in outlines:
            area, inter = cv2.intersectConvexConvex(outline, strip)
            if area <= 0.0 or inter is None:
                continue
            p = inter.reshape(-1, 2).astype(np.float64) @ u
            lo, hi = min(lo, float(p.min())), max(hi, float(p.max()))
        if hi > lo and (hi - lo) * 1e-3 < best[0]:
            best = ((hi - lo) * 1e-3, float(angle))
    return best


def narrowest_grasp(spec: ObjectSpec, finger_width_m: float, max_slope_rad: float = math.pi / 6,
                    n_directions: int = 90, resolution_m: float = 0.0005) -> tuple[float, float]:
    """Narrowest jaw span [m] over every grasping line across the object, and its direction [rad].

    Unlike :func:`grasp_width` the line may pass anywhere (the paper's grasps are off the centre
    of mass; that is what d9 measures), but both pads must bear on the object over their whole
    width: every line of the finger-wide strip crosses the footprint, so a disc cannot "fit" by
    its rim; and the sides they close on must be within ``max_slope_rad`` of square to the
    closing direction, so a box cannot "fit" across its corner. Computed on the footprint rasterised at ``resolution_m`` for each direction: per
    row (a line along the closing direction) the extent of the object, then the span of
    ``finger_width_m`` consecutive, all-occupied rows.
    """
    from scipy.ndimage import maximum_filter1d, minimum_filter1d  # noqa: PLC0415

    reach = float(np.abs(spec.vertices[:, :2]).max()) * 2.0
    # at most ~800 pixels across: a file in the wrong units can be metres wide
    resolution_m = max(resolution_m, reach / 800.0)
    outlines = [o.astype(np.float64) * 1e-3 / resolution_m for o in _footprints(spec.pieces)]  # px
    rows = max(1, round(finger_width_m / resolution_m))
    size = int(math.ceil(reach / resolution_m)) + 4
    best = (math.inf, 0.0)
    for angle in np.linspace(0.0, math.pi, n_directions, endpoint=False):
        # rotate so that the closing direction u becomes the image's x axis (columns)
        c, s = math.cos(angle), math.sin(angle)
        rot = np.array([[c, s], [-s, c]])
        mask = np.zeros((size, size), np.uint8)
        for outline in outlines:
            pts = np.round(outline @ rot.T + size / 2.0).astype(np.int32)
            cv2.fillConvexPoly(mask, pts, 1)
        filled = mask.any(axis=1)
        if filled.sum() < rows:
            continue
        cols = np.arange(size)
        left = np.where(filled, np.where(mask, cols, size).min(axis=1), size)
        right = np.where(filled, np.where(mask, cols, -1).max(axis=1), -1)
        # windows of `rows` consecutive rows, all occupied: span = max(right) - min(left) + 1
        full = minimum_filter1d(filled.astype(np.uint8), rows, mode="constant", cval=0).astype(bool)
        # the sides' slope over the strip: how far the leftmost / rightmost column moves
        steep = max(1.0, math.tan(max_slope_rad) * rows)
        for edge in (left, right):
            e = np.where(filled, edge, 0)
            full &= (maximum_filter1d(e, rows, mode="nearest")
                     - minimum_filter1d(e, rows, mode="nearest")) <= steep
        span = (maximum_filter1d(right, rows, mode="constant", cval=-1)
                - minimum_filter1d(left, rows, mode="constant", cval=size))
        if full.any():
            width = float(span[full].min()) * resolution_m
            if width < best[0]:
                best = (width, float(angle))
    return best


def _footprint_diameter(spec: ObjectSpec) -> float:
    pts = cv2.convexHull((spec.vertices[:, :2] * 1e3).astype(np.float32)).reshape(-1, 2).astype(np.float64)
    d = pts[:, None, :] - pts[None, :, :]
    return float(np.sqrt((d**2).sum(-1)).max()) * 1e-3


def check_fits(spec: ObjectSpec, config: ObjectsConfig, source: str) -> None:
    """Raise MeshError (naming ``source``) if the object does not fit the gripper or the cell."""
    largest = float(spec.extents.max())
    if largest < config.min_size_m:
        raise MeshError(f"{source}: too small: {largest * 1e3:.1f} mm across < {config.min_size_m * 1e3:.0f} mm "
                        "(wrong units? --scale converts the file's units to metres)")
    fits = config.max_grasp_width_m - config.grasp_clearance_m
    # only an object no grasping line fits is refused; one that fits somewhere is a valid object
    # on which some grasps fail (the paper grasps off the centre of mass)
    width, _ = narrowest_grasp(spec, config.finger_width_m, config.max_contact_slope_rad)
    if width > fits:
        raise MeshError(
            f"{source}: too wide for the gripper: no grasping line across it fits; the narrowest spans "
            f"{width * 1e3:.0f} mm > {fits * 1e3:.0f} mm ({config.max_grasp_width_m * 1e3:.0f} mm opening less "
            f"{config.grasp_clearance_m * 1e3:.0f} mm clearance; try a smaller --scale"
            # ten times too wide is a unit mistake rather than a big object
            + ("; wrong units? the file is read as metres: --scale 0.001 for mm, 0.0254 for inches)"
               if width > 10 * fits else ")")
        )
    diameter = _footprint_diameter(spec)
    if diameter > min(config.work_area_m):
        raise MeshError(
            f"{source}: too large for the work area: footprint {diameter * 1e3:.0f} mm across > "
            f"{min(config.work_area_m) * 1e3:.0f} mm (try a smaller --scale)"
        )
    height = float(spec.extents[2])
    if height > config.max_height_m:
        raise MeshError(
            f"{source}: too tall: {height * 1e3:.0f} mm resting > {config.max_height_m * 1e3:.0f} mm (try a smaller --scale)"
        )


def _resting_rotation(points: np.ndarray, com: np.ndarray, min_tip_rad: float) -> np.ndarray:
    """Rotation putting the solid (hull of ``points``, centre ``com``) on a stable face.

    Candidate faces are the hull's planar facets. A facet is stable when the centre of mass
    projects inside it; its tipping angle is atan(distance of that projection to the facet's edge
    / height of the centre of mass). Among facets tipping at ``min_tip_rad`` or more, take the one
    with the lowest centre of mass (the most probable rest of a dropped object); if none, the
    facet hardest to tip. Then yaw the footprint's long side onto x.
    """
    hull = trimesh.convex.convex_hull(points)
    size = float(np.ptp(hull.vertices, axis=0).max())
    normals = np.round(hull.face_normals, 4)
    _, first = np.unique(normals, axis=0, return_index=True)
    best_key, best_normal = None, None
    for n in hull.face_normals[np.sort(first)]:
        proj = hull.vertices @ n
        top = proj.max()
        height = top - com @ n
        support = hull.vertices[proj >= top - 1e-6 * size]
        if len(support) < 3:
            continue
        e1 = np.cross(n, [1.0, 0.0, 0.0] if abs(n[0]) < 0.9 else [0.0, 1.0, 0.0])
        e1 /= np.linalg.norm(e1)
        e2 = np.cross(n, e1)
        # millimetres for OpenCV (see _footprints)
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
    corners = cv2.boxPoints(cv2.minAreaRect(((hull.vertices @ r.T)[:, :2] * 1e3).astype(np.float32)))
    edges = [corners[1] - corners[0], corners[2] - corners[1]]
    major = max(edges, key=lambda e: float(np.hypot(*e)))
    yaw = Rotation.from_euler("z", -math.atan2(float(major[1]), float(major[0]))).as_matrix()
    return yaw @ r


# ------------------------------------------------------------------------------------------------
# procedural primitives (all convex point clouds; hulls are taken by _hull)


def _box(centre: Sequence[float], size: Sequence[float]) -> Piece:
    c, h = np.asarray(centre, float), np.asarray(size, float) / 2
    corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], float)
    return _hull(c + corners * h)


def _circle(n: int) -> np.ndarray:
    a = np.linspace(0.0, 2 * math.pi, n, endpoint=False)
    return np.c_[np.cos(a), np.sin(a)]


def _cylinder_points(p0: Sequence[float], p1: Sequence[float], radius: float, n: int = 24) -> np.ndarray:
    p0, p1 = np.asarray(p0, float), np.asarray(p1, float)
    axis = (p1 - p0) / np.linalg.norm(p1 - p0)
    e1 = np.cross(axis, [0.0, 0.0, 1.0] if abs(axis[2]) < 0.9 else [1.0, 0.0, 0.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(axis, e1)
    ring = radius * (_circle(n) @ np.stack([e1, e2]))
    return np.concatenate([p0 + ring, p1 + ring])


def _cylinder(p0: Sequence[float], p1: Sequence[float], radius: float, n: int = 24) -> Piece:
    return _hull(_cylinder_points(p0, p1, radius, n))


def _flat_bottom(points: np.ndarray, zmin: float) -> Piece:
    """The hull of ``points`` cut flat at height ``zmin``: a resting face for a round solid."""
    pts = np.array(points, float)
    pts[:, 2] = np.maximum(pts[:, 2], zmin)
    return _hull(pts)


def _sphere_points(radius: Sequence[float] | float, subdivisions: int = 2) -> np.ndarray:
    return trimesh.creation.icosphere(subdivisions=subdivisions).vertices * np.asarray(radius, float)


def _ellipsoid(centre: Sequence[float], radii: Sequence[float] | float, zmin: float | None = None) -> Piece:
    pts = np.asarray(centre, float) + _sphere_points(radii)
    if zmin is not None:
        pts[:, 2] = np.maximum(pts[:, 2], zmin)  # flatten the bottom onto a plane: a resting face
    return _hull(pts)


def _capsule(p0: Sequence[float], p1: Sequence[float], radius: float) -> Piece:
    s = _sphere_points(radius, 1)
    return _hull(np.concatenate([np.asarray(p0, float) + s, np.asarray(p1, float) + s]))


def _cone(length: float, radius: Callable[[np.ndarray], np.ndarray], stations: int = 9, n: int = 24) -> list[Piece]:
    """A generalized cone lying along x with a flat bottom, as few convex pieces as its profile allows.

    Cross-sections are circles of radius r(x) about a straight horizontal axis at height
    h = r_min / 2, cut by the table plane z = 0: the flat strip underneath (at least 1.7 r_min
    wide) stops it rolling, while the top view still shows the full width 2 r(x). Adjacent slices
    are merged while their hull adds < 1 % volume (a linear or bulging profile is one piece).
    """
    x = np.linspace(0.0, length, stations)
    r = radius(x / length)
    h = 0.5 * float(r.min())
    a = np.linspace(0.0, 2 * math.pi, n, endpoint=False)

    def section(i: int) -> np.ndarray:
        y, z = r[i] * np.cos(a), h + r[i] * np.sin(a)
        keep = z >= 0.0
        chord = math.sqrt(r[i] ** 2 - h**2)
        ys = np.concatenate([y[keep], [-chord, chord]])
        zs = np.concatenate([z[keep], [0.0, 0.0]])
        return np.c_[np.full_like(ys, x[i]), ys, zs]

    sections = [section(i) for i in range(stations)]
    slice_vol = [_piece_volume(*_hull(np.concatenate(sections[i : i + 2]))) for i in range(stations - 1)]
    pieces, start = [], 0
    while start < stations - 1:
        end = start + 1
        while end < stations - 1:
            merged = _hull(np.concatenate(sections[start : end + 2]))
            if _piece_volume(*merged) > 1.01 * sum(slice_vol[start : end + 1]):
                break
            end += 1
        pieces.append(_hull(np.concatenate(sections[start : end + 1])))
        start = end
    return pieces


def _stone(semi_axes: Sequence[float], seed: int) -> list[Piece]:
    """A rounded, irregular convex stone with a flat-ish underside (seeded: same stone every time)."""
    rng = np.random.default_rng(seed)
    dirs = trimesh.creation.icosphere(subdivisions=2).vertices
    # smooth random bumps: a few random low-order lobes, so the stone is irregular but not spiky
    bumps = np.ones(len(dirs))
    for _ in range(6):
        k = rng.normal(size=3)
        k /= np.linalg.norm(k)
        bumps += rng.uniform(-0.08, 0.08) * (dirs @ k) ** 2 + rng.uniform(-0.04, 0.04) * (dirs @ k)
    pts = dirs * bumps[:, None] * np.asarray(semi_axes, float)
    pts[:, 2] = np.maximum(pts[:, 2], -0.7 * semi_axes[2])  # stones rest on their flattest side
    return [_hull(pts)]


# ------------------------------------------------------------------------------------------------
# the registry

_WHITE = (0.92, 0.92, 0.90, 1.0)
_CREAM = (0.95, 0.90, 0.75, 1.0)
_PALE_YELLOW = (0.95, 0.95, 0.55, 1.0)
_PALE_BLUE = (0.70, 0.85, 0.95, 1.0)
_PALE_GREEN = (0.70, 0.92, 0.70, 1.0)
_PALE_PINK = (0.96, 0.78, 0.80, 1.0)
_STONE_GREY = (0.78, 0.76, 0.72, 1.0)
_SILVER = (0.85, 0.85, 0.88, 1.0)
_TENNIS = (0.85, 0.95, 0.35, 1.0)


@dataclass(frozen=True)
class _Entry:
    mass: float  # [kg]
    rgba: tuple[float, float, float, float]
    description: str
    build: Callable[[], list[Piece]]  # pieces in any frame, already in the resting orientation


def _cup() -> list[Piece]:
    r_out, wall, height, base = 0.037, 0.004, 0.085, 0.006  # 85 mm: passes under the palm
    pieces = [_cylinder((0, 0, 0), (0, 0, base), r_out, 32)]
    sectors = 8  # an octagonal cavity: few pieces, still a cup to the top camera
    for k in range(sectors):
        a0, a1 = 2 * math.pi * k / sectors, 2 * math.pi * (k + 1) / sectors
        arc = np.linspace(a0, a1, 5)
        outer = np.c_[r_out * np.cos(arc), r_out * np.sin(arc)]
        # inner boundary is the chord of the inner circle: keeps each wall sector convex
        inner = np.array([[math.cos(a0), math.sin(a0)], [math.cos(a1), math.sin(a1)]]) * (r_out - wall) / math.cos(math.pi / sectors)
        ring = np.concatenate([outer, inner])
        pts = np.concatenate([np.c_[ring, np.full(len(ring), base)], np.c_[ring, np.full(len(ring), height)]])
        pieces.append(_hull(pts))
    # C-shaped handle on +y: two arms and a grip, 10 x 12 mm section
    y0 = r_out - 0.004
    pieces.append(_box((0, y0 + 0.014, 0.075), (0.012, 0.028, 0.010)))
    pieces.append(_box((0, y0 + 0.014, 0.025), (0.012, 0.028, 0.010)))
    pieces.append(_box((0, y0 + 0.023, 0.050), (0.012, 0.010, 0.040)))
    return pieces


def _plug() -> list[Piece]:
    # a mains plug lying on its broad face: body, two pins, cable strain relief
    body = _box((0, 0, 0.012), (0.050, 0.036, 0.024))
    pins = [_cylinder((0.025, y, 0.012), (0.044, y, 0.012), 0.0024, 12) for y in (-0.0095, 0.0095)]
    relief = _cylinder((-0.025, 0, 0.012), (-0.055, 0, 0.012), 0.006, 16)
    return [body, *pins, relief]


def _doll() -> list[Piece]:
    # lying on its back, head towards +x; every part touches the table so it cannot rock
    return [
        _ellipsoid((0.075, 0, 0.020), (0.021, 0.019, 0.020), zmin=0.002),  # head
        _ellipsoid((0.020, 0, 0.014), (0.038, 0.022, 0.014), zmin=0.002),  # torso
        _capsule((0.045, 0.026, 0.007), (0.000, 0.028, 0.007), 0.006),  # arms along the body
        _capsule((0.045, -0.026, 0.007), (0.000, -0.028, 0.007), 0.006),
        _capsule((-0.015, 0.011, 0.009), (-0.080, 0.013, 0.009), 0.009),  # legs
        _capsule((-0.015, -0.011, 0.009), (-0.080, -0.013, 0.009), 0.009),
    ]


def _hammer() -> list[Piece]:
    # plastic toy mallet lying flat: head across y at +x, handle along x
    head = _cylinder((0.095, -0.045, 0.018), (0.095, 0.045, 0.018), 0.018, 20)
    handle = _box((0.0, 0, 0.010), (0.160, 0.024, 0.020))
    grip_end = _cylinder((-0.080, 0, 0.011), (-0.092, 0, 0.011), 0.011, 16)
    return [head, handle, grip_end]


def _dinosaur() -> list[Piece]:
    # standing on four legs, head towards +x, tail towards -x
    leg_h = 0.028
    pieces = [
        _ellipsoid((0.0, 0, leg_h + 0.020), (0.050, 0.025, 0.024)),  # body
        # head held low enough (top at 88 mm) to pass under the palm (ObjectsConfig.max_height_m)
        _capsule((0.040, 0, leg_h + 0.028), (0.065, 0, leg_h + 0.043), 0.011),  # neck
        _ellipsoid((0.080, 0, leg_h + 0.048), (0.020, 0.012, 0.012)),  # head
        _capsule((-0.045, 0, leg_h + 0.022), (-0.085, 0, leg_h + 0.012), 0.013),  # tail
        _capsule((-0.085, 0, leg_h + 0.012), (-0.120, 0, leg_h + 0.004), 0.007),
    ]
    for x in (0.028, -0.028):
        for y in (0.016, -0.016):
            pieces.append(_cylinder((x, y, 0.0), (x, y, leg_h + 0.010), 0.008, 12))
    return pieces


def _pear(t: np.ndarray) -> np.ndarray:
    """o5's radius [m] along its axis: a bulb of 36 mm radius near one end, tapering to 12 mm."""
    bulb = np.sin(np.pi * np.clip(t, 0.0, 1.0) ** 0.6) * (1.0 - 0.5 * t)
    return 0.012 + 0.024 * bulb / 0.8574  # 0.8574: the bulb's peak value, so the peak is 36 mm


_CONE_DOC = "generalized cone, flat underneath"

_REGISTRY: dict[str, _Entry] = {
    "box": _Entry(0.30, _WHITE, "60 x 40 x 40 mm box lying on a 60 x 40 face", lambda: [_box((0, 0, 0.02), (0.060, 0.040, 0.040))]),
    "cylinder": _Entry(0.20, _PALE_BLUE, "cylinder 50 mm across, 80 mm tall, standing on its base",
                       lambda: [_cylinder((0, 0, 0), (0, 0, 0.080), 0.025, 32)]),
    # Experiment 1 (paper section 4.1, Figure 12): five generalized cones
    "o1": _Entry(0.45, _WHITE, f"o1: tapered {_CONE_DOC}, 200 mm long, 36-72 mm wide",
                 lambda: _cone(0.200, lambda t: 0.018 + 0.018 * t)),
    "o2": _Entry(0.30, _CREAM, f"o2: barrel {_CONE_DOC}, 160 mm long, 44-72 mm wide",
                 lambda: _cone(0.160, lambda t: 0.022 + 0.014 * np.sin(np.pi * t))),
    "o3": _Entry(0.55, _PALE_YELLOW, f"o3: bottle {_CONE_DOC}, 220 mm long, body 72 mm, neck 28 mm",
                 lambda: _cone(0.220, lambda t: 0.014 + 0.022 * np.clip((0.80 - t) / 0.25, 0.0, 1.0) ** 0.7)),
    "o4": _Entry(0.35, _PALE_GREEN, f"o4: waisted {_CONE_DOC}, 180 mm long, 42-72 mm wide",
                 lambda: _cone(0.180, lambda t: 0.036 - 0.015 * np.sin(np.pi * t))),
    "o5": _Entry(0.20, _PALE_PINK, f"o5: pear {_CONE_DOC}, 140 mm long, 24-72 mm wide",
                 lambda: _cone(0.140, _pear)),
    # Experiment 2 (section 4.2, Figure 15): the cones and ten everyday objects
    "stone1": _Entry(0.83, _STONE_GREY, "stone, the heaviest object (830 g), 138 x 74 x 61 mm, resting on its flattest side",
                     lambda: _stone((0.068, 0.036, 0.035), seed=101)),
    "stone2": _Entry(0.45, _STONE_GREY, "stone, 107 x 70 x 46 mm, resting on its flattest side", lambda: _stone((0.052, 0.036, 0.028), seed=102)),
    "stone3": _Entry(0.22, _STONE_GREY, "stone, 89 x 59 x 38 mm, resting on its flattest side", lambda: _stone((0.040, 0.030, 0.022), seed=103)),
    "cup": _Entry(0.23, _WHITE, "mug 74 mm across (98 mm with the handle on +y), 85 mm tall, standing upright", _cup),
    # lying on its side: standing, its 122 mm would meet the palm (max_height_m); a dent along the
    # underside (a 35 mm flat, as on an empty can that was set down hard) stops it rolling
    "soda_can": _Entry(0.030, _SILVER, "empty soda can (30 g, the lightest), 122 mm long, 66 mm across, lying on a dented side (35 mm flat)",
                       lambda: [_flat_bottom(_cylinder_points((-0.061, 0, 0), (0.061, 0, 0), 0.033, 32), -0.85 * 0.033)]),
    "tennis_ball": _Entry(0.057, _TENNIS, "tennis ball 67 mm across, flattened underneath (35 mm flat) so it cannot roll",
                          lambda: [_ellipsoid((0, 0, 0), 0.0335, zmin=-0.85 * 0.0335)]),
    "plug": _Entry(0.045, _WHITE, "mains plug lying flat: 50 x 36 x 24 mm body, two pins, cable relief; 99 mm long", _plug),
    "doll": _Entry(0.12, _PALE_PINK, "plastic doll lying on its back, 185 x 68 x 40 mm", _doll),
    "hammer": _Entry(0.30, _PALE_YELLOW, "wooden mallet lying flat, 205 mm long, head 90 mm across (300 g: a real one; 150 g as a toy held anywhere)", _hammer),
    "dinosaur": _Entry(0.10, _PALE_GREEN, "plastic toy dinosaur standing on four legs, 227 x 50 x 88 mm", _dinosaur),
}

#: named object sets: the first cell objects and the paper's two experiments
OBJECT_SETS: dict[str, tuple[str, ...]] = {
    "basic": ("box", "cylinder"),
    "experiment1": ("o1", "o2", "o3", "o4", "o5"),
    "experiment2": ("o1", "o2", "o3", "o4", "o5", "stone1", "stone2", "stone3", "cup", "soda_can",
                    "tennis_ball", "plug", "doll", "hammer", "dinosaur"),
}


def object_names(set_name: str | None = None) -> tuple[str, ...]:
    """Names of the registry's objects, or of one set of :data:`OBJECT_SETS`."""
    if set_name is None:
        return tuple(_REGISTRY)
    if set_name not in OBJECT_SETS:
        raise ConfigError(f"unknown object set {set_name!r} (known: {', '.join(OBJECT_SETS)})")
    return OBJECT_SETS[set_name]


@lru_cache(maxsize=None)
def _registry_object(name: str) -> ObjectSpec:
    entry = _REGISTRY[name]
    pieces = _to_object_frame(entry.build())
    return ObjectSpec(name, entry.mass, _freeze(pieces), entry.rgba, entry.description)


def _check_mass_scale(mass: float | None, scale: float | None) -> None:
    for field_name, value, unit in (("mass", mass, " kg"), ("scale", scale, "")):
        if value is None:
            continue
        try:
            ok = math.isfinite(float(value)) and float(value) > 0.0
        except (TypeError, ValueError):
            ok = False
        if not ok:
            raise ConfigError(f"--{field_name} must be a finite number > 0{unit}, got {value!r}")


def _scaled(spec: ObjectSpec, scale: float) -> ObjectSpec:
    # scaling about the origin keeps the frame: z = 0 stays lowest, the centre of mass stays at x-y 0
    return replace(spec, pieces=_freeze([(v * scale, f) for v, f in spec.pieces]),
                   description=f"{spec.description} (scaled x{scale:g})")


def get_object(name_or_path: str | os.PathLike[str], *, mass: float | None = None, scale: float | None = None,
               config: ObjectsConfig | None = None) -> ObjectSpec:
    """A registry object by name, or a mesh file by path (see :func:`load_mesh`).

    ``mass`` [kg] overrides the object's mass; ``scale`` multiplies its size. Raises ConfigError
    for a bad mass/scale or unknown name, MeshError for a bad or unfitting mesh.
    """
    config = config or ObjectsConfig()
    _check_mass_scale(mass, scale)
    key = str(name_or_path)
    if key in _REGISTRY:
        spec = _registry_object(key)
        if scale is not None and float(scale) != 1.0:
            spec = _scaled(spec, float(scale))
            check_fits(spec, config, key)
        return spec if mass is None else replace(spec, mass=float(mass))
    if Path(key).suffix.lower() in MESH_EXTENSIONS or os.sep in key or Path(key).exists():
        return load_mesh(key, mass=mass, scale=scale, config=config)
    raise ConfigError(f"unknown object {key!r}: not a mesh path (.stl/.obj/.ply) nor one of {', '.join(_REGISTRY)}")


# ------------------------------------------------------------------------------------------------
# meshes from files


def cache_dir(config: ObjectsConfig | None = None) -> Path:
    """The decomposition cache: config.cache_dir, else $GRASP_CELL_CACHE, else ~/.cache/grasp_cell."""
    config = config or ObjectsConfig()
    if config.cache_dir is not None:
        return Path(config.cache_dir)
    env = os.environ.get("GRASP_CELL_CACHE")
    return Path(env) if env else Path.home() / ".cache" / "grasp_cell"


def _cache_key(data: bytes, scale: float, params: dict) -> str:
    h = hashlib.sha256()
    h.update(data)
    h.update(json.dumps({"scale": repr(float(scale)), "params": params, "version": _CACHE_VERSION},
                        sort_keys=True).encode())
    return h.hexdigest()


def _read_cache(path: Path) -> list[Piece] | None:
    try:
        with np.load(path) as z:
            n = int(z["n"])
            return [(z[f"v{i}"].astype(np.float64), z[f"f{i}"].astype(np.int32)) for i in range(n)]
    except (OSError, KeyError, ValueError, EOFError, zipfile.BadZipFile):
        return None  # missing or corrupt: recompute (and overwrite)


def _write_cache(path: Path, pieces: Sequence[Piece]) -> None:
    arrays = {"n": np.array(len(pieces))}
    for i, (v, f) in enumerate(pieces):
        arrays[f"v{i}"], arrays[f"f{i}"] = v, f
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    # readers never see a half-written file, concurrent writers race harmlessly
    write_atomic(path, buf.getvalue())


def _decompose(mesh: trimesh.Trimesh, config: ObjectsConfig) -> list[Piece]:
    import coacd  # heavy import, only when a mesh needs it

    coacd.set_log_level("error")
    d = asdict(config.decomposition)
    d.pop("convex_volume_ratio")
    parts = coacd.run_coacd(coacd.Mesh(np.asarray(mesh.vertices), np.asarray(mesh.faces)),
                            preprocess_mode="off", **d)
    pieces = []
    for v, _ in parts:
        try:
            piece = _hull(v)
        except Exception:  # qhull refuses a flat sliver; it carries no volume anyway
            continue
        if _piece_volume(*piece) > 0.0:
            pieces.append(piece)
    if not pieces:
        raise ValueError("CoACD returned no solid piece")
    return pieces


def _decomposed(mesh: trimesh.Trimesh, data: bytes, scale: float, config: ObjectsConfig) -> tuple[list[Piece], bool]:
    """Convex pieces of a watertight, non-convex mesh, from the cache when possible; (pieces, hit)."""
    params = asdict(config.decomposition)
    path = cache_dir(config) / "pieces" / f"{_cache_key(data, scale, params)}.npz"
    cached = _read_cache(path)
    if cached is not None:
        return cached, True
    pieces = _decompose(mesh, config)
    _write_cache(path, pieces)
    return pieces, False


def _shared_edge_fraction(mesh: trimesh.Trimesh) -> float:
    _, counts = np.unique(mesh.edges_sorted, axis=0, return_counts=True)
    return float((counts == 2).mean()) if len(counts) else 0.0


def load_mesh(path: str | os.PathLike[str], *, mass: float | None = None, scale: float | None = None,
              config: ObjectsConfig | None = None) -> ObjectSpec:
    """An object from an STL, OBJ or PLY file.

    ``scale`` converts the file's units to metres (default 1). Without ``mass`` the mass is
    ``config.default_density_kg_m3`` times the volume. Watertight non-convex meshes are
    decomposed with CoACD (cached); open meshes become their convex hull (said in the
    description); triangle soups and degenerate meshes are refused. The
    resting pose is the stable face of lowest centre of mass (see ``_resting_rotation``).
    """
    config = config or ObjectsConfig()
    _check_mass_scale(mass, scale)
    scale = 1.0 if scale is None else float(scale)
    p = Path(path)
    ext = p.suffix.lower()
    if ext not in MESH_EXTENSIONS:
        raise MeshError(f"{p}: unsupported mesh extension {p.suffix!r} (expected one of {', '.join(MESH_EXTENSIONS)})")
    try:
        data = p.read_bytes()
    except OSError as exc:
        raise MeshError(f"{p}: cannot read file ({exc.strerror or exc})") from None
    # trimesh skips or repairs what it cannot parse (a nan vertex is merged away): check the file
    # itself, then what trimesh parsed before any repair
    check_mesh_file(data, ext, str(p))
    try:
        raw = trimesh.load(io.BytesIO(data), file_type=ext[1:], force="mesh", process=False)
    except Exception as exc:  # trimesh raises many types for malformed files
        raise MeshError(f"{p}: not a readable {ext[1:].upper()} mesh ({type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''})") from None
    if not isinstance(raw, trimesh.Trimesh) or len(raw.faces) == 0:
        raise MeshError(f"{p}: contains no triangles")
    check_arrays(raw.vertices, raw.faces, str(p))
    # parsed again as before the checks existed, so that the same files give the same pieces
    mesh = trimesh.load(io.BytesIO(data), file_type=ext[1:], force="mesh", process=True)
    mesh.apply_scale(scale)
    mesh.update_faces(mesh.nondegenerate_faces())
    mesh.remove_unreferenced_vertices()
    extents = mesh.extents if len(mesh.vertices) else np.zeros(3)
    if len(mesh.faces) < 4 or float(np.min(extents)) < 1e-4:
        raise MeshError(f"{p}: degenerate mesh (flat or fewer than 4 faces), not a solid")
    shared = _shared_edge_fraction(mesh)
    if shared < _MIN_SHARED_EDGE_FRACTION:
        raise MeshError(f"{p}: triangle soup ({shared:.0%} of edges shared by two faces), not a solid; "
                        "export it as a closed mesh")
    notes = []
    if mesh.is_watertight:
        if mesh.volume < 0:
            mesh.invert()
        hull = mesh.convex_hull
        if mesh.volume >= config.decomposition.convex_volume_ratio * hull.volume:
            pieces, how = [_hull(mesh.vertices)], "convex: 1 piece"
        else:
            try:
                pieces, hit = _decomposed(mesh, data, scale, config)
            except ValueError as exc:
                raise MeshError(f"{p}: convex decomposition failed ({exc})") from None
            how = f"CoACD: {len(pieces)} pieces{' (cached)' if hit else ''}"
    else:
        open_edges = int(len(mesh.edges_sorted) - 2 * np.count_nonzero(
            np.unique(mesh.edges_sorted, axis=0, return_counts=True)[1] == 2))
        # an open surface has no inside, so no volume, centre of mass or decomposition: its
        # convex hull is the one solid it defines unambiguously
        pieces = [_hull(mesh.vertices)]
        how = f"open mesh ({open_edges} unpaired edges): replaced by its convex hull, 1 piece"
    com, volume = _centre_of_mass(pieces)
    try:
        rot = _resting_rotation(np.concatenate([v for v, _ in pieces]), com, config.min_tip_angle_rad)
    except ValueError as exc:
        raise MeshError(f"{p}: {exc}") from None
    pieces = _to_object_frame(pieces, rot)
    if mass is None:
        mass = config.default_density_kg_m3 * volume
        notes.append(f"mass from {config.default_density_kg_m3:g} kg/m^3")
    desc = f"mesh {p.name} x{scale:g} ({how}{'; ' + '; '.join(notes) if notes else ''})"
    spec = ObjectSpec(p.stem, float(mass), _freeze(pieces), _WHITE, desc)
    check_fits(spec, config, str(p))
    return spec


def summary(spec: ObjectSpec, config: ObjectsConfig | None = None) -> dict:
    """A JSON-ready row: name, mass_kg, size_mm (x, y, z), grasp_width_mm, pieces, description."""
    config = config or ObjectsConfig()
    width, _ = grasp_width(spec, config.finger_width_m)
    return {
        "name": spec.name,
        "mass_kg": round(spec.mass, 4),
        "size_mm": [round(float(e) * 1e3, 1) for e in spec.extents],
        "grasp_width_mm": round(width * 1e3, 1),
        "pieces": len(spec.pieces),
        "description": spec.description,
    }
