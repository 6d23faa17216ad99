"""Tests of grasp_cell.report.reproduce and ``grasp-cell reproduce``: every part is written, the report
puts ours beside the paper's and links only files that exist, and a rerun resumes (reuses what
is finished, recomputes what is missing, finishes an interrupted experiment exactly)."""

from __future__ import annotations

import csv
import json
import os
import re
from pathlib import Path

import pytest

from grasp_cell.cli import main
from grasp_cell.config import REPRODUCE_QUICK, ExperimentSizes, ReproduceConfig
from grasp_cell.errors import ConfigError
from grasp_cell.experiments import executors as X
from grasp_cell.experiments.spec import Execution, RunSpec
from grasp_cell.report import comparison
from grasp_cell.report import reproduce as R
from grasp_cell.report.markdown import examples_growth, part_names, targets_met

#: Smaller than --quick so the default test run stays fast (mechanical backend: no rendering).
TINY = ReproduceConfig(study_objects=4, study_grasps_per_object=20, experiments=(
    ("1", ExperimentSizes(iterations=(3, 2), baseline=2)),
    ("2", ExperimentSizes(iterations=(3,), baseline=1, objects=(0, 5, 9)))))
PARTS = part_names(R.experiment_configs(TINY, "mechanical"))


def run(out: Path, *, seed: int = 0, progress: bool = False, workers: int = 1, **kw) -> R.ReproduceResult:
    kw.setdefault("sizes", TINY)
    return R.reproduce(out, spec=RunSpec(world="mechanical", seeds=1, run_seed=seed),
                       execution=Execution(workers=workers, progress=progress), **kw)


def trials(path: Path) -> list[list[str]]:
    with open(path, newline="") as f:
        return list(csv.reader(f))


@pytest.fixture(scope="module")
def done(tmp_path_factory) -> tuple[Path, R.ReproduceResult]:
    out = tmp_path_factory.mktemp("report")
    return out, run(out, seed=1)


def test_every_part_is_written(done):
    out, res = done
    assert res.report == out / "report.md"
    for f in ("study/table1.csv", "study/table1.md", "study/table4.md", "study/table5.md",
              "experiment1/trials.csv", "experiment1/grades.png",
              "experiment1/success_examples.png", "experiment2/table2.md",
              "experiment2/memory.json", "table3/table3.csv", "table3/table3.md",
              "generalize/generalize.md", "generalize/generalize.png", "reproduce.json"):
        assert (out / f).stat().st_size > 0, f
    assert all(res.parts[p]["ran"] for p in PARTS[:-1])
    assert "vision" not in res.parts and not (out / "vision").exists()  # the mechanical model has no cameras
    # Sizes reached the parts: Experiment 1 = (3 + 2 + 2 baseline) iterations x 5 cones.
    assert len(trials(out / "experiment1" / "trials.csv")) - 1 == 7 * 5
    e2 = trials(out / "experiment2" / "trials.csv")
    assert len(e2) - 1 == 4 * 3 and {r[5] for r in e2[1:]} == {"cone00", "cone05", "cone09"}
    assert "4 random cones x 20 grasps" in (out / "study" / "table1.md").read_text()
    # section 4.2's new objects: trained on Experiment 2's cones, tried on the cones it never used
    g = json.loads((out / "generalize" / "generalize.json").read_text())
    assert g["train_objects"] == 3 and g["test"] == "held-out-cones" and g["test_objects"] == 5
    assert set(g["arms"]) == {"learner (frozen)", "learner (learning)", "s5"}
    assert "Generalisation to new objects" in res.report.read_text()
    assert "new objects grasped: test-set success gain over s5" in (out / "claims.md").read_text()


def test_report_beside_the_paper(done):
    out, res = done
    text = res.report.read_text()
    for heading in ("Table 1", "Table 2", "Table 3", "Table 4", "Table 5", "Experiment 1",
                    "Experiment 2", "Claims and targets"):
        assert heading in text, heading
    # The paper's numbers appear beside ours: Table 1's s5 mean (70), Table 2's a1 range,
    # Table 3's first row, Table 4's first parameter, the 52 examples of Experiment 2.
    assert re.search(r"\| s5 \| [\d.]+ \(70\)", text)
    assert "| a1 | deg |" in text and "| -20 | 17 |" in text
    assert "(100)" in text and "0.633" in text and "52 stored examples" in text
    # Run facts: seed, versions, wall time.
    assert "| seed / seeds | 1 / 1 |" in text and "| mujoco | " in text
    assert "| wall time (last invocation) |" in text
    # Every figure is embedded with a relative link to a file that exists.
    links = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", text)
    assert len(links) == 5  # Figure 3, Figures 13/14 and 17/18
    assert any(link.endswith('figure3.png') for link in links)
    for link in links:
        assert not Path(link).is_absolute() and (out / link).is_file(), link
    # The experiment tables give the last iterations against the heuristic baseline.
    summary = json.loads((out / "experiment1" / "summary.json").read_text())
    assert f"{summary['baseline']['average']['mean']:.1f}" in text
    assert "gain over baseline" in text


