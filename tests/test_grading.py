"""Tests of grasp_cell.cell.grading: the grade formula, side-image segmentation, and the side-camera
height against MuJoCo's true lowest point (truth used in tests only)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

import grasp_cell.cell  # noqa: F401  (picks MUJOCO_GL)

# isort: split
import mujoco

from grasp_cell import vision
from grasp_cell.cell import grading as gr
from grasp_cell.cell.camera import calibration as cal
from grasp_cell.config import GradingConfig

CFG = GradingConfig()


# ---- grade formula ------------------------------------------------------------------------------

def test_grade_formula_values():
    assert gr.grade_from_sag(-0.005) == 100.0
    assert gr.grade_from_sag(0.0) == 100.0
    assert gr.grade_from_sag(CFG.tolerance) == 100.0
    assert gr.grade_from_sag(0.0025) == pytest.approx(100 * math.exp(-0.05))  # ~95.1
    assert gr.grade_from_sag(CFG.tolerance + CFG.scale) == pytest.approx(100 / math.e)
    assert gr.grade_from_sag(0.2) < 1e-6
    sags = np.linspace(-0.01, 0.1, 500)
    grades = np.array([gr.grade_from_sag(s) for s in sags])
    assert np.all(np.diff(grades) <= 0) and grades.min() >= 0 and grades.max() <= 100
    stricter = replace(CFG, tolerance=0.001, scale=0.005)
    assert gr.grade_from_sag(0.004, stricter) < gr.grade_from_sag(0.004)


def test_optimal_height():
    assert gr.optimal_height(0.016, 0.14) == pytest.approx(0.124)
    assert gr.optimal_height(0.020, 0.14, table_z=0.002) == pytest.approx(0.122)


# ---- segmentation and presentation on synthetic side images --------------------------------

@pytest.fixture(scope="module")
def view() -> gr.SideView:
    model = mujoco.MjModel.from_xml_path(str(cal.DEFAULT_SCENE))
    present = model.site("present").pos
    return gr.SideView.from_model(model, present)


ORANGE = (240, 100, 12)
GREY = (160, 160, 158)


def _synthetic(view: gr.SideView, drop_px: int = 0, fallen: bool = False, held: bool = True):
    """Black frame, the arm (blue-grey) above an orange palm and finger, a grey object held."""
    h, w = view.camera.height, view.camera.width
    img = np.full((h, w, 3), 6, np.uint8)
    tcp = view.camera.project(view.tcp)[0]
    palm = int(view.palm_row())
    cx, cy = int(round(tcp[0])), int(round(tcp[1]))
    img[: palm - 40, cx - 20: cx + 20] = (60, 70, 95)  # quill
    img[palm - 40: palm, cx - 35: cx + 35] = ORANGE  # palm
    img[palm: cy + 18, cx - 18: cx + 18] = ORANGE  # near finger down to its bottom
    if held:
        img[cy - 20 + drop_px: cy + 24 + drop_px, cx - 60: cx - 18] = GREY
    if fallen:
        img[h - 30: h - 10, cx + 100: cx + 160] = GREY
    return img, cy + 23 + drop_px


def test_gripper_colour_comes_from_the_model(view):
    assert view.gripper_hues == (9, 12)  # the MJCF's orange palm / fingers and pads
    spec = mujoco.MjSpec.from_file(str(cal.DEFAULT_SCENE))
    for name in ("gripper_palm", "gripper_finger_left", "gripper_finger_right",
                 "gripper_pad_left", "gripper_pad_right"):
        spec.geom(name).rgba = [0.1, 0.3, 0.9, 1.0]  # a blue gripper
    model = spec.compile()
    blue = gr.SideView.from_model(model, model.site("present").pos)
    assert blue.gripper_hues[0] == blue.gripper_hues[1] and 105 <= blue.gripper_hues[0] <= 120
    img, _ = _synthetic(view)
    assert (gr.segment_side(img, view) == gr.GRIPPER).sum() > 1000
    assert (gr.segment_side(img, blue) == gr.GRIPPER).sum() == 0  # orange is not this gripper


def test_segmentation_labels(view):
    img, _ = _synthetic(view, fallen=True)
    labels = gr.segment_side(img, view)
    tcp = view.camera.project(view.tcp)[0]
    cx, cy = int(tcp[0]), int(tcp[1])
    assert labels[cy, cx] == gr.GRIPPER
    assert labels[cy, cx - 40] == gr.OBJECT
    assert labels[5, cx] == gr.IGNORED  # the arm above the palm
    assert labels[5, 5] == gr.BACKGROUND
    assert labels[-20, cx + 130] == gr.OBJECT  # bright, but ...
    m = gr.measure_height(img, view)
    assert m.lowest_px[1] < view.camera.height - 40  # ... not touching the gripper: not the held object


def _full_frame(image, view, config=CFG):
    """The side measurement on the whole frame, as grading did before it worked on the bright
    pixels' box: the reference the box must reproduce bit for bit."""
    import cv2
    hsv = cv2.cvtColor(image, cv2.COLOR_RGB2HSV)
    v_min = config.dark_value + 1
    lo, hi = view.gripper_hues[0] - config.gripper_hue_margin, view.gripper_hues[1] + config.gripper_hue_margin
    gripper = np.zeros(hsv.shape[:2], np.uint8)
    for a, b in ((lo, hi), (lo + 180, hi + 180), (lo - 180, hi - 180)):
        a, b = max(a, 0), min(b, 179)
        if a <= b:
            gripper |= cv2.inRange(hsv, (a, config.gripper_saturation_min, v_min), (b, 255, 255))
    bright = hsv[:, :, 2] >= v_min
    labels = np.where(bright, gr.OBJECT, gr.BACKGROUND).astype(np.uint8)
    cut = int(math.floor(view.palm_row())) + 1
    labels[:cut][bright[:cut]] = gr.IGNORED
    labels[gripper > 0] = gr.GRIPPER
    obj = (labels == gr.OBJECT).astype(np.uint8)
    n, lab, stats, _ = cv2.connectedComponentsWithStats(obj, connectivity=8)
    touch = cv2.dilate((labels == gr.GRIPPER).astype(np.uint8), np.ones((5, 5), np.uint8))
    touching = np.zeros(n, bool)
    touching[np.unique(lab[(touch > 0) & (obj > 0)])] = True
    touching[0] = False
    keep = np.flatnonzero(touching & (stats[:, cv2.CC_STAT_AREA] >= 3))
    total = int(stats[keep, cv2.CC_STAT_AREA].sum()) if len(keep) else 0
    if total < config.min_object_px:
        return labels, None, total
    bottoms = stats[keep, cv2.CC_STAT_TOP] + stats[keep, cv2.CC_STAT_HEIGHT] - 1
    row = int(bottoms.max())
    cols = np.flatnonzero(np.isin(lab[row], keep[bottoms == row]))
    return labels, (float(cols.mean()), float(row)), total


