"""The cell: scene, names, reset, cameras, gripper physics. All measured in the sim."""

from __future__ import annotations

import math
import os
import shutil
from dataclasses import dataclass

import mujoco
import numpy as np
import pytest
import trimesh

import grasp_cell  # noqa: F401  (selects the OpenGL backend before mujoco is imported)
from grasp_cell.cell.action import Arm, GripperState
from grasp_cell.cell.workcell import Workcell, compile_cell
from grasp_cell.config import WorkcellConfig
from grasp_cell.errors import MeshError, SceneError


@dataclass(frozen=True)
class _Spec:
    """Test double of grasp_cell.cell.objects.lookup.ObjectSpec (same interface), from trimesh primitives."""

    name: str
    mass: float
    pieces: tuple
    rgba: tuple = (0.9, 0.9, 0.9, 1.0)
    description: str = ""


def box_spec(sx: float, sy: float, sz: float, mass: float) -> _Spec:
    mesh = trimesh.creation.box(extents=(sx, sy, sz))
    mesh.apply_translation((0, 0, sz / 2))  # object frame: z = 0 at the lowest vertex
    return _Spec("box", mass, ((np.asarray(mesh.vertices), np.asarray(mesh.faces, dtype=np.int32)),))


def cylinder_spec(radius: float, height: float, mass: float) -> _Spec:
    mesh = trimesh.creation.cylinder(radius=radius, height=height, sections=32)
    mesh.apply_translation((0, 0, height / 2))
    return _Spec("cylinder", mass, ((np.asarray(mesh.vertices), np.asarray(mesh.faces, dtype=np.int32)),))


SCENE = WorkcellConfig().scene


def test_scene_loads_on_its_own() -> None:
    m = mujoco.MjModel.from_xml_path(str(SCENE))
    # 4 arm joints + 2 finger slides; 4 arm servos + 1 grip; 3 cameras.
    assert (m.nq, m.nu, m.ncam) == (6, 5, 3)
    assert m.key("home").qpos.shape == (6,)


def test_the_gripper_model_compiles_on_its_own() -> None:
    m = mujoco.MjModel.from_xml_path(str(SCENE.parents[1] / "assets" / "gripper.xml"))
    assert (m.nq, m.nu) == (2, 1) and m.geom("pad_left").priority == 1


def test_the_arm_model_compiles_on_its_own() -> None:
    # the arm declares the gripper model it attaches, so it opens without the scene
    m = mujoco.MjModel.from_xml_path(str(SCENE.parents[1] / "assets" / "scara.xml"))
    assert (m.nq, m.nu) == (6, 5) and m.body("gripper_palm").parentid[0] == m.body("wrist").id


def test_the_scene_opens_from_its_own_folder(monkeypatch: pytest.MonkeyPatch) -> None:
    # a relative path from the scene's folder (absolute paths: every other test)
    monkeypatch.chdir(SCENE.parent)
    assert mujoco.MjModel.from_xml_path(SCENE.name).nbody == 9


def test_the_cell_compiles_from_a_relative_scene_path(monkeypatch: pytest.MonkeyPatch) -> None:
    # the composition opens the scene by its absolute path: the arm's gripper file is found
    monkeypatch.chdir(SCENE.parents[1])
    m = compile_cell(None, WorkcellConfig(scene=SCENE.relative_to(SCENE.parents[1])))
    assert m.nbody == 9 and m.body("gripper_palm").parentid[0] == m.body("wrist").id


