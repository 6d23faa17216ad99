"""The named objects of the cell: box, cylinder and the paper's objects (Figures 12 and 15),
each a union of convex primitives (no decomposition), and the object sets of the experiments.
See docs/objects.md for their sizes, masses and how each rests."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import cache

import numpy as np
import trimesh
from numpy.typing import ArrayLike

from grasp_cell.cell.objects.solids import ObjectSpec, Piece, freeze, hull, piece_volume, to_object_frame
from grasp_cell.registry import Registry
from grasp_cell.sets import OBJECT_SETS

# ------------------------------------------------------------------------------------------------
# procedural primitives (all convex point clouds; hulls are taken by hull)


def _box(centre: Sequence[float], size: Sequence[float]) -> Piece:
    c, h = np.asarray(centre, float), np.asarray(size, float) / 2
    corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], float)
    return hull(c + corners * h)


def _circle(n: int) -> np.ndarray:
    a = np.linspace(0.0, 2 * math.pi, n, endpoint=False)
    return np.c_[np.cos(a), np.sin(a)]


def _cylinder_points(p0: ArrayLike, p1: ArrayLike, radius: float, n: int = 24) -> np.ndarray:
    p0, p1 = np.asarray(p0, float), np.asarray(p1, float)
    axis = (p1 - p0) / np.linalg.norm(p1 - p0)
    e1 = np.cross(axis, [0.0, 0.0, 1.0] if abs(axis[2]) < 0.9 else [1.0, 0.0, 0.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(axis, e1)
    ring = radius * (_circle(n) @ np.stack([e1, e2]))
    return np.concatenate([p0 + ring, p1 + ring])


def _cylinder(p0: Sequence[float], p1: Sequence[float], radius: float, n: int = 24) -> Piece:
    return hull(_cylinder_points(p0, p1, radius, n))


def _flat_bottom(points: np.ndarray, zmin: float) -> Piece:
    """The hull of ``points`` cut flat at height ``zmin``: a resting face for a round solid."""
    pts = np.array(points, float)
    pts[:, 2] = np.maximum(pts[:, 2], zmin)
    return hull(pts)


def _sphere_points(radius: Sequence[float] | float, subdivisions: int = 2) -> np.ndarray:
    return trimesh.creation.icosphere(subdivisions=subdivisions).vertices * np.asarray(radius, float)


def _ellipsoid(centre: Sequence[float], radii: Sequence[float] | float, zmin: float | None = None) -> Piece:
    pts = np.asarray(centre, float) + _sphere_points(radii)
    if zmin is not None:
        pts[:, 2] = np.maximum(pts[:, 2], zmin)  # flatten the bottom onto a plane: a resting face
    return hull(pts)


def _capsule(p0: Sequence[float], p1: Sequence[float], radius: float) -> Piece:
    s = _sphere_points(radius, 1)
    return hull(np.concatenate([np.asarray(p0, float) + s, np.asarray(p1, float) + s]))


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
    slice_vol = [piece_volume(*hull(np.concatenate(sections[i : i + 2]))) for i in range(stations - 1)]
    pieces, start = [], 0
    while start < stations - 1:
        end = start + 1
        while end < stations - 1:
            merged = hull(np.concatenate(sections[start : end + 2]))
            if piece_volume(*merged) > 1.01 * sum(slice_vol[start : end + 1]):
                break
            end += 1
        pieces.append(hull(np.concatenate(sections[start : end + 1])))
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
    return [hull(pts)]


# ------------------------------------------------------------------------------------------------
# the registry

WHITE = (0.92, 0.92, 0.90, 1.0)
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
        pieces.append(hull(pts))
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

#: the built-in objects by name
REGISTRY: Registry[_Entry] = Registry("unknown object", {
    "box": _Entry(0.30, WHITE, "60 x 40 x 40 mm box lying on a 60 x 40 face", lambda: [_box((0, 0, 0.02), (0.060, 0.040, 0.040))]),
    "cylinder": _Entry(0.20, _PALE_BLUE, "cylinder 50 mm across, 80 mm tall, standing on its base",
                       lambda: [_cylinder((0, 0, 0), (0, 0, 0.080), 0.025, 32)]),
    # Experiment 1 (paper section 4.1, Figure 12): five generalized cones
    "o1": _Entry(0.45, WHITE, f"o1: tapered {_CONE_DOC}, 200 mm long, 36-72 mm wide",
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
    "cup": _Entry(0.23, WHITE, "mug 74 mm across (98 mm with the handle on +y), 85 mm tall, standing upright", _cup),
    # lying on its side: standing, its 122 mm would meet the palm (max_height_m); a dent along the
    # underside (a 35 mm flat, as on an empty can that was set down hard) stops it rolling
    "soda_can": _Entry(0.030, _SILVER, "empty soda can (30 g, the lightest), 122 mm long, 66 mm across, lying on a dented side (35 mm flat)",
                       lambda: [_flat_bottom(_cylinder_points((-0.061, 0, 0), (0.061, 0, 0), 0.033, 32), -0.85 * 0.033)]),
    "tennis_ball": _Entry(0.057, _TENNIS, "tennis ball 67 mm across, flattened underneath (35 mm flat) so it cannot roll",
                          lambda: [_ellipsoid((0, 0, 0), 0.0335, zmin=-0.85 * 0.0335)]),
    "plug": _Entry(0.045, WHITE, "mains plug lying flat: 50 x 36 x 24 mm body, two pins, cable relief; 99 mm long", _plug),
    "doll": _Entry(0.12, _PALE_PINK, "plastic doll lying on its back, 185 x 68 x 40 mm", _doll),
    "hammer": _Entry(0.30, _PALE_YELLOW, "wooden mallet lying flat, 205 mm long, head 90 mm across (300 g: a real one; 150 g as a toy held anywhere)", _hammer),
    "dinosaur": _Entry(0.10, _PALE_GREEN, "plastic toy dinosaur standing on four legs, 227 x 50 x 88 mm", _dinosaur),
}, hint=", or give a mesh path (.stl/.obj/.ply)")

def object_names(set_name: str | None = None) -> tuple[str, ...]:
    """Names of the registry's objects, or of one set of :data:`OBJECT_SETS`."""
    if set_name is None:
        return tuple(REGISTRY)
    return OBJECT_SETS[set_name]


@cache
def registry_object(name: str) -> ObjectSpec:
    entry = REGISTRY[name]
    pieces = to_object_frame(entry.build())
    return ObjectSpec(name, entry.mass, freeze(pieces), entry.rgba, entry.description)


