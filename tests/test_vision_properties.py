"""Property tests of grasp_cell.vision (hypothesis): invariants no single example pins.

- The centre of mass and the main axis move with the silhouette: a translation by whole pixels
  shifts them (and the boundary) exactly; a quarter turn of the image turns them; an ellipse drawn
  at any angle gives that angle.
- The thinned boundary of any random blob is a closed 8-connected curve whose every pixel has
  exactly two boundary neighbours, on the object, interior on the left.
"""

from __future__ import annotations

import math
from dataclasses import replace

import cv2
import numpy as np
import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import assume, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from grasp_cell import vision  # noqa: E402
from grasp_cell.config import VisionConfig  # noqa: E402
from grasp_cell.errors import NoObjectError  # noqa: E402

SIZE = 280  # px, the square test image; shapes are placed in its middle [90, 190]

_shape = st.one_of(
    st.tuples(st.just("circle"), st.integers(90, 190), st.integers(90, 190), st.integers(4, 40)),
    st.tuples(st.just("ellipse"), st.integers(100, 180), st.integers(100, 180), st.integers(8, 40),
              st.integers(3, 25), st.integers(0, 179)),
    st.tuples(st.just("polygon"), st.lists(st.tuples(st.integers(90, 190), st.integers(90, 190)),
                                           min_size=3, max_size=7)),
    st.tuples(st.just("stroke"), st.integers(90, 190), st.integers(90, 190), st.integers(90, 190),
              st.integers(90, 190), st.integers(1, 6)),
    st.tuples(st.just("cut"), st.integers(90, 190), st.integers(90, 190), st.integers(90, 190),
              st.integers(90, 190), st.integers(1, 3)),
)
blobs = st.lists(_shape, min_size=1, max_size=4)
#: unions of round shapes with no part thinner than the smoothing: nothing for the thinning to cut
fat_blobs = st.lists(st.one_of(
    st.tuples(st.just("circle"), st.integers(90, 190), st.integers(90, 190), st.integers(8, 40)),
    st.tuples(st.just("ellipse"), st.integers(100, 180), st.integers(100, 180), st.integers(12, 40),
              st.integers(8, 25), st.integers(0, 179))), min_size=1, max_size=3)


def draw(shapes) -> np.ndarray:
    """A grey image of the shapes (white on the black table); "cut" draws black slits."""
    img = np.zeros((SIZE, SIZE), np.uint8)
    for s in shapes:
        if s[0] == "circle":
            cv2.circle(img, s[1:3], s[3], 220, cv2.FILLED)
        elif s[0] == "ellipse":
            cv2.ellipse(img, s[1:3], s[3:5], s[5], 0, 360, 220, cv2.FILLED)
        elif s[0] == "polygon":
            cv2.fillPoly(img, [np.array(s[1], np.int32)], 220)
        else:
            cv2.line(img, s[1:3], s[3:5], 220 if s[0] == "stroke" else 0, s[5])
    return img


def analyse_or_none(img: np.ndarray, smooth: int = 5) -> vision.Silhouette | None:
    try:
        return vision.analyse(img, replace(VisionConfig(), smooth_kernel_px=smooth))
    except NoObjectError:
        return None


@settings(max_examples=12)
@given(blobs, st.integers(-40, 40), st.integers(-40, 40))
def test_translation_moves_centre_and_boundary_exactly_and_keeps_the_axis(shapes, dx, dy):
    img = draw(shapes)
    sil = analyse_or_none(img)
    assume(sil is not None)
    moved = analyse_or_none(np.roll(img, (dy, dx), axis=(0, 1)))  # the margin keeps it whole
    assert moved is not None
    assert moved.area_px == sil.area_px
    np.testing.assert_allclose(moved.center, sil.center + [dx, dy], rtol=0, atol=1e-9)
    np.testing.assert_allclose(moved.axis, sil.axis, rtol=0, atol=1e-9)
    assert (moved.h1, moved.h2) == pytest.approx((sil.h1, sil.h2), abs=1e-9)
    np.testing.assert_array_equal(moved.boundary, sil.boundary + [dx, dy])
    np.testing.assert_array_equal(moved.mask, np.roll(sil.mask, (dy, dx), axis=(0, 1)))


