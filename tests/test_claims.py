"""The paper's claims beside ours: when a claim differs, the measured reasons, and a claims
file from a tiny reproduce run at 10 seeds (the ``reproduce --seeds 10`` code path)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from _runs import run as run_kw

from grasp_cell.cli import main
from grasp_cell.config import ExperimentSizes, ReproduceConfig, StudyConfig
from grasp_cell.experiments.spec import Execution, RunSpec
from grasp_cell.report import claims as K
from grasp_cell.report import reproduce as R


def test_outside_ci_uses_the_ci_or_the_target():
    assert not K._claim("T", "x", 10.0, [9.0, 11.0]).outside_ci  # 10 inside 10 ± CI
    assert K._claim("T", "x", 20.0, [9.0, 11.0, 10.0]).outside_ci
    assert K._claim("T", "gain", 20.0, [18.0, 19.0], target=True).outside_ci
    assert not K._claim("T", "gain", 20.0, [25.0, 30.0], target=True).outside_ci
    nan = K._claim("T", "x", 1.0, [])
    assert nan.n == 0 and math.isnan(nan.mean) and not nan.differs and nan.verdict == K.INCONCLUSIVE


def _at(mean: float, ci: float, paper: float, kind: str, target: bool = False) -> str:
    return K.Claim("T", "x", paper, mean, ci, 5, target=target, kind=kind).verdict


def test_verdict_is_the_ci_against_the_margin():
    """Agrees: the CI inside paper ± margin; differs: the CI entirely outside; else inconclusive."""
    assert K.MARGINS["grade"].value == 5.0
    assert _at(71.0, 2.0, 70.0, "grade") == K.AGREES  # [69, 73] inside [65, 75]
    assert _at(73.4, 3.6, 70.0, "grade") == K.INCONCLUSIVE  # [69.8, 77] crosses 75
    assert _at(81.0, 0.5, 70.0, "grade") == K.DIFFERS  # [80.5, 81.5] above 75
    assert _at(58.0, 1.0, 70.0, "grade") == K.DIFFERS  # below 65
    assert _at(70.0, 6.0, 70.0, "grade") == K.INCONCLUSIVE  # centred, but wider than the margin
    # the edges belong to the margin (agrees), a hair beyond does not
    assert _at(72.0, 3.0, 70.0, "grade") == K.AGREES
    assert _at(72.0, 3.01, 70.0, "grade") == K.INCONCLUSIVE
    assert _at(77.0, 1.99, 70.0, "grade") == K.DIFFERS and _at(77.0, 2.0, 70.0, "grade") == K.INCONCLUSIVE
    # a statistically clear difference inside the margin agrees; outside_ci alone would call it different
    small = K.Claim("T", "x", 70.0, 73.0, 1.0, 10, kind="grade")
    assert small.outside_ci and small.verdict == K.AGREES and not small.differs
    # per kind: R^2 ± 0.05, shares ± 10 points, counts ± 25 % of the paper's count
    assert _at(0.739, 0.02, 0.82, "r2") == K.DIFFERS and _at(0.80, 0.02, 0.82, "r2") == K.AGREES
    assert _at(48.0, 5.0, 57.0, "share") == K.INCONCLUSIVE and _at(50.0, 2.0, 57.0, "share") == K.AGREES
    assert K.Claim("T", "n", 52.0, 27.2, 6.2, 5, kind="count").margin == pytest.approx(13.0)
    assert _at(27.2, 6.2, 52.0, "count") == K.DIFFERS and _at(45.0, 5.0, 52.0, "count") == K.AGREES
    # no margin (kind ""): agreement needs a CI of zero width; differs is outside_ci
    assert _at(10.0, 0.0, 10.0, "") == K.AGREES and _at(10.5, 1.0, 10.0, "") == K.INCONCLUSIVE
    assert _at(12.0, 1.0, 10.0, "") == K.DIFFERS


def test_verdict_of_a_target_is_one_sided():
    """">= target": agrees when the CI lies above target - margin, however high; differs when it
    lies entirely below it."""
    assert _at(18.7, 7.5, 20.0, "share", target=True) == K.AGREES  # 11.2 >= 10
    assert _at(90.0, 5.0, 20.0, "share", target=True) == K.AGREES
    assert _at(12.0, 5.0, 20.0, "share", target=True) == K.INCONCLUSIVE  # [7, 17] crosses 10
    assert _at(4.0, 5.0, 20.0, "share", target=True) == K.DIFFERS  # [-1, 9] below 10
    assert _at(9.0, 9.2, 0.0, "share", target=True) == K.AGREES  # [-0.2, 18.2] above -10


def test_every_claim_of_the_study_has_a_margin_of_its_kind():
    cs = K.study_claims(StudyConfig(objects=3, grasps_per_object=20), seeds=2)
    assert all(c.kind in K.MARGINS and c.margin > 0 for c in cs)
    assert {c.kind for c in cs} == {"grade", "share", "r2"}
    record = cs[0].record()
    assert record["margin"] == 5.0 and record["verdict"] == cs[0].verdict and "outside_ci" in record


def test_markdown_shows_margin_ci_and_verdict():
    cs = [K.Claim("Table 1", "s5 mean grade", 70.0, 73.4, 3.6, 5, kind="grade"),
          K.Claim("Section 4.2", "stored examples", 52.0, 27.2, 6.2, 5, kind="count"),
          K.Claim("Experiment 2", "success gain", 20.0, 18.7, 7.5, 5, target=True, kind="share")]
    rows = [r for r in K.claims_markdown(cs).splitlines() if r.startswith("| ") and "---" not in r]
    assert rows[0] == "| where | claim | paper | margin | ours (mean ± 95 % CI) | n | verdict |"
    assert rows[1] == "| Table 1 | s5 mean grade | 70 | ± 5 | 73.4 ± 3.6 | 5 | inconclusive |"
    assert rows[2] == "| Section 4.2 | stored examples | 52 | ± 13 (25 %) | 27.2 ± 6.2 | 5 | **differs** |"
    assert rows[3] == "| Experiment 2 | success gain | ≥ 20 | − 10 | 18.7 ± 7.5 | 5 | agrees |"
    md = K.claims_markdown(cs)
    assert "3 claims with an interval: 1 agree, 1 differ, 1 inconclusive." in md
    assert "without a measured reason yet: Section 4.2 stored examples." in md
    table = K.margins_markdown()
    assert all(f"| {k} |" in table for k in K.MARGINS if k) and "± 25 % of the paper's count" in table


def test_one_seed_has_no_interval_and_never_differs():
    one = K._claim("T", "x", 20.0, [9.0])
    short = K._claim("T", "gain", 20.0, [5.0], target=True)
    assert one.n == 1 and one.ci == 0.0 and not one.differs and not short.differs
    md = K.claims_markdown([one, short])
    rows = [line for line in md.splitlines() if line.startswith("| T |")]
    assert len(rows) == 2 and not any("±" in r for r in rows)
    assert md.count("– (one seed)") == 2 and "**yes**" not in md


@pytest.mark.parametrize("make, message", [
    (lambda d: d / "missing", "no such folder"),
    (lambda d: (d / "file.txt").write_text("x") and d / "file.txt", "not a folder"),
    (lambda d: d, "no experiment1/trials.csv or experiment2/trials.csv"),
    (lambda d: (d / "trials.csv").write_text("seed_index\n") and d, "one experiment's folder"),
])
def test_claims_of_a_folder_it_cannot_use_is_one_line_and_writes_nothing(tmp_path, capsys, make, message):
    target = make(tmp_path)
    before = sorted(tmp_path.rglob("*"))
    assert main(["claims", str(target)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err and str(target) in err
    assert sorted(tmp_path.rglob("*")) == before  # nothing created


def test_markdown_lists_reasons_only_for_differences():
    cs = [
        K.Claim("Table 4", "first R^2", 0.633, 0.2, 0.01, 3, reason="measured because"),
        K.Claim("Table 1", "s5", 70.0, 70.5, 2.0, 3, reason="not shown"),
        K.Claim("Table 2", "d9 max", 14.0, 50.0, 5.0, 3),
    ]
    md = K.claims_markdown(cs)
    assert "measured because" in md and "(inconclusive): not shown" in md
    assert "without a measured reason yet: Table 2 d9 max" in md


def test_study_claims_carry_the_table4_diagnosis():
    cs = K.study_claims(StudyConfig(objects=4, grasps_per_object=30), seeds=2)
    t4 = next(c for c in cs if c.where == "Table 4" and "first" in c.what)
    assert t4.n == 2 and 0.0 <= t4.mean <= 1.0 and "10-degree bins" in t4.reason
    assert {c.where for c in cs} == {"Table 1", "Table 4", "Table 5"}


TINY10 = ReproduceConfig(
    study_objects=4,
    study_grasps_per_object=20,
    experiments=(
        ("1", ExperimentSizes(iterations=(2,), baseline=1, objects=(0, 1))),
        ("2", ExperimentSizes(iterations=(2,), baseline=1, objects=(0, 5))),
    ),
)


def test_reproduce_ten_seeds_writes_comparison_ablation_and_claims(tmp_path):
    res = R.reproduce(tmp_path, spec=RunSpec(world="mechanical", seeds=10), execution=Execution(progress=False),
                      sizes=TINY10)
    report = res.report.read_text()
    for title in (
        "Comparison, Experiment 1",
        "Comparison, Experiment 2",
        "Ablation, Experiment 2",
        "The paper's claims beside ours",
    ):
        assert f"## {title}" in report
    claims = json.loads((tmp_path / "claims.json").read_text())
    assert {c["where"] for c in claims} >= {"Table 1", "Table 2", "Table 3", "Experiment 2"}
    assert all(c["n"] == 10 for c in claims if c["where"] in ("Table 1", "Table 2", "Experiment 2"))
    abl = json.loads((tmp_path / "comparison" / "experiment2" / "ablation" / "comparison.json").read_text())
    assert abl["seeds"] == 10 and len(abl["policies"]) == 5
    # the claims command rewrites the same file from the folder
    assert main(["claims", str(tmp_path), "--study-seeds", "2"]) == 0
    assert "2 seed(s)" in (tmp_path / "claims.md").read_text()


def test_experiment_gain_is_one_definition_in_summary_report_and_claims(tmp_path):
    """Regression: report.md pooled the sessions (35.2 ± 5.2), claims.md took the first session
    (30.8 ± 9.8), both labelled "last 5 iterations". One definition (GAIN_DEFINITION), stated."""
    from dataclasses import replace

    from grasp_cell.experiments.registry import experiment_config
    from grasp_cell.experiments.summary import GAIN_DEFINITION
    from grasp_cell.report.markdown import experiment_table
    from grasp_cell.study.world import MechanicalWorld

    exp = replace(experiment_config("1", "mechanical"), iterations=(6, 6), baseline_iterations=2)
    res = run_kw(exp, MechanicalWorld, tmp_path / "experiment1", seeds=2, progress=False, figures=False)
    grade, success = K.experiment_claims(tmp_path / "experiment1", "1")
    g = res.summary["gain_last5"]
    assert grade.n == success.n == 2 * 2  # seeds x sessions
    assert grade.mean == g["average"]["mean"] and grade.ci == g["average"]["ci95"]
    assert success.mean == g["success"]["mean"]
    assert "each session" in grade.what
    assert GAIN_DEFINITION in experiment_table(res.summary)
    assert GAIN_DEFINITION in K.claims_markdown([grade, success])


@pytest.fixture(scope="module")
def tiny_experiment2(tmp_path_factory):
    """A finished Experiment 2 on the mechanical model, 2 seeds: its folder and trial rows."""
    from dataclasses import replace

    from grasp_cell.experiments.registry import experiment_config
    from grasp_cell.experiments.results import read_trials
    from grasp_cell.study.world import MechanicalWorld

    folder = tmp_path_factory.mktemp("claims") / "experiment2"
    exp = replace(experiment_config("2", "mechanical", object_indices=(0, 3, 5, 9)), iterations=(6,),
                  baseline_iterations=1)
    run_kw(exp, MechanicalWorld, folder, seeds=2, figures=False)
    return folder, read_trials(folder / "trials.csv")


def test_stored_examples_diagnosis_counts_the_trials_by_the_literal_rule(tiny_experiment2):
    folder, rows = tiny_experiment2
    claims = {c.what: c for c in K._table2_claims(folder, rows)}
    stored = claims["stored examples at the end of Experiment 2"]
    learn = [r for r in rows if r["kind"] == "learn" and r["session"] == 0]
    storable = [float(sum(r["grade"] >= 95.0 for r in learn if r["seed_index"] == k)) for k in (0, 1)]
    success = [float(sum(r["grade"] >= 80.0 for r in learn if r["seed_index"] == k)) for k in (0, 1)]
    assert f"none removed) gives {K._pm(storable)} examples" in stored.reason
    assert f"per seed {K._pm(success)} successful trials (the paper: 199)" in stored.reason
    added = [float(sum(r["stored_example"] is not None for r in learn if r["seed_index"] == k)) for k in (0, 1)]
    assert f"; {K._pm(added)} were stored" in stored.reason
    assert stored.mean <= max(storable)  # the final examples are some of the storable trials


def test_range_diagnosis_reads_portion_by_the_stored_examples(tiny_experiment2):
    from grasp_cell.grasping.learner.memory import portion

    folder, rows = tiny_experiment2
    claims = {c.what: c for c in K._table2_claims(folder, rows)}
    mems = K._memories(folder)
    for m in mems:
        by_ex = K.portion_by_examples(m)
        q = np.array([e.quality for e in m.examples])
        gap = q.min(axis=0) - (-np.array([m.config.angle_limit, m.config.angle_limit, m.config.d9_limit]))
        assert np.allclose(by_ex.low, q.min(axis=0) - portion(len(m.examples), m.config) * gap)
    alt = [K.portion_by_examples(m).low[0] * K.DEG for m in mems]
    a1_min = claims["learned a1 min [deg]"]
    assert f"the range's min becomes {K._pm(alt)} deg" in a1_min.reason
    learn = [r for r in rows if r["kind"] == "learn" and r["session"] == 0]
    tried = [min(r["a1_rad"] * K.DEG for r in learn if r["seed_index"] == k and r["a1_rad"] is not None)
             for k in (0, 1)]
    assert f"among all trials tried {K._pm(tried)} deg" in a1_min.reason
    assert all(claims[f"learned {n} {s} [deg]"].reason for n in ("a1", "a2") for s in ("min", "max"))


def test_table3_diagnoses_judge_with_the_papers_ranges(tiny_experiment2):
    from grasp_cell.study import compare

    folder, _ = tiny_experiment2
    cfg = StudyConfig(objects=4, grasps_per_object=40)
    mems = K._memories(folder)
    claims = {c.what: c for c in K._table3_claims(mems, cfg)}
    q, g = compare.study_grasps(cfg)
    paper = K.paper_ranges()
    assert paper.low[0] == pytest.approx(math.radians(-20)) and paper.high[2] == pytest.approx(0.14)
    # the paper's ranges in place of ours: judged grasp by grasp, as the table computes it
    sel = (np.rint(g) >= 96)
    theirs = [float(100.0 * np.mean([not paper.contains(tuple(x)) for x in q[sel]])) for _ in mems]
    reason = claims["96-100: not acceptable [%]"].reason
    assert f"(the same stored examples) {K._pm(theirs, 0)} % of the row is not acceptable" in reason
    assert reason.startswith("of the model's 96-100 grasps, outside each learned range")
    assert claims["96-100: matched within 5 [%]"].reason
    rows = compare.table3_rows(mems[0], q, g)
    assert rows == compare.table3_rows(mems[0], q, g, ranges=mems[0].ranges())  # its own ranges: the same table


def test_full_model_diagnosis_adds_the_angle_steps():
    per = K._study_seed(StudyConfig(objects=4, grasps_per_object=40))
    assert per["t4_full"] <= per["t4_full_steps"] + 1e-9 <= 1.0 + 1e-9  # more columns never fit worse
    assert 0.0 <= per["t4_full_above0"] <= 1.0
    cs = K.study_claims(StudyConfig(objects=4, grasps_per_object=30), seeds=2)
    full = next(c for c in cs if c.what == "R^2 of the full model")
    assert "indicator columns" in full.reason and "graded above 0" in full.reason


def test_table5_diagnosis_measures_the_boxes_twice_as_fine_and_coarse():
    from grasp_cell.grasping import features as feat
    from grasp_cell.study import tables as study

    cfg = StudyConfig(objects=4, grasps_per_object=40)
    per = K._study_seed(cfg)
    s5 = study.run_strategy(study.prepare_objects(cfg), "s5", cfg)
    keep = ~np.isnan(s5.features).any(axis=1)
    F, y = s5.features[keep], s5.grade[keep]
    ia = feat.INDEX
    fine = study.feature_bins(F, 2 * cfg.pair_bins, cfg.angle_bin / 2)
    assert per["t5_a2_d9_fine"] == pytest.approx(study.prediction_quality(fine[:, [ia["a2"], ia["d9"]]], y))
    coarse = study.feature_bins(F, cfg.triplet_bins // 2, cfg.angle_bin * 2)
    assert per["t5_triplet_coarse"] == pytest.approx(
        study.prediction_quality(coarse[:, [ia["a1"], ia["a2"], ia["d9"]]], y))
    cs = {c.what: c for c in K.study_claims(cfg, seeds=2)}
    assert "Twice as fine (16 bins, 5 degrees)" in cs["prediction quality of (a2, d9)"].reason
    assert "twice as coarse (3 bins, 20 degrees)" in cs["prediction quality of (a1, a2, d9)"].reason
