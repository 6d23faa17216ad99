"""Tests of grasp_cell.cell.camera.calibration: four-point mapping, parallax, storage, and vision on rendered
top images (MuJoCo's true geometry is used here only, as the reference)."""

from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path

import cv2
import numpy as np
import pytest

from grasp_cell import vision
from grasp_cell.cell.camera import calibration as cal
from grasp_cell.cli import main as cli_main
from grasp_cell.config import CalibrationConfig
from grasp_cell.errors import CalibrationError

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def calib() -> cal.TopCalibration:
    return cal.calibrate()


def test_four_point_mapping_is_exact_on_its_points(calib):
    assert calib.reprojection_error_mm < 1e-3
    assert calib.check_error_mm < 0.3 and calib.check_max_error_mm < 0.5
    assert calib.image_size == (768, 576)
    # the four table points span most of the image (well-conditioned mapping)
    low = calib.image_points[0]
    assert np.ptp(low[:, 0]) > 500 and np.ptp(low[:, 1]) > 350


def test_accuracy_on_25_random_table_points_and_parallax(calib):
    rows = cal.measure_accuracy(calib, np.random.default_rng(2024), 25, heights=(0.0, 0.016, 0.04))
    table, grasp, high = rows
    assert table["corrected_mean_mm"] <= 1.0 and table["single_plane_mean_mm"] <= 1.0
    assert table["corrected_max_mm"] <= 0.5
    # The paper's single plane misplaces points above the table (parallax grows with height);
    # the two-plane mapping removes it.
    assert grasp["single_plane_mean_mm"] > 1.5 and high["single_plane_mean_mm"] > 4.0
    assert grasp["corrected_mean_mm"] <= 0.2 and high["corrected_mean_mm"] <= 0.2


def test_two_planes_agree_with_the_camera_model(calib):
    import mujoco

    import grasp_cell.cell  # noqa: F401

    model = mujoco.MjModel.from_xml_path(str(cal.DEFAULT_SCENE))
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    cam = cal.PinholeCamera.from_model(model, data, "top", 768, 576)
    rng = np.random.default_rng(5)
    for z in (0.0, 0.016, 0.08):
        xy = rng.uniform([0.45, -0.15], [0.65, 0.15], size=(10, 2))
        px = cam.project(np.c_[xy, np.full(10, z)])
        assert np.max(np.hypot(*(calib.image_to_robot(px, z) - xy).T)) < 2e-4
        back = calib.robot_to_image(xy, z)
        assert np.max(np.abs(back - px)) < 0.4


def test_grasp_to_action_midpoint_and_direction():
    # 1 px = 1 mm, image x -> robot -y, image y -> robot -x, origin (0.5, 0.2): like the top camera.
    h = np.array([[0.0, -0.001, 0.5], [-0.001, 0.0, 0.2], [0.0, 0.0, 1.0]])
    c = cal.TopCalibration(h, h, 0.0, 0.05, "x", (768, 576))
    x, y, th = cal.grasp_to_action(c, (100, 100), (300, 100))
    assert (x, y) == pytest.approx((0.4, 0.0))
    assert th == pytest.approx(-math.pi / 2)  # the line runs along robot y; folded to [-pi/2, pi/2)
    x, y, th = cal.grasp_to_action(c, (100, 300), (100, 100))
    assert (x, y) == pytest.approx((0.3, 0.1)) and th == pytest.approx(0.0)
    _, _, th = cal.grasp_to_action(c, (0, 0), (100, 100))
    assert th == pytest.approx(math.pi / 4)
    with pytest.raises(CalibrationError):
        cal.grasp_to_action(c, (5, 5), (5, 5))


