"""Random generalized cones and their synthetic top images."""

import numpy as np
import pytest

from grasp_cell import vision
from grasp_cell.config import ConeConfig, MechanicsConfig
from grasp_cell.study import cones, mechanics


def test_seeded_and_deterministic():
    a = cones.random_cones(5, np.random.default_rng(7))
    b = cones.random_cones(5, np.random.default_rng(7))
    c = cones.random_cones(5, np.random.default_rng(8))
    assert all(np.array_equal(x.image, y.image) for x, y in zip(a, b))
    assert not np.array_equal(a[0].image, c[0].image)


def test_within_config_and_image():
    cfg = ConeConfig()
    for cone in cones.random_cones(10, np.random.default_rng(1), cfg):
        assert cfg.length_px[0] <= cone.length_px <= cfg.length_px[1]
        assert cone.radius.min() >= cfg.radius_px[0] - 1e-9
        assert cone.radius.max() <= cfg.radius_px[1] + 1e-9
        h, w = cfg.image_shape
        out = cone.outline()
        assert out.min() >= 0 and out[:, 0].max() <= w - 1 and out[:, 1].max() <= h - 1
        assert set(np.unique(cone.image)) == {cfg.background_grey, cfg.object_grey}


def test_vision_recovers_the_cone():
    for cone in cones.random_cones(4, np.random.default_rng(2)):
        sil = vision.analyse(cone.image)
        x, y = cone.outline().T
        area = 0.5 * abs(float(x @ np.roll(y, -1) - y @ np.roll(x, -1)))  # shoelace
        assert sil.area_px == pytest.approx(area, rel=0.03)
        # The main axis is the cone's axis (up to direction).
        assert abs(sil.axis @ cone.direction) > 0.97
        # The solid rebuilt from the silhouette matches the true one.
        unit = MechanicsConfig(density_kg_m3=1.0)
        props = mechanics.mass_properties(sil.mask, sil.center, sil.axis, 1.0, unit)
        assert props.volume_m3 == pytest.approx(cone.volume_px3(), rel=0.05)
        assert np.hypot(*(props.com_xy - cone.com_xy())) < 2.0


def test_figure3_png(tmp_path):
    path = cones.figure3(cones.random_cones(4, np.random.default_rng(0)), tmp_path / "f.png", 2)
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
