"""Analytic grasp quality: force closure and the Ferrari-Canny epsilon with soft-finger contacts.

A contact i at point p_i with inward unit normal n_i, sliding friction mu and torsional friction
gamma [m] (MuJoCo's condim 4: the moment about the normal is at most gamma times the normal
force) contributes, per unit normal force, the primitive wrenches

* friction-cone edges f_j = n_i + mu (cos phi_j t1 + sin phi_j t2), j = 0..m-1, with torque
  (p_i - c) x f_j (an inscribed pyramid: the linearised cone is never more permissive);
* the torsional pair: force n_i, torque (p_i - c) x n_i +- gamma n_i,

torques about the object's centre of mass c, divided by a length rho so that they are
comparable with forces. The grasp wrench space is the convex hull of all contacts' primitives
(the L1 space of Ferrari and Canny: total normal force at most 1). Force closure: the origin is
strictly inside it. epsilon: the radius of the largest ball about the origin inside it (0 when
not in force closure). With the pads' squeeze F on each of the two contacts (total normal force
2F) and gravity m g as the disturbance, :func:`resistance_margin` is the signed distance [N] of
the wrench the grasp must supply, (0, 0, m g, 0, 0, 0), to the boundary of 2F times the hull:
how much extra disturbance the grasp still resists once it holds the object.

Contacts on an object (:func:`pad_contact`) are where each pad, closing along the grasping line,
first touches the object's mesh: rays through the grasp point at heights over the pad's face
are intersected exactly with the convex pieces as half-space sets; the hits within
``QualityConfig.patch_m`` of the first form the contact patch, whose mean point and mean face
normal are the contact.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial import ConvexHull, QhullError
from scipy.spatial.transform import Rotation

from grasp_cell.config import QualityConfig

__all__ = ["ContactModel", "GraspQuality", "ObjectGeometry", "epsilon", "force_closure",
           "grasp_quality", "pad_contact", "resistance_margin", "soft_finger_wrenches",
           "tangent_basis"]

_TOL = 1e-9


def tangent_basis(n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit tangents (t1, t2) with (n, t1, t2) right-handed; t1 = n x z (n x y near z)."""
    n = np.asarray(n, float) / np.linalg.norm(n)
    helper = np.array([0.0, 0.0, 1.0]) if abs(n[2]) < 0.9 else np.array([0.0, 1.0, 0.0])
    t1 = np.cross(n, helper)
    t1 /= np.linalg.norm(t1)
    return t1, np.cross(n, t1)


def soft_finger_wrenches(points: np.ndarray, normals: np.ndarray, com: np.ndarray, mu: float,
                         torsion_m: float, torque_scale_m: float, edges: int = 8) -> np.ndarray:
    """(k (edges + 2), 6) primitive wrenches (force [N], torque / rho [N]) per unit normal force
    of the contacts ``points`` (k, 3) [m] with inward unit ``normals`` (k, 3)."""
    if edges < 3 or mu < 0 or torsion_m < 0 or torque_scale_m <= 0:
        raise ValueError("soft_finger_wrenches: edges >= 3, mu, torsion >= 0 and rho > 0")
    phi = 2 * np.pi * np.arange(edges) / edges
    out = []
    for p, n in zip(np.atleast_2d(points), np.atleast_2d(normals)):
        n = np.asarray(n, float) / np.linalg.norm(n)
        t1, t2 = tangent_basis(n)
        forces = n + mu * (np.cos(phi)[:, None] * t1 + np.sin(phi)[:, None] * t2)
        r = np.asarray(p, float) - com
        out.append(np.hstack([forces, np.cross(r, forces) / torque_scale_m]))
        spin = np.cross(r, n)
        for sign in (1.0, -1.0):
            out.append(np.hstack([n, (spin + sign * torsion_m * n) / torque_scale_m])[None])
    return np.vstack(out)


def _facets(wrenches: np.ndarray) -> np.ndarray | None:
    """Facet equations (a, c), a unit: a.x + c <= 0 inside; None when the hull is not 6-D."""
    try:
        return ConvexHull(wrenches).equations
    except (QhullError, ValueError):
        return None  # flat (e.g. no torsion: the spin about the grasping line is free)


