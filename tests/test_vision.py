"""Tests of grasp_cell.vision on synthetic images with known answers."""

from __future__ import annotations

import json
import math
from dataclasses import replace

import cv2
import numpy as np
import pytest

from grasp_cell import vision
from grasp_cell.cli import main as cli_main
from grasp_cell.config import VisionConfig
from grasp_cell.errors import BorderError, NoObjectError

H, W = 576, 768


def _canvas() -> np.ndarray:
    return np.zeros((H, W), np.uint8)


def _ellipse(center, axes, angle_deg, value=200, img=None) -> np.ndarray:
    """Pixels whose centres lie in the ellipse (exact; cv2.ellipse rounds the angle to 1 deg)."""
    img = _canvas() if img is None else img
    yy, xx = np.mgrid[0:img.shape[0], 0:img.shape[1]]
    t = math.radians(angle_deg)
    u = (xx - center[0]) * math.cos(t) + (yy - center[1]) * math.sin(t)
    v = -(xx - center[0]) * math.sin(t) + (yy - center[1]) * math.cos(t)
    img[(u / axes[0]) ** 2 + (v / axes[1]) ** 2 <= 1.0] = value
    return img


def _rect(center, size, angle_deg, value=200, img=None) -> np.ndarray:
    """Pixels whose centres lie in the rotated rectangle (exact)."""
    img = _canvas() if img is None else img
    yy, xx = np.mgrid[0:img.shape[0], 0:img.shape[1]]
    t = math.radians(angle_deg)
    u = (xx - center[0]) * math.cos(t) + (yy - center[1]) * math.sin(t)
    v = -(xx - center[0]) * math.sin(t) + (yy - center[1]) * math.cos(t)
    img[(np.abs(u) <= size[0] / 2) & (np.abs(v) <= size[1] / 2)] = value
    return img


def _neighbour_counts(boundary: np.ndarray, shape) -> np.ndarray:
    on = np.zeros(shape, np.uint8)
    on[boundary[:, 1], boundary[:, 0]] = 1
    counts = cv2.filter2D(on, cv2.CV_16S, np.ones((3, 3), np.float32),
                          borderType=cv2.BORDER_CONSTANT)
    return counts[boundary[:, 1], boundary[:, 0]] - 1


def _assert_thin_closed(sil: vision.Silhouette) -> None:
    b = sil.boundary
    assert len(np.unique(b, axis=0)) == len(b), "a boundary pixel is visited twice"
    steps = np.abs(np.diff(np.vstack([b, b[:1]]), axis=0)).max(axis=1)
    assert np.all(steps == 1), "consecutive boundary pixels are not 8-neighbours"
    counts = _neighbour_counts(b, sil.mask.shape)
    assert np.all(counts == 2), f"{np.count_nonzero(counts != 2)} pixels without exactly 2 neighbours"
    assert sil.mask[b[:, 1], b[:, 0]].all(), "boundary pixels must be object pixels"


# ---- segmentation -----------------------------------------------------------------------------

@pytest.mark.parametrize("smooth", [1, 5])
def test_small_patches_removed_large_kept(smooth):
    cfg = replace(VisionConfig(), smooth_kernel_px=smooth)
    img = _ellipse((400, 300), (80, 40), 0)
    img[50:57, 50:57] = 255  # 49 px: removed
    sil = vision.analyse(img, cfg)
    assert sil.n_objects == 1
    assert not sil.mask[50:57, 50:57].any()
    img[100:110, 100:110] = 255  # 100 px: kept as a second (smaller) object
    sil = vision.analyse(img, cfg)
    assert sil.n_objects == 2
    assert not sil.mask[100:110, 100:110].any(), "the largest object must be the one analysed"
    assert abs(sil.center[0] - 400) < 0.5


def test_patch_of_exactly_50_px_is_kept():
    cfg = replace(VisionConfig(), smooth_kernel_px=1)
    img = _canvas()
    img[200:205, 300:310] = 255  # 50 px, the only object
    sil = vision.analyse(img, cfg)
    assert sil.area_px == 50
    img[200:205, 300:310] = 0
    img[200:207, 300:307] = 255  # 49 px
    with pytest.raises(NoObjectError):
        vision.analyse(img, cfg)


def test_holes_are_filled():
    img = _ellipse((384, 288), (100, 100), 0)
    _ellipse((384, 288), (40, 40), 0, value=0, img=img)  # a big hole
    img[250:252, 330:332] = 0  # a tiny hole
    solid = vision.analyse(_ellipse((384, 288), (100, 100), 0))
    sil = vision.analyse(img)
    assert sil.mask[288, 384] and sil.mask[251, 331]
    assert sil.area_px == solid.area_px


