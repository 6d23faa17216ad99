"""Property tests of grasp_cell.grasping.features and the Appendix A grade (hypothesis).

- Swapping p1 and p2 (with their normals) swaps a1 and a2, as the paper's rule "a1 > mu or
  a2 > mu" treats them alike; a3/a7, a4/a8, d2/d3, d4/d8, d5/d6 swap too; a5 changes sign; the
  grasping line's features (a6, d1, d7, d9, d10, d11, d12) do not change.
- A rigid motion of the image (a turn and a shift of points, normals, centre and axis together)
  changes no feature: they are measured in the object's frame.
- The mechanical model's grade and rotation torque do not change when p1 and p2 swap.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import assume, given  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from grasp_cell import vision  # noqa: E402
from grasp_cell.grasping import features as F  # noqa: E402
from grasp_cell.study import mechanics  # noqa: E402

coord = st.floats(-300.0, 300.0, allow_nan=False)
angle = st.floats(-math.pi, math.pi, allow_nan=False)
point = st.tuples(coord, coord)

SWAPPED = {"a1": "a2", "a3": "a7", "a4": "a8", "d2": "d3", "d4": "d8", "d5": "d6"}
SWAPPED.update({v: k for k, v in SWAPPED.items()})
LINE = ("a6", "d1", "d7", "d9", "d10", "d11", "d12")


def unit(t: float) -> np.ndarray:
    return np.array([math.cos(t), math.sin(t)])


def wrap(a: np.ndarray) -> np.ndarray:
    """An angle difference into (-pi, pi]."""
    return np.pi - (np.pi - np.asarray(a)) % (2 * np.pi)


def row(p1, p2, t1, t2, c, t_axis, h1=40.0, h2=70.0) -> dict[str, float]:
    out = F.compute(np.array(p1), np.array(p2), unit(t1), unit(t2), np.array(c), unit(t_axis), h1, h2)
    return dict(zip(F.FEATURE_NAMES, out[0]))


@given(point, point, angle, angle, point, angle)
def test_swapping_p1_and_p2_swaps_a1_and_a2(p1, p2, t1, t2, c, t_axis):
    assume(math.dist(p1, p2) > 1.0)
    f, g = row(p1, p2, t1, t2, c, t_axis), row(p2, p1, t2, t1, c, t_axis)
    for name in F.FEATURE_NAMES:
        other = SWAPPED.get(name, name)
        if name == "a5":
            assert abs(wrap(g["a5"] + f["a5"])) < 1e-9
        elif name == "a6":  # a line's direction, folded: equal up to the fold at +-pi/2
            assert abs(wrap(2 * (g["a6"] - f["a6"]))) < 1e-9
        elif name in SWAPPED or name in LINE:
            assert g[other] == pytest.approx(f[name], abs=1e-9), name
    # the paper's sliding rule is symmetric
    mu = math.radians(20)
    assert (abs(f["a1"]) > mu or abs(f["a2"]) > mu) == (abs(g["a1"]) > mu or abs(g["a2"]) > mu)


@given(point, point, angle, angle, point, angle, angle, point)
def test_features_do_not_change_under_a_rigid_motion(p1, p2, t1, t2, c, t_axis, turn, shift):
    assume(math.dist(p1, p2) > 1.0)
    rot = np.array([[math.cos(turn), -math.sin(turn)], [math.sin(turn), math.cos(turn)]])

    def move(p):
        return rot @ np.asarray(p) + np.asarray(shift)

    f = row(p1, p2, t1, t2, c, t_axis)
    g = row(move(p1), move(p2), t1 + turn, t2 + turn, move(c), t_axis + turn)
    for name in F.FEATURE_NAMES:
        if name.startswith("a"):
            assert abs(wrap(g[name] - f[name])) < 1e-7 or (
                name == "a6" and abs(wrap(2 * (g[name] - f[name]))) < 1e-7), name
        else:
            assert g[name] == pytest.approx(f[name], abs=1e-6), name


@given(point, point, angle, angle, point, angle, st.floats(5.0, 100.0), st.floats(5.0, 100.0))
def test_feature_ranges_and_definitions(p1, p2, t1, t2, c, t_axis, h1, h2):
    assume(math.dist(p1, p2) > 1.0)
    f = row(p1, p2, t1, t2, c, t_axis, h1, h2)
    for name in F.FEATURE_NAMES:
        if name.startswith("a"):
            assert -math.pi - 1e-12 <= f[name] <= math.pi + 1e-12, name
    assert -math.pi / 2 < f["a6"] <= math.pi / 2
    for name in ("d2", "d3", "d5", "d6", "d10", "d11", "d12"):
        assert f[name] >= 0.0, name
    assert f["d10"] == pytest.approx(math.dist(p1, p2))
    assert f["d11"] == pytest.approx(f["d10"] / (h1 + h2))
    assert f["d9"] == pytest.approx(f["d1"] / h1)
    assert f["d7"] == pytest.approx((f["d4"] + f["d8"]) / 2, abs=1e-9)
    assert abs(f["d1"]) <= f["d12"] + 1e-9  # the line's distance is at most the midpoint's
    assert f["d2"] == pytest.approx(math.hypot(f["d4"], f["d5"]), abs=1e-6)
    assert f["d3"] == pytest.approx(math.hypot(f["d8"], f["d6"]), abs=1e-6)


@given(st.lists(st.tuples(point, point, st.floats(-1.2, 1.2), st.floats(-1.2, 1.2)), min_size=1, max_size=6),
       point)
def test_mechanical_grade_is_symmetric_in_the_two_fingers(grasps, com):
    props = mechanics.MassProperties(0.4, 1e-4, np.array(com))
    p1 = np.array([g[0] for g in grasps])
    p2 = np.array([g[1] for g in grasps])
    assume(np.all(np.hypot(*(p2 - p1).T) > 1.0))
    a1 = np.array([g[2] for g in grasps])
    a2 = np.array([g[3] for g in grasps])
    m_per_px = 0.0005
    t12 = mechanics.rotation_torque(props, p1, p2, m_per_px)
    t21 = mechanics.rotation_torque(props, p2, p1, m_per_px)
    np.testing.assert_allclose(t12, t21, rtol=1e-9, atol=1e-12)
    g12 = mechanics.grade_grasps(props, p1, p2, a1, a2, m_per_px)
    g21 = mechanics.grade_grasps(props, p2, p1, a2, a1, m_per_px)
    np.testing.assert_allclose(g12, g21, rtol=1e-9, atol=1e-9)
    assert np.all((g12 >= 0.0) & (g12 <= 100.0))
    # either finger sliding (|a| > mu) zeroes the grade
    mu = mechanics.MechanicsConfig().mu
    assert np.all(g12[(np.abs(a1) > mu) | (np.abs(a2) > mu)] == 0.0)


def test_boundary_normals_are_visions_normals_and_features_use_them():
    yy, xx = np.mgrid[0:200, 0:260]
    img = np.where(((xx - 130) / 80.0) ** 2 + ((yy - 100) / 45.0) ** 2 <= 1.0, 200, 0).astype(np.uint8)
    sil = vision.analyse(img)
    normals = F.boundary_normals(sil)
    assert normals.shape == (len(sil.boundary), 2)
    for i in range(0, len(sil.boundary), 7):
        n = vision.internal_normal(sil, i)
        if n is None:
            assert np.isnan(normals[i]).all()
        else:
            np.testing.assert_allclose(normals[i], n)
    i1, i2 = 0, len(sil.boundary) // 2
    f = F.features(sil, i1, i2)
    pts = sil.boundary.astype(float)
    expect = F.compute(pts[i1], pts[i2], normals[i1], normals[i2], sil.center, sil.axis, sil.h1, sil.h2)[0]
    assert list(f) == list(F.FEATURE_NAMES)
    np.testing.assert_allclose([f[k] for k in F.FEATURE_NAMES], expect)


@given(st.floats(0.05, 0.6), st.floats(-0.7, 0.7), st.floats(-0.7, 0.7))
def test_mechanical_grade_uses_the_given_config(mu, a1, a2):
    from dataclasses import replace

    cfg = replace(mechanics.MechanicsConfig(), mu=mu)
    props = mechanics.MassProperties(0.4, 1e-4, np.array([0.0, 3.0]))
    p1, p2 = np.array([[-30.0, 0.0]]), np.array([[30.0, 0.0]])
    got = mechanics.grade_grasps(props, p1, p2, np.array([a1]), np.array([a2]), 0.0005, cfg)
    torque = mechanics.rotation_torque(props, p1, p2, 0.0005, cfg)
    assert got == pytest.approx(mechanics.grade(a1, a2, torque, cfg))
    assert (got[0] == 0.0) == (abs(a1) > mu or abs(a2) > mu) or got[0] == pytest.approx(0.0, abs=1e-300)