def test_the_scene_compiles_to_the_same_model() -> None:
    """The scene's bodies, geoms, sizes and masses, recorded when the gripper asset moved from
    the scene into assets/scara.xml: the arm attaches the same gripper in the same place."""
    m = mujoco.MjModel.from_xml_path(str(SCENE))
    names = lambda kind, n: [mujoco.mj_id2name(m, kind, i) for i in range(n)]  # noqa: E731
    assert (m.nbody, m.ngeom, m.njnt, m.nu, m.nq, m.nsite, m.ncam) == (9, 12, 6, 5, 6, 4, 3)
    assert names(mujoco.mjtObj.mjOBJ_BODY, m.nbody) == [
        "world", "base", "inner_link", "outer_link", "quill", "wrist",
        "gripper_palm", "gripper_finger_left", "gripper_finger_right"]
    assert names(mujoco.mjtObj.mjOBJ_GEOM, m.ngeom) == [
        "table", "backdrop", "column", "inner_link", "outer_link", "quill", "flange", "gripper_palm",
        "gripper_finger_left", "gripper_pad_left", "gripper_finger_right", "gripper_pad_right"]
    np.testing.assert_array_equal(m.body_mass, [0.0, 20.0, 4.0, 2.5, 0.8, 0.3, 0.2, 0.042, 0.042])
    np.testing.assert_array_equal(m.geom_size, [
        [0.6, 0.9, 0.025], [0.01, 0.3, 0.3], [0.09, 0.2, 0.0], [0.2575, 0.05, 0.025], [0.2275, 0.04, 0.025],
        [0.015, 0.15, 0.0], [0.03, 0.005, 0.0], [0.075, 0.02, 0.015], [0.005, 0.012, 0.046],
        [0.002, 0.012, 0.012], [0.005, 0.012, 0.046], [0.002, 0.012, 0.012]])


def test_visual_geoms_never_collide_and_the_gripper_does() -> None:
    m = mujoco.MjModel.from_xml_path(str(SCENE))
    for name in ("column", "inner_link", "outer_link", "quill", "flange"):  # class "visual"
        assert (m.geom(name).contype[0], m.geom(name).conaffinity[0]) == (0, 0), name
    for name in ("gripper_palm", "gripper_finger_left", "gripper_pad_left"):  # class "collision"
        assert (m.geom(name).contype[0], m.geom(name).conaffinity[0]) == (2, 1), name


def test_everything_is_named_and_found_by_name() -> None:
    with Workcell(box_spec(0.05, 0.04, 0.04, 0.2)) as cell:
        m = cell.model
        for kind, count in [
            (mujoco.mjtObj.mjOBJ_BODY, m.nbody),
            (mujoco.mjtObj.mjOBJ_JOINT, m.njnt),
            (mujoco.mjtObj.mjOBJ_ACTUATOR, m.nu),
            (mujoco.mjtObj.mjOBJ_CAMERA, m.ncam),
            (mujoco.mjtObj.mjOBJ_GEOM, m.ngeom),
            (mujoco.mjtObj.mjOBJ_SITE, m.nsite),
        ]:
            names = [mujoco.mj_id2name(m, kind, i) for i in range(1 if kind == mujoco.mjtObj.mjOBJ_BODY else 0, count)]
            assert all(names), f"unnamed {kind.name}: {names}"
            assert len(set(names)) == len(names)
        assert cell.names.object_qpos == m.joint("object").qposadr[0]
        assert set(cell.names.cameras) == {"top", "side", "overview"}


def test_missing_name_is_a_scene_error(tmp_path) -> None:
    # the scene includes ../assets/*.xml: a copy of both folders, so nothing is written in the tree
    shutil.copytree(SCENE.parent, tmp_path / "scenes")
    shutil.copytree(SCENE.parent.parent / "assets", tmp_path / "assets")
    bad = tmp_path / "scenes" / "bad_scene.xml"
    bad.write_text(SCENE.read_text().replace('name="top"', 'name="top_cam"'))
    with pytest.raises(SceneError, match="camera named 'top'"):
        Workcell(None, WorkcellConfig(scene=bad))


def test_random_controls_one_second_no_warnings() -> None:
    rng = np.random.default_rng(1)
    with Workcell(cylinder_spec(0.025, 0.05, 0.2)) as cell:
        cell.reset(rng)
        m, d = cell.model, cell.data
        lo, hi = m.actuator_ctrlrange[:, 0], m.actuator_ctrlrange[:, 1]
        for _ in range(int(round(1.0 / m.opt.timestep / 10))):
            d.ctrl[:] = rng.uniform(lo, hi)
            mujoco.mj_step(m, d, 10)
        assert d.time == pytest.approx(1.0 + 0.0, abs=0.01)
        assert all(w.number == 0 for w in d.warning), [(i, w.number) for i, w in enumerate(d.warning)]
        assert np.all(np.isfinite(d.qpos))


