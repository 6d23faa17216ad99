"""The paper's claims beside ours: when a claim differs, the measured reasons, and a claims
file from a tiny reproduce run at 10 seeds (the ``reproduce --seeds 10`` code path)."""

from __future__ import annotations

import json
import math

import pytest
from _runs import run as run_kw

from grasp_cell.cli import main
from grasp_cell.config import ExperimentSizes, ReproduceConfig, StudyConfig
from grasp_cell.experiments.spec import Execution, RunSpec
from grasp_cell.report import claims as K
from grasp_cell.report import reproduce as R


def test_differs_uses_the_ci_or_the_target():
    assert not K._claim("T", "x", 10.0, [9.0, 11.0]).differs  # 10 inside 10 ± CI
    assert K._claim("T", "x", 20.0, [9.0, 11.0, 10.0]).differs
    assert K._claim("T", "gain", 20.0, [18.0, 19.0], target=True).differs
    assert not K._claim("T", "gain", 20.0, [25.0, 30.0], target=True).differs
    nan = K._claim("T", "x", 1.0, [])
    assert nan.n == 0 and math.isnan(nan.mean) and not nan.differs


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
    assert "measured because" in md and "(within our CI): not shown" in md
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
