"""Realism profiles: seeded per-trial noise, clean = today's cell, the sensor's noise
level against its parameters, calibration under lens distortion, profile files."""

from __future__ import annotations

import json
import re
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from grasp_cell.cell.camera import calibration, realism, sensor
from grasp_cell.cell.camera.realism import PROFILES, SensorConfig, load_profile, profile_from_dict
from grasp_cell.cell.camera.sensor import Sensor
from grasp_cell.cell.control import Trial
from grasp_cell.cell.objects.lookup import get_object
from grasp_cell.cell.workcell import Workcell
from grasp_cell.cli import main
from grasp_cell.errors import ConfigError
from grasp_cell.experiments.runner import check_params

PAPER = PROFILES["paper"]


@pytest.fixture(scope="module")
def o2():
    return get_object("o2")


def _frames(cell: Workcell, seed: int) -> tuple[np.ndarray, np.ndarray]:
    cell.reset(np.random.default_rng(seed))
    return cell.render_top(), cell.render_side()


def test_same_seed_same_noisy_images_different_seed_different(o2) -> None:
    with Workcell(o2, realism=PAPER) as a, Workcell(o2, realism=PAPER) as b:
        top_a, side_a = _frames(a, 3)
        top_b, side_b = _frames(b, 3)
        assert np.array_equal(top_a, top_b) and np.array_equal(side_a, side_b)
        top_c, side_c = _frames(b, 4)
        assert not np.array_equal(top_a, top_c) and not np.array_equal(side_a, side_c)
        # the same placement again (seed 3) after another trial: the same frames, nothing carried over
        top_d, _ = _frames(b, 3)
        assert np.array_equal(top_a, top_d)


def test_realism_does_not_shift_the_placement_draws(o2) -> None:
    with Workcell(o2) as clean, Workcell(o2, realism=PROFILES["harsh"]) as harsh:
        for seed in (0, 7):
            r1, r2 = np.random.default_rng(seed), np.random.default_rng(seed)
            clean.reset(r1)
            harsh.reset(r2)
            assert np.array_equal(clean.object_pose()[0], harsh.object_pose()[0])
            assert r1.bit_generator.state == r2.bit_generator.state  # nothing drawn from it
            assert r1.random() == r2.random()


def test_trial_generator_reads_the_state_and_draws_nothing() -> None:
    rng = np.random.default_rng(11)
    before = json.dumps(rng.bit_generator.state, default=str)
    g1 = realism.trial_generator(rng).random(4)
    assert json.dumps(rng.bit_generator.state, default=str) == before
    assert np.array_equal(g1, realism.trial_generator(np.random.default_rng(11)).random(4))
    assert not np.array_equal(g1, realism.trial_generator(np.random.default_rng(12)).random(4))


def test_clean_is_todays_cell_byte_for_byte(o2) -> None:
    assert PROFILES["clean"].clean and realism.active(PROFILES["clean"]) is None
    assert not PAPER.clean
    with Workcell(o2) as plain, Workcell(o2, realism=PROFILES["clean"]) as clean:
        assert clean._scene_realism is None  # the clean path never calls into realism
        for seed in (0, 5):
            assert all(np.array_equal(x, y) for x, y in zip(_frames(plain, seed), _frames(clean, seed)))
    with Trial(o2) as t0, Trial(o2, realism=PROFILES["clean"]) as t1:
        assert t0.run(2).to_json(wall=False) == t1.run(2).to_json(wall=False)


def test_the_profile_changes_the_images_and_restores_the_model(o2) -> None:
    with Workcell(o2) as plain, Workcell(o2, realism=PAPER) as real:
        top0, side0 = _frames(plain, 1)
        top1, side1 = _frames(real, 1)
        assert np.abs(top0.astype(int) - top1.astype(int)).mean() > 0.5
        assert np.abs(side0.astype(int) - side1.astype(int)).mean() > 0.5
        sr = real._scene_realism
        sr.restore()
        for field in ("light_diffuse", "light_dir", "cam_pos", "cam_quat", "mat_rgba", "geom_rgba"):
            assert np.array_equal(getattr(real.model, field), sr._nominal[field]), field