def test_rerun_reuses_finished_parts(done, tmp_path):
    out, first = done
    before = {p: (out / p).read_bytes() for p in ("experiment1/trials.csv",
                                                   "study/table1.md", "table3/table3.md")}
    again = run(out, seed=1)
    assert not any(again.parts[p]["ran"] for p in PARTS[:-1])
    assert {p: (out / p).read_bytes() for p in before} == before
    # A missing table is recomputed alone, and comes out the same.
    (out / "study" / "table4.md").unlink()
    third = run(out, seed=1)
    assert third.parts["tables45"]["ran"] and not third.parts["table1"]["ran"]
    assert (out / "study" / "table4.md").is_file()
    assert not third.parts["experiment1"]["ran"]
    # Other parameters into the same folder are refused, naming the file and the field.
    with pytest.raises(ConfigError, match=r"reproduce.json.*seed.*use another --out"):
        run(out, seed=2)


def test_interrupted_experiment_resumes_exactly(tmp_path):
    whole = run(tmp_path / "whole")
    cut = tmp_path / "cut"
    run(cut)
    csv_path = cut / "experiment2" / "trials.csv"
    lines = csv_path.read_text().splitlines(keepends=True)
    # Keep the header and five rows, the last one half written: as if killed mid-run.
    csv_path.write_text("".join(lines[:6]) + lines[6][:20])
    (cut / "table3" / "table3.md").unlink()
    res = run(cut)
    assert res.parts["experiment2"]["ran"] and res.parts["table3"]["ran"]
    assert not res.parts["experiment1"]["ran"]
    assert sorted(trials(csv_path)) == sorted(trials(whole.out / "experiment2" / "trials.csv"))
    assert (cut / "table3" / "table3.csv").read_text() == (
        whole.out / "table3" / "table3.csv").read_text()


def test_quick_preset_is_small():
    q = REPRODUCE_QUICK
    assert q.study_objects < 20 and q.study_grasps_per_object < 100
    cfgs = R.experiment_configs(q, "cell")
    assert cfgs["1"].objects == ("o5", "o3", "o4", "o1", "o2")  # the paper's order, kept
    assert len(cfgs["1"].iterations) == 1 and cfgs["1"].iterations[0] < 20
    assert cfgs["2"].objects == ("o1", "stone1", "cup", "soda_can", "tennis_ball", "hammer")
    full = R.experiment_configs(ReproduceConfig(), "cell")
    assert full["1"].iterations == (20, 20, 25) and len(full["2"].objects) == 15


def test_targets_and_growth():
    def summary(examples, gain_avg, gain_succ):
        return {"experiment": "x", "seeds": 1, "sessions": [
            {"session": 0, "iterations": len(examples), "last5": {},
             "curves": {"examples": {"mean": examples, "ci95": [0.0] * len(examples)}}}],
            "gain_last5": {"average": {"mean": gain_avg}, "success": {"mean": gain_succ}}}

    levels = summary([2, 4, 6, 8, 9, 9, 9, 10], 12.0, 25.0)
    assert examples_growth(levels) == [(8.0, 2.0)]
    assert targets_met(levels) == {"grade gain ≥ 10": True, "success gain ≥ 20": True,
                                     "examples level off": True}
    grows = summary([1, 1, 2, 2, 4, 6, 8, 10], 9.0, 30.0)
    met = targets_met(grows)
    assert met == {"grade gain ≥ 10": False, "success gain ≥ 20": True,
                   "examples level off": False}
    assert "examples level off" not in targets_met(summary([1, 2, 3], 20.0, 30.0))


