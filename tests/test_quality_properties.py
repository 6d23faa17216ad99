"""Property tests of grasp_cell.benchmarks.quality (hypothesis): force closure and epsilon do not depend
on where the grasp is in the world.

A rigid motion (a turn about the vertical and a shift, optionally upside down) of the contact
points, their normals and the centre of mass together changes neither epsilon nor force closure;
the friction cone's edges turn with it (the tangent basis is built from n x z), so the wrench set
is the same set turned, and its hull's inscribed ball is the same.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import given  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from grasp_cell.benchmarks import quality as Q  # noqa: E402

small = st.floats(-0.03, 0.03, allow_nan=False)
tilt = st.floats(-0.6, 0.6, allow_nan=False)  # rad, a normal's departure from the grasping line


def contacts(width, y1, z1, y2, z2, tilt1, tilt2, yaw1, yaw2):
    """Two pad contacts on either side of an object: points (2, 3), inward normals (2, 3)."""
    p = np.array([[-width / 2, y1, z1], [width / 2, y2, z2]])
    n1 = np.array([math.cos(tilt1), math.sin(tilt1) * math.cos(yaw1), math.sin(tilt1) * math.sin(yaw1)])
    n2 = np.array([-math.cos(tilt2), math.sin(tilt2) * math.cos(yaw2), math.sin(tilt2) * math.sin(yaw2)])
    return p, np.stack([n1, n2])


grasp = st.tuples(st.floats(0.02, 0.12), small, small, small, small, tilt, tilt,
                  st.floats(0, 2 * math.pi), st.floats(0, 2 * math.pi))


def motion(yaw: float, flip: bool) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return rz @ np.diag([1.0, -1.0, -1.0]) if flip else rz  # flip: half a turn about x


@given(grasp, st.tuples(small, small, small), st.floats(0.1, 1.2), st.floats(0.0, 0.01),
       st.floats(-math.pi, math.pi), st.booleans(), st.tuples(*[st.floats(-1.0, 1.0)] * 3))
def test_force_closure_and_epsilon_are_invariant_under_rigid_motion(g, com, mu, torsion, yaw, flip, shift):
    pts, normals = contacts(*g)
    com = np.array(com)
    rho = 0.05
    w = Q.soft_finger_wrenches(pts, normals, com, mu, torsion, rho)
    r, t = motion(yaw, flip), np.array(shift)
    w_moved = Q.soft_finger_wrenches(pts @ r.T + t, normals @ r.T, com @ r.T + t, mu, torsion, rho)
    # the same wrenches, turned: forces and torques both by r
    np.testing.assert_allclose(np.sort(w_moved @ np.kron(np.eye(2), r), axis=0), np.sort(w, axis=0), atol=1e-9)
    e, e_moved = Q.epsilon(w), Q.epsilon(w_moved)
    assert e_moved == pytest.approx(e, abs=1e-7)
    if abs(e) > 1e-6:
        assert Q.force_closure(w_moved) == Q.force_closure(w)


@given(grasp, st.tuples(small, small, small), st.floats(0.1, 1.2), st.floats(0.0, 0.01))
def test_more_friction_never_loses_closure(g, com, mu, torsion):
    pts, normals = contacts(*g)
    rho = 0.05
    e = Q.epsilon(Q.soft_finger_wrenches(pts, normals, np.array(com), mu, torsion, rho))
    e_more = Q.epsilon(Q.soft_finger_wrenches(pts, normals, np.array(com), 1.5 * mu, torsion, rho))
    assert e >= 0.0 and e_more >= e - 1e-9  # the larger cone contains the smaller one


@given(st.floats(0.02, 0.12), st.floats(0.2, 1.2), st.floats(1e-4, 0.01))
def test_antipodal_grasp_through_the_centre_is_force_closure(width, mu, torsion):
    pts, normals = contacts(width, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    w = Q.soft_finger_wrenches(pts, normals, np.zeros(3), mu, torsion, 0.05)
    assert Q.force_closure(w)
    # and without torsion the spin about the grasping line is free: no closure
    w0 = Q.soft_finger_wrenches(pts, normals, np.zeros(3), mu, 0.0, 0.05)
    assert not Q.force_closure(w0) and Q.epsilon(w0) == 0.0


@given(st.floats(-1.0, 1.0), st.floats(-1.0, 1.0), st.floats(-1.0, 1.0))
def test_tangent_basis_is_right_handed_and_as_documented(x, y, z):
    n = np.array([x, y, z])
    if np.linalg.norm(n) < 1e-3:
        return
    t1, t2 = Q.tangent_basis(n)
    u = n / np.linalg.norm(n)
    np.testing.assert_allclose(np.stack([u, t1, t2]) @ np.stack([u, t1, t2]).T, np.eye(3), atol=1e-12)
    assert np.cross(u, t1) @ t2 == pytest.approx(1.0)
    helper = [0.0, 0.0, 1.0] if abs(u[2]) < 0.9 else [0.0, 1.0, 0.0]  # t1 = n x z (n x y near z)
    expect = np.cross(u, helper)
    np.testing.assert_allclose(t1, expect / np.linalg.norm(expect), atol=1e-12)
