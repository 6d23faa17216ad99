"""Experiments under realism profiles side by side (grasp_cell.report.realism_runs): per-seed
gains and slopes, paired differences, section 4.2's claims rows, on synthetic trial rows."""

from __future__ import annotations

import pytest

from grasp_cell.report import realism_runs as rr


def _rows(slope: float, base: float, seeds: int = 3, its: int = 5, objs: int = 2) -> list[dict]:
    rows = []
    for k in range(seeds):
        for it in range(its):
            for o in range(objs):
                rows.append({"seed_index": k, "kind": "learn", "session": 0, "iteration": it,
                             "object": f"o{o}", "grade": 60.0 + slope * it + k,
                             "path": "stored" if o else "heuristic"})
        for o in range(objs):
            rows.append({"seed_index": k, "kind": "baseline", "session": 0, "iteration": 0,
                         "object": f"o{o}", "grade": base + k})
    return rows


def test_per_seed_gain_and_slope() -> None:
    s = rr.per_seed(_rows(slope=5.0, base=50.0))
    assert sorted(s) == [0, 1, 2]
    assert s[0]["slope"] == pytest.approx(5.0)
    assert s[1]["grade_gain"] == pytest.approx(70.0 - 50.0)  # the last five = all five iterations
    assert s[0]["success_gain"] == pytest.approx(20.0)  # the last iteration (80) succeeds: 1 in 5
    assert s[2]["curve"] == pytest.approx([62.0, 67.0, 72.0, 77.0, 82.0])
    assert s[0]["stored_first"] == pytest.approx(50.0)  # one object of two re-used a stored grasp


def test_an_incomplete_seed_is_left_out() -> None:
    rows = [r for r in _rows(2.0, 50.0) if not (r["seed_index"] == 1 and r["kind"] == "baseline")]
    assert sorted(rr.per_seed(rows)) == [0, 2]


def test_claims_rows_against_targets_and_clean(monkeypatch: pytest.MonkeyPatch, tmp_path) -> None:
    data = {"clean": _rows(0.0, 50.0), "paper": _rows(5.0, 45.0)}
    monkeypatch.setattr(rr, "read_trials", lambda path: data[path.parent.name])
    res = rr.compare_profiles({"clean": tmp_path / "clean", "paper": tmp_path / "paper"})
    d = res["paired"]["paper - clean"]
    assert d["slope"]["mean"] == pytest.approx(5.0) and d["baseline"]["mean"] == pytest.approx(-5.0)
    claims = rr.realism_claims(res)
    assert [c.paper for c in claims] == [10.0, 20.0, 0.0]
    assert claims[0].mean == pytest.approx(70.0 - 45.0) and not claims[0].differs  # >= 10
    assert claims[2].mean == pytest.approx((70.0 - 45.0) - (60.0 - 50.0)) and claims[2].differs
    assert "slope" in claims[0].reason


def test_vision_part_writes_its_page_and_the_claims_rows(tmp_path) -> None:
    """reproduce's vision part: two Experiment 2 folders side by side, named relative to the
    reproduce folder in vision.json, and section 4.2's rows in claims.md from their trials."""
    import json
    import shutil
    from dataclasses import replace

    from _runs import run

    from grasp_cell.config import StudyConfig
    from grasp_cell.experiments.registry import experiment_config
    from grasp_cell.report import claims as K
    from grasp_cell.study.world import MechanicalWorld

    exp = replace(experiment_config("2", "mechanical", object_indices=(0, 1)), iterations=(3,), baseline_iterations=1)
    run(exp, MechanicalWorld, tmp_path / "experiment2", seeds=2, figures=False)
    shutil.copytree(tmp_path / "experiment2", tmp_path / "vision" / "experiment2-paper")  # the same trials
    runs = {"clean": tmp_path / "experiment2", "paper": tmp_path / "vision" / "experiment2-paper"}
    rr.write_vision(tmp_path / "vision", runs, "2 seeds, 2 objects")
    saved = json.loads((tmp_path / "vision" / "vision.json").read_text())
    assert saved["runs"] == {"clean": "experiment2", "paper": "vision/experiment2-paper"}
    page = (tmp_path / "vision" / "vision.md").read_text()
    assert "(2 seeds, 2 objects)" in page and "| paper - clean (paired) | 2 |" in page
    assert (tmp_path / "vision" / "vision.png").stat().st_size > 0
    rows = rr.vision_claims(tmp_path)
    assert [c.kind for c in rows] == ["grade", "share", "grade"]
    assert rows[2].mean == 0.0 and rows[2].ci == 0.0 and rows[2].verdict == K.AGREES  # same trials: no difference
    text = K.write_claims(tmp_path, study_seeds=1, study_config=StudyConfig(objects=2, grasps_per_object=10),
                          extra=rows)
    assert "| Section 4.2 (Experiment 2, realism paper) | grade gain under paper minus under clean" in text
    assert rr.vision_claims(tmp_path / "vision") == []  # no vision part there
    # the claims command adds them from the folder too
    from grasp_cell.cli import main

    assert main(["claims", str(tmp_path), "--study-seeds", "1"]) == 0
    assert "grade gain under paper minus under clean" in (tmp_path / "claims.md").read_text()