@pytest.mark.parametrize("name", ["paper", "harsh"])
@pytest.mark.parametrize("level", [20, 128, 230])
def test_noise_level_on_a_flat_patch_matches_the_profile(name: str, level: int) -> None:
    cfg = PROFILES[name].sensor
    sensor = Sensor(cfg, (576, 768), focal_px=1300.0)
    out = sensor.apply(np.full((576, 768), level, np.uint8), np.random.default_rng(0))
    win = np.s_[188:388, 284:484]  # 200 x 200 px at the centre (vignetting < 3 % there)
    expected = level * sensor.vignette[win]
    residual = out[win] - expected
    want = cfg.noise_dn(float(expected.mean()))
    assert abs(residual.mean()) < 0.05
    assert residual.std() == pytest.approx(want, rel=0.05), (residual.std(), want)
    # vignetting: the corner gets (1 - vignetting) of the light
    assert sensor.vignette[0, 0] == pytest.approx(1 - cfg.vignetting)
    assert out[:20, :20].mean() == pytest.approx((level * sensor.vignette[:20, :20]).mean(), abs=0.5)


def test_noise_model_in_electrons() -> None:
    cfg = SensorConfig(full_well_e=10000.0, read_noise_e=100.0)
    # at full scale: 10000 e-, shot noise 100 e- and read noise 100 e-: sqrt(2) x 100 e- = 3.61 DN
    assert cfg.noise_dn(255) == pytest.approx(np.sqrt(2 * 100**2 * (255 / 1e4) ** 2 + 1 / 12))
    assert SensorConfig().noise_dn(100) == pytest.approx(np.sqrt(1 / 12))


@pytest.mark.parametrize("name", ["paper", "harsh"])
def test_distorted_camera_still_calibrates_within_the_stated_error(name: str, tmp_path: Path) -> None:
    profile = PROFILES[name]
    calib = calibration.calibrate(realism=profile)
    clean = calibration.calibrate()
    assert calib.check_error_mm <= profile.calibration_error_mm
    # the lens is really in the calibration images: the planar mapping fits them less well
    assert calib.check_error_mm > clean.check_error_mm
    cfg = replace(calibration.CalibrationConfig(), file=tmp_path / "c.json")
    assert calibration.calibration_file(cfg, profile) != calibration.calibration_file(cfg)
    assert calibration.calibration_file(cfg, PROFILES["clean"]) == calibration.calibration_file(cfg)


def test_distortion_maps_move_the_corner_by_the_stated_amount() -> None:
    mx, my = sensor.distortion_maps(768, 576, 1300.0, -0.02)
    c = np.array([383.5, 287.5])
    # the distorted corner pixel shows the ideal image 1/(1 - 0.02) further out
    assert np.hypot(mx[0, 0] - c[0], my[0, 0] - c[1]) == pytest.approx(np.hypot(*c) / 0.98, rel=1e-4)
    back = sensor.undistort_points(np.array([[0.0, 0.0]]), 768, 576, 1300.0, -0.02)
    assert back[0] == pytest.approx([mx[0, 0], my[0, 0]], abs=1e-3)


def test_profile_files_load_and_bad_keys_are_named(tmp_path: Path) -> None:
    f = tmp_path / "mine.toml"
    f.write_text('[sensor]\nfull_well_e = 30000\nread_noise_e = 40\n[geometry]\ndistortion = -0.02\n')
    p = load_profile(f)
    assert p.name == "mine" and p.sensor.read_noise_e == 40.0 and p.geometry.distortion == -0.02
    assert load_profile("paper") is PAPER and load_profile(None).clean
    for body, key in (({"sensor": {"read_noise_e": -1}}, "read_noise_e"),
                      ({"sensor": {"full_well_e": float("nan")}}, "full_well_e"),
                      ({"sensor": {"bits": "8"}}, "bits"), ({"lighting": {"glare": 1}}, "glare"),
                      ({"optics": {}}, "optics"), ({"appearance": {"object_grey": [0.9, 0.1]}}, "object_grey")):
        with pytest.raises(ConfigError, match=key):
            profile_from_dict(body, "x.toml")
    with pytest.raises(ConfigError, match="--realism"):
        load_profile("sharp")


def test_run_json_records_the_profile_and_refuses_another(tmp_path: Path) -> None:
    check_params(tmp_path, {"seeds": 1})
    with pytest.raises(ConfigError, match="realism"):
        check_params(tmp_path, {"seeds": 1, "realism": PAPER.to_dict()})
    other = tmp_path / "b"
    other.mkdir()
    check_params(other, {"seeds": 1, "realism": PAPER.to_dict()})
    with pytest.raises(ConfigError, match="realism"):
        check_params(other, {"seeds": 1})