def test_geometry_matches_the_cameras_and_home() -> None:
    with Workcell() as cell:
        g, m = cell.geometry, cell.model
        assert g.table_z == pytest.approx(0.0, abs=1e-9)
        assert 0.08 <= g.gripper_opening <= 0.11
        # the top camera sees the work area at 0.6 mm/px: 576 rows span 2 * half-extent x.
        cam = m.camera("top")
        height = cam.pos[2] - g.table_z
        span = 2 * height * math.tan(math.radians(m.cam_fovy[cam.id]) / 2)
        assert span == pytest.approx(2 * g.work_area_half_extents[0], rel=0.01)
        assert tuple(m.cam_resolution[cam.id]) == (768, 576)
        assert span / 576 == pytest.approx(0.0006, rel=0.01)
        # home is out of the top view: no arm or gripper geom projects into the image.
        mujoco.mj_forward(m, cell.data)
        for gid in range(m.ngeom):
            if m.geom_bodyid[gid] == 0:
                continue
            x, y = cell.data.geom_xpos[gid][:2]
            inside = abs(x - g.work_area_center[0]) < g.work_area_half_extents[0] + 0.05 and abs(y) < g.work_area_half_extents[1] + 0.05
            assert not inside, m.geom(gid).name


def test_top_image_format_and_content() -> None:
    with Workcell(box_spec(0.06, 0.04, 0.03, 0.2)) as cell:
        cell.reset(np.random.default_rng(0))
        image = cell.render_top()
        assert image.shape == (576, 768) and image.dtype == np.uint8 and image.ndim == 2
        # a bright object on a dark table; its area matches 60 x 40 mm at 0.6 mm/px (+- 10%).
        assert np.median(image) < 30
        bright = int(np.count_nonzero(image > 128))
        assert bright == pytest.approx((60 / 0.6) * (40 / 0.6), rel=0.1)
        side = cell.render_side()
        assert side.shape == (480, 640, 3) and side.dtype == np.uint8


def test_home_arm_is_out_of_the_top_view() -> None:
    with Workcell() as cell:  # empty cell at home: the top image is the black table only
        cell.reset(np.random.default_rng(0))
        assert int(cell.render_top().max()) < 40


def test_side_view_shows_the_held_object_and_the_gripper() -> None:
    with Workcell(box_spec(0.04, 0.10, 0.04, 0.2)) as cell:
        cell.reset(np.random.default_rng(2))
        arm = Arm(cell)
        _grasp_centre(cell, arm)
        arm.close()
        arm.lift()
        assert arm.present().reached
        assert arm.gripper_state() is GripperState.CLOSED_ON_OBJECT
        rgb = cell.render_side().astype(int)
        r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
        light = (r > 120) & (g > 120) & (b > 120)  # the object
        orange = (r > 120) & (b < 60)  # the gripper
        dark = rgb.max(axis=2) < 40  # table and backdrop
        assert light.sum() > 2000 and orange.sum() > 2000 and dark.mean() > 0.6
        # the object hangs below the palm, around the image's vertical centre line
        rows, cols = np.nonzero(light)
        assert abs(cols.mean() - rgb.shape[1] / 2) < 60


def test_same_seed_same_images_and_qpos() -> None:
    spec = box_spec(0.08, 0.03, 0.03, 0.2)
    with Workcell(spec) as a, Workcell(spec) as b:
        a.reset(np.random.default_rng(7))
        b.reset(np.random.default_rng(7))
        assert a.data.qpos.tobytes() == b.data.qpos.tobytes()
        assert a.render_top().tobytes() == b.render_top().tobytes()
        # a reset of a used cell gives the same state again (compiled once, reset from the keyframe).
        a.step(100)
        a.reset(np.random.default_rng(7))
        assert a.data.qpos.tobytes() == b.data.qpos.tobytes()
        b.reset(np.random.default_rng(8))
        assert a.data.qpos.tobytes() != b.data.qpos.tobytes()


