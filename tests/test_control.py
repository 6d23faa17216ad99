"""One grasping trial end to end: observe/act, steps, failure paths, determinism, CLI, the world."""

from __future__ import annotations

import importlib.util
import json
import math
from dataclasses import replace
from pathlib import Path

import mujoco
import numpy as np
import pytest
from _runs import run as run_kw

from grasp_cell.cell import control
from grasp_cell.cell.camera import calibration
from grasp_cell.cell.objects import lookup as objects
from grasp_cell.cli import main
from grasp_cell.config import StrategyConfig, TrialConfig
from grasp_cell.errors import ConfigError
from grasp_cell.grasping.policies import ExplicitParams, ExplicitPoints, GraspPolicy, make_policy
from grasp_cell.grasping.strategies import CellS5, get_strategy
from grasp_cell.trial import GraspProposal, run_trial

ISSUE_KEYS = {"object", "seed", "p1_px", "p2_px", "f1_mm", "f2_deg", "a1_deg", "a2_deg", "d9", "safe",
              "grade", "min_height_mm", "optimal_height_mm", "sag_true_mm", "reason", "wall_s"}
FAILURES = ("no object seen", "no grasp located", "unsafe grasp", "unreachable", "descend blocked",
            "nothing in the gripper", "approach did not reach")


def _load_script(name: str):
    """The physics-demonstration helpers live in scripts/ (the report script) and are tested here."""
    path = Path(__file__).resolve().parent.parent / "scripts" / f"{name}.py"
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)  # type: ignore[union-attr]
    return module


quality_table = _load_script("quality_table")


@pytest.fixture(scope="module")
def box_trial():
    with control.Trial("box") as t:
        yield t


def shifted(calib: calibration.TopCalibration, dx: float, dy: float) -> calibration.TopCalibration:
    """A wrong calibration: every mapped point moved by (dx, dy) [m]."""
    t = np.array([[1.0, 0.0, dx], [0.0, 1.0, dy], [0.0, 0.0, 1.0]])
    return replace(calib, homography_low=t @ calib.homography_low, homography_high=t @ calib.homography_high)


# ---- the trial runs -----------------------------------------------------------------------------


def test_centred_grasp_on_the_box_runs_every_step(box_trial: control.Trial) -> None:
    rec = box_trial.run(1, ExplicitParams(0.0, 0.0))
    assert rec.reason is None, rec.reason
    assert rec.path == "f1f2" and rec.safe is True and rec.gripper == "closed_on_object"
    assert rec.held and rec.grade >= 90.0
    assert rec.put_back is True
    assert abs(rec.a1) < math.radians(8) and abs(rec.a2) < math.radians(8) and abs(rec.d9) < 0.1
    # the side-image height agrees with MuJoCo's truth to the grading's accuracy
    assert abs(rec.sag_true - (rec.optimal_height - rec.min_height)) < 1.5e-3
    # step 8: the object is back on the table inside the top view, the arm out of it
    pos, _ = box_trial.cell.object_pose()
    assert abs(pos[2]) < 2e-3
    assert np.hypot(*(pos[:2] - box_trial.cell.geometry.work_area_center)) < 0.05
    assert list(rec.timings)[:3] == ["place", "render_top", "vision"] and "retreat" in rec.timings
    assert box_trial.run(1, ExplicitParams(0.0, 0.0)).renders == 1 + TrialConfig().side_frames


@pytest.mark.parametrize("name", ["o2", "stone2", "tennis_ball"])
def test_s5_trials_on_representative_objects(name: str) -> None:
    with control.Trial(name) as t:
        ran = 0
        for seed in range(3):
            rec = t.run(seed)
            assert 0.0 <= rec.grade <= 100.0
            assert rec.path == "s5"
            if rec.reason is None:
                ran += 1
                assert rec.min_height is not None or not rec.held
                if rec.held:
                    assert abs(rec.sag_true - (rec.optimal_height - rec.min_height)) < 2e-3
            else:
                assert rec.grade == 0.0 and rec.reason.startswith(FAILURES), rec.reason
        assert ran >= 1


