"""The paper's claims beside ours: when a claim differs, the measured reasons, and a claims
file from a tiny reproduce run at 10 seeds (the ``reproduce --seeds 10`` code path)."""

from __future__ import annotations

import json
import math


from grasp_cell.cli import main
from grasp_cell.config import ExperimentSizes, ReproduceConfig, StudyConfig
from grasp_cell.report import claims as K
from grasp_cell.report import reproduce as R


def test_differs_uses_the_ci_or_the_target():
    assert not K._claim("T", "x", 10.0, [9.0, 11.0]).differs  # 10 inside 10 ± CI
    assert K._claim("T", "x", 20.0, [9.0, 11.0, 10.0]).differs
    assert K._claim("T", "gain", 20.0, [18.0, 19.0], target=True).differs
    assert not K._claim("T", "gain", 20.0, [25.0, 30.0], target=True).differs
    nan = K._claim("T", "x", 1.0, [])
    assert nan.n == 0 and math.isnan(nan.mean) and not nan.differs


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
    res = R.reproduce(tmp_path, seeds=10, backend="mechanical", progress=False, sizes=TINY10)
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
