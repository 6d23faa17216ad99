"""Known answers for the analytic grasp measures (grasp_cell.benchmarks.quality)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from grasp_cell.benchmarks import quality as q
from grasp_cell.cell.objects import lookup as objects
from grasp_cell.cell.workcell import Workcell

R = 0.03  # half the grasp width [m]
ANTIPODAL = (np.array([[-R, 0.0, 0.0], [R, 0.0, 0.0]]), np.array([[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]]))


def _eps(mu: float, torsion: float, com=(0.0, 0.0, 0.0), normals=None, edges: int = 8, rho: float = R) -> float:
    pts, nrm = ANTIPODAL
    w = q.soft_finger_wrenches(pts, nrm if normals is None else normals, np.asarray(com, float), mu,
                               torsion, rho, edges)
    return q.epsilon(w)


def test_hand_computed_symmetric_epsilon():
    # Two antipodal soft contacts at +-rho, 4-edge pyramids along the tangent axes, unit total
    # normal force. In coordinates P = (f_y - t_z)/sqrt2, Q = (f_y + t_z)/sqrt2 (and the same for
    # f_z, t_y) contact 1's primitives are x + {+-sqrt2 mu P1, +-sqrt2 mu P2, +-g t_x}, contact 2's
    # -x + {+-sqrt2 mu Q1, +-sqrt2 mu Q2, +-g t_x}, g = torsion / rho. The facet through one
    # primitive of each axis (t_x with the same sign) has u_x = 0 and distance
    # 1 / sqrt(2 / mu^2 + 1 / g^2); the facet through all of contact 1's cone and torsion
    # points and contact 2's Q points has distance 1 / sqrt(1 + 4 / mu^2). epsilon is the smaller.
    for mu, torsion in ((1.0, 0.007), (0.5, 0.003), (1.0, 0.02), (0.8, 0.01)):
        g = torsion / R
        hand = min(1 / math.sqrt(2 / mu**2 + 1 / g**2), 1 / math.sqrt(1 + 4 / mu**2))
        assert _eps(mu, torsion, edges=4) == pytest.approx(hand, rel=0.01)


def _pads_at(z: float, half: float = 0.004) -> q.ContactModel:
    return q.ContactModel(mu=1.0, torsion_m=0.007, pad_force=10.0, pad_bottom_z=z - half,
                          pad_top_z=z + half)


IDENTITY = np.array([1.0, 0.0, 0.0, 0.0])


def test_antipodal_box_face_through_com_is_force_closure():
    box = objects.get_object("box")
    geom = q.ObjectGeometry.from_spec(box)
    assert geom.com[:2] == pytest.approx([0.0, 0.0], abs=1e-9)
    half = box.extents / 2
    z = float(geom.com[2])
    # identity pose: the pads close along x through the centre of mass, centred on its height
    res = q.grasp_quality(geom, np.zeros(3), IDENTITY, np.array([-0.1, 0.0]), np.array([0.1, 0.0]),
                          _pads_at(z))
    assert res.force_closure and res.epsilon > 0
    pts, nrm = res.contacts
    assert pts == pytest.approx(np.array([[-half[0], 0, z], [half[0], 0, z]]), abs=1e-9)
    assert nrm == pytest.approx(np.array([[1.0, 0, 0], [-1.0, 0, 0]]), abs=1e-9)
    assert res.margin_n > 0  # 10 N pads hold the 0.3 kg box
    heavy = q.ObjectGeometry(geom.planes, geom.com, geom.radius, mass=100.0)
    assert q.grasp_quality(heavy, np.zeros(3), IDENTITY, np.array([-0.1, 0.0]), np.array([0.1, 0.0]),
                           _pads_at(z)).margin_n < 0
    # the same box turned 90 deg about z and moved: contacts on its other faces, same epsilon
    # as an identity grasp across its y extent
    turned = np.array([math.cos(math.pi / 4), 0.0, 0.0, math.sin(math.pi / 4)])
    moved = q.grasp_quality(geom, np.array([0.5, 0.1, 0.0]), turned, np.array([0.4, 0.1]),
                            np.array([0.6, 0.1]), _pads_at(z))
    across = q.grasp_quality(geom, np.zeros(3), IDENTITY, np.array([0.0, -0.1]), np.array([0.0, 0.1]),
                             _pads_at(z))
    assert moved.contacts[0][:, 0] == pytest.approx([0.5 - half[1], 0.5 + half[1]], abs=1e-9)
    assert moved.epsilon == pytest.approx(across.epsilon, rel=1e-9)


def test_pad_contact_is_the_first_touched_patch():
    geom = q.ObjectGeometry.from_spec(objects.get_object("box"))
    z = float(geom.com[2])
    # a pad above the box misses it
    assert q.grasp_quality(geom, np.zeros(3), IDENTITY, np.array([-0.1, 0.0]), np.array([0.1, 0.0]),
                           _pads_at(1.0)).contacts is None
    # a pad overlapping the box's top edge touches only its lower part: patch centre below z
    top = float(geom.com[2] * 2)
    c = q.pad_contact(geom, np.array([[-0.2, 0.0, top - 0.0025 + k * 0.001] for k in range(5)]),
                      np.array([1.0, 0.0, 0.0]), 0.0005)
    assert c is not None and c[0][2] == pytest.approx(top - 0.0015)
    assert q.pad_contact(geom, np.array([[-0.2, 0.5, z]]), np.array([1.0, 0.0, 0.0]), 0.0005) is None


def test_contacts_at_sixty_degrees_with_mu_one_are_not_force_closure():
    a = math.radians(60)  # the grasping line (x) at 60 deg to each normal; friction cone 45 deg
    normals = np.array([[math.cos(a), math.sin(a), 0.0], [-math.cos(a), math.sin(a), 0.0]])
    pts, _ = ANTIPODAL
    w = q.soft_finger_wrenches(pts, normals, np.zeros(3), 1.0, 0.007, R)
    assert not q.force_closure(w)
    assert q.epsilon(w) == 0.0
    a = math.radians(30)  # inside the cone: force closure again
    normals = np.array([[math.cos(a), math.sin(a), 0.0], [-math.cos(a), math.sin(a), 0.0]])
    assert q.force_closure(q.soft_finger_wrenches(pts, normals, np.zeros(3), 1.0, 0.007, R))


def test_epsilon_grows_with_torsion_and_falls_with_com_offset():
    by_torsion = [_eps(1.0, t) for t in (0.001, 0.003, 0.007, 0.015)]
    assert all(b > a for a, b in zip(by_torsion, by_torsion[1:]))
    by_offset = [_eps(1.0, 0.007, com=(0.0, d, 0.0)) for d in (0.0, 0.005, 0.01, 0.02)]
    assert all(b < a for a, b in zip(by_offset, by_offset[1:]))


def test_point_contacts_without_torsion_are_not_force_closure():
    # two hard fingers cannot resist a spin about the line joining them
    assert _eps(1.0, 0.0) == 0.0


def test_tangent_basis_is_orthonormal_right_handed():
    for n in (np.array([0.3, -0.4, 0.866]), np.array([0.0, 0.0, 1.0]), np.array([1.0, 0.0, 0.0])):
        t1, t2 = q.tangent_basis(n)
        n = n / np.linalg.norm(n)
        assert abs(t1 @ n) < 1e-12 and abs(t2 @ n) < 1e-12 and abs(t1 @ t2) < 1e-12
        assert np.cross(n, t1) @ t2 == pytest.approx(1.0)


def test_contact_model_reads_the_cells_pads():
    with Workcell(None) as cell:
        pads = q.ContactModel.from_cell(cell.model, cell.geometry)
        friction = cell.model.geom("gripper_pad_left").friction.copy()
        g = cell.geometry
    assert (pads.mu, pads.torsion_m) == (pytest.approx(friction[0]), pytest.approx(friction[1]))
    assert pads.pad_force == pytest.approx(g.grip_force) and pads.pad_force > 0
    assert pads.pad_top_z - pads.pad_bottom_z == pytest.approx(2 * g.pad_half_size[2])
    assert pads.pad_bottom_z == pytest.approx(g.grasp_height - g.tcp_to_pad_bottom)
