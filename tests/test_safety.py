"""Appendix B safety checks."""

import numpy as np
import pytest

from grasp_cell.config import SafetyConfig
from grasp_cell.grasping import safety

M_PER_PX = 0.0005  # 2 px per mm


def bar_mask(width_px=60):
    mask = np.zeros((240, 320), bool)
    mask[120 - width_px // 2:120 + width_px // 2, 60:260] = True
    return mask


def test_safe_grasp_across_a_bar():
    mask = bar_mask(60)
    res = safety.check(mask, (160, 90), (160, 149), M_PER_PX)
    assert res.ok and res.reason == ""


def test_too_wide_names_values():
    cfg = SafetyConfig(opening_m=0.02)  # 40 px < 60 px bar
    res = safety.check(bar_mask(60), (160, 90), (160, 149), M_PER_PX, cfg)
    assert not res.ok and "opening" in res.reason and "0.0200" in res.reason


def test_finger_sweeping_through_a_protrusion():
    mask = bar_mask(60)
    mask[60:90, 163:175] = True  # a knob above the bar, just beside p1's finger path
    res = safety.check(mask, (160, 90), (160, 149), M_PER_PX)
    assert not res.ok and "p1" in res.reason
    # Without the knob (or with a narrow finger that misses it) the grasp is safe.
    narrow = SafetyConfig(finger_width_m=0.002)
    assert safety.check(mask, (160, 90), (160, 149), M_PER_PX, narrow).ok


def test_grasp_along_the_bar_hits_with_both_fingers_inside():
    """Two points on the same side: the fingers' sweep crosses the object."""
    mask = bar_mask(60)
    codes = safety.check_batch(mask, np.array([[100, 90]]), np.array([[200, 90]]), M_PER_PX,
                               SafetyConfig(opening_m=0.2))
    assert codes[0] in (safety.FINGER1_HITS, safety.FINGER2_HITS)


def test_footprint_geometry():
    cfg = SafetyConfig()
    pts = safety.finger_footprints(np.array([160, 90]), np.array([160, 150]), M_PER_PX, cfg)[0]
    opening_px = cfg.opening_m / M_PER_PX
    # finger 1 lies above p1 (smaller y), from margin outside it to opening/2 + thickness
    y1 = pts[0][:, 1]
    assert y1.max() == pytest.approx(90 - cfg.contact_margin_m / M_PER_PX)
    assert y1.min() == pytest.approx(120 - opening_px / 2 - cfg.finger_thickness_m / M_PER_PX)
    x = pts[0][:, 0]
    assert x.max() - x.min() == pytest.approx(cfg.finger_width_m / M_PER_PX)
    assert pts[1][:, 1].min() > 150
