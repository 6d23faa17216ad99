"""Tables 1, 4, 5: statistics, determinism and the command line."""

from dataclasses import replace

import numpy as np
import pytest

from grasp_cell.cli import main
from grasp_cell.config import StudyConfig
from grasp_cell.study import tables as study

SMALL = replace(StudyConfig(), objects=4, grasps_per_object=25, seed=3)


@pytest.fixture(scope="module")
def objects():
    return study.prepare_objects(SMALL)


def test_run_strategy_shapes_and_range(objects):
    s = study.run_strategy(objects, "s4", SMALL)
    n = SMALL.objects * SMALL.grasps_per_object
    assert s.grade.shape == (n,) and s.features.shape == (n, 20)
    assert np.all((s.grade >= 0) & (s.grade <= 100))
    assert np.array_equal(np.bincount(s.object_index), [SMALL.grasps_per_object] * SMALL.objects)


def test_summarize_known_answer():
    row = study.summarize(np.array([0, 80, 85, 90, 95, 100.0]))
    assert row[0] == pytest.approx(75)
    assert row[1] == pytest.approx(np.std([0, 80, 85, 90, 95, 100], ddof=1))
    assert row[2:] == pytest.approx((5 / 6 * 100, 4 / 6 * 100, 3 / 6 * 100, 2 / 6 * 100))


def test_maxr_finds_the_generating_variables():
    rng = np.random.default_rng(0)
    X = rng.normal(size=(500, 12))
    y = 3 * X[:, 4] - 2 * X[:, 9] + 0.1 * rng.normal(size=500)
    models = study.maxr(X, y, 3)
    assert set(models[1][0]) == {4, 9}
    assert models[1][1] > 0.99 and models[0][1] < models[1][1] <= models[2][1] + 1e-12


def test_prediction_quality_known_answers():
    b = np.repeat(np.arange(4), 10)[:, None]
    assert study.prediction_quality(b, b[:, 0] * 10.0) == pytest.approx(1.0)
    y = np.tile(np.arange(10.0), 4)  # the same spread in every bin: the bins explain nothing
    assert study.prediction_quality(b, y) == pytest.approx(0.0)


def test_tables_deterministic_byte_for_byte(tmp_path, objects):
    out = []
    for k in range(2):
        d = tmp_path / str(k)
        rows, test, sets = study.table1(SMALL, study.prepare_objects(SMALL))
        study.write_table1(d, rows, test, sets, SMALL)
        s5, (r4, full, rank), t5 = study.run_features(SMALL, objects)
        n = study.located(s5)
        study.write_table4(d, r4, full, rank, n)
        study.write_table5(d, t5, n, SMALL.pair_bins, SMALL.triplet_bins, SMALL.angle_bin)
        out.append({p.name: p.read_bytes() for p in sorted(d.iterdir())})
    assert out[0] == out[1] and len(out[0]) == 6


def test_cli_strategies_and_features(tmp_path, capsys):
    args = ["--objects", "3", "--grasps-per-object", "20", "--seed", "1", "--out", str(tmp_path)]
    assert main(["study", "strategies", *args]) == 0
    header = (tmp_path / "table1.csv").read_text().splitlines()[0]
    assert header == "strategy,mean,stdv,prob80,prob85,prob90,prob95"
    md = (tmp_path / "table1.md").read_text()
    assert "Welch" in md and "70" in md  # the paper's s5 mean beside ours
    assert main(["study", "features", *args]) == 0
    assert (tmp_path / "table4.md").exists() and (tmp_path / "table5.csv").exists()
    assert main(["study", "cones", "--objects", "3", "--out", str(tmp_path)]) == 0
    assert (tmp_path / "figure3.png").exists()
    capsys.readouterr()


def test_cli_rejects_bad_out(tmp_path, capsys):
    f = tmp_path / "file"
    f.write_text("x")
    assert main(["study", "cones", "--out", str(f)]) == 2
    assert "--out" in capsys.readouterr().err


def test_default_study_meets_the_targets():
    """The calibrated defaults: s1 < ... < s5, each mean within 10 of the paper's, s5 > s4
    at p < 0.01, and the triplet a1, a2, d9 predicting at >= 0.9."""
    cfg = StudyConfig()
    objects = study.prepare_objects(cfg)
    rows, test, sets = study.table1(cfg, objects)
    means = [rows[f"s{k}"][0] for k in range(1, 6)]
    assert means == sorted(means)
    for k, m in enumerate(means, 1):
        assert abs(m - study.PAPER_TABLE1[f"s{k}"][0]) <= 10
    assert test["welch_p"] < 0.01
    t5 = study.table5(sets["s5"].features, sets["s5"].grade, cfg.pair_bins, cfg.triplet_bins,
                      cfg.angle_bin)
    assert dict(t5.triplets)[("a1", "a2", "d9")] >= 0.9
    assert study.table1_fit(rows) < 5.0


def test_calibration_recovers_a_fit(objects):
    sets = {n: study.run_strategy(objects, n, SMALL) for n in ("s1", "s2", "s3", "s4", "s5")}
    fitted, rms = study.calibrate_mechanics(sets, SMALL)
    assert fitted.best == pytest.approx(2 * fitted.k_mus_force)
    start = {n: study.summarize(s.grade) for n, s in sets.items()}
    assert rms <= study.table1_fit(start) + 1e-9


def test_cli_too_few_grasps_for_tables_4_5_is_exit_2(tmp_path, capsys):
    # 1 grasp once ended in a ZeroDivisionError inside the regression
    assert main(["study", "features", "--objects", "1", "--grasps-per-object", "1", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "--grasps-per-object" in err
    assert main(["study", "cones", "--out", "/proc/no/such"]) == 2
    assert "cannot create" in capsys.readouterr().err