def test_object_rests_near_the_centre_after_reset() -> None:
    with Workcell(cylinder_spec(0.03, 0.04, 0.3)) as cell:
        for seed in range(3):
            cell.reset(np.random.default_rng(seed))
            pos, _ = cell.object_pose()
            assert np.all(np.abs(pos[:2] - cell.geometry.work_area_center) <= cell.config.place_jitter + 1e-3)
            assert cell.object_lowest_z() == pytest.approx(0.0, abs=5e-4)
            dof = cell.names.object_dof
            assert np.linalg.norm(cell.data.qvel[dof : dof + 3]) < 2e-3


def test_place_object_puts_it_where_asked() -> None:
    with Workcell(box_spec(0.03, 0.03, 0.02, 0.1)) as cell:
        cell.reset(np.random.default_rng(0))
        cell.place_object(0.45, 0.1, 0.3)
        pos, quat = cell.object_pose()
        assert pos[:2] == pytest.approx([0.45, 0.1], abs=5e-4)
        assert 2 * math.atan2(quat[3], quat[0]) == pytest.approx(0.3, abs=1e-2)


def test_bad_mass_is_refused() -> None:
    with pytest.raises(MeshError, match="mass"):
        Workcell(box_spec(0.05, 0.04, 0.04, -1.0))


def _grasp_centre(cell: Workcell, arm: Arm) -> tuple[float, float, float]:
    """Grasp the object at its centre across its frame's x axis; returns (x, y, theta)."""
    pos, quat = cell.object_pose()
    theta = 2 * math.atan2(quat[3], quat[0])  # grasping line along the object's x axis
    theta = math.atan2(math.sin(theta), math.cos(theta))
    assert arm.approach(pos[0], pos[1], theta).reached
    assert arm.descend().reached
    return float(pos[0]), float(pos[1]), theta


@pytest.mark.parametrize("width", [0.03, 0.07])
def test_close_squeezes_with_the_fixed_force(width: float) -> None:
    with Workcell(box_spec(width, 0.04, 0.04, 0.2)) as cell:
        cell.reset(np.random.default_rng(3))
        arm = Arm(cell)
        _grasp_centre(cell, arm)
        assert arm.close() is GripperState.CLOSED_ON_OBJECT
        cell.step(50)
        forces = cell.pad_forces()
        assert forces == pytest.approx([cell.geometry.grip_force] * 2, rel=0.05)
        assert arm.finger_gap() == pytest.approx(width, abs=1e-3)


def test_lift_carries_a_centred_03kg_box() -> None:
    with Workcell(box_spec(0.04, 0.06, 0.04, 0.3)) as cell:
        cell.reset(np.random.default_rng(4))
        arm = Arm(cell)
        x, y, theta = _grasp_centre(cell, arm)
        arm.close()
        tcp0, (obj0, _) = arm.pose(), cell.object_pose()
        assert arm.move(x, y, cell.geometry.grasp_height + 0.100, theta).reached
        cell.step(100)  # hold 0.2 s
        tcp1, (obj1, _) = arm.pose(), cell.object_pose()
        assert obj1[2] - obj0[2] == pytest.approx(0.100, abs=2e-3)
        slip = np.linalg.norm((obj1 - tcp1[:3]) - (obj0 - tcp0[:3]))
        assert slip < 1e-3


