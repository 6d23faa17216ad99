"""Invariants of the typed config and of the limits read from the compiled model."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from grasp_cell.cell.objects.fit import cell_limits
from grasp_cell.cell.workcell import Workcell
from grasp_cell.config import ObjectsConfig, WorkcellConfig


@pytest.fixture(scope="module")
def geometry():
    with Workcell() as cell:
        yield cell.geometry


def test_object_limits_are_read_from_the_compiled_cell(geometry) -> None:
    limits = cell_limits()
    assert limits.opening_m == pytest.approx(geometry.gripper_opening) == pytest.approx(0.090, abs=1e-6)
    assert limits.finger_width_m == pytest.approx(2 * geometry.pad_half_size[1]) == pytest.approx(0.024)
    np.testing.assert_allclose(limits.work_area_m, 2 * np.asarray(geometry.work_area_half_extents))
    assert limits.span_m == pytest.approx(geometry.gripper_opening - ObjectsConfig().grasp_clearance_m)
    assert limits.liftable_mass_kg == pytest.approx(geometry.liftable_mass)


def test_limits_follow_the_model_not_a_copy() -> None:
    # softer pads lift less: the limit is the compiled model's, whatever config says
    soft = cell_limits(ObjectsConfig(), WorkcellConfig(pad_friction=(0.5, 0.007, 1e-4)))
    assert soft.liftable_mass_kg == pytest.approx(cell_limits().liftable_mass_kg / 2)
    assert cell_limits(replace(ObjectsConfig(), palm_margin_m=0.0)).max_height_m == pytest.approx(
        cell_limits().max_height_m + ObjectsConfig().palm_margin_m)


def test_tallest_object_clears_the_open_fingers_at_approach(geometry) -> None:
    tips = geometry.approach_height - geometry.tcp_to_finger_bottom
    assert cell_limits().max_height_m < tips


def test_tallest_object_fits_under_the_palm_at_the_grasping_height(geometry) -> None:
    palm = geometry.grasp_height + geometry.tcp_to_palm_bottom
    assert geometry.tcp_to_palm_bottom == pytest.approx(0.080, abs=1e-6)
    assert cell_limits().max_height_m == pytest.approx(palm - ObjectsConfig().palm_margin_m)
    assert cell_limits().max_height_m < palm


def test_every_named_object_fits_under_the_palm() -> None:
    from grasp_cell.cell.objects import lookup as objects

    for name in objects.object_names():
        spec = objects.get_object(name)
        assert spec.extents[2] <= cell_limits().max_height_m, name
