"""Appendix B safety checks: will the open gripper reach the two grasping points unharmed?

1. Width: |p2 - p1| must not exceed the gripper's opening.
2. Footprint: each finger, a ``finger_width`` (across the grasping line) by ``finger_thickness``
   (along it) block, sweeps from its open position (inner face ``opening/2`` from the grasp's
   midpoint) in to its contact point. That swept rectangle, projected into the image and started
   ``contact_margin`` outside the contact, must not meet the silhouette (Figure 20).

Dimensions are configured in metres (:class:`~grasp_cell.config.SafetyConfig`) and turned into
pixels with the image scale ``m_per_px``. The footprint is tested on a grid of
``samples_along`` x ``samples_across`` points per finger, vectorised over grasps.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import cast

import numpy as np

from grasp_cell.config import SafetyConfig

#: Reason codes of :func:`check_batch`; :data:`REASONS` gives their text.
OK, TOO_WIDE, FINGER1_HITS, FINGER2_HITS = 0, 1, 2, 3
REASONS = {
    OK: "",
    TOO_WIDE: "grasp width exceeds the gripper opening",
    FINGER1_HITS: "finger at p1 sweeps through the object",
    FINGER2_HITS: "finger at p2 sweeps through the object",
}


@dataclass(frozen=True)
class SafetyResult:
    """Outcome of the checks; ``reason`` is empty when ``ok``."""

    ok: bool
    reason: str = ""


def finger_footprints(
    p1: np.ndarray, p2: np.ndarray, m_per_px: float, config: SafetyConfig = SafetyConfig()
) -> np.ndarray:
    """Sample points (n, 2 fingers, samples_along*samples_across, 2) [px] of the swept blocks."""
    p1 = np.atleast_2d(np.asarray(p1, float))
    p2 = np.atleast_2d(np.asarray(p2, float))
    mid = (p1 + p2) / 2
    line = p2 - p1
    half = np.hypot(line[:, 0], line[:, 1]) / 2
    u = line / np.maximum(2 * half, 1e-12)[:, None]
    v = np.stack([-u[:, 1], u[:, 0]], axis=1)
    opening = config.opening_m / m_per_px
    start = half + config.contact_margin_m / m_per_px  # from the midpoint, outward
    end = np.maximum(opening / 2 + config.finger_thickness_m / m_per_px, start)
    fa = np.linspace(0.0, 1.0, config.samples_along)
    fc = np.linspace(-0.5, 0.5, config.samples_across) * config.finger_width_m / m_per_px
    along = start[:, None] + (end - start)[:, None] * fa[None, :]  # (n, A)
    out = np.empty((len(p1), 2, len(fa) * len(fc), 2))
    for f, sign in enumerate((-1.0, 1.0)):  # finger 1 sits on the p1 side: -u from the midpoint
        pts = (mid[:, None, None, :]
               + sign * along[:, :, None, None] * u[:, None, None, :]
               + fc[None, None, :, None] * v[:, None, None, :])
        out[:, f] = pts.reshape(len(p1), -1, 2)
    return out


def check_batch(
    mask: np.ndarray, p1: np.ndarray, p2: np.ndarray, m_per_px: float,
    config: SafetyConfig = SafetyConfig(),
) -> np.ndarray:
    """Reason code per grasp ((n,) int: OK, TOO_WIDE, FINGER1_HITS, FINGER2_HITS)."""
    p1 = np.atleast_2d(np.asarray(p1, float))
    p2 = np.atleast_2d(np.asarray(p2, float))
    width_m = np.hypot(*(p2 - p1).T) * m_per_px
    codes = np.where(width_m > config.opening_m, TOO_WIDE, OK)
    pts = finger_footprints(p1, p2, m_per_px, config)
    h, w = mask.shape
    cols = np.rint(pts[..., 0]).astype(np.intp)
    rows = np.rint(pts[..., 1]).astype(np.intp)
    inside = (rows >= 0) & (rows < h) & (cols >= 0) & (cols < w)
    hit = np.zeros(rows.shape, bool)
    hit[inside] = mask[rows[inside], cols[inside]]
    hit_any = cast(np.ndarray, hit.any(axis=2))  # (n, 2)
    codes = np.where((codes == OK) & hit_any[:, 0], FINGER1_HITS, codes)
    codes = np.where((codes == OK) & hit_any[:, 1], FINGER2_HITS, codes)
    return codes


def check(
    mask: np.ndarray, p1: np.ndarray, p2: np.ndarray, m_per_px: float,
    config: SafetyConfig = SafetyConfig(),
) -> SafetyResult:
    """Both checks for one grasp (points (x, y) [px]); a failure names its reason and values."""
    code = int(check_batch(mask, p1, p2, m_per_px, config)[0])
    if code == OK:
        return SafetyResult(True)
    if code == TOO_WIDE:
        width = float(np.hypot(*(np.asarray(p2, float) - p1))) * m_per_px
        detail = f"{width:.4f} m > opening_m {config.opening_m:.4f} m"
        return SafetyResult(False, f"{REASONS[code]}: {detail}")
    return SafetyResult(False, REASONS[code])