def test_store_reload_and_invalidation(calib, tmp_path):
    path = tmp_path / "calib.json"
    cal.save(calib, path)
    again = cal.load(path)
    assert np.allclose(again.homography_low, calib.homography_low)
    assert again.scene_hash == calib.scene_hash == cal.scene_hash()
    cfg = replace(CalibrationConfig(), file=path)
    # reused while the scene hash matches (a marker value survives)...
    obj = json.loads(path.read_text())
    obj["check_error_mm"] = 123.0
    path.write_text(json.dumps(obj))
    assert cal.load_or_calibrate(config=cfg).check_error_mm == 123.0
    # ...and redone (and stored) when it does not.
    obj["scene_hash"] = "0" * 16
    path.write_text(json.dumps(obj))
    fresh = cal.load_or_calibrate(config=cfg)
    assert fresh.scene_hash == calib.scene_hash and fresh.check_error_mm < 1.0
    assert cal.load(path).check_error_mm == pytest.approx(fresh.check_error_mm)
    assert not list(tmp_path.glob("*.tmp")), "atomic write leaves no temporary file"


def test_scene_hash_changes_with_the_scene(tmp_path):
    (tmp_path / "scenes").mkdir()
    (tmp_path / "assets").symlink_to(REPO / "assets")
    text = (REPO / "scenes" / "workcell.xml").read_text()
    moved = text.replace('name="top" pos="0.55 0 0.78"', 'name="top" pos="0.55 0.001 0.78"')
    assert moved != text
    (tmp_path / "scenes" / "a.xml").write_text(text)
    (tmp_path / "scenes" / "b.xml").write_text(moved)
    assert cal.scene_hash(tmp_path / "scenes" / "a.xml") == cal.scene_hash()
    assert cal.scene_hash(tmp_path / "scenes" / "b.xml") != cal.scene_hash()


def test_bad_calibration_files(tmp_path):
    with pytest.raises(CalibrationError, match="no calibration file"):
        cal.load(tmp_path / "missing.json")
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(CalibrationError, match="unreadable"):
        cal.load(bad)
    bad.write_text(json.dumps({"version": 1, "homography_low": [[1, 0], [0, 1]]}))
    with pytest.raises(CalibrationError, match="bad or missing field"):
        cal.load(bad)


def test_find_marker_errors():
    with pytest.raises(CalibrationError, match="not found"):
        cal.find_marker(np.zeros((50, 50), np.uint8))
    img = np.zeros((50, 50), np.uint8)
    img[0:5, 10:15] = 255
    with pytest.raises(CalibrationError, match="border"):
        cal.find_marker(img)


