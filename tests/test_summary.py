"""An experiment's figures and Table 2 as a reader sees them (grasp_cell.experiments.summary)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from grasp_cell.experiments import summary as S
from grasp_cell.experiments.registry import experiment_config
from grasp_cell.grasping.learner.memory import Memory

GOLDEN = Path(__file__).parent / "fixtures" / "golden"


def test_figures_keep_their_text_inside_and_the_legend_off_the_data(tmp_path, monkeypatch):
    """Figures 13/14: nothing clipped, the legend (over the baseline line before) below the axes,
    whole numbers of trials on the x axis."""
    from _figure_checks import capture, clipped_texts, legends_over_axes, non_integer_ticks

    figs = capture(monkeypatch, S)
    summary = json.loads((GOLDEN / "mech_exp1" / "summary.json").read_text(encoding="utf-8"))
    paths = S.plot_figures(summary, experiment_config("1", "mechanical"), tmp_path)
    assert [p.name for p in paths] == ["grades.png", "success_examples.png"] and len(figs) == 2
    for fig in figs:
        assert clipped_texts(fig) == []
        assert legends_over_axes(fig) == []
        assert non_integer_ticks(fig) == []
        labels = [t.get_text() for leg in fig.legends for t in leg.get_texts()]
        assert "heuristic baseline" in labels and "session 1" in labels


def test_table2_sd_is_the_sample_sd(tmp_path):
    """One convention everywhere: the sample SD (n - 1), as claims.md's CIs use; stated in the table."""
    mem = Memory.load(GOLDEN / "mech_exp1" / "memory.json")
    finals = [mem, Memory.load(GOLDEN / "mech_exp2" / "memory.json")]
    rows = S.write_table2(finals, tmp_path)
    lows = [S._ranges_paper_units(m)["a1"][0] for m in finals]
    assert rows[0]["min_sd"] == pytest.approx(np.std(lows, ddof=1))
    assert rows[0]["min_sd"] != pytest.approx(np.std(lows))
    assert S.SD_LABEL in (tmp_path / "table2.md").read_text(encoding="utf-8")
    assert S.sample_sd([3.0]) == 0.0


def test_session_rows_get_their_ci():
    rows = [{"seed_index": k, "kind": S.KIND_LEARN, "session": 0, "iteration": i, "position": 0,
             "grade": 50.0 + 10 * k + i, "n_examples": 1} for k in range(3) for i in range(6)]
    (last5,) = S.session_last5(rows, 1, 3, 80.0)
    mean, half = last5["average"]
    assert mean == pytest.approx(np.mean([50 + 10 * k + 3 for k in range(3)]))
    assert half == pytest.approx(S.ci95([53.0, 63.0, 73.0])[1]) and half > 0