def test_bright_box_gives_the_full_frame_measurement(view):
    rng = np.random.default_rng(0)
    h, w = view.camera.height, view.camera.width
    frames = [_synthetic(view)[0], _synthetic(view, fallen=True)[0], _synthetic(view, held=False)[0],
              _synthetic(view, drop_px=12)[0], np.full((h, w, 3), 6, np.uint8)]
    edge = _synthetic(view)[0]
    edge[:, :3] = GREY  # bright pixels on the image border
    edge[-2:, :] = ORANGE
    frames.append(edge)
    low = _synthetic(view, fallen=True)[0]
    low[: int(view.palm_row()) - 45] = 6  # the box starts a few rows above the palm: not at row 0
    frames.append(low)
    for _ in range(4):  # dark frames with bright speckle and blobs of the gripper's and other colours
        img = np.where(rng.random((h, w, 1)) < 0.0005, rng.integers(0, 256, (h, w, 3)), 5).astype(np.uint8)
        for colour in (ORANGE, GREY, (41, 0, 0)):
            y, x = rng.integers(0, h - 40), rng.integers(0, w - 40)
            img[y:y + rng.integers(2, 40), x:x + rng.integers(2, 40)] = colour
        frames.append(img)
    for img in frames:
        labels, lowest, total = _full_frame(img, view)
        m = gr.measure_height(img, view)
        assert np.array_equal(gr.segment_side(img, view), labels)
        assert np.array_equal(m.labels, labels)
        assert (m.lowest_px, m.object_px) == (lowest, total)


