"""Tests of grasp_cell.cell.engines.batch (the warp engine). Without the [warp] extra only the checks that
need no MuJoCo Warp run; the physics tests are slow (Warp's CPU device steps ~10-100 world-steps/s
and compiles its kernels for minutes on first use) and skip with the reason when it is missing."""

from __future__ import annotations

import math
import sys

import numpy as np
import pytest

from grasp_cell.cell.engines.batch import WARP_MISSING, BatchConfig, import_warp
from grasp_cell.errors import ConfigError
from grasp_cell.experiments.registry import experiment_config
from grasp_cell.experiments.spec import Execution, RunSpec

try:
    import mujoco_warp  # noqa: F401
except ImportError:  # the [warp] extra is not installed
    HAVE_WARP = False
else:
    HAVE_WARP = True

needs_warp = pytest.mark.skipif(not HAVE_WARP, reason='MuJoCo Warp is not installed (pip install -e ".[warp]")')


def test_batch_config_checks():
    BatchConfig().check()
    with pytest.raises(ConfigError, match="--worlds 0"):
        BatchConfig(worlds=0).check()
    with pytest.raises(ConfigError, match="renderer 'pov'"):
        BatchConfig(renderer="pov").check()
    with pytest.raises(ConfigError, match="--device 'tpu'"):
        BatchConfig(device="tpu").check()


def test_missing_warp_is_one_line(monkeypatch):
    monkeypatch.setitem(sys.modules, "mujoco_warp", None)  # import fails as if not installed
    with pytest.raises(ConfigError) as exc:
        import_warp()
    assert str(exc.value).startswith(WARP_MISSING) and "\n" not in str(exc.value)


def test_engine_warp_refuses_workers_and_mechanical(tmp_path):
    from grasp_cell.cli import main

    base = ["experiment", "1", "--engine", "warp", "--no-progress"]
    with pytest.raises(ConfigError, match="--engine warp with --workers / --executor ray: .* use --worlds"):
        RunSpec(experiment_config("1"), engine="warp").check(Execution(workers=2))
    with pytest.raises(ConfigError, match="--backend cell"):
        RunSpec(experiment_config("1", "mechanical"), world="mechanical", engine="warp").check()
    with pytest.raises(ConfigError, match="--engine 'jax'"):
        RunSpec(experiment_config("1"), engine="jax").check()
    assert main([*base, "--workers", "2", "--out", str(tmp_path / "a")]) == 2
    assert not (tmp_path / "a").exists()


def _batch_records(obj: str, seeds: list[int], renderer: str = "warp"):
    from grasp_cell.cell.control import Trial
    from grasp_cell.cell.engines.batch import BatchTrial
    from grasp_cell.grasping.policies import make_policy
    from grasp_cell.trial import ask_policy

    bt = BatchTrial(Trial(obj), BatchConfig(worlds=len(seeds), renderer=renderer))
    try:
        rngs = [np.random.default_rng(s) for s in seeds]
        obs = bt.observe_many(rngs, seeds, keep_images=True)
        props = [ask_policy(make_policy("s5"), o, r) for o, r in zip(obs, rngs)]
        return bt.act_many(list(zip(obs, props)))
    finally:
        bt.close()


@pytest.mark.slow
@needs_warp
def test_batch_is_deterministic_and_agrees_with_the_c_path():
    """Two worlds of o2 (seeds 0, 1) twice on Warp's CPU device: the same records and images; and
    against MuJoCo C: the same held, grades within 2 points, features within a pixel."""
    from grasp_cell.cell.control import Trial

    seeds = [0, 1]
    a = _batch_records("o2", seeds)
    b = _batch_records("o2", seeds)
    for ra, rb in zip(a, b):
        assert ra.to_json(wall=False) == rb.to_json(wall=False)
        assert np.array_equal(ra.images["top"], rb.images["top"])
        assert all(np.array_equal(x, y) for x, y in zip(ra.images["side"], rb.images["side"]))
    with Trial("o2") as t:
        ref = [t.run(s) for s in seeds]
    one_px = math.atan(1 / 6)  # VisionConfig.normal_neighbour_px: one pixel turns a normal by this
    for c, w in zip(ref, a):
        assert w.reason is None and c.reason is None
        assert w.held == c.held
        assert abs(w.grade - c.grade) <= 2.0
        assert abs(w.a1 - c.a1) <= one_px and abs(w.a2 - c.a2) <= one_px
        assert abs(w.d9 - c.d9) <= 1.0 / math.dist(c.p1_px, c.p2_px)
        assert w.put_back is None and w.sim_s > 2.0 and w.renders == 1 + t.config.side_frames


