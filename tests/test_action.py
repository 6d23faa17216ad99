"""The action subsystem: kinematics against the compiled model, moves, gripper states."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

import grasp_cell  # noqa: F401  (selects the OpenGL backend before mujoco is imported)
from grasp_cell.cell.action import Arm, GripperState, ScaraKinematics, wrap_angle
from grasp_cell.cell.workcell import Workcell
from grasp_cell.errors import UnreachableError


@pytest.fixture(scope="module")
def cell():
    with Workcell() as c:
        yield c


def test_ik_round_trip_200_random_poses_in_the_model(cell: Workcell) -> None:
    """Random reachable poses (from random joints with the chosen elbow): IK, then the model's
    own kinematics put the tool site on the target to 0.1 mm."""
    rng = np.random.default_rng(0)
    kin = ScaraKinematics.from_geometry(cell.geometry)
    m, d = cell.model, mujoco.MjData(cell.model)
    r = cell.geometry.arm_ranges
    worst_mm = worst_deg = 0.0
    for _ in range(200):
        q = rng.uniform(r[:, 0], r[:, 1])
        q[1] = rng.uniform(0.05, r[1, 1])  # elbow sign chosen by the IK (+1), away from the singularity
        x, y, z, theta = kin.fk(q)
        qi = kin.ik(x, y, z, theta)
        d.qpos[cell.names.arm_qpos] = qi
        mujoco.mj_kinematics(m, d)
        site = cell.names.tcp_site
        worst_mm = max(worst_mm, 1e3 * float(np.linalg.norm(d.site_xpos[site] - [x, y, z])))
        xmat = d.site_xmat[site]
        worst_deg = max(worst_deg, abs(math.degrees(wrap_angle(math.atan2(xmat[3], xmat[0]) - theta))))
    assert worst_mm < 0.1
    assert worst_deg < 0.01


def test_wrist_takes_the_nearest_equivalent_angle(cell: Workcell) -> None:
    kin = ScaraKinematics.from_geometry(cell.geometry)
    q = kin.ik(0.55, 0.0, 0.1, math.pi - 0.05)
    near = kin.ik(0.55, 0.0, 0.1, -math.pi + 0.05, wrist_near=q[3])
    assert abs(near[3] - q[3]) == pytest.approx(0.1, abs=1e-9)  # not a 354 deg spin
    assert np.allclose(kin.fk(near), kin.fk(kin.ik(0.55, 0.0, 0.1, -math.pi + 0.05)), atol=1e-12)


@pytest.mark.parametrize(
    ("pose", "message"),
    [
        ((0.9, 0.0, 0.05, 0.0), "reaches"),  # beyond 0.8 m
        ((0.02, 0.0, 0.05, 0.0), "reaches"),  # inside the 0.05 m dead zone
        ((0.55, 0.0, 0.25, 0.0), "quill"),  # above the quill's stroke
        ((0.55, 0.0, -0.01, 0.0), "quill"),  # below the stroke
        ((-0.60, -0.30, 0.05, 0.0), "shoulder"),  # behind the robot: shoulder past 150 deg
        ((0.55, 0.0, 0.05, float("nan")), "finite"),  # a NaN angle once crashed the wrist choice
        ((float("inf"), 0.0, 0.05, 0.0), "finite"),
    ],
)
def test_unreachable_targets_are_refused(cell: Workcell, pose, message: str) -> None:
    arm = Arm(cell)
    before = cell.data.qpos.copy()
    with pytest.raises(UnreachableError, match=message):
        arm.move(*pose)
    assert np.array_equal(before, cell.data.qpos)  # nothing moved


def test_moves_reach_their_tolerance() -> None:
    rng = np.random.default_rng(2)
    with Workcell() as cell:
        cell.reset(rng)
        arm = Arm(cell)
        g = cell.geometry
        for _ in range(6):
            x, y = g.work_area_center + rng.uniform(-1, 1, 2) * g.work_area_half_extents
            z = rng.uniform(g.grasp_height, g.approach_height)
            theta = rng.uniform(-math.pi, math.pi)
            result = arm.move(x, y, z, theta)
            assert result.reached, result
            assert result.error_mm <= 1.0 and result.error_deg <= 0.5
            assert 0.1 <= result.sim_s <= 1.0
            # the reported pose is the measured tool site
            assert np.allclose(result.pose, arm.pose(), atol=1e-9)
        result = arm.present()
        assert result.reached
        assert arm.retreat().reached
        home = ScaraKinematics.from_geometry(g).fk(g.home_arm_qpos)
        assert np.linalg.norm(arm.pose()[:3] - home[:3]) <= 1e-3


def test_gripper_opens_to_its_opening_and_closes_empty() -> None:
    with Workcell() as cell:
        cell.reset(np.random.default_rng(0))
        arm = Arm(cell)
        assert arm.close() is GripperState.CLOSED_EMPTY
        assert arm.finger_gap() < 0.005
        assert arm.open() is GripperState.OPEN
        assert arm.finger_gap() == pytest.approx(cell.geometry.gripper_opening, abs=5e-4)
        assert cell.data.time < 0.5  # each takes < 0.25 s of simulated time


def test_motion_composition_uses_fixed_heights() -> None:
    with Workcell() as cell:
        cell.reset(np.random.default_rng(0))
        arm = Arm(cell)
        g = cell.geometry
        x, y = g.work_area_center
        assert arm.approach(x, y, 0.3).pose[2] == pytest.approx(g.approach_height, abs=1e-3)
        assert arm.descend().pose[2] == pytest.approx(g.grasp_height, abs=1e-3)
        lifted = arm.lift()
        assert lifted.pose[2] == pytest.approx(g.approach_height, abs=1e-3)
        assert lifted.pose[:2] == pytest.approx((x, y), abs=1e-3)


def test_cli_move_json(capsys) -> None:
    import json

    from grasp_cell.cli import main

    assert main(["move", "0.55", "0.05", "0.08", "0.4", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out) == {"reached", "pose", "error_mm", "error_deg", "sim_s", "wall_s"}
    assert out["reached"] is True and out["error_mm"] <= 1.0 and out["error_deg"] <= 0.5
    assert out["pose"] == pytest.approx([0.55, 0.05, 0.08, 0.4], abs=1e-3)


def test_cli_move_unreachable_is_one_line_exit_2(capsys) -> None:
    from grasp_cell.cli import main

    assert main(["move", "1.2", "0", "0.05", "0"]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "reaches" in err and "Traceback" not in err


def test_cli_move_nan_is_one_line_exit_2(capsys) -> None:
    from grasp_cell.cli import main

    assert main(["move", "0.55", "0", "0.05", "nan"]) == 2  # was a traceback from the wrist choice
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "finite" in err
