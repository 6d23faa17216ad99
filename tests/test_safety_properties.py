"""Property tests of Appendix B's safety checks (grasp_cell.grasping.safety, hypothesis).

- The finger footprints are the gripper's geometry: two blocks on the grasping line, finger 1 on
  p1's side and finger 2 on p2's, each finger_width across and symmetric about the line;
  swapping p1 and p2 swaps the fingers (and a finger-2 hit becomes a finger-1 hit).
- ``check`` is ``check_batch`` for one grasp, with the width in metres in its reason.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import assume, given  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from grasp_cell.config import SafetyConfig  # noqa: E402
from grasp_cell.grasping import safety  # noqa: E402

CFG = SafetyConfig()
M_PER_PX = 0.0005
point = st.tuples(st.floats(60.0, 260.0), st.floats(60.0, 200.0))


@given(point, point)
def test_footprints_sit_outside_each_point_across_the_line(p1, p2):
    assume(math.dist(p1, p2) > 2.0)
    fp = safety.finger_footprints(p1, p2, M_PER_PX, CFG)
    assert fp.shape == (1, 2, CFG.samples_along * CFG.samples_across, 2)
    p1, p2 = np.array(p1), np.array(p2)
    u = (p2 - p1) / np.linalg.norm(p2 - p1)
    v = np.array([-u[1], u[0]])
    mid = (p1 + p2) / 2
    half = np.linalg.norm(p2 - p1) / 2
    start = half + CFG.contact_margin_m / M_PER_PX
    end = max(CFG.opening_m / M_PER_PX / 2 + CFG.finger_thickness_m / M_PER_PX, start)
    for f, sign in ((0, -1.0), (1, 1.0)):  # finger 1 beyond p1, finger 2 beyond p2
        along = (fp[0, f] - mid) @ u * sign
        across = (fp[0, f] - mid) @ v
        assert along.min() == pytest.approx(start) and along.max() == pytest.approx(end)
        assert across.min() == pytest.approx(-CFG.finger_width_m / M_PER_PX / 2)
        assert across.max() == pytest.approx(CFG.finger_width_m / M_PER_PX / 2)
    swapped = safety.finger_footprints(p2, p1, M_PER_PX, CFG)
    np.testing.assert_allclose(np.sort(swapped[0, 0], axis=0), np.sort(fp[0, 1], axis=0), atol=1e-9)


@given(point, point, st.tuples(st.integers(80, 240), st.integers(70, 190), st.integers(3, 30), st.integers(3, 30)))
def test_check_is_check_batch_and_swapping_swaps_the_finger(p1, p2, rect):
    assume(math.dist(p1, p2) > 2.0)
    x, y, w, h = rect
    mask = np.zeros((260, 320), bool)
    mask[y:y + h, x:x + w] = True
    code = int(safety.check_batch(mask, p1, p2, M_PER_PX, CFG)[0])
    res = safety.check(mask, p1, p2, M_PER_PX, CFG)
    assert res.ok is (code == safety.OK)
    assert res.reason.startswith(safety.REASONS[code])
    width = math.dist(p1, p2) * M_PER_PX
    assert (code == safety.TOO_WIDE) == (width > CFG.opening_m)
    if code == safety.TOO_WIDE:
        assert res.reason == f"{safety.REASONS[code]}: {width:.4f} m > opening_m {CFG.opening_m:.4f} m"
    back = int(safety.check_batch(mask, p2, p1, M_PER_PX, CFG)[0])
    swap = {safety.OK: safety.OK, safety.TOO_WIDE: safety.TOO_WIDE}
    if code in swap:
        assert back == code
    else:  # a finger hit: the same finger block, now called the other one (unless both hit)
        assert back in (safety.FINGER1_HITS, safety.FINGER2_HITS)
        fp = safety.finger_footprints(p1, p2, M_PER_PX, CFG)[0]
        hits = [bool(mask[np.clip(np.rint(f[:, 1]).astype(int), 0, 259), np.clip(np.rint(f[:, 0]).astype(int), 0, 319)].any()) for f in fp]
        assert code == (safety.FINGER1_HITS if hits[0] else safety.FINGER2_HITS)
        assert back == (safety.FINGER1_HITS if hits[1] else safety.FINGER2_HITS)


def test_width_exactly_at_the_opening_is_allowed():
    mask = np.zeros((100, 400), bool)
    px = CFG.opening_m / M_PER_PX
    assert safety.check_batch(mask, (10.0, 50.0), (10.0 + px, 50.0), M_PER_PX, CFG)[0] == safety.OK
    assert safety.check_batch(mask, (10.0, 50.0), (10.0 + px * 1.001, 50.0), M_PER_PX, CFG)[0] == safety.TOO_WIDE


def test_too_wide_names_the_width_and_a_batch_is_its_grasps():
    mask = np.zeros((100, 400), bool)
    px = 1.5 * CFG.opening_m / M_PER_PX
    res = safety.check(mask, (10.0, 50.0), (10.0 + px, 50.0), M_PER_PX, CFG)
    assert res.ok is False
    assert res.reason == (f"{safety.REASONS[safety.TOO_WIDE]}: {1.5 * CFG.opening_m:.4f} m > "
                          f"opening_m {CFG.opening_m:.4f} m")
    # a batch gives each grasp's own code (and footprints)
    mask[40:60, 150:250] = True
    rng = np.random.default_rng(3)
    p1 = rng.uniform([120, 20], [280, 80], (12, 2))
    p2 = p1 + rng.uniform(-60, 60, (12, 2))
    codes = safety.check_batch(mask, p1, p2, M_PER_PX, CFG)
    assert len(set(codes.tolist())) >= 2
    fp = safety.finger_footprints(p1, p2, M_PER_PX, CFG)
    for k in range(12):
        assert codes[k] == safety.check_batch(mask, p1[k], p2[k], M_PER_PX, CFG)[0]
        np.testing.assert_array_equal(fp[k], safety.finger_footprints(p1[k], p2[k], M_PER_PX, CFG)[0])
