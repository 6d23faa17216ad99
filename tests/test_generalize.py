"""``grasp-cell generalize``: the policies learn on a train set, are tried on an unseen test set
with their memory frozen and still learning, against s5 on the same test trials; resumable; the
claims row of section 4.2's "grasped new objects"."""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import pytest

from grasp_cell.cli import main
from grasp_cell.errors import ConfigError
from grasp_cell.experiments.results import read_trials
from grasp_cell.experiments.spec import Execution, RunSpec
from grasp_cell.report.claims import generalize_claims
from grasp_cell.report.generalize import GeneralizeProtocol, held_out_seed, resolve_set, run_generalize


def tiny(out, *, seeds=2, **kw):
    kw = {"train_iterations": 2, "test_iterations": 2, "policies": ("learner", "designed"), **kw}
    return run_generalize(GeneralizeProtocol("cone00,cone01,cone02", "cone15,cone16", **kw), out,
                          RunSpec(world="mechanical", seeds=seeds), execution=Execution(progress=False))


def test_tiny_generalize_on_the_mechanical_model(tmp_path):
    res = tiny(tmp_path)
    assert set(res["arms"]) == {"learner (frozen)", "learner (learning)", "designed (frozen)",
                                "designed (learning)", "s5"}
    for f in ("generalize.json", "generalize.md", "generalize.csv", "generalize.png"):
        assert (tmp_path / f).stat().st_size > 0
    train = read_trials(tmp_path / "train" / "learner" / "trials.csv")
    learned = {k: max(r["n_examples"] for r in train if r["seed_index"] == k and r["iteration"] == 1
                      and r["position"] == 2) for k in (0, 1)}
    frozen = read_trials(tmp_path / "test" / "learner-frozen" / "trials.csv")
    live = read_trials(tmp_path / "test" / "learner-learning" / "trials.csv")
    s5 = read_trials(tmp_path / "test" / "s5" / "trials.csv")
    assert len(frozen) == len(live) == len(s5) == 2 * 2 * 2
    # frozen: the train set's memory, unchanged (each seed its own)
    for k in (0, 1):
        assert {r["n_examples"] for r in frozen if r["seed_index"] == k} == {learned[k]}
        assert all(r["stored_example"] is None for r in frozen)
    # the state went through the policy's save()/load(): the learning arm starts from it
    first = min((r for r in live if r["seed_index"] == 0), key=lambda r: (r["iteration"], r["position"]))
    assert first["n_examples"] >= learned[0]
    state = json.loads((tmp_path / "train" / "learner" / "policies" / "seed0.json").read_text())
    assert len(state["examples"]) == learned[0]
    # every arm ran the same test trials (objects in the same poses), not the train's
    key = lambda rows: sorted((r["seed_index"], r["iteration"], r["position"], r["object"], r["trial_seed"]) for r in rows)  # noqa: E731
    assert key(frozen) == key(live) == key(s5)
    assert not {r["trial_seed"] for r in s5} & {r["trial_seed"] for r in train}
    assert {r["object"] for r in s5} == {"cone15", "cone16"}
    # the table's paired gain is per seed against s5
    e = res["arms"]["learner (frozen)"]
    per = res["per_seed"]
    gains = [a - b for a, b in zip(per["learner (frozen)"]["success"], per["s5"]["success"])]
    assert e["success_gain"]["mean"] == pytest.approx(sum(gains) / 2)
    # resumed: nothing runs again, the same table
    again = tiny(tmp_path)
    assert again["trials_run_now"] == 0 and again["arms"] == res["arms"]
    (claim_l, claim_d) = generalize_claims(tmp_path)
    assert claim_l.where == "Section 4.2" and "learner (frozen)" in claim_l.what and claim_l.target
    assert claim_l.mean == pytest.approx(e["success_gain"]["mean"]) and claim_l.n == 2


def test_generalize_refuses_shared_objects_and_changed_parameters(tmp_path):
    with pytest.raises(ConfigError, match="share object"):
        run_generalize(GeneralizeProtocol("cone00,cone01", "cone01"), tmp_path / "a", RunSpec(world="mechanical"),
                       execution=Execution(progress=False))
    tiny(tmp_path / "b", seeds=1, policies=("s5",))
    with pytest.raises(ConfigError, match="test_iterations"):
        tiny(tmp_path / "b", seeds=1, policies=("s5",), test_iterations=3)


def test_sets_by_backend():
    held = resolve_set("held-out-cones", "mechanical")
    assert held.names == ("cone15", "cone16", "cone17", "cone18", "cone19")
    assert len(resolve_set("experiment2", "mechanical").names) == 15
    with pytest.raises(ConfigError, match="cone names"):
        resolve_set("random-test", "mechanical")
    assert held_out_seed(0) != 0 and held_out_seed(0) == held_out_seed(0) != held_out_seed(1)


def test_tiny_generalize_on_the_cell(tmp_path, capsys):
    """The cell with a shipped test set: a registry object to learn on, one held-out random object."""
    out = tmp_path / "g"
    assert main(["generalize", "--train", "box", "--test", "random-test", "--test-objects", "1",
                 "--train-iterations", "1", "--test-iterations", "1", "--seeds", "1", "--policies", "learner",
                 "--out", str(out), "--no-progress"]) == 0
    text = capsys.readouterr().out
    assert "| learner (frozen) |" in text and "| s5 |" in text
    run = json.loads((out / "test" / "s5" / "run.json").read_text())
    (obj,) = run["objects"]
    assert obj["name"] == "random_000" and obj["mass_kg"] == 0.1 and obj["scale"] == 0.015
    assert obj["source"].endswith("random/000/000.urdf") and len(obj["sha256"]) == 64
    assert len(read_trials(out / "test" / "learner-frozen" / "trials.csv")) == 1