def test_cli_calibrate(tmp_path, capsys):
    path = tmp_path / "c.json"
    assert cli_main(["calibrate", "--file", str(path), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["reprojection_error_mm"] < 1e-3 and out["check_error_mm"] < 0.3
    assert path.is_file() and cal.load(path).scene_hash == out["scene_hash"]
    assert cli_main(["calibrate", "--file", str(path), "--scene", str(tmp_path / "nope.xml")]) == 2


# ---- vision on rendered top images -------------------------------------------------------------

def _true_silhouette_moments(cell, cam: cal.PinholeCamera) -> tuple[np.ndarray, float]:
    """Centre (x, y) [px] and axis angle [rad] of the projected true silhouette (4x supersampled)."""
    m, d = cell.model, cell.data
    s = 4
    canvas = np.zeros((576 * s, 768 * s), np.uint8)
    for g in cell.names.object_geoms:
        mesh = m.mesh(int(m.geom_dataid[g]))
        verts = m.mesh_vert[mesh.vertadr[0]: mesh.vertadr[0] + mesh.vertnum[0]]
        world = verts @ d.geom_xmat[g].reshape(3, 3).T + d.geom_xpos[g]
        px = cam.project(world)
        hull = cv2.convexHull(np.round((s * (px + 0.5) - 0.5) * 16).astype(np.int32))
        cv2.fillPoly(canvas, [hull], 1, cv2.LINE_8, 4)
    mo = cv2.moments(canvas, binaryImage=True)
    centre = (np.array([mo["m10"], mo["m01"]]) / mo["m00"] + 0.5) / s - 0.5
    theta = 0.5 * math.atan2(2 * mo["mu11"], mo["mu20"] - mo["mu02"]) % math.pi
    return centre, theta


@pytest.mark.parametrize("name,elongated", [
    ("box", True), ("cylinder", False), ("o1", True), ("o3", True), ("hammer", True),
    ("tennis_ball", False),
])
def test_rendered_top_image_centre_and_axis(name, elongated):
    from grasp_cell.cell.objects.lookup import get_object
    from grasp_cell.cell.workcell import Workcell

    with Workcell(get_object(name)) as cell:
        cell.reset(np.random.default_rng(11))
        sil = vision.analyse(cell.render_top())
        cam = cal.PinholeCamera.from_model(cell.model, cell.data, "top", 768, 576)
        centre, theta = _true_silhouette_moments(cell, cam)
    assert np.hypot(*(sil.center - centre)) < 1.5
    if elongated:
        err = (math.degrees(sil.axis_angle - theta) + 90) % 180 - 90
        assert abs(err) < 1.0


def test_camera_centre_and_silhouette_height(calib):
    # MJCF camera "top"; extrapolated from two planes 10 cm apart, 0.78 m below it: ~1 mm in z
    assert np.allclose(calib.camera_centre(), [0.55, 0.0, 0.78], atol=2e-3)
    box = np.array([[x, y, z] for x in (-0.03, 0.03) for y in (-0.02, 0.02) for z in (0.0, 0.04)])
    assert calib.silhouette_height(box) == pytest.approx(0.04, abs=1e-6)
    rng = np.random.default_rng(0)
    sphere = rng.normal(size=(2000, 3))
    sphere = 0.03 * sphere / np.linalg.norm(sphere, axis=1, keepdims=True) + [0, 0, 0.03]
    assert calib.silhouette_height(sphere) == pytest.approx(0.03, abs=0.002)


def test_parallax_of_a_tall_object_off_the_optical_axis(calib):
    """A standing cylinder 88 mm tall (the tallest that fits under the palm) 0.1 m off the camera
    axis: its silhouette centre maps ~12-14 mm off at the table plane and at the grasp height, and
    onto its axis at the silhouette height. (The soda can used here before now lies on its side.)"""
    import mujoco

    from grasp_cell.cell.objects.lookup import get_object
    from grasp_cell.cell.workcell import Workcell

    obj = get_object("cylinder", scale=1.1)
    z_sil = calib.silhouette_height(np.vstack([v for v, _ in obj.pieces]))
    assert z_sil == pytest.approx(0.088, abs=1e-3)
    with Workcell(obj) as cell:
        cell.reset(np.random.default_rng(4))
        a = cell.names.object_qpos
        cell.data.qpos[a: a + 2] = [0.62, -0.09]
        mujoco.mj_forward(cell.model, cell.data)
        sil = vision.analyse(cell.render_top())
        err = {z: 1e3 * np.hypot(*(calib.image_to_robot(sil.center, z)[0] - [0.62, -0.09]))
               for z in (0.0, 0.016, z_sil)}
    assert err[0.0] > 12 and err[0.016] > 10
    assert err[z_sil] < 0.5


def test_cli_calibrate_bad_scenes_are_one_line_exit_2(tmp_path, capsys):
    not_xml = tmp_path / "part.obj"  # MjSpec.from_file reads a mesh as a spec; it fails to compile
    not_xml.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    broken = tmp_path / "broken.xml"
    broken.write_text("<mujoco><worldbody>")
    no_home = tmp_path / "bare.xml"
    no_home.write_text('<mujoco><worldbody><camera name="top" pos="0 0 1"/></worldbody></mujoco>')
    for scene, message in ((not_xml, "cannot compile"), (broken, "cannot load"), (no_home, "home")):
        assert cli_main(["calibrate", "--file", str(tmp_path / "c.json"), "--scene", str(scene)]) == 2
        err = capsys.readouterr().err.strip()
        assert "\n" not in err and str(scene) in err and message in err, err
    for target in (tmp_path, Path("/proc/no/such/c.json")):  # were tracebacks from save()
        assert cli_main(["calibrate", "--file", str(target)]) == 2
        err = capsys.readouterr().err.strip()
        assert "\n" not in err and str(target) in err, err
