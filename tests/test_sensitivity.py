"""The claims at every point of a sweep (grasp_cell.report.sensitivity), on a mechanical sweep of
a learning parameter: the same claims as claims.md computes from each point's folder."""

from __future__ import annotations

from dataclasses import replace

import pytest

from grasp_cell.config import StudyConfig
from grasp_cell.errors import ConfigError
from grasp_cell.experiments import sweep as S
from grasp_cell.experiments.registry import experiment_config
from grasp_cell.experiments.results import read_trials
from grasp_cell.experiments.spec import Execution, RunSpec
from grasp_cell.report import claims as K
from grasp_cell.report import sensitivity as SE

STUDY = StudyConfig(objects=3, grasps_per_object=20)


@pytest.fixture(scope="module")
def swept(tmp_path_factory):
    out = tmp_path_factory.mktemp("sweep")
    exp = replace(experiment_config("2", "mechanical", object_indices=(0, 4, 9)), iterations=(4,),
                  baseline_iterations=1)
    S.run_sweep(RunSpec(exp, world="mechanical", seeds=2), [("learning.store_grade", (90.0, 99.0))], out,
                execution=Execution(progress=False))
    return out


def test_every_point_has_the_claims_of_its_folder(swept):
    res = SE.write_sensitivity(swept, study_config=STUDY)
    assert res.points == [{"learning.store_grade": 90.0}, {"learning.store_grade": 99.0}]
    assert [c.what for c in res.claims[0]] == [c.what for c in res.claims[1]]
    folder = swept / "point01"
    rows = read_trials(folder / "trials.csv")
    direct = K.experiment_claims(folder, "2") + SE._s5_in_the_cell(rows, 80.0) + K._table2_claims(folder, rows)
    assert [c.where for c in direct][2:4] == ["Table 1 (s5 graded by the cell)"] * 2
    for mine, theirs in zip(res.claims[1], direct):
        assert (mine.what, mine.mean, mine.ci, mine.verdict) == (theirs.what, theirs.mean, theirs.ci, theirs.verdict)
    stored = [next(c for c in pc if c.what.startswith("stored examples")) for pc in res.claims]
    assert stored[0].mean >= stored[1].mean  # a lower storage grade stores at least as many
    md = (swept / "sensitivity.md").read_text()
    assert "| Section 4.2: stored examples at the end of Experiment 2 | 52 | ± 13 |" in md
    assert "point 1: learning.store_grade=99" in md and "nearest the paper" in md
    assert (swept / "sensitivity.png").stat().st_size > 0


def test_nearest_the_paper_is_the_point_closest_to_it():
    a = [K.Claim("S", "n", 52.0, 30.0, 2.0, 3, kind="count")]
    b = [K.Claim("S", "n", 52.0, 50.0, 2.0, 3, kind="count")]
    md = SE.sensitivity_markdown(SE.SensitivityResult([{"x": 1.0}, {"x": 2.0}], [a, b]))
    assert md.splitlines()[2].endswith("| 50 ± 2 (agrees) | 1 |")
    assert "point 0: 0 agree, 1 differ; point 1: 1 agree, 0 differ" in md


def test_a_folder_that_is_no_sweep_is_one_error(tmp_path):
    with pytest.raises(ConfigError, match="no sweep.json"):
        SE.sweep_claims(tmp_path)


def test_table_1s_s5_row_in_the_cell_is_the_baseline_trials():
    rows = [{"kind": "baseline", "seed_index": k, "grade": g} for k, gs in enumerate([[100, 60], [80, 79]]) for g in gs]
    rows.append({"kind": "learn", "seed_index": 0, "grade": 0.0})
    grade, good = SE._s5_in_the_cell(rows, 80.0)
    assert grade.mean == pytest.approx(79.75) and grade.paper == 70 and grade.n == 2
    assert good.mean == pytest.approx(50.0) and good.paper == 57


def test_the_study_over_the_cells_constants_runs_each_setting_and_resumes(tmp_path):
    """``run_sensitivity`` on the cell at a smoke test's sizes: today's run and a sweep of the pad
    softness; a softer pad changes the trials (the constant reaches the cell), a rerun runs none."""
    exp = SE.quick_experiments(["2"])
    exp = {"2": replace(exp["2"], objects=exp["2"].objects[:2], iterations=(2,), baseline_iterations=1)}
    const = (SE.Constant("gripper.pad_solref", (0.03,), "test"),)
    res = SE.run_sensitivity(tmp_path, seeds=2, experiments=exp, constants=const,
                             execution=Execution(workers=1, progress=False), study_config=STUDY)
    assert res.settings == [("today", None), ("gripper.pad_solref", 0.03)]
    assert res.today["gripper.pad_solref"] == pytest.approx(0.004)
    today = read_trials(tmp_path / "exp2" / "today" / "trials.csv")
    soft = read_trials(tmp_path / "exp2" / "gripper.pad_solref" / "point00" / "trials.csv")
    assert [r["trial_seed"] for r in today] == [r["trial_seed"] for r in soft]
    assert [r["grade"] for r in today] != [r["grade"] for r in soft]
    assert [c.what for c in res.claims["2"][0]] == [c.what for c in res.claims["2"][1]]
    md = (tmp_path / "sensitivity.md").read_text()
    assert "pad_solref 0.03 (today 0.004)" in md and "## Verdicts" in md
    assert (tmp_path / "sensitivity.png").stat().st_size > 10_000
    v = SE.study_verdicts(res)
    assert len(v["claims"]) == len(res.claims["2"][0]) and [s["setting"] for s in v["settings"]] == [
        "pad_solref 0.03 (today 0.004)"]
    before = (tmp_path / "exp2" / "today" / "trials.csv").read_bytes()
    again = SE.run_sensitivity(tmp_path, seeds=2, experiments=exp, constants=const,
                               execution=Execution(workers=1, progress=False), study_config=STUDY)
    assert (tmp_path / "exp2" / "today" / "trials.csv").read_bytes() == before
    assert [[c.mean for c in pc] for pc in again.claims["2"]] == [[c.mean for c in pc] for pc in res.claims["2"]]
    with pytest.raises(ConfigError, match="another sensitivity study"):
        SE.run_sensitivity(tmp_path, seeds=3, experiments=exp, constants=const, study_config=STUDY)