def test_the_same_mesh_under_another_name_is_not_unseen(tmp_path, capsys):
    shipped = Path(__file__).resolve().parents[1] / "objects" / "random" / "000"
    copy = tmp_path / "mine" / "zero.obj"
    copy.parent.mkdir()
    shutil.copy(shipped / "000.obj", copy)
    train = tmp_path / "train.toml"
    train.write_text('[[objects]]\nname = "my_cube"\nmesh = "mine/zero.obj"\nmass = 0.1\nscale = 0.015\n')
    with pytest.raises(ConfigError, match=r"share 1 object\(s\) by content .*my_cube = random_000"):
        run_generalize(GeneralizeProtocol(str(train), "random-test", test_objects=1), tmp_path / "g",
                       execution=Execution(progress=False))
    assert not (tmp_path / "g").exists()


@pytest.mark.parametrize("given", [",", "learner,,s5", " ", "learner,learner"])
def test_policies_without_a_name_or_twice_are_refused(given, tmp_path, capsys):
    code = main(["generalize", "--train", "cone00", "--test", "cone15", "--backend", "mechanical",
                 "--policies", given, "--out", str(tmp_path / "g"), "--no-progress"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "--policies" in err[0], err
    assert not (tmp_path / "g").exists()


def test_a_test_undefined_on_the_data_is_printed_as_undefined():
    from grasp_cell.report.comparison import tests_against  # noqa: PLC0415
    from grasp_cell.report.generalize import generalize_markdown  # noqa: PLC0415

    t = tests_against([100.0, 100.0], [0.0, 0.0])  # no variance in either sample
    assert math.isnan(t["welch_p"]) and math.isnan(t["welch_t"]) and 0 < t["mannwhitney_p"] < 1
    assert tests_against([100.0, 100.0], [100.0, 100.0])["welch_p"] == 1.0  # the same data: no difference
    cell = {"mean": 100.0, "ci95": 0.0}
    result = {"baseline": "s5", "success_grade": 70.0, "arms": {
        "learner (frozen)": {"grade": cell, "success": cell, "success_gain": cell, "grade_gain": cell,
                             "success_tests": t, "grade_tests": t},
        "s5": {"grade": cell, "success": cell}}}
    row = next(ln for ln in generalize_markdown(result).splitlines() if ln.startswith("| learner (frozen)"))
    assert f"| undefined | {t['mannwhitney_p']:.3g} | undefined |" in row, row


@pytest.mark.parametrize("flag", ["--train", "--test"])
def test_an_unknown_set_names_its_own_flag(flag, tmp_path, capsys):
    sets = {"--train": "box", "--test": "random-test", flag: "nosuch"}
    code = main(["generalize", "--train", sets["--train"], "--test", sets["--test"], "--out", str(tmp_path / "g"),
                 "--no-progress"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and f"{flag} nosuch" in err[0] and "--objects" not in err[0], err


def test_the_generalize_figure_keeps_its_title_and_integer_iterations(tmp_path, monkeypatch):
    """Two test iterations: ticks 1 and 2, not 1.0, 1.2, ... 2.0; the title is not clipped at
    either side; the legend covers no bar or curve."""
    from _figure_checks import capture, clipped_texts, legends_over_axes, non_integer_ticks

    from grasp_cell.experiments.registry import experiment_config
    from grasp_cell.report import generalize as G

    figs = capture(monkeypatch, G)
    arms = ["learner (frozen)", "learner (learning)", "s5"]
    result = {"arms": {a: {"success": {"mean": 60.0 + i, "ci95": 5.0}} for i, a in enumerate(arms)},
              "baseline": "s5", "success_grade": 80.0, "seeds": 5,
              "train": ",".join(experiment_config("2", "cell").objects), "test": "random-test"}
    curves = {a: [[50.0, 70.0], [60.0, 80.0], [55.0, 65.0]] for a in arms}
    G._plot(result, curves, tmp_path / "g.png")
    (fig,) = figs
    assert clipped_texts(fig) == [] and legends_over_axes(fig) == []
    assert non_integer_ticks(fig) == []
    it_ax = next(ax for ax in fig.axes if "iteration" in ax.get_xlabel())
    lo, hi = it_ax.get_xlim()
    assert [t for t in it_ax.get_xticks() if lo <= t <= hi] == [1.0, 2.0]
    assert "dinosaur, tested on" in fig._suptitle.get_text().replace("\n", " ")
    # one test iteration (reproduce --quick): the tick 1 alone, not 0.945 ... 1.050
    G._plot(result, {a: [[50.0], [60.0]] for a in arms}, tmp_path / "g1.png")
    one = next(ax for ax in figs[-1].axes if "iteration" in ax.get_xlabel())
    assert non_integer_ticks(figs[-1]) == []
    lo, hi = one.get_xlim()
    assert [t for t in one.get_xticks() if lo <= t <= hi] == [1.0]
