"""Invariants of the typed config: values that mirror the MJCF must equal the compiled model's."""

from __future__ import annotations

import numpy as np
import pytest

from grasp_cell.config import ObjectsConfig
from grasp_cell.cell.workcell import Workcell


@pytest.fixture(scope="module")
def geometry():
    with Workcell() as cell:
        yield cell.geometry


def test_objects_limits_mirror_the_cell(geometry) -> None:
    cfg = ObjectsConfig()
    assert cfg.max_grasp_width_m == pytest.approx(geometry.gripper_opening, abs=1e-6)
    assert cfg.finger_width_m == pytest.approx(2 * geometry.pad_half_size[1], abs=1e-6)
    np.testing.assert_allclose(cfg.work_area_m, 2 * np.asarray(geometry.work_area_half_extents), atol=1e-6)


def test_tallest_object_clears_the_open_fingers_at_approach(geometry) -> None:
    tips = geometry.approach_height - geometry.tcp_to_finger_bottom
    assert ObjectsConfig().max_height_m < tips


def test_tallest_object_fits_under_the_palm_at_the_grasping_height(geometry) -> None:
    palm = geometry.grasp_height + geometry.tcp_to_palm_bottom
    assert geometry.tcp_to_palm_bottom == pytest.approx(0.080, abs=1e-6)
    assert ObjectsConfig().max_height_m < palm


def test_every_named_object_fits_under_the_palm() -> None:
    from grasp_cell.cell import objects

    for name in objects.object_names():
        spec = objects.get_object(name)
        assert spec.extents[2] <= ObjectsConfig().max_height_m, name