def test_measured_height_follows_the_lowest_row(view):
    f = view.camera.focal_px
    depth = float(view.camera.depth_of(view.tcp)[0])
    base = gr.measure_height(_synthetic(view)[0], view)
    lower = gr.measure_height(_synthetic(view, drop_px=10)[0], view)
    assert base.height is not None and lower.height is not None
    assert base.height - lower.height == pytest.approx(10 * depth / f, rel=1e-6)
    # a nearer plane: the same pixel is less far below the camera axis
    flat = gr.NearProfile.flat(0.04)
    near = gr.measure_height(_synthetic(view, drop_px=10)[0], view, flat)
    cam_z = view.camera.position[2]
    d_near = depth - CFG.depth_fraction * 0.04
    assert (cam_z - near.height) == pytest.approx((cam_z - lower.height) * d_near / depth)
    # the profile is read at the lowest pixel's lateral position (image left = +lateral)
    lat = 39.5 * depth / f  # the object's lowest row: columns cx-60 .. cx-19
    profile = gr.NearProfile(lateral=np.array([-0.05, lat, lat + 0.03]), near=np.array([0.0, 0.04, 0.0]))
    img, _ = _synthetic(view, drop_px=10)  # the object lies left of the finger: lateral = +lat
    assert gr.measure_height(img, view, profile).height == pytest.approx(near.height)
    assert profile.at(0.2, 0.008) == 0.04 and profile.at(-0.05, 0.008) == 0.0


def test_grade_presentation_cases(view):
    good, _ = _synthetic(view)
    row = gr.measure_height(good, view)
    opt = row.height
    r = gr.grade_presentation([good, good], view, opt)
    assert r.held and r.grade == 100.0 and r.sag == pytest.approx(0.0)
    # swinging: the minimal height over the frames counts
    swing = [good, _synthetic(view, drop_px=12)[0], good]
    r = gr.grade_presentation(swing, view, opt)
    assert r.held and r.min_height < opt and 0 < r.grade < 100
    assert r.grade == pytest.approx(gr.grade_from_sag(opt - r.min_height))
    # not held: nothing below the gripper (a fallen object elsewhere does not count)
    empty, _ = _synthetic(view, held=False, fallen=True)
    r = gr.grade_presentation([empty, empty], view, opt)
    assert not r.held and r.grade == 0.0
    # fell during the presentation
    r = gr.grade_presentation([good, empty], view, opt)
    assert not r.held and r.grade == 0.0 and "fell" in r.reason
    with pytest.raises(Exception):
        gr.grade_presentation([], view, opt)


# ---- rendered presentations: side height vs MuJoCo truth ---------------------------------------

@pytest.fixture(scope="module")
def calib() -> cal.TopCalibration:
    return cal.calibrate()


def _present(name: str, offset: float, calib: cal.TopCalibration, rng_seed: int = 1):
    """Grasp ``name`` across its main axis at ``offset`` [m] along it, present it; yield the cell."""
    from grasp_cell.cell.action import Arm
    from grasp_cell.cell.objects.lookup import get_object
    from grasp_cell.cell.workcell import Workcell

    obj = get_object(name)
    cell = Workcell(obj)
    cell.reset(np.random.default_rng(rng_seed))
    sil = vision.analyse(cell.render_top())
    m_per_px = float(np.linalg.norm(np.diff(calib.image_to_robot(np.array([[0.0, 0.0], [1.0, 0.0]])), axis=0)))
    t1 = sil.center + sil.axis * offset / m_per_px
    i1 = vision.ray_to_boundary(sil, t1, sil.minor_axis)
    i2 = vision.ray_to_boundary(sil, t1, -sil.minor_axis)
    assert i1 is not None and i2 is not None
    p1, p2 = sil.boundary[i1], sil.boundary[i2]
    height = max(float(v[:, 2].max()) for v, _ in obj.pieces)  # silhouette edge height (prisms)
    x, y, th = cal.grasp_to_action(calib, p1, p2, z=height)
    near = gr.near_profile(calib, sil, p1, p2, z=height)
    arm = Arm(cell)
    arm.approach(x, y, th)
    arm.descend()
    arm.close()
    z_close = float(arm.pose()[2])
    arm.lift()
    arm.present()
    view = gr.SideView.from_model(cell.model, cell.geometry.present_pose[:3])
    opt = gr.optimal_height(z_close, float(arm.pose()[2]), cell.geometry.table_z)
    return cell, view, near, opt


