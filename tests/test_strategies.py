"""Strategy distributions by seeded sample statistics; locating grasps from (f1, f2)."""

import cv2
import numpy as np
import pytest
from scipy import stats

from grasp_cell import vision
from grasp_cell.config import StrategyConfig
from grasp_cell.errors import ConfigError
from grasp_cell.grasping import features as F
from grasp_cell.grasping import strategies as S


@pytest.fixture(scope="module")
def bar():
    """A long bar, tilted 20 deg, so axis-strategy draws rarely fall off the ends."""
    img = np.full((260, 360), 30, np.uint8)
    box = cv2.boxPoints(((180, 130), (260, 70), 20.0))
    cv2.fillPoly(img, [np.round(box).astype(np.int32)], 200)
    return vision.analyse(img)


@pytest.fixture(scope="module")
def disc():
    img = np.full((200, 200), 30, np.uint8)
    cv2.circle(img, (100, 100), 60, 200, -1)
    return vision.analyse(img)


def draws(strategy, sil, n, seed=0):
    rng = np.random.default_rng(seed)
    out = [strategy.choose(sil, rng) for _ in range(n)]
    assert all(isinstance(g, S.Grasp) for g in out)
    return out


def test_locate_on_centre_and_side(bar):
    g = S.locate(bar, 0.0, 0.0)
    assert isinstance(g, S.Grasp) and g.side == 1
    p1, p2 = bar.boundary[g.i1], bar.boundary[g.i2]
    y = S.perpendicular(bar.axis)
    assert (p1 - bar.center) @ y > 30 and (p2 - bar.center) @ y < -30  # p1 on +Y
    f = F.features(bar, g.i1, g.i2)
    assert abs(f["a1"]) < 0.05 and abs(f["d9"]) < 0.03
    g2 = S.locate(bar, 40.0, 0.2, side=-1)
    assert (bar.boundary[g2.i1] - bar.center) @ y < 0
    assert F.features(bar, g2.i1, g2.i2)["a1"] == pytest.approx(0.2, abs=0.05)  # f2 = a1
    assert (bar.boundary[g2.i1] - bar.center) @ bar.axis == pytest.approx(40, abs=1.5)


def test_locate_failure_reasons(bar):
    far = S.locate(bar, 500.0, 0.0)
    assert isinstance(far, S.Failure) and "outside the silhouette" in far.reason


def test_s1_uniform_on_boundary(disc):
    gs = draws(S.S1(), disc, 400)
    idx = np.array([[g.i1, g.i2] for g in gs]).ravel() / len(disc.boundary)
    assert stats.kstest(idx, "uniform").pvalue > 0.01
    assert all(g.i1 != g.i2 for g in gs)


def test_s2_f2_gaussian(disc):
    cfg = StrategyConfig()
    f2 = np.array([g.f2 for g in draws(S.S2(cfg), disc, 400)])
    assert stats.kstest(f2 / cfg.s2_f2_sigma, "norm").pvalue > 0.01


def test_s3_s4_spreads(bar):
    # Narrow enough that draws rarely leave the bar: accepted draws are then untruncated.
    cfg = StrategyConfig(s3_f1_sigma_h1=0.3, s4_f1_sigma_h1=0.2)
    for cls, k1, s2 in ((S.S3, cfg.s3_f1_sigma_h1, cfg.s3_f2_sigma),
                        (S.S4, cfg.s4_f1_sigma_h1, cfg.s4_f2_sigma)):
        gs = draws(cls(cfg), bar, 400)
        f1 = np.array([g.f1 for g in gs])
        f2 = np.array([g.f2 for g in gs])
        assert abs(f1.mean()) < 4 * k1 * bar.h1 / 20
        assert f1.std() == pytest.approx(k1 * bar.h1, rel=0.15)
        assert abs(f2.mean()) < 4 * s2 / 20 and f2.std() == pytest.approx(s2, rel=0.15)


def test_wide_f1_is_redrawn_inside_the_object(bar):
    gs = draws(S.S3(StrategyConfig(s3_f1_sigma_h1=1.5)), bar, 200)
    f1 = np.array([g.f1 for g in gs])
    assert f1.min() > -bar.h1 and f1.max() < bar.h2
    assert f1.std() < 1.5 * bar.h1 * 0.8  # truncated by the redraws


def test_s5_shifts_toward_the_centre(bar):
    cfg = StrategyConfig()
    gs = draws(S.S5(cfg), bar, 400)
    a3 = np.array([S.angle_to_center(bar, g.i1) for g in gs])
    f2 = np.array([g.f2 for g in gs])
    shift = np.clip(cfg.s5_bias * a3, -cfg.s5_bias_max, cfg.s5_bias_max)
    resid = f2 - shift
    assert abs(resid.mean()) < 4 * cfg.s5_f2_sigma / 20
    assert resid.std() == pytest.approx(cfg.s5_f2_sigma, rel=0.15)
    # The shift points toward the centre: f2 correlates with a3.
    assert np.corrcoef(a3, f2)[0, 1] > 0.2


def test_same_seed_same_grasps(bar):
    for name in S.STRATEGIES:
        a = draws(S.get_strategy(name), bar, 30, seed=5)
        b = draws(S.get_strategy(name), bar, 30, seed=5)
        ta = np.array([(g.i1, g.i2, g.f1, g.f2, g.side) for g in a])
        tb = np.array([(g.i1, g.i2, g.f1, g.f2, g.side) for g in b])
        np.testing.assert_array_equal(ta, tb)


def test_bad_names():
    with pytest.raises(ConfigError, match="s6"):
        S.get_strategy("s6")
    with pytest.raises(ConfigError, match="p1_side"):
        S.S3(StrategyConfig(p1_side="left"))