def test_experiment_command_on_the_warp_engine_runs_to_the_end(tmp_path, monkeypatch, capsys):
    """``experiment 1 --engine warp`` through the lock-step executor to its summary line, its batch
    world's driver on plain MuJoCo worlds; trials.csv has the bytes of the C engine's run."""
    from grasp_cell.cell.engines import batch
    from grasp_cell.cli import main

    real = batch.BatchWorld
    monkeypatch.setattr(batch, "BatchWorld", lambda **kw: real(**kw, worlds=batch.MujocoWorlds))
    args = ["experiment", "1", "--sessions", "1", "--iterations", "1", "--baseline-iterations", "1",
            "--no-progress"]
    assert main([*args, "--engine", "warp", "--worlds", "2", "--out", str(tmp_path / "warp")]) == 0
    out = capsys.readouterr().out
    assert "2 world(s) in lock-step" in out and "wrote" in out
    assert main([*args, "--workers", "1", "--out", str(tmp_path / "c")]) == 0
    assert (tmp_path / "warp" / "trials.csv").read_bytes() == (tmp_path / "c" / "trials.csv").read_bytes()
    assert '"backend": "cell+warp"' in (tmp_path / "warp" / "run.json").read_text()


def _steps_and_frames(monkeypatch: pytest.MonkeyPatch) -> dict[int, list[tuple[str, object]]]:
    """Every physics step and every image, per MjData (by id), while the patch is in place:
    consecutive steps merged into one count."""
    import mujoco

    from grasp_cell.cell.workcell import Workcell

    seen: dict[int, list[tuple[str, object]]] = {}

    def add(key: int, kind: str, value: object) -> None:
        seq = seen.setdefault(key, [])
        if kind == "steps" and seq and seq[-1][0] == "steps":
            seq[-1] = ("steps", int(seq[-1][1]) + int(value))  # type: ignore[call-overload]
        else:
            seq.append((kind, value))

    real_step, real_image = mujoco.mj_step, Workcell.image

    def step(m, d, nstep=1):
        add(id(d), "steps", nstep)
        real_step(m, d, nstep)

    def image(self, camera, data=None):
        add(id(self.data if data is None else data), "image", camera)
        return real_image(self, camera, data)

    monkeypatch.setattr(mujoco, "mj_step", step)
    monkeypatch.setattr(Workcell, "image", image)
    return seen


def _comparable(record) -> dict:
    """A record without its wall-clock fields and images (compared apart)."""
    d = record.to_json()
    for k in ("wall_s", "timings_s"):
        d.pop(k, None)
    return d


@pytest.mark.parametrize("obj, seeds", [("o2", [0, 1]), ("o4", [3, 5, 7])])
def test_both_drivers_issue_the_same_steps_and_frames(monkeypatch, obj, seeds):
    """The trial's one script on its two drivers: the C path (one world, ``Workcell.run``) and the
    lock-step driver of the batch engine over plain MuJoCo worlds (no Warp needed) issue, trial for
    trial, the same physics steps between the same frames, and so give the same records and images."""
    from grasp_cell.cell.control import Trial
    from grasp_cell.cell.engines.batch import BatchTrial, MujocoWorlds
    from grasp_cell.grasping.policies import make_policy
    from grasp_cell.trial import ask_policy

    with Trial(obj, put_back=False) as c_trial, Trial(obj, calib=c_trial.calib, put_back=False) as b_trial:
        bt = BatchTrial(b_trial, BatchConfig(worlds=len(seeds)), worlds=MujocoWorlds)
        seen = _steps_and_frames(monkeypatch)
        c_records, c_seqs = [], []
        for s in seeds:
            c_records.append(c_trial.run(s, make_policy("s5"), keep_images=True))
            c_seqs.append(seen.pop(id(c_trial.cell.data)))
        rngs = [np.random.default_rng(s) for s in seeds]
        obs = bt.observe_many(rngs, seeds, keep_images=True)
        props = [ask_policy(make_policy("s5"), o, r) for o, r in zip(obs, rngs)]
        b_records = bt.act_many(list(zip(obs, props)))
        b_seqs = [seen.pop(id(d)) for d in bt.batch.data]
    assert not seen  # no other MjData stepped or imaged
    for s, c_seq, b_seq, c_rec, b_rec in zip(seeds, c_seqs, b_seqs, c_records, b_records):
        assert sum(1 for kind, _ in c_seq if kind == "image") == c_rec.renders >= 1
        assert b_seq == c_seq, f"seed {s}: the drivers issued different steps or frames"
        assert _comparable(b_rec) == _comparable(c_rec)
        assert c_rec.images.keys() == b_rec.images.keys()
        assert np.array_equal(c_rec.images["top"], b_rec.images["top"])
        for a, b in zip(c_rec.images.get("side", []), b_rec.images.get("side", [])):
            assert np.array_equal(a, b)
    assert any(r.reason is None for r in c_records)  # at least one trial got to its grade


def test_a_batch_trial_never_puts_back():
    from grasp_cell.cell.control import Trial
    from grasp_cell.cell.engines.batch import BatchTrial, MujocoWorlds

    with Trial("o1") as t, pytest.raises(ConfigError, match="put_back=False"):
        BatchTrial(t, BatchConfig(worlds=1), worlds=MujocoWorlds)