def test_explicit_points_are_snapped_to_the_boundary(box_trial: control.Trial) -> None:
    first = box_trial.run(2, ExplicitParams(0.0, 0.0))
    p1, p2 = first.p1_px, first.p2_px
    rec = box_trial.run(2, ExplicitPoints((p1[0] + 0.4, p1[1] - 0.4), p2))
    assert rec.path == "points" and rec.p1_px == p1 and rec.p2_px == p2
    assert rec.grade == pytest.approx(first.grade)


# ---- failure paths: grade 0 and a reason, never an exception ------------------------------------


def test_no_object_seen() -> None:
    dark = replace(objects.get_object("box"), rgba=(0.05, 0.05, 0.05, 1.0))
    with control.Trial(dark) as t:
        rec = t.run(0)
    assert rec.grade == 0.0 and rec.reason.startswith("no object seen")
    assert rec.safe is None and rec.p1_px is None


def test_unsafe_grasp_is_not_performed() -> None:
    with control.Trial("o1") as t:
        top = t.run(0)  # any trial: learn where the object's ends are
        rec = t.run(0, ExplicitPoints(*_ends(t)))
    assert top.object == "o1"
    assert rec.grade == 0.0 and rec.safe is False
    assert rec.reason.startswith("unsafe grasp: grasp width exceeds the gripper opening")
    assert rec.x is None  # never mapped, never moved


def _ends(t: control.Trial) -> tuple[tuple[float, float], tuple[float, float]]:
    from grasp_cell import vision

    t.cell.reset(np.random.default_rng(0))
    sil = vision.analyse(t.cell.render_top())
    ends = [sil.center + s * h * sil.axis for s, h in ((-1, sil.h1 - 3), (1, sil.h2 - 3))]
    return tuple(map(float, ends[0])), tuple(map(float, ends[1]))  # type: ignore[return-value]


def test_unreachable_and_empty_gripper(box_trial: control.Trial) -> None:
    good = box_trial.calib
    try:
        box_trial.calib = shifted(good, 0.5, 0.0)  # 1.05 m from the base: out of reach
        rec = box_trial.run(0, ExplicitParams(0.0, 0.0))
        assert rec.grade == 0.0 and rec.reason.startswith("unreachable"), rec.reason
        box_trial.calib = shifted(good, 0.0, 0.12)  # beside the object: the jaws close on nothing
        rec = box_trial.run(0, ExplicitParams(0.0, 0.0))
        assert rec.grade == 0.0 and rec.reason == "nothing in the gripper after closing", rec.reason
        assert rec.gripper == "closed_empty"
    finally:
        box_trial.calib = good


def test_chooser_that_locates_nothing(box_trial: control.Trial) -> None:
    class Nothing(GraspPolicy):
        def propose(self, obs, rng):
            return GraspProposal(path="none")

    rec = box_trial.run(0, Nothing())
    assert rec.grade == 0.0 and rec.reason == "no grasp located (none)"


def test_bad_selections_are_user_errors(box_trial: control.Trial) -> None:
    with pytest.raises(ConfigError, match="strategy 's7'"):
        box_trial.run(0, "s7")
    with pytest.raises(ConfigError, match="finite"):
        box_trial.run(0, ExplicitParams(math.nan, 0.0))
    with pytest.raises(ConfigError, match="s1"):
        control.Trial("box", config=TrialConfig(strategy="nope"))
    with pytest.raises(ConfigError, match="--video"):
        box_trial.run(0, video="trial.gif")


# ---- determinism --------------------------------------------------------------------------------


