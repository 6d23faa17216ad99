"""The physics-graded study: grasps.csv from cell trials, resume, and the tables on a fixture CSV."""

from __future__ import annotations

import shutil
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from grasp_cell.benchmarks import physics
from grasp_cell.benchmarks import physics_tables as pt
from grasp_cell.cell.objects.sets import refs_for_names
from grasp_cell.cli import main
from grasp_cell.config import PhysicsStudyConfig
from grasp_cell.errors import ConfigError
from grasp_cell.experiments.spec import Execution, RunSpec
from grasp_cell.grasping import features as feat
from grasp_cell.study import tables

FIXTURE = Path(__file__).parent / "fixtures" / "physics_study" / "grasps.csv"
SMALL = PhysicsStudyConfig(grasps=5, table1_grasps=0, strategies=("s5",), chunk=3)
QUIET = Execution(progress=False)


def _spec(refs: tuple, seed: int = 0) -> RunSpec:
    """The study's run: its objects, one seed, run seed ``seed``."""
    return RunSpec(objects=tuple(refs), run_seed=seed)


def test_grasp_seed_depends_on_coordinates_only():
    a = physics.grasp_seed(0, 0, "s5", "o1", 3)
    assert a == physics.grasp_seed(0, 0, "s5", "o1", 3)
    others = {physics.grasp_seed(1, 0, "s5", "o1", 3), physics.grasp_seed(0, 1, "s5", "o1", 3),
              physics.grasp_seed(0, 0, "s4", "o1", 3), physics.grasp_seed(0, 0, "s5", "o2", 3),
              physics.grasp_seed(0, 0, "s5", "o1", 4)}
    assert a not in others and len(others) == 5


def test_plan_chunks_skips_done_grasps():
    refs = refs_for_names(["o1", "o2"])
    cfg = replace(SMALL, strategies=("s1", "s5"), table1_grasps=2)
    chunks = physics.plan_chunks(refs, cfg)
    assert sum(len(c.grasps) for c in chunks) == 2 * (5 + 2)
    left = physics.plan_chunks(refs, cfg, {(0, "s5", "o1", 0), (0, "s5", "o1", 4)})
    assert [c.grasps for c in left if c.obj.name == "o1" and c.strategy == "s5"] == [(1, 2, 3)]
    with pytest.raises(ConfigError, match="s9"):
        physics.plan_chunks(refs, replace(cfg, strategies=("s9",)))


def test_physics_study_two_objects_five_grasps_resumes(tmp_path):
    refs = refs_for_names(["o2", "soda_can"])
    run = physics.run_physics(_spec(refs), tmp_path / "a", SMALL, QUIET)
    assert (run.ran, run.total) == (10, 10)
    rows = physics.read_grasps(run.grasps_csv)
    assert [(r["object"], r["grasp"]) for r in rows] == [(o, i) for o in ("o2", "soda_can") for i in range(5)]
    for r in rows:
        assert 0.0 <= r["grade"] <= 100.0 and r["strategy"] == "s5"
        if r["reason"] is None:  # a tried grasp: features, model grade and contact line logged
            assert all(r[n] is not None for n in feat.FEATURE_NAMES)
            assert r["model_grade"] is not None and r["line1_x"] is not None
    assert any(r["grade"] > 0 for r in rows)
    # an interrupted run (last row half written) resumes to the same file
    text = run.grasps_csv.read_text()
    cut = text[: text.rfind("\n", 0, len(text) - 1) + 1]
    (tmp_path / "b").mkdir()
    shutil.copy(tmp_path / "a" / "run.json", tmp_path / "b" / "run.json")
    (tmp_path / "b" / "grasps.csv").write_text(cut + "0,s5,soda")
    again = physics.run_physics(_spec(refs), tmp_path / "b", SMALL, QUIET)
    assert again.ran == 1
    assert (tmp_path / "b" / "grasps.csv").read_text() == text
    assert physics.run_physics(_spec(refs), tmp_path / "a", SMALL, QUIET).ran == 0
    with pytest.raises(ConfigError, match="other parameters"):
        physics.run_physics(_spec(refs, seed=3), tmp_path / "a", SMALL, QUIET)


