"""Known answers for the Appendix A mechanical model."""

import math

import numpy as np
import pytest

from grasp_cell.config import MechanicsConfig
from grasp_cell.study import mechanics

M_PER_PX = 0.0005


def cylinder_mask(length: int = 160, radius: int = 30, shape=(120, 240)) -> np.ndarray:
    """Top view of a cylinder lying along image x: a rectangle 2r wide."""
    mask = np.zeros(shape, bool)
    r0, c0 = shape[0] // 2 - radius, 40
    mask[r0:r0 + 2 * radius, c0:c0 + length] = True
    return mask


def frame(mask):
    rows, cols = np.nonzero(mask)
    return np.array([cols.mean(), rows.mean()]), np.array([1.0, 0.0])


def test_centred_symmetric_grasp_grades_100():
    cfg = MechanicsConfig()
    mask = cylinder_mask()
    c, ax = frame(mask)
    props = mechanics.mass_properties(mask, c, ax, M_PER_PX, cfg)
    p1, p2 = c + [0, -30], c + [0, 30]  # across the cylinder through its centre of mass
    g = mechanics.grade_grasps(props, p1, p2, np.zeros(1), np.zeros(1), M_PER_PX, cfg)
    assert g[0] == pytest.approx(100.0)
    assert mechanics.grade(0.0, 0.0, 0.0, cfg) == pytest.approx(100.0)


def test_beyond_friction_angle_grades_zero():
    cfg = MechanicsConfig()
    assert mechanics.grade(cfg.mu + 1e-3, 0.0, 0.0, cfg) == 0.0
    assert mechanics.grade(0.0, -(cfg.mu + 1e-3), 0.0, cfg) == 0.0
    assert mechanics.grade(cfg.mu - 1e-3, 0.0, 0.0, cfg) > 0.0


def test_grade_formula_and_monotonic_in_torque():
    cfg = MechanicsConfig(k_mus_force=0.01, best=0.015, sigma=0.01, mu=0.5)
    # resistance 0.02 - torque 0.004 = 0.016 >= best: still 100
    assert mechanics.grade(0.0, 0.0, 0.004, cfg) == pytest.approx(100.0)
    # resistance 2*0.01*cos(0.3) - 0.01 below best: 100 exp(-diff/sigma)
    res = 0.02 * math.cos(0.3)
    expected = 100 * math.exp(-(0.015 - (res - 0.01)) / 0.01)
    assert mechanics.grade(0.3, -0.3, 0.01, cfg) == pytest.approx(expected)
    g = mechanics.grade(0.1, 0.1, np.linspace(0, 0.05, 20), cfg)
    assert np.all(np.diff(g) <= 0) and g[-1] < g[0]


def test_cylinder_torque_closed_form_equals_integral():
    cfg = MechanicsConfig()
    length, radius = 160, 30
    mask = cylinder_mask(length, radius)
    c, ax = frame(mask)
    props = mechanics.mass_properties(mask, c, ax, M_PER_PX, cfg)
    mass = cfg.density_kg_m3 * math.pi * (radius * M_PER_PX) ** 2 * length * M_PER_PX
    assert props.mass_kg == pytest.approx(mass, rel=1e-9)
    # A grasping line across the axis, 25 px from the centre: arm 25 px.
    p1, p2 = c + [25, -30], c + [25, 30]
    closed = mass * cfg.g * 25 * M_PER_PX
    integral = mechanics.torque_volume_integral(mask, c, ax, p1, p2, M_PER_PX, cfg)
    fast = mechanics.rotation_torque(props, p1, p2, M_PER_PX, cfg)[0]
    assert integral == pytest.approx(closed, rel=0.01)  # pixel sums of the disc: ~0.5 %
    assert fast == pytest.approx(closed, rel=1e-6)
    # An oblique line through the centre has no arm at all.
    assert mechanics.rotation_torque(props, c - [20, 10], c + [20, 10], M_PER_PX, cfg)[0] < 1e-9


def test_cone_com_is_weighted_by_volume():
    """A frustum's solid centre of mass sits toward its wide end, beyond the area centroid."""
    cfg = MechanicsConfig()
    mask = np.zeros((120, 240), bool)
    cols = np.arange(40, 200)
    half = np.linspace(10, 40, len(cols))
    rows = np.arange(120)[:, None]
    mask[:, cols] = np.abs(rows - 60) <= half[None, :]
    c, ax = frame(mask)
    props = mechanics.mass_properties(mask, c, ax, M_PER_PX, cfg)
    assert props.com_xy[0] > c[0] + 5  # the r^2 weighting pulls it to the wide (right) end
    assert props.com_xy[1] == pytest.approx(c[1], abs=0.5)