def _bar_tilt_after_lift(offset: float, mass: float = 0.5) -> float:
    """Grip a 200 mm bar ``offset`` from its centre, lift and hold 1 s; its tilt [rad]."""
    with Workcell(box_spec(0.20, 0.03, 0.03, mass)) as cell:
        cell.reset(np.random.default_rng(5))
        arm = Arm(cell)
        pos, quat = cell.object_pose()
        yaw = 2 * math.atan2(quat[3], quat[0])
        axis = np.array([math.cos(yaw), math.sin(yaw)])
        gx, gy = pos[:2] + offset * axis
        theta = yaw + math.pi / 2  # grasping line across the bar
        arm.approach(gx, gy, theta)
        arm.descend()
        arm.close()
        arm.lift()
        cell.step(500)
        _, q = cell.object_pose()
        z_axis = np.array(
            [2 * (q[1] * q[3] + q[0] * q[2]), 2 * (q[2] * q[3] - q[0] * q[1]), 1 - 2 * (q[1] ** 2 + q[2] ** 2)]
        )
        return float(math.acos(np.clip(z_axis[2], -1.0, 1.0)))


def test_soft_pads_resist_rotation_only_up_to_a_torque() -> None:
    # heavy (0.5 kg): centred it is held level; 80 mm off its centre of mass (0.39 N m) it turns.
    assert _bar_tilt_after_lift(0.0) < math.radians(2)
    assert _bar_tilt_after_lift(0.08) > math.radians(20)
    # light (0.1 kg): held level even 80 mm off its centre (0.08 N m).
    assert _bar_tilt_after_lift(0.08, mass=0.1) < math.radians(2)


def test_cli_render_top_png(tmp_path, capsys) -> None:
    import cv2

    from grasp_cell.cli import main

    out = tmp_path / "top.png"
    assert main(["render", "--camera", "top", "--seed", "1", "--out", str(out)]) == 0
    image = cv2.imread(str(out), cv2.IMREAD_UNCHANGED)
    assert image.shape == (576, 768) and image.dtype == np.uint8


def test_cli_render_bad_mass_is_exit_2(tmp_path, capsys) -> None:
    from grasp_cell.cli import main

    assert main(["render", "--object", "box", "--mass", "-1", "--out", str(tmp_path / "x.png")]) == 2
    assert "mass" in capsys.readouterr().err


def _exit_code(argv: list[str]) -> int:
    """The CLI's exit status, whether a handler returns it or argparse exits."""
    from grasp_cell.cli import main

    try:
        return main(argv)
    except SystemExit as exc:
        return int(exc.code)