def test_cli_reproduce(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(R, "REPRODUCE_QUICK", TINY)  # --quick, at the tiny sizes
    out = tmp_path / "r"
    argv = ["reproduce", "--out", str(out), "--quick", "--backend", "mechanical",
            "--no-progress", "--seed", "5"]
    assert main(argv) == 0
    assert "wrote" in capsys.readouterr().out and (out / "report.md").is_file()
    text = (out / "report.md").read_text()
    assert "| mode | quick (CI) |" in text and "| seed / seeds | 5 / 1 |" in text
    assert main(argv) == 0
    assert "computed: report; reused: table1, tables45," in capsys.readouterr().out  # the report is always rewritten
    assert main([*argv[:-1], "6"]) == 2  # another seed into the same folder
    assert "use another --out" in capsys.readouterr().err
    (tmp_path / "file").write_text("")
    assert main(["reproduce", "--out", str(tmp_path / "file"), "--backend", "mechanical"]) == 2
    assert "is not a directory" in capsys.readouterr().err


@pytest.mark.slow
@pytest.mark.smoke
def test_reproduce_quick_on_the_cell(tmp_path):
    """End to end: ``grasp-cell reproduce --quick`` on the MuJoCo cell (the CI smoke run)."""
    out = tmp_path / "quick"
    assert main(["reproduce", "--out", str(out), "--quick", "--no-progress"]) == 0
    text = (out / "report.md").read_text()
    assert "| trial backend | cell" in text
    cfgs = R.experiment_configs(REPRODUCE_QUICK, "cell")
    for number, cfg in cfgs.items():
        rows = trials(out / f"experiment{number}" / "trials.csv")[1:]
        n_its = sum(cfg.iterations) + cfg.baseline_iterations
        assert len(rows) == n_its * len(cfg.objects)
        assert any(float(r[6]) > 0 for r in rows)  # some grasps held the object
    assert (out / "table3" / "table3.md").is_file()
    for link in re.findall(r"!\[[^\]]*\]\(([^)]+)\)", text):
        assert (out / link).is_file()
    # section 4.2's vision claim: Experiment 2 again under the paper profile, its rows in claims.md
    assert json.loads((out / "vision/experiment2-paper/run.json").read_text())["realism"]["name"] == "paper"
    assert "## Experiment 2 under the paper realism profile (section 4.2)" in text
    claims = (out / "claims.md").read_text()
    assert "| Section 4.2 (Experiment 2, realism paper) | tolerated instability of the vision subsystem" in claims
    assert "grade gain under paper minus under clean" in claims


@pytest.mark.slow
@pytest.mark.smoke
def test_reproduce_quick_under_the_paper_profile(tmp_path):
    """``reproduce --quick --realism paper`` end to end: every cell part runs under the profile and
    records it, the generalisation part included (it replays Experiment 2 under the same one)."""
    out = tmp_path / "paper"
    assert main(["reproduce", "--out", str(out), "--quick", "--realism", "paper", "--no-progress"]) == 0
    assert (out / "report.md").is_file() and (out / "claims.md").is_file()
    for run_json in ("experiment1/run.json", "experiment2/run.json", "generalize/run.json",
                     "generalize/test/s5/run.json"):
        assert json.loads((out / run_json).read_text())["realism"]["name"] == "paper", run_json
    assert "realism" not in json.loads((out / "comparison/experiment1/designed/run.json").read_text())
    # the vision part runs the clean cell beside it: paper minus clean all the same
    assert "realism" not in json.loads((out / "vision/experiment2-clean/run.json").read_text())
    assert "grade gain under paper minus under clean" in (out / "claims.md").read_text()


def test_workers_get_single_threaded_renderers(monkeypatch):
    for k in X.WORKER_THREAD_VARS:
        monkeypatch.delenv(k, raising=False)
    monkeypatch.setenv("OMP_NUM_THREADS", "3")  # the user's value wins
    with X.single_threaded_workers(1):
        assert "LP_NUM_THREADS" not in os.environ
    with X.single_threaded_workers(2):
        assert os.environ["LP_NUM_THREADS"] == "0" and os.environ["OMP_NUM_THREADS"] == "3"
        assert os.environ["OPENBLAS_NUM_THREADS"] == "1"
    assert "LP_NUM_THREADS" not in os.environ and os.environ["OMP_NUM_THREADS"] == "3"


def test_full_run_defaults_to_five_seeds(tmp_path):
    res = R.reproduce(tmp_path, spec=RunSpec(world="mechanical", seeds=R.FULL_SEEDS), execution=Execution(progress=False),
                      sizes=ReproduceConfig(study_objects=3, study_grasps_per_object=20, experiments=(
                          ("1", ExperimentSizes(iterations=(2,), baseline=1)),
                          ("2", ExperimentSizes(iterations=(2,), baseline=1, objects=(1,))))))
    assert json.loads((tmp_path / "reproduce.json").read_text())["params"]["seeds"] == R.FULL_SEEDS
    summary = json.loads((tmp_path / "experiment1" / "summary.json").read_text())
    assert summary["seeds"] == 5 and "mean ± 95% CI over seeds" in res.report.read_text()


def test_reproduce_weights_follow_the_trial_counts() -> None:
    exps = R.experiment_configs(REPRODUCE_QUICK, "cell")
    parts = part_names(exps)
    w = R.reproduce_weights(parts, exps, 1, R.study_config(REPRODUCE_QUICK, 0), "cell")
    assert list(w) == list(parts)
    # the trials of --quick, each at a cell trial's measured cost
    assert w["experiment1"] == pytest.approx(45 * R.CELL_TRIAL_S) and w["experiment2"] == pytest.approx(48 * R.CELL_TRIAL_S)
    assert w["table1"] < 0.2 * w["experiment1"]
    assert w["report"] > 0  # claims.md re-runs the study: the report part is not free


def test_vision_part_weighs_experiment2_under_the_other_profile() -> None:
    """The vision part runs Experiment 2's trials again under the paper profile (1.5x a clean
    cell trial); under --realism paper the experiments cost that and the vision part's clean run less."""
    exps = R.experiment_configs(REPRODUCE_QUICK, "cell")
    parts = part_names(exps, vision=True)
    assert parts.index("vision") == parts.index("table3") + 1 and "vision" not in part_names(exps)
    w = R.reproduce_weights(parts, exps, 1, R.study_config(REPRODUCE_QUICK, 0), "cell")
    assert w["vision"] == pytest.approx(48 * R.REALISM_TRIAL_S) and w["experiment2"] == pytest.approx(48 * R.CELL_TRIAL_S)
    paper = R.reproduce_weights(parts, exps, 1, R.study_config(REPRODUCE_QUICK, 0), "cell", realism=True)
    assert paper["vision"] == pytest.approx(w["experiment2"]) and paper["experiment2"] == pytest.approx(w["vision"])
    w2 = R.reproduce_weights(parts, exps, 5, R.study_config(REPRODUCE_QUICK, 0), "cell", workers=2)
    assert w2["vision"] == pytest.approx(5 * 48 * R.REALISM_TRIAL_S / 2)


def test_vision_part_runs_the_other_profile_where_the_cell_renders_one() -> None:
    from grasp_cell.cell.camera.realism import load_profile

    name, paper = R.vision_spec(RunSpec(world="cell", seeds=3).check())
    assert name == "paper" and paper.realism is not None and paper.realism.name == "paper" and paper.seeds == 3
    name, clean = R.vision_spec(RunSpec(world="cell", realism=load_profile("paper")).check())
    assert name == "clean" and clean.realism is None
    assert R.vision_spec(RunSpec(world="mechanical")) is None
    assert R.vision_spec(RunSpec(world="cell", engine="warp"), Execution()) is None  # warp renders clean only


def test_full_run_weights_count_every_part() -> None:
    """The default run's parts by their trials: the comparison's 12 750 mechanical trials, the
    generalisation part's 300 test trials, the report's study claims at 5 seeds."""
    exps, cexps = R.experiment_configs(R.REPRODUCE_FULL, "cell"), R.experiment_configs(R.REPRODUCE_FULL, "mechanical")
    assert R.comparison_trials(cexps, R.FULL_SEEDS) == 12750
    assert R.generalize_trials(exps["2"], "cell", R.FULL_SEEDS, False) == 300
    w = R.reproduce_weights(part_names(exps), exps, R.FULL_SEEDS, R.study_config(R.REPRODUCE_FULL, 0), "cell", cexps)
    assert w["comparison"] == pytest.approx(R.COMPARISON_FIXED_S + 12750 * R.COMPARISON_TRIAL_S)
    assert w["generalize"] == pytest.approx(R.GENERALIZE_FIXED_S + 300 * R.GENERALIZE_TRIAL_S)
    assert w["report"] == pytest.approx(R.REPORT_FIXED_S + R.REPORT_GRASP_SEED_S * 2000 * R.FULL_SEEDS)
    # on two workers the parts made of units take half their trials' time; the serial ones the same
    w2 = R.reproduce_weights(part_names(exps), exps, R.FULL_SEEDS, R.study_config(R.REPRODUCE_FULL, 0), "cell", cexps,
                             workers=2)
    assert w2["experiment1"] == pytest.approx(w["experiment1"] / 2)
    assert w2["comparison"] == pytest.approx(R.COMPARISON_FIXED_S + 12750 * R.COMPARISON_TRIAL_S / 2)
    assert w2["generalize"] == pytest.approx(R.GENERALIZE_FIXED_S + 300 * R.GENERALIZE_TRIAL_S / 2)
    assert (w2["report"], w2["table1"]) == (w["report"], w["table1"])


def test_progress_numbers_every_part_and_names_the_policies(tmp_path, capsys):
    """Regression: part 1/7 was followed by part 3/7, and the comparison's progress groups all
    said the experiment's name, never the policy."""
    run(tmp_path, progress=True)
    err = capsys.readouterr().err
    numbers = [line.split(" part ", 1)[1].split()[0] for line in err.splitlines() if ": part " in line]
    assert numbers == [f"{k}/{len(PARTS)}" for k in range(1, len(PARTS) + 1)], numbers
    for policy in comparison.COMPARED:
        assert f"[{policy}]: " in err, policy