@settings(max_examples=12)
@given(fat_blobs, st.integers(1, 3))
def test_quarter_turns_turn_centre_and_axis(shapes, quarters):
    img = draw(shapes)
    sil = analyse_or_none(img)
    assume(sil is not None)
    turned = analyse_or_none(np.ascontiguousarray(np.rot90(img, quarters)))
    assert turned is not None
    # not exact (measured: 400 vs 414 px for two touching circles): where the thinning cuts a
    # neck, which pixels go depends on where the contour starts, which does not turn with the image
    assert turned.area_px == pytest.approx(sil.area_px, rel=0.05, abs=3)
    # np.rot90 once: pixel (x, y) -> (y, W - 1 - x), a direction (u, v) -> (v, -u)
    c, a = sil.center.copy(), sil.axis.copy()
    for _ in range(quarters):
        c = np.array([c[1], SIZE - 1 - c[0]])
        a = np.array([a[1], -a[0]])
    np.testing.assert_allclose(turned.center, c, rtol=0, atol=0.5)
    m = cv2.moments(sil.mask.astype(np.uint8), binaryImage=True)
    mu20, mu02, mu11 = (m[k] / m["m00"] for k in ("mu20", "mu02", "mu11"))
    # only an elongated blob has a main axis worth comparing (a round one's is any direction)
    assume(math.hypot(mu20 - mu02, 2 * mu11) > 0.3 * (mu20 + mu02))
    assert abs(float(turned.axis @ a)) > math.cos(math.radians(3.0))
    if abs(sil.h2 - sil.h1) > 4.0:  # the axis points away from the nearer edge
        assert float(turned.axis @ a) > 0
        assert (turned.h1, turned.h2) == pytest.approx((sil.h1, sil.h2), abs=2.0)


@settings(max_examples=15)
@given(st.floats(0.0, math.pi, exclude_max=True), st.floats(20.0, 60.0), st.floats(0.3, 0.7),
       st.floats(-3.0, 3.0), st.floats(-3.0, 3.0))
def test_ellipse_at_any_angle_gives_its_centre_axis_and_extents(theta, a, ratio, ox, oy):
    b = a * ratio
    cx, cy = SIZE / 2 + ox, SIZE / 2 + oy
    yy, xx = np.mgrid[0:SIZE, 0:SIZE]
    u = (xx - cx) * math.cos(theta) + (yy - cy) * math.sin(theta)
    v = -(xx - cx) * math.sin(theta) + (yy - cy) * math.cos(theta)
    img = np.where((u / a) ** 2 + (v / b) ** 2 <= 1.0, 200, 0).astype(np.uint8)
    sil = vision.analyse(img, replace(VisionConfig(), smooth_kernel_px=1))
    np.testing.assert_allclose(sil.center, (cx, cy), rtol=0, atol=0.15)
    err = (sil.axis_angle - theta + math.pi / 2) % math.pi - math.pi / 2
    assert abs(err) < math.radians(2.0)  # a digitised ellipse 20 x 12 px: up to ~1.2 deg
    assert sil.axis @ [math.cos(theta), math.sin(theta)] == pytest.approx(
        math.copysign(1.0, sil.axis @ [math.cos(theta), math.sin(theta)]), abs=1e-3)
    assert sil.h1 <= sil.h2 and sil.h1 == pytest.approx(a, abs=1.0) and sil.h2 == pytest.approx(a, abs=1.0)
    assert sil.area_px == pytest.approx(math.pi * a * b, rel=0.03)
    assert np.hypot(*sil.minor_axis) == pytest.approx(1.0) and abs(sil.minor_axis @ sil.axis) < 1e-12


@settings(max_examples=15)
@given(blobs, st.sampled_from([1, 3, 5]))
def test_thinned_boundary_has_two_neighbours_everywhere(shapes, smooth):
    sil = analyse_or_none(draw(shapes), smooth)
    assume(sil is not None)
    b = sil.boundary
    assert len(b) >= 4
    assert len(np.unique(b, axis=0)) == len(b), "a boundary pixel is visited twice"
    steps = np.abs(np.diff(np.vstack([b, b[:1]]), axis=0)).max(axis=1)
    assert np.all(steps == 1), "consecutive boundary pixels are not 8-neighbours"
    on = np.zeros(sil.mask.shape, np.uint8)
    on[b[:, 1], b[:, 0]] = 1
    counts = cv2.filter2D(on, cv2.CV_16S, np.ones((3, 3), np.float32), borderType=cv2.BORDER_CONSTANT)
    assert np.all(counts[b[:, 1], b[:, 0]] - 1 == 2)
    # on the object, at its edge (a 4-neighbour is background), interior on the left
    mask = sil.mask
    assert mask[b[:, 1], b[:, 0]].all()
    padded = np.pad(mask, 1)
    edge = ~(padded[b[:, 1], b[:, 0] + 1] & padded[b[:, 1] + 2, b[:, 0] + 1]
             & padded[b[:, 1] + 1, b[:, 0]] & padded[b[:, 1] + 1, b[:, 0] + 2])
    assert edge.all()
    x, y = b[:, 0].astype(float), b[:, 1].astype(float)
    assert np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y) > 0
    # the index map and the bounding box describe this boundary
    assert np.array_equal(sil.index_map[b[:, 1], b[:, 0]], np.arange(len(b)))
    assert np.count_nonzero(sil.index_map >= 0) == len(b)
    assert sil.bbox == (b[:, 0].min(), b[:, 1].min(), b[:, 0].max(), b[:, 1].max())
