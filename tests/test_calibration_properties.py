"""Property tests of grasp_cell.cell.camera.calibration (Appendix C, hypothesis).

- The image -> robot map inverts the camera's projection: a table point at any height in the work
  area, projected by the top camera's pinhole model, maps back within the calibration's stated
  accuracy (its held-out check points: ``check_max_error_mm``, < 0.5 mm).
- ``robot_to_image`` and ``image_to_robot`` are inverse to each other at any height.
- The action of a grasp does not depend on which point is p1: the jaw is symmetric.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import given  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

import grasp_cell.cell  # noqa: E402,F401  (the OpenGL backend before mujoco)

# isort: split
import mujoco  # noqa: E402

from grasp_cell.cell.camera import calibration as cal  # noqa: E402

work_x = st.floats(0.42, 0.68)  # m, the table area the top camera sees (robot frame)
work_y = st.floats(-0.16, 0.16)
height = st.floats(0.0, 0.1)


@pytest.fixture(scope="module")
def calib() -> cal.TopCalibration:
    return cal.calibrate()


@pytest.fixture(scope="module")
def camera() -> cal.PinholeCamera:
    model = mujoco.MjModel.from_xml_path(str(cal.DEFAULT_SCENE))
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    return cal.PinholeCamera.from_model(model, data, "top", 768, 576)


@given(st.lists(st.tuples(work_x, work_y), min_size=1, max_size=8), height)
def test_image_to_robot_inverts_the_projection(calib, camera, xy, z):
    xy = np.array(xy)
    px = camera.project(np.c_[xy, np.full(len(xy), z)])
    assert np.all((px >= 0) & (px <= [767, 575])), "the work area is in view"
    err_mm = 1e3 * np.hypot(*(calib.image_to_robot(px, z) - xy).T)
    assert calib.check_max_error_mm < 0.5
    assert np.max(err_mm) <= max(calib.check_max_error_mm, 0.2)
    # the paper's single plane (z = 0) misplaces raised points, more the higher they are
    if z > 0.02:
        flat_mm = 1e3 * np.hypot(*(calib.image_to_robot(px, 0.0) - xy).T)
        assert np.min(flat_mm) > np.max(err_mm)


@given(st.lists(st.tuples(st.floats(20.0, 748.0), st.floats(20.0, 556.0)), min_size=1, max_size=8), height)
def test_robot_to_image_is_the_inverse_map(calib, px, z):
    px = np.array(px)
    xy = calib.image_to_robot(px, z)
    np.testing.assert_allclose(calib.robot_to_image(xy, z), px, atol=1e-4)


@given(st.tuples(st.floats(20.0, 748.0), st.floats(20.0, 556.0)),
       st.tuples(st.floats(20.0, 748.0), st.floats(20.0, 556.0)), height)
def test_grasp_action_is_symmetric_in_the_two_points(calib, p1, p2, z):
    if math.dist(p1, p2) < 1.0:
        return
    x, y, theta = cal.grasp_to_action(calib, p1, p2, z)
    x2, y2, theta2 = cal.grasp_to_action(calib, p2, p1, z)
    assert (x, y) == pytest.approx((x2, y2), abs=1e-12)
    assert -math.pi / 2 <= theta < math.pi / 2
    assert abs((theta - theta2 + math.pi / 2) % math.pi - math.pi / 2) < 1e-9
    mid = calib.image_to_robot(np.array([p1, p2]), z).mean(axis=0)
    assert (x, y) == pytest.approx(tuple(mid), abs=1e-12)