def test_threshold_is_fixed_and_strict():
    img = _ellipse((384, 288), (60, 30), 0, value=60)
    with pytest.raises(NoObjectError):
        vision.analyse(img)  # 60 is not > 60
    sil = vision.analyse(img, replace(VisionConfig(), threshold=59))
    assert sil.area_px > 5000


def test_no_object_and_border():
    with pytest.raises(NoObjectError):
        vision.analyse(_canvas())
    with pytest.raises(BorderError, match="border"):
        vision.analyse(_ellipse((30, 300), (60, 30), 0))


def test_colour_input_is_converted():
    grey = _ellipse((384, 288), (90, 30), 20)
    rgb = np.repeat(grey[:, :, None], 3, axis=2)
    a, b = vision.analyse(grey), vision.analyse(rgb)
    assert a.area_px == b.area_px and np.allclose(a.center, b.center)


# ---- moments and axis ---------------------------------------------------------------------------

@pytest.mark.parametrize("center,axes,angle", [
    ((400.3, 300.7), (150, 60), 30.0),
    ((250.6, 320.2), (120, 50), 117.4),
    ((500.1, 250.9), (80, 30), 0.0),
    ((384.5, 288.5), (100, 70), 163.2),
])
def test_centre_and_axis_of_ellipses(center, axes, angle):
    sil = vision.analyse(_ellipse(center, axes, angle))
    assert np.hypot(*(sil.center - center)) < 0.1
    err = (math.degrees(sil.axis_angle) - angle + 90) % 180 - 90
    assert abs(err) < 0.3
    assert 0 <= sil.axis_angle < math.pi
    # Symmetric shape: h1 and h2 both the semi-major axis to within a pixel.
    assert abs(sil.h1 - axes[0]) < 1.0 and abs(sil.h2 - axes[0]) < 1.0
    assert sil.h1 <= sil.h2
    # axis is +X: a unit vector along the main axis
    assert abs(np.hypot(*sil.axis) - 1) < 1e-12
    assert abs(abs(np.dot(sil.axis, [math.cos(sil.axis_angle), math.sin(sil.axis_angle)])) - 1) < 1e-12


@pytest.mark.parametrize("angle", [0.0, 12.5, 45.0, 71.3, 135.0])
def test_centre_and_axis_of_rectangles(angle):
    center = (380.4, 290.6)
    sil = vision.analyse(_rect(center, (220, 70), angle))
    assert np.hypot(*(sil.center - center)) < 0.2
    err = (math.degrees(sil.axis_angle) - angle + 90) % 180 - 90
    assert abs(err) < 0.3


def test_x_axis_direction_points_away_from_the_nearer_edge():
    # A bar with a heavy disc near its right end: the centre moves right, so the nearer edge
    # along the axis is the right one and -X must point right (+x in the image).
    img = _rect((300, 300), (300, 40), 0)
    _ellipse((410, 300), (50, 50), 0, img=img)
    sil = vision.analyse(img)
    assert sil.axis[0] < -0.999
    assert sil.h1 < sil.h2
    # The far (left) end of the bar is at x = 150, the right edge of the disc at x = 460.
    assert abs(sil.h2 - (sil.center[0] - 150)) < 1.0
    assert abs(sil.h1 - (460 - sil.center[0])) < 1.0
    # Mirrored image: the direction flips.
    sil_m = vision.analyse(img[:, ::-1].copy())
    assert sil_m.axis[0] > 0.999
    assert abs(sil_m.h1 - sil.h1) < 1e-6


# ---- boundary -----------------------------------------------------------------------------------

def test_boundary_two_neighbours_on_many_shapes():
    rng = np.random.default_rng(1234)
    checked = 0
    for _ in range(150):
        img = np.zeros((220, 220), np.uint8)
        for _ in range(int(rng.integers(1, 6))):
            kind = int(rng.integers(4))
            c = tuple(int(v) for v in rng.integers(50, 170, 2))
            if kind == 0:
                cv2.circle(img, c, int(rng.integers(3, 45)), 255, cv2.FILLED)
            elif kind == 1:  # thin strokes: 1-5 px lines in any direction
                end = tuple(int(v) for v in rng.integers(30, 190, 2))
                cv2.line(img, c, end, 255, int(rng.integers(1, 6)))
            elif kind == 2:  # random (often self-intersecting, concave) polygons
                pts = rng.integers(30, 190, (int(rng.integers(3, 8)), 2)).astype(np.int32)
                cv2.fillPoly(img, [pts], 255)
            else:  # cut notches and slits into what is there
                end = tuple(int(v) for v in rng.integers(30, 190, 2))
                cv2.line(img, c, end, 0, int(rng.integers(1, 4)))
        for smooth in (1, 3, 5):
            try:
                sil = vision.analyse(img, replace(VisionConfig(), smooth_kernel_px=smooth))
            except NoObjectError:
                continue
            _assert_thin_closed(sil)
            checked += 1
    assert checked > 300


