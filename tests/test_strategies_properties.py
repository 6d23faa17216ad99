"""Property tests of Figure 8's locating (grasp_cell.grasping.strategies, hypothesis).

- Every s3/s4/s5 draw is reproduced by locating its own (f1, f2, side): p1 from the axis, p2 by
  the ray at f2 from p1's normal; f2 is its mean plus sigma times the second normal draw.
- The cell's s5 (whole-length spread) is what ``get_strategy("s5", sigma_length=...)`` gives.
- A ray from outside the object reaches nothing; from inside, the point it reaches is on the ray.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import given  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from grasp_cell import vision  # noqa: E402
from grasp_cell.config import StrategyConfig  # noqa: E402
from grasp_cell.grasping import strategies as S  # noqa: E402


def _ellipse_silhouette() -> vision.Silhouette:
    yy, xx = np.mgrid[0:240, 0:320]
    t = math.radians(25)
    u = (xx - 160.3) * math.cos(t) + (yy - 118.6) * math.sin(t)
    v = -(xx - 160.3) * math.sin(t) + (yy - 118.6) * math.cos(t)
    egg = (u / np.where(u > 0, 90.0, 60.0)) ** 2 + (v / 38.0) ** 2 <= 1.0  # lopsided: h1 < h2
    return vision.analyse(np.where(egg, 200, 0).astype(np.uint8))


SIL = _ellipse_silhouette()


@given(st.sampled_from(["s3", "s4", "s5"]), st.sampled_from(["+Y", "-Y", "random"]), st.integers(0, 2**32 - 1))
def test_a_draw_is_located_by_its_own_parameters(name, p1_side, seed):
    strat = S.get_strategy(name, StrategyConfig(p1_side=p1_side))
    g = strat.draw(SIL, np.random.default_rng(seed))
    if isinstance(g, S.Failure):
        assert g.reason
        return
    assert isinstance(g.i1, int) and isinstance(g.i2, int) and g.i1 != g.i2
    assert g.side in (1, -1)
    assert S.find_p1(SIL, g.f1, g.side) == g.i1
    assert S.find_p2(SIL, g.i1, g.f2) == g.i2
    assert S.locate(SIL, g.f1, g.f2, g.side) == g
    # the three draws: side, f1 ~ N(0, sigma1), z ~ N(0, 1); f2 = mean + sigma2 z
    rng = np.random.default_rng(seed)
    p1_side = strat.config.p1_side
    side = (1 if rng.random() < 0.5 else -1) if p1_side == "random" else (1 if p1_side == "+Y" else -1)
    f1 = rng.normal(0.0, strat.f1_sigma(SIL))
    z = rng.normal()
    assert (g.side, g.f1) == (side, pytest.approx(f1))
    assert g.f2 == pytest.approx(strat.f2_mean(SIL, g.i1) + strat.f2_sigma * z)


def test_the_cell_s5_is_chosen_by_its_spread():
    cell = S.get_strategy("s5", StrategyConfig(), sigma_length=0.3)
    assert isinstance(cell, S.CellS5) and cell.f1_sigma(SIL) == pytest.approx(0.3 * (SIL.h1 + SIL.h2))
    assert not isinstance(S.get_strategy("s5"), S.CellS5)
    assert not isinstance(S.get_strategy("s4", sigma_length=0.3), S.CellS5)


@given(st.floats(0.0, 319.0), st.floats(0.0, 239.0), st.floats(-math.pi, math.pi))
def test_rays_start_inside_and_end_on_the_ray(x, y, angle):
    d = np.array([math.cos(angle), math.sin(angle)])
    i = vision.ray_to_boundary(SIL, (x, y), d)
    if not SIL.mask[int(round(y)), int(round(x))]:
        assert i is None
        return
    if i is None:
        return
    p = SIL.boundary[i].astype(float) - (x, y)
    assert p @ d >= -1.0  # ahead of the start
    assert abs(p[0] * d[1] - p[1] * d[0]) <= 1.0  # within a pixel of the ray's line


def test_failures_name_the_step_and_choose_stops_after_max_tries():
    # (lines the coverage run found unreached) f1 beyond the object: t1 outside, at every try
    assert "outside the silhouette" in S.locate(SIL, 10 * SIL.h2, 0.0).reason
    # from p1 straight out of the object (half a turn from the internal normal): nothing reached
    i1 = S.find_p1(SIL, 0.0, 1)
    out = S.locate(SIL, 0.0, math.pi, 1)
    assert isinstance(out, S.Failure) and out.reason.startswith("no boundary reached from p1 at f2 = 180.0 deg")
    assert S.find_p2(SIL, i1, math.pi) == out
    far = S.get_strategy("s3", StrategyConfig(s3_f1_sigma_h1=1e6, max_tries=4))
    calls = []
    draw = far.draw
    far.draw = lambda sil, rng: calls.append(1) or draw(sil, rng)
    res = far.choose(SIL, np.random.default_rng(0))
    assert isinstance(res, S.Failure) and len(calls) == 4
    assert isinstance(S.get_strategy("s3").choose(SIL, np.random.default_rng(0)), S.Grasp)