@pytest.mark.slow
def test_physics_study_same_grasps_with_two_workers(tmp_path):
    refs = refs_for_names(["o2", "soda_can"])
    cfg = replace(SMALL, grasps=2, chunk=1)
    one = physics.run_physics(_spec(refs), tmp_path / "one", cfg, QUIET)
    two = physics.run_physics(_spec(refs), tmp_path / "two", cfg, Execution(workers=2, progress=False))
    assert physics.read_grasps(one.grasps_csv) == physics.read_grasps(two.grasps_csv)


def test_read_grasps_refuses_other_files(tmp_path):
    bad = tmp_path / "grasps.csv"
    bad.write_text("object,grade\no1,3\n")
    with pytest.raises(ConfigError, match="columns"):
        physics.read_grasps(bad)
    with pytest.raises(ConfigError, match="no such"):
        physics.read_grasps(tmp_path / "missing.csv")


def test_table1_on_fixture_matches_direct_summary():
    rows = physics.read_grasps(FIXTURE)
    t1 = pt.table1_by_strategy(rows)
    assert set(t1) == {"s1", "s2", "s3", "s4", "s5"}
    for s, vals in t1.items():
        g = np.array([r["grade"] for r in rows if r["strategy"] == s])
        assert vals[0] == pytest.approx(g.mean())
        assert vals[1] == pytest.approx(g.std(ddof=1))
        assert vals[2] == pytest.approx(100 * (g >= 80).mean())


def test_tables_4_5_on_fixture_use_the_located_s5_grasps():
    rows = physics.read_grasps(FIXTURE)
    f, g, kept = pt.grasp_matrix(rows, "s5")
    assert len(kept) == sum(r["strategy"] == "s5" and r["a1"] is not None for r in rows)
    ph = pt.compute_tables(rows)
    assert ph.n_s5 == len(g)
    assert ph.table4[0] == tables.table4(f, g)[0]
    t5 = dict(ph.table5.triplets)
    rank, n, q, (best, bq) = ph.triplet
    assert n == 1140 and q == pytest.approx(t5[("a1", "a2", "d9")]) and bq >= q
    assert (rank == 1) == (best == ("a1", "a2", "d9"))
    assert ph.s5_vs_s4 is not None and 0.0 <= ph.s5_vs_s4["welch_p"] <= 1.0


def test_tables_need_enough_s5_grasps():
    rows = [r for r in physics.read_grasps(FIXTURE) if r["strategy"] != "s5"]
    with pytest.raises(ConfigError, match="s5 grasps"):
        pt.compute_tables(rows)


def test_write_physics_tables_on_fixture(tmp_path):
    rows = physics.read_grasps(FIXTURE)
    ph = pt.compute_tables(rows)
    small = replace(tables.StudyConfig(), objects=4, grasps_per_object=30)
    mo = pt.model_tables(small)
    paths = pt.write_physics_tables(tmp_path, rows, ph, mo)
    md = paths[0].read_text()
    for s in ("s1", "s5"):
        assert f"| {s} |" in md
    assert "Order by mean grade: physics" in md and "rank" in md
    assert (tmp_path / "physics" / "table5.md").is_file() and (tmp_path / "model" / "table4.csv").is_file()


def test_cli_study_physics_errors(tmp_path, capsys):
    assert main(["study", "physics", "--strategies", "s1,s2", "--out", str(tmp_path)]) == 2
    assert "s5 is needed" in capsys.readouterr().err
    assert main(["study", "predictors", "--grasps", str(tmp_path / "none.csv")]) == 2
    assert "no such file" in capsys.readouterr().err


def test_within_objects_separates_object_from_features():
    rows = physics.read_grasps(FIXTURE)
    f, g, kept = pt.grasp_matrix(rows, "s5")
    names = [r["object"] for r in kept]
    by_object = {o: 10.0 * k for k, o in enumerate(sorted(set(names)))}
    w = pt.within_objects(f, np.array([by_object[o] for o in names]), names)
    assert w.object_only == pytest.approx(1.0)  # the grade is the object's: nothing left to explain
    w = pt.within_objects(f, g, names)
    assert w.object_only <= min(q for _, q in w.pairs) and w.best_triplet[1] >= w.triplet
    assert len(w.pairs) == 190