def epsilon(wrenches: np.ndarray) -> float:
    """Ferrari-Canny epsilon: radius of the largest origin-centred ball in the hull; 0 if none."""
    eq = _facets(wrenches)
    if eq is None:
        return 0.0
    return max(0.0, float(np.min(-eq[:, -1])))


def force_closure(wrenches: np.ndarray) -> bool:
    """True when the origin is strictly inside the grasp wrench space."""
    return epsilon(wrenches) > _TOL


def resistance_margin(wrenches: np.ndarray, needed: np.ndarray, total_force: float) -> float:
    """Signed distance [N] of the wrench ``needed`` to the boundary of ``total_force`` times the
    hull (positive inside: every disturbance of that size on top is still resisted)."""
    eq = _facets(wrenches)
    if eq is None:
        return -math.inf
    return float(np.min(-(eq[:, :-1] @ np.asarray(needed, float) + total_force * eq[:, -1])))


@dataclass(frozen=True)
class ContactModel:
    """The pads: sliding friction, torsional friction [m], the squeeze of each pad [N] and the
    heights [m] of the pad face's bottom and top edges when closed at the grasping height."""

    mu: float
    torsion_m: float
    pad_force: float
    pad_bottom_z: float = 0.0
    pad_top_z: float = 0.024

    @classmethod
    def from_cell(cls, model: object, geometry: object) -> ContactModel:
        """From a compiled cell: the left pad's friction (geom gripper_pad_left) and the
        :class:`~grasp_cell.cell.workcell.CellGeometry`'s grip force and pad size."""
        f = model.geom("gripper_pad_left").friction  # type: ignore[attr-defined]
        g = geometry
        bottom = g.grasp_height - g.tcp_to_pad_bottom  # type: ignore[attr-defined]
        return cls(float(f[0]), float(f[1]), float(g.grip_force),  # type: ignore[attr-defined]
                   float(bottom), float(bottom + 2 * g.pad_half_size[2]))  # type: ignore[attr-defined]


@dataclass(frozen=True)
class ObjectGeometry:
    """An object's convex pieces as half-spaces (object frame), its centre of mass and size."""

    planes: tuple[tuple[np.ndarray, np.ndarray], ...]  # per piece: outward normals (f, 3), offsets (f,)
    com: np.ndarray  # (3,) [m]
    radius: float  # largest vertex distance from the centre of mass [m]
    mass: float  # [kg]

    @classmethod
    def from_spec(cls, spec: object) -> ObjectGeometry:
        """From an :class:`~grasp_cell.cell.objects.lookup.ObjectSpec` (uniform density, like MuJoCo)."""
        planes, vols, coms = [], [], []
        for v, f in spec.pieces:  # type: ignore[attr-defined]
            tri = v[f]
            normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
            keep = np.linalg.norm(normal, axis=1) > 1e-15
            normal = normal[keep] / np.linalg.norm(normal[keep], axis=1)[:, None]
            planes.append((normal, np.einsum("ij,ij->i", normal, tri[keep, 0])))
            # signed tetrahedra from the origin: volume and centroid of the closed piece
            vol6 = np.einsum("ij,ij->i", tri[:, 0], np.cross(tri[:, 1], tri[:, 2]))
            vols.append(vol6.sum() / 6)
            coms.append((vol6[:, None] * tri.sum(axis=1)).sum(axis=0) / (4 * vol6.sum()))
        w = np.asarray(vols)
        com = (np.asarray(coms) * w[:, None]).sum(axis=0) / w.sum()
        verts = spec.vertices  # type: ignore[attr-defined]
        return cls(tuple(planes), com, float(np.linalg.norm(verts - com, axis=1).max()),
                   float(spec.mass))  # type: ignore[attr-defined]


def _ray_entry(planes: tuple[np.ndarray, np.ndarray], origin: np.ndarray, u: np.ndarray
               ) -> tuple[float, np.ndarray] | None:
    """(t, outward normal) where the ray origin + t u enters a convex piece, or None."""
    normals, offsets = planes
    nu = normals @ u
    gap = offsets - normals @ origin  # >= 0: origin on the inner side of the face
    t_in, t_out, face = -math.inf, math.inf, -1
    for k in range(len(nu)):
        if abs(nu[k]) < 1e-15:
            if gap[k] < 0:
                return None
            continue
        t = gap[k] / nu[k]
        if nu[k] < 0 and t > t_in:
            t_in, face = t, k
        elif nu[k] > 0 and t < t_out:
            t_out = t
    if face < 0 or t_in > t_out or t_in < 0:
        return None
    return t_in, normals[face]