@pytest.mark.parametrize(("args", "message"), [
    (["--out", "{tmp}/x.jpgx"], "OpenCV can write"),  # cv2.imwrite raised on it once
    (["--out", "{tmp}"], "is a folder"),  # a directory
    (["--out", "/proc/no/such/x.png"], "cannot create files in /proc"),  # imwrite returned False, exit 0
    (["--seed", "-1", "--out", "{tmp}/x.png"], "--seed"),  # numpy refuses negative seeds
])
def test_cli_render_bad_output_or_seed_is_exit_2(tmp_path, capsys, args, message) -> None:
    code = _exit_code(["render", *(a.replace("{tmp}", str(tmp_path)) for a in args)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and message in err[-1] and "Traceback" not in "\n".join(err)
    assert not (tmp_path / "x.png").exists()


@pytest.mark.skipif(bool(os.environ.get("DISPLAY")), reason="with a display mujoco's default GLFW works")
def test_mujoco_imported_first_without_gl_is_a_clear_error() -> None:
    import subprocess
    import sys

    code = ("import mujoco\nfrom grasp_cell.cell.workcell import Workcell\nfrom grasp_cell.errors import GraspCellError\n"
            "with Workcell() as c:\n    try:\n        c.render_top()\n    except GraspCellError as e:\n"
            "        print('CAUGHT', e)\n")
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM")}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=60)
    assert "CAUGHT" in out.stdout and "import grasp_cell.cell before mujoco" in out.stdout, out.stderr[-500:]


def test_pad_friction_is_set_through_mjspec() -> None:
    from grasp_cell.config import WorkcellConfig

    before = SCENE.parent.parent.joinpath("assets", "gripper.xml").read_bytes()
    with Workcell(config=WorkcellConfig(pad_friction=(0.5, 0.007, 1e-4))) as cell:
        for name in ("gripper_pad_left", "gripper_pad_right"):
            assert cell.model.geom(name).friction.tolist() == pytest.approx([0.5, 0.007, 1e-4])
    with Workcell() as cell:
        assert cell.model.geom("gripper_pad_left").friction[0] == pytest.approx(1.0)
    assert SCENE.parent.parent.joinpath("assets", "gripper.xml").read_bytes() == before


def test_liftable_mass_comes_from_the_compiled_pads() -> None:
    with Workcell() as cell:
        m = cell.model
        mu = min(m.geom_friction[m.geom(name).id][0] for name in ("gripper_pad_left", "gripper_pad_right"))
        force = cell.geometry.grip_force
        g = float(np.linalg.norm(m.opt.gravity))
        assert cell.geometry.pad_friction == mu
        assert cell.geometry.liftable_mass == pytest.approx(2 * mu * force / g)


def test_a_mass_no_gripper_can_lift_is_refused_before_any_motion() -> None:
    from grasp_cell.errors import ConfigError

    with Workcell() as empty:
        limit = empty.geometry.liftable_mass
    with pytest.raises(ConfigError, match=rf"mass 1e\+09 kg is more than the gripper can lift: {limit:.2f} kg") as info:
        Workcell(box_spec(0.06, 0.04, 0.04, 1e9))
    assert "\n" not in str(info.value)
    Workcell(box_spec(0.06, 0.04, 0.04, 0.99 * limit)).close()  # at the limit it is a valid object


def test_cli_trial_heavy_mass_is_one_line(capsys) -> None:
    assert _exit_code(["trial", "--mass", "1e9"]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "more than the gripper can lift" in err and "kg" in err


def test_cli_render_without_object_shows_the_trial_default(tmp_path, capsys) -> None:
    import cv2

    from grasp_cell.cell.objects.lookup import get_object

    out = tmp_path / "top.png"
    assert _exit_code(["render", "--camera", "top", "--out", str(out)]) == 0
    image = cv2.imread(str(out), cv2.IMREAD_GRAYSCALE)
    with Workcell(get_object("o1")) as cell:
        cell.reset(np.random.default_rng(0))
        assert np.array_equal(image, cell.render_top())
    assert (image > 60).sum() > 1000  # the object, not an empty table
    # --object none still gives the empty cell
    assert _exit_code(["render", "--object", "none", "--out", str(tmp_path / "empty.png")]) == 0
    assert (cv2.imread(str(tmp_path / "empty.png"), cv2.IMREAD_GRAYSCALE) > 60).sum() == 0


def test_cli_render_into_a_file_says_it_is_a_file(tmp_path, capsys) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert _exit_code(["render", "--out", str(blocker / "x.png")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.endswith("is a file, not a folder") and "File exists" not in err


def test_pad_solref_and_the_object_mass_scale_are_set_through_mjspec() -> None:
    """The sensitivity study's pad softness and mass scale change the compiled cell only; the
    defaults compile the MJCF's values, and a scaled mass the cell cannot lift is refused."""
    from grasp_cell.errors import ConfigError

    obj = box_spec(0.06, 0.04, 0.04, 0.1)
    with Workcell(obj) as plain:
        assert plain.model.geom("gripper_pad_left").solref.tolist() == pytest.approx([0.004, 1.0])
        mass = float(plain.model.body("object").mass[0])
    with Workcell(obj, WorkcellConfig(pad_solref=(0.01, 0.8), object_mass_scale=2.0)) as cell:
        for name in ("gripper_pad_left", "gripper_pad_right"):
            assert cell.model.geom(name).solref.tolist() == pytest.approx([0.01, 0.8])
        assert float(cell.model.body("object").mass[0]) == pytest.approx(2.0 * mass)
    assert mass == pytest.approx(0.1)
    with pytest.raises(SceneError, match="pad_solref"):
        compile_cell(None, WorkcellConfig(pad_solref=(0.0, 1.0)))
    with pytest.raises(SceneError, match="object_mass_scale"):
        compile_cell(None, WorkcellConfig(object_mass_scale=-1.0))
    with pytest.raises(ConfigError, match="more than the gripper can lift"):
        Workcell(obj, WorkcellConfig(object_mass_scale=1e4))