def test_same_seed_same_record_and_images(box_trial: control.Trial) -> None:
    a = box_trial.run(5, keep_images=True)
    box_trial.run(6)  # another trial in between must not leak state
    b = box_trial.run(5, keep_images=True)
    # the same stored calibration (other tests in the suite may rewrite the shared cache file)
    with control.Trial("box", calib=box_trial.calib) as fresh:
        c = fresh.run(5, keep_images=True)
    assert a.to_json(wall=False) == b.to_json(wall=False) == c.to_json(wall=False)
    for other in (b, c):
        assert np.array_equal(a.images["top"], other.images["top"])
        assert len(a.images.get("side", [])) == len(other.images.get("side", []))
        for x, y in zip(a.images.get("side", []), other.images.get("side", []), strict=True):
            assert np.array_equal(x, y)
    assert box_trial.run(7).to_json(wall=False) != a.to_json(wall=False)


# ---- command line -------------------------------------------------------------------------------


def test_cli_json_has_the_issue_keys(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["trial", "--object", "box", "--seed", "1", "--f1", "0", "--f2", "0", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert ISSUE_KEYS <= set(out)
    assert out["object"] == "box" and out["seed"] == 1 and out["reason"] is None
    assert out["f1_mm"] == 0.0 and out["f2_deg"] == 0.0 and out["grade"] >= 90


def test_cli_refuses_bad_arguments(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["trial", "--f1", "3"]) == 2
    assert "--f1 and --f2 go together" in capsys.readouterr().err
    assert main(["trial", "--strategy", "s2", "--points", "1,2,3,4"]) == 2
    assert main(["trial", "--points", "1,2"]) == 2
    assert main(["trial", "--object", "no_such_thing"]) == 2


def test_video_is_written(box_trial: control.Trial, tmp_path) -> None:
    import imageio.v2 as imageio

    out = tmp_path / "trial.mp4"
    rec = box_trial.run(1, ExplicitParams(0.0, 0.0), video=out)
    reader = imageio.get_reader(str(out))
    frames = [f for f in reader]
    reader.close()
    w, h = TrialConfig().video_size
    assert frames[0].shape == (h, w, 3)
    # one frame per 1/25 s of simulated time, from the top image to the retreat
    assert abs(len(frames) - rec.sim_s * TrialConfig().video_fps) <= 3
    assert rec.to_json(wall=False) == box_trial.run(1, ExplicitParams(0.0, 0.0)).to_json(wall=False)


# ---- the learning subsystem's backend -----------------------------------------------------------


def test_cell_world_serves_the_paper_learner() -> None:
    world = control.CellWorld()
    try:
        res = run_trial(world, "stone3", make_policy("heuristic"), np.random.default_rng(0),
                        policy_rng=np.random.default_rng(3))
        rec = res.record
        assert rec.reason is None, rec.reason  # the heuristic only offers feasible (safe) grasps
        assert rec.grade >= 80 and None not in (rec.a1, rec.a2, rec.d9, rec.f1, rec.f2)
        assert rec.path == "heuristic" and rec.safe is True
        assert world.trial("stone3") is world.trial("stone3")  # compiled once per object
    finally:
        world.close()


def test_act_needs_the_latest_observation(box_trial: control.Trial) -> None:
    first = box_trial.observe(np.random.default_rng(0))
    box_trial.observe(np.random.default_rng(1))
    with pytest.raises(ConfigError, match="latest observe"):
        box_trial.act(first, GraspProposal(path="none"))


def test_observation_holds_no_simulator_state(box_trial: control.Trial) -> None:
    obs = box_trial.observe(np.random.default_rng(0))
    assert obs.image.shape == (576, 768) and obs.image.dtype == np.uint8
    assert obs.silhouette is not None and obs.object == "box" and obs.calibration is box_trial.calib
    assert not any(isinstance(v, (mujoco.MjData, mujoco.MjModel)) for v in vars(obs).values())
    box_trial.act(obs, GraspProposal(path="none"))


# ---- physics in which the quality parameters matter (slow) --------------------------------------


def test_heavy_bar_grade_falls_along_the_axis_light_bar_does_not() -> None:
    def mean_grade(t: control.Trial, f1: float) -> float:
        return float(np.mean([t.run(s, ExplicitParams(f1, 0.0)).grade for s in (0, 1, 2)]))

    with control.Trial(quality_table.bar(0.6)) as heavy:
        centred, mid, far = (mean_grade(heavy, f1) for f1 in (0.0, 0.05, 0.08))
    assert centred >= 90 and centred > mid > far and far <= 20
    with control.Trial(quality_table.bar(0.04)) as light:
        assert mean_grade(light, 0.08) >= 90


def test_wedge_beyond_the_friction_angle_is_squeezed_out() -> None:
    # pads: mu = 1.0 (assets/gripper.xml), friction angle 45 deg
    for beta, held in ((30, True), (50, False)):
        spec, x_grasp = quality_table.wedge(beta)
        with control.Trial(spec, config=TrialConfig(apply_safety=False)) as t:
            rec = quality_table.wedge_trial(t, spec, x_grasp, 0)
        assert abs(abs(math.degrees(rec.a1)) - beta) < 4 and abs(abs(math.degrees(rec.a2)) - beta) < 4
        if held:
            assert rec.reason is None and rec.grade >= 80
        else:
            # squeezed out while closing, or on the way up
            assert rec.grade == 0.0 and not rec.held
            assert rec.reason in (None, "nothing in the gripper after closing"), rec.reason


@pytest.mark.slow
def test_a_researchers_mesh() -> None:
    mesh = Path(__file__).resolve().parent / "fixtures" / "meshes" / "angle_block.STL"
    with control.Trial(objects.get_object(mesh, scale=0.0254)) as t:  # stored in inches (tests/fixtures/meshes/README.md)
        recs = [t.run(s, ExplicitParams(0.0, 0.0)) for s in range(2)]
    assert all(r.reason is None and r.grade >= 90 for r in recs), [r.reason for r in recs]


@pytest.mark.slow
@pytest.mark.smoke
def test_cli_end_to_end_with_video(tmp_path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "o2.mp4"
    code = main(["trial", "--object", "o2", "--seed", "3", "--json", "--video", str(out)])
    rec = json.loads(capsys.readouterr().out)
    assert code == (0 if rec["reason"] is None else 1)
    assert ISSUE_KEYS <= set(rec) and out.stat().st_size > 10_000


def test_cli_help_documents_the_exit_status_and_refuses_negative_seeds(capsys) -> None:
    with pytest.raises(SystemExit):
        main(["trial", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "Exit status: 0" in text and "1 when a step failed" in text and "2 on a user error" in text
    with pytest.raises(SystemExit) as info:
        main(["trial", "--seed", "-1"])
    assert info.value.code == 2 and "--seed" in capsys.readouterr().err


def test_cli_unwritable_video_is_one_line_exit_2(capsys) -> None:
    assert main(["trial", "--object", "box", "--video", "/proc/no/such/v.mp4"]) == 2  # was a traceback
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "--video" in err


# ---- the cell's heuristic -------------------------------------------------------------------------


def _lopsided_silhouette():
    import cv2  # noqa: PLC0415

    from grasp_cell import vision  # noqa: PLC0415

    img = np.zeros((400, 600), np.uint8)
    cv2.rectangle(img, (100, 180), (460, 220), 200, -1)  # a handle ...
    cv2.circle(img, (470, 200), 60, 200, -1)  # ... with a heavy head at one end
    return vision.analyse(img)


def test_cell_s5_spreads_f1_over_the_whole_length() -> None:
    sil = _lopsided_silhouette()
    assert sil.h2 > 1.3 * sil.h1  # lopsided: h1 (toward the head) is the short side
    cfg = TrialConfig()
    assert cfg.s5_f1_sigma_length is not None
    cell = get_strategy("s5", StrategyConfig(), sigma_length=cfg.s5_f1_sigma_length)
    study = get_strategy("s5", StrategyConfig())
    assert isinstance(cell, CellS5) and not isinstance(study, CellS5)
    rng = np.random.default_rng(3)
    f_cell = [g.f1 for g in (cell.draw(sil, rng) for _ in range(400)) if hasattr(g, "f1")]
    f_study = [g.f1 for g in (study.draw(sil, rng) for _ in range(400)) if hasattr(g, "f1")]
    assert cell.f1_sigma(sil) == pytest.approx(cfg.s5_f1_sigma_length * (sil.h1 + sil.h2))
    # the study's s5 keeps its Table 1 calibration (sigma = 0.25 h1) ...
    assert np.std(f_study) == pytest.approx(StrategyConfig().s5_f1_sigma_h1 * sil.h1, rel=0.2)
    # ... the cell's reaches along the whole object, toward both ends
    assert np.std(f_cell) > 1.5 * np.std(f_study)
    assert max(f_cell) > 0.5 * sil.h2 and min(f_cell) < -0.5 * sil.h1


def test_cell_kit_proposes_with_the_cell_heuristic(box_trial: control.Trial) -> None:
    assert isinstance(box_trial.kit.strategy("s5"), CellS5)
    sil = _lopsided_silhouette()
    kit = box_trial.kit
    assert kit.s5_sigma_length == TrialConfig().s5_f1_sigma_length
    # the kit's draw is the cell's s5 draw, seed for seed ...
    cell = get_strategy("s5", kit.strategies, sigma_length=kit.s5_sigma_length)
    for seed in range(5):
        f = kit.propose_s5(sil, np.random.default_rng(seed))
        g = cell.draw(sil, np.random.default_rng(seed))
        assert f is not None and all(math.isfinite(v) for v in f)
        assert f == (g.f1, g.f2)
    # ... spread over the whole length, not the study's 0.25 h1
    rng = np.random.default_rng(1)
    f1s = [f[0] for f in (kit.propose_s5(sil, rng) for _ in range(200)) if f is not None]
    assert len(f1s) > 150
    assert np.std(f1s) > 1.5 * StrategyConfig().s5_f1_sigma_h1 * sil.h1


# ---- step 8 only where it is seen ---------------------------------------------------------------


def test_put_back_changes_no_result(tmp_path: Path) -> None:
    """An experiment with and without step 8 writes the same trials.csv; each record differs only
    in what step 8 adds (put_back, its moves, the simulated time)."""
    import functools

    from grasp_cell.experiments.registry import experiment_config

    exp = experiment_config("2", "cell", iterations=(2,), baseline_iterations=0, objects=("o1", "o4", "cup"))
    csv = {}
    for put_back in (True, False):
        factory = functools.partial(control.CellWorld, put_back=put_back)
        run_kw(exp, factory, tmp_path / str(put_back), run_seed=3, progress=False, figures=False)
        csv[put_back] = (tmp_path / str(put_back) / "trials.csv").read_bytes()
    assert csv[True] == csv[False] and csv[True].count(b"\n") == 7

    seen, unseen = control.CellWorld(put_back=True), control.CellWorld()
    try:
        step8 = {"put_back", "sim_s", "moves"}
        for name, seed in (("o2", 0), ("box", 4)):
            a, b = (run_trial(w, name, make_policy("s5"), np.random.default_rng(seed)).record.to_json(wall=False)
                    for w in (seen, unseen))
            assert {k: v for k, v in a.items() if k not in step8} == {k: v for k, v in b.items() if k not in step8}
            assert b["put_back"] is None and "retreat" not in b["moves"] and b["sim_s"] < a["sim_s"]
            assert {k: a["moves"][k] for k in b["moves"]} == b["moves"]
            if a["reason"] is None:
                assert a["put_back"] is True and "retreat" in a["moves"]
    finally:
        seen.close()
        unseen.close()


def test_put_back_is_kept_for_trials_and_videos(box_trial: control.Trial, tmp_path: Path) -> None:
    assert box_trial.put_back  # a Trial (the trial/move commands) puts the object back
    with control.Trial("box", put_back=False, calib=box_trial.calib) as t:
        rec = t.run(1, ExplicitParams(0.0, 0.0))
        assert rec.put_back is None and "retreat" not in rec.moves
        rec = t.run(1, ExplicitParams(0.0, 0.0), video=tmp_path / "t.mp4")  # a video shows step 8
        assert rec.put_back is True and "retreat" in rec.moves