@pytest.mark.parametrize("smooth", [1, 5])
def test_boundary_of_thin_parts_and_concavities(smooth):
    cfg = replace(VisionConfig(), smooth_kernel_px=smooth)
    img = _canvas()
    cv2.circle(img, (200, 300), 60, 255, cv2.FILLED)  # dumbbell with a 1-px neck
    cv2.circle(img, (400, 300), 60, 255, cv2.FILLED)
    cv2.line(img, (200, 300), (400, 300), 255, 1)
    cv2.line(img, (300, 100), (300, 200), 255, 2)  # a 2-px wide spur
    cv2.line(img, (200, 300), (300, 150), 255, 3)
    cv2.rectangle(img, (380, 240), (390, 300), 0, cv2.FILLED)  # a deep notch
    sil = vision.analyse(img, cfg)
    _assert_thin_closed(sil)


def test_boundary_is_ordered_with_interior_on_the_left():
    sil = vision.analyse(_ellipse((384, 288), (90, 50), 10))
    b = sil.boundary.astype(float)
    signed = np.sum(b[:, 0] * np.roll(b[:, 1], -1) - np.roll(b[:, 0], -1) * b[:, 1])
    assert signed > 0
    assert np.all(sil.index_map[sil.boundary[:, 1], sil.boundary[:, 0]] == np.arange(len(b)))
    assert np.count_nonzero(sil.index_map >= 0) == len(b)


# ---- primitives ---------------------------------------------------------------------------------

def test_ray_on_circle_reaches_the_radius():
    c, r = np.array([384.3, 288.6]), 100.0
    sil = vision.analyse(_ellipse(c, (r, r), 0))
    for ang in np.linspace(0, 2 * np.pi, 37):
        d = np.array([math.cos(ang), math.sin(ang)])
        i = vision.ray_to_boundary(sil, c, d)
        assert i is not None
        p = sil.boundary[i]
        assert abs(np.hypot(*(p - c)) - r) < 1.0
        # the hit lies on the ray, within a pixel
        off = p - c
        assert abs(off[0] * d[1] - off[1] * d[0]) < 1.0 and np.dot(off, d) > 0


def test_ray_on_rectangle_and_edge_cases():
    sil = vision.analyse(_rect((384, 288), (201, 101), 0))  # x 284..484, y 238..338
    i = vision.ray_to_boundary(sil, (384, 288), (1, 0))
    assert tuple(sil.boundary[i]) == (484, 288)
    i = vision.ray_to_boundary(sil, (384, 288), (0, -1))
    assert tuple(sil.boundary[i]) == (384, 238)
    i = vision.ray_to_boundary(sil, (300, 300), (-1, -1))  # toward the top-left corner region
    assert tuple(sil.boundary[i]) == (284, 284)
    # From a boundary point along the internal normal: the opposite side.
    j = vision.ray_to_boundary(sil, (484, 288), (-1, 0))
    assert tuple(sil.boundary[j]) == (284, 288)
    # From a boundary point heading outward, or from outside the object: nothing.
    assert vision.ray_to_boundary(sil, (484, 288), (1, 0)) is None
    assert vision.ray_to_boundary(sil, (100, 100), (1, 1)) is None
    with pytest.raises(ValueError):
        vision.ray_to_boundary(sil, (384, 288), (0, 0))


def test_ray_cannot_slip_through_diagonal_boundary():
    sil = vision.analyse(_rect((384, 288), (200, 200), 45.0))
    rng = np.random.default_rng(7)
    for _ in range(300):
        d = rng.normal(size=2)
        start = sil.center + rng.uniform(-40, 40, 2)
        i = vision.ray_to_boundary(sil, start, d)
        assert i is not None