def pad_contact(geom: ObjectGeometry, starts: np.ndarray, direction: np.ndarray, patch_m: float
                ) -> tuple[np.ndarray, np.ndarray] | None:
    """Where a pad closing along ``direction`` first touches the object (object frame): of the
    rays from ``starts`` (k, 3) the hits within ``patch_m`` of the first one form the contact
    patch; its mean point and mean inward normal. None when every ray misses."""
    d = np.asarray(direction, float) / np.linalg.norm(direction)
    hits = []
    for start in np.atleast_2d(starts):
        ray = [h for pl in geom.planes if (h := _ray_entry(pl, start, d)) is not None]
        if ray:
            t, n_out = min(ray, key=lambda h: h[0])
            hits.append((t, start + t * d, -n_out))
    if not hits:
        return None
    first = min(h[0] for h in hits)
    patch = [h for h in hits if h[0] <= first + patch_m]
    n = np.mean([h[2] for h in patch], axis=0)
    return np.mean([h[1] for h in patch], axis=0), n / np.linalg.norm(n)


@dataclass(frozen=True)
class GraspQuality:
    """The analytic measures of one grasp (contacts None: the line missed the object)."""

    contacts: tuple[np.ndarray, np.ndarray] | None
    force_closure: bool
    epsilon: float  # Ferrari-Canny, per unit total normal force (torques / rho)
    margin_n: float  # gravity resisted with the pads' force: signed distance [N]


def _pad_rays(start_xy: np.ndarray, pads: ContactModel, n: int) -> np.ndarray:
    """(n, 3) ray origins [world] above one grasp point, over the pad face's height. The rays
    stay on the grasping line (the grasp points are where the paper's fingers touch); across
    the line a rigid model of the soft pad would move the touch to its corners."""
    zs = np.linspace(pads.pad_bottom_z, pads.pad_top_z, n)
    return np.array([[start_xy[0], start_xy[1], z] for z in zs])


def grasp_quality(geom: ObjectGeometry, pos: np.ndarray, quat: np.ndarray, line1_xy: np.ndarray,
                  line2_xy: np.ndarray, pads: ContactModel, g: float = 9.81,
                  config: QualityConfig = QualityConfig()) -> GraspQuality:
    """Force closure, epsilon and the gravity margin of the grasp whose pads close along the
    robot (x, y) line ``line1_xy`` -> ``line2_xy`` on the object at ``pos``/``quat`` (MuJoCo's
    body pose, w x y z). Wrenches are taken in the world frame, gravity along -z."""
    w_, x_, y_, z_ = np.asarray(quat, float)
    rot = Rotation.from_quat([x_, y_, z_, w_]).as_matrix()  # MuJoCo's quaternions are w first
    l1, l2 = np.asarray(line1_xy, float), np.asarray(line2_xy, float)
    u = np.r_[(l2 - l1) / np.linalg.norm(l2 - l1), 0.0]
    contacts = []
    for start, d in ((l1 - config.ray_margin_m * u[:2], u), (l2 + config.ray_margin_m * u[:2], -u)):
        rays = _pad_rays(start, pads, config.pad_rays)
        c = pad_contact(geom, (rays - pos) @ rot, rot.T @ d, config.patch_m)
        if c is None:
            return GraspQuality(None, False, 0.0, -math.inf)
        contacts.append((rot @ c[0] + pos, rot @ c[1]))
    pts, nrm = np.array([c[0] for c in contacts]), np.array([c[1] for c in contacts])
    com = rot @ geom.com + pos
    rho = config.torque_scale_m or geom.radius
    w = soft_finger_wrenches(pts, nrm, com, pads.mu, pads.torsion_m, rho, config.friction_edges)
    eps = epsilon(w)
    needed = np.array([0.0, 0.0, geom.mass * g, 0.0, 0.0, 0.0])
    margin = resistance_margin(w, needed, 2 * pads.pad_force)
    return GraspQuality((pts, nrm), eps > _TOL, eps, margin)