def _rotate_about_grasping_line(cell, angle: float) -> None:
    """Turn the object about the world x axis through the tool point (the grasping line at
    presentation) by ``angle`` [rad]: the sag of an off-centre grasp, set kinematically."""
    d, a = cell.data, cell.names.object_qpos
    tcp = d.site("gripper_tcp").xpos.copy()
    q = np.array([math.cos(angle / 2), math.sin(angle / 2), 0.0, 0.0])
    r = np.zeros(9)
    mujoco.mju_quat2Mat(r, q)
    d.qpos[a: a + 3] = tcp + r.reshape(3, 3) @ (d.qpos[a: a + 3] - tcp)
    out = np.zeros(4)
    mujoco.mju_mulQuat(out, q, d.qpos[a + 3: a + 7].copy())
    d.qpos[a + 3: a + 7] = out
    mujoco.mj_forward(cell.model, d)


CASES = [("box", 0.0), ("box", 0.02), ("cylinder", 0.0), ("o1", 0.0), ("o4", 0.0),
         ("tennis_ball", 0.0), ("cup", 0.0), ("dinosaur", 0.04), ("hammer", 0.05), ("plug", 0.0)]


def test_side_height_accuracy_across_objects_and_poses(calib):
    checked, errors = 0, []
    for name, offset in CASES:
        cell, view, near, opt = _present(name, offset, calib)
        with cell:
            mujoco.mj_forward(cell.model, cell.data)
            if not cell.gripper_touches_object() or cell.object_lowest_z() < 0.05:
                continue  # dropped: the physics of the cell decides; nothing to measure here
            for angle in (0.0, math.radians(8), math.radians(-20), math.radians(35)):
                if angle:
                    _rotate_about_grasping_line(cell, angle)
                m = gr.measure_height(cell.render_side(), view, near)
                truth = cell.object_lowest_z()
                assert m.height is not None, f"{name}: held object not found"
                below_axis = view.camera.position[2] - truth
                errors.append((name, offset, angle, 1e3 * (m.height - truth), below_axis))
                checked += 1
    assert checked >= 24
    err = np.array([abs(e[3]) for e in errors])
    below = np.array([e[4] for e in errors])
    # The depth of the lowest point is the residual unknown: its effect grows with the distance
    # below the camera axis (0.124 m, the unmoved lowest point's height). Measured here: 0.96 mm
    # worst, 0.27 mm mean. A wider sweep (17 objects x offsets 0/20/40 mm x 2 seeds x 4 turns,
    # 352 poses) gave 1.41 mm worst within 25 mm of the axis (sag up to ~25 mm, grades >= ~10)
    # and 1.82 mm worst beyond it (stone1, 26 mm below): hence the two bounds.
    near_axis = below <= 0.025
    assert near_axis.sum() >= 15 and below.max() >= 0.025
    worst = errors[int(np.argmax(np.where(near_axis, err, -1)))]
    assert err[near_axis].max() <= 1.5, f"side height error {worst}"
    assert err.max() <= 2.0, f"side height error {errors[int(np.argmax(err))]}"
    assert err.mean() <= 0.5


def test_presentation_grades_good_and_dropped(calib):
    cell, view, near, opt = _present("box", 0.0, calib)
    with cell:
        frames = gr.capture_frames(cell, 3, 0.05)
        result = gr.grade_presentation(frames, view, opt, near)
        mujoco.mj_forward(cell.model, cell.data)
        truth_sag = opt - cell.object_lowest_z()
        assert result.held and result.grade >= 95.0
        assert abs(result.sag - truth_sag) <= 1.5e-3
        # open the gripper: the object falls, the grade is 0
        from grasp_cell.cell.action import Arm
        Arm(cell).open()
        cell.step(300)
        fell = gr.grade_presentation(gr.capture_frames(cell, 2, 0.05), view, opt, near)
        assert not fell.held and fell.grade == 0.0