def test_cli_lists_every_parameter_with_units(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["realism", "--list"]) == 0
    out = capsys.readouterr().out
    for name in PROFILES:
        assert out.count(f"{name}: ") == 1
    assert "sensor.read_noise_e = 50.0 [e- rms]" in out and "geometry.bump_rad = 0.087 [rad (+-)]" in out
    assert main(["realism", "--toml", "harsh"]) == 0
    text = capsys.readouterr().out
    path = Path(__file__).parent / "_harsh_roundtrip.toml"
    try:
        path.write_text(text)
        assert load_profile(path).digest() == PROFILES["harsh"].digest()
    finally:
        path.unlink()


def test_mechanical_world_refuses_a_profile() -> None:
    from grasp_cell.experiments.spec import RunSpec  # noqa: PLC0415
    from grasp_cell.experiments.worlds import world_factory  # noqa: PLC0415

    with pytest.raises(ConfigError, match="the mechanical model has no cameras"):
        RunSpec(world="mechanical", realism=PAPER).check()
    assert world_factory("cell", realism=PROFILES["clean"]).__name__ == "CellWorld"


def test_every_parameter_has_a_unit_bounds_and_a_justification() -> None:
    from dataclasses import fields

    for cls in (realism.RealismProfile, realism.SensorConfig, realism.LightingConfig,
                realism.AppearanceConfig, realism.GeometryConfig):
        for f in fields(cls):
            if f.name in ("name", "description") or f.name in realism._SECTIONS:
                continue
            lo, hi = f.metadata["bounds"]
            assert lo <= hi and f.metadata["doc"] and f.name in realism.UNITS, f.name
    for p in PROFILES.values():  # the shipped profiles are within their own bounds
        assert realism.profile_from_dict(p.to_dict(), "x", p.name) == p


ABSURD = [("sensor", "read_noise_e", 1e300, "[0, 1000]"), ("sensor", "blur_px", [400, 400], "[0, 10]"),
          ("sensor", "full_well_e", 1e-300, "[1000, 1e+06]"), ("geometry", "bump_m", 5, "[0, 0.05]"),
          ("lighting", "direction_sigma_rad", 3.0, "[0, 0.8]"), ("sensor", "exposure_sigma", 50, "[0, 1]")]


@pytest.mark.parametrize(("section", "key", "value", "bounds"), ABSURD)
def test_physically_absurd_values_name_the_key_value_and_range(section: str, key: str, value: object, bounds: str,
                                                               tmp_path: Path,
                                                               capsys: pytest.CaptureFixture[str]) -> None:
    cls = realism._SECTIONS[section]
    python_value = tuple(value) if isinstance(value, list) else value
    with pytest.raises(ConfigError, match=rf"{section}\.{key} = .*{re.escape(bounds)}"):
        cls(**{key: python_value})
    with pytest.raises(ConfigError, match=rf"x\.toml: {section}\.{key} = .*{re.escape(bounds)}"):
        profile_from_dict({section: {key: value}}, "x.toml")
    f = tmp_path / "absurd.toml"
    f.write_text(f"[{section}]\n{key} = {json.dumps(value)}\n")
    assert main(["realism", "--check", str(f)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"{section}.{key}" in err[0] and bounds in err[0] and "absurd.toml" in err[0], err


def test_a_renamed_copy_resumes_and_a_changed_one_names_the_parameter(tmp_path: Path) -> None:
    check_params(tmp_path, {"seeds": 1, "realism": PAPER.to_dict()})
    before = (tmp_path / "run.json").read_bytes()
    renamed = replace(PAPER, name="mine", description="my copy of paper")
    check_params(tmp_path, {"seeds": 1, "realism": renamed.to_dict()})  # the same parameters: resumes
    assert (tmp_path / "run.json").read_bytes() == before
    changed = replace(renamed, sensor=replace(PAPER.sensor, read_noise_e=60.0))
    with pytest.raises(ConfigError, match=r"realism sensor\.read_noise_e: 50\.0 -> 60\.0"):
        check_params(tmp_path, {"seeds": 1, "realism": changed.to_dict()})
    with pytest.raises(ConfigError, match=r"realism: paper -> clean"):
        check_params(tmp_path, {"seeds": 1})