def test_normal_on_circle_points_to_centre():
    c, r = np.array([384.0, 288.0]), 80.0
    sil = vision.analyse(_ellipse(c, (r, r), 0))
    errs = []
    for i in range(len(sil.boundary)):
        n = vision.internal_normal(sil, i)
        assert n is not None, "a circle of radius 80 px has low curvature everywhere"
        to_c = c - sil.boundary[i]
        errs.append(math.degrees(math.acos(np.clip(np.dot(n, to_c) / np.hypot(*to_c), -1, 1))))
        ang = vision.normal_angle(sil, i)
        assert abs(ang - math.atan2(n[1], n[0])) < 1e-12
    assert max(errs) < 10.0 and np.mean(errs) < 4.0


def test_normal_on_rectangle_sides_and_corners():
    sil = vision.analyse(_rect((384, 288), (201, 101), 0))  # x 284..484, y 238..338
    expect = {(484, 288): (-1, 0), (284, 288): (1, 0), (384, 238): (0, 1), (384, 338): (0, -1)}
    for (x, y), n_exp in expect.items():
        i = int(sil.index_map[y, x])
        n = vision.internal_normal(sil, i)
        assert n is not None and np.allclose(n, n_exp, atol=1e-9)
    for x, y in [(484, 238), (284, 238), (484, 338), (284, 338)]:
        assert vision.internal_normal(sil, int(sil.index_map[y, x])) is None
        assert vision.normal_angle(sil, int(sil.index_map[y, x])) is None


def test_normal_undefined_depends_on_curvature_limit():
    img = _ellipse((384, 288), (20, 20), 0)  # small circle: turn ~ k / r = 0.3 rad
    sil = vision.analyse(img)
    sil_tight = vision.analyse(img, replace(VisionConfig(), max_turn_angle=0.1))
    defined = np.count_nonzero(~np.isnan(sil.normals[:, 0]))
    defined_tight = np.count_nonzero(~np.isnan(sil_tight.normals[:, 0]))
    assert defined == len(sil.boundary) and defined_tight < 0.1 * len(sil.boundary)


# ---- CLI ----------------------------------------------------------------------------------------

def test_cli_json_and_overlay(tmp_path, capsys):
    img = np.repeat(_ellipse((400.3, 300.7), (150, 60), 30)[:, :, None], 3, axis=2)
    path, overlay = tmp_path / "e.png", tmp_path / "o.png"
    cv2.imwrite(str(path), img)
    assert cli_main(["vision", str(path), "--json", "--overlay", str(overlay)]) == 0
    out = json.loads(capsys.readouterr().out)
    for key in ("area_px", "center_px", "axis_angle_deg", "boundary_px", "h1_px"):
        assert key in out
    assert abs(out["axis_angle_deg"] - 30) < 0.3
    assert abs(out["center_px"][0] - 400.3) < 0.1 and abs(out["center_px"][1] - 300.7) < 0.1
    drawn = cv2.imread(str(overlay))
    assert drawn.shape == (H, W, 3) and (drawn[:, :, 1] == 255).sum() >= out["boundary_px"] // 2


def test_cli_no_object_exit_status(tmp_path, capsys):
    path = tmp_path / "black.png"
    cv2.imwrite(str(path), np.zeros((40, 40), np.uint8))
    assert cli_main(["vision", str(path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "error" in err[0]


def test_cli_bad_overlay_name_is_one_line_exit_2(tmp_path, capsys):
    path = tmp_path / "disc.png"
    image = np.zeros((80, 80), np.uint8)
    cv2.circle(image, (40, 40), 15, 200, -1)
    cv2.imwrite(str(path), image)
    for overlay in (tmp_path / "o.jpgx", tmp_path):  # cv2.imwrite raised on both once
        assert cli_main(["vision", str(path), "--overlay", str(overlay)]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "--overlay" in err[0]


def test_cli_vision_empty_image_names_the_file(tmp_path, capsys) -> None:
    import cv2

    from grasp_cell.cli import main

    path = tmp_path / "empty_table.png"
    cv2.imwrite(str(path), np.full((576, 768), 10, np.uint8))
    assert main(["vision", str(path)]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and f"{path}: no pixel brighter than threshold" in err


def test_cli_vision_overlay_creates_missing_folders(tmp_path, capsys) -> None:
    import cv2

    from grasp_cell.cli import main

    image = np.zeros((120, 160), np.uint8)
    cv2.rectangle(image, (50, 40), (110, 80), 255, -1)
    cv2.imwrite(str(tmp_path / "in.png"), image)
    out = tmp_path / "new" / "deeper" / "overlay.png"
    assert main(["vision", str(tmp_path / "in.png"), "--overlay", str(out)]) == 0
    assert cv2.imread(str(out)) is not None
