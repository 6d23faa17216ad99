"""Feature definitions on shapes whose answers are known by hand."""

import math

import cv2
import numpy as np
import pytest

from grasp_cell import vision
from grasp_cell.grasping import features as F


def one(p1, p2, n1, n2, center=(0.0, 0.0), axis=(1.0, 0.0), h1=40.0, h2=60.0):
    row = F.compute(np.array(p1, float), np.array(p2, float), np.array(n1, float),
                    np.array(n2, float), np.array(center, float), np.array(axis, float), h1, h2)
    return dict(zip(F.FEATURE_NAMES, row[0]))


def test_twenty_named_features():
    assert len(F.FEATURE_NAMES) == 20 and len(set(F.FEATURE_NAMES)) == 20
    assert {"a1", "a2", "a7", "d1", "d5", "d8", "d9"} <= set(F.FEATURE_NAMES)


def test_symmetric_grasp_across_the_axis():
    f = one((0, 10), (0, -10), (0, -1), (0, 1))
    assert f["a1"] == pytest.approx(0) and f["a2"] == pytest.approx(0)
    assert f["a5"] == pytest.approx(0)
    assert f["d1"] == pytest.approx(0) and f["d9"] == pytest.approx(0)
    assert f["d5"] == pytest.approx(10) and f["d6"] == pytest.approx(10)
    assert f["d8"] == pytest.approx(0) and f["d10"] == pytest.approx(20)
    assert f["d11"] == pytest.approx(20 / 100)
    assert f["a6"] == pytest.approx(math.pi / 2)  # the grasping line is perpendicular to X


def test_oblique_grasp_signs():
    # p1 on +Y, line to p2 passes through x = 5 on the axis (the +X side of the centre).
    f = one((0, 10), (10, -10), (0, -1), (0, 1))
    assert f["a1"] == pytest.approx(math.atan2(10, 20))  # n1 x line = +10: positive
    assert f["a2"] == pytest.approx(math.atan2(10, 20))
    assert f["d1"] == pytest.approx(100 / math.hypot(10, 20))
    assert f["d9"] == pytest.approx(f["d1"] / 40)
    assert f["d8"] == pytest.approx(10) and f["d4"] == pytest.approx(0)
    assert f["d7"] == pytest.approx(5)
    # Mirror the grasp in the Y axis: line passes on -X, angles change sign.
    g = one((0, 10), (-10, -10), (0, -1), (0, 1))
    assert g["a1"] == pytest.approx(-f["a1"]) and g["d1"] == pytest.approx(-f["d1"])
    assert g["d9"] < 0


def test_a7_points_to_centre():
    # From p2 = (0, -10) with normal +Y the centre is straight along the normal.
    f = one((30, 10), (0, -10), (0, -1), (0, 1))
    assert f["a7"] == pytest.approx(0)
    assert f["a3"] == pytest.approx(math.atan2(-30, 10))  # c - p1 = (-30, -10) from n1 = (0, -1)


def test_frame_rotation_invariance():
    rng = np.random.default_rng(3)
    p1, p2, n1, n2 = (rng.normal(size=2) * 20 for _ in range(4))
    n1, n2 = n1 / np.linalg.norm(n1), n2 / np.linalg.norm(n2)
    base = F.compute(p1, p2, n1, n2, np.zeros(2), np.array([1.0, 0.0]), 30.0, 50.0)
    th = 0.7
    R = np.array([[math.cos(th), -math.sin(th)], [math.sin(th), math.cos(th)]])
    c = np.array([100.0, 80.0])
    rot = F.compute(R @ p1 + c, R @ p2 + c, R @ n1, R @ n2, c, R @ [1.0, 0.0], 30.0, 50.0)
    np.testing.assert_allclose(rot, base, atol=1e-9)


def test_features_on_a_vision_silhouette():
    img = np.full((200, 300), 30, np.uint8)
    cv2.rectangle(img, (60, 70), (240, 130), 200, -1)  # 181 x 61 px bar along x
    sil = vision.analyse(img)
    c = sil.center
    top = int(np.argmin(np.hypot(*(sil.boundary - [c[0], 70]).T)))
    bottom = int(np.argmin(np.hypot(*(sil.boundary - [c[0], 130]).T)))
    f = F.features(sil, top, bottom)
    assert set(f) == set(F.FEATURE_NAMES)
    assert abs(f["a1"]) < 0.05 and abs(f["a2"]) < 0.05
    assert abs(f["d9"]) < 0.02
    assert f["d10"] == pytest.approx(60, abs=1.5)
    assert f["d5"] == pytest.approx(30, abs=1.5)
