"""The Gymnasium environment (grasp_cell.env.gym): spaces, seeding, actions, attempts, vectorising."""

from __future__ import annotations

import math
import multiprocessing
import os
import subprocess
import sys
import warnings

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")

from gymnasium.utils.env_checker import check_env  # noqa: E402

import grasp_cell.env  # noqa: E402
from grasp_cell.cell.control import CellWorld  # noqa: E402
from grasp_cell.cell.engines.batch import BatchConfig  # noqa: E402
from grasp_cell.env import ENV_ID, EnvRunSpec, GraspCellEnv, env_spec, make_env  # noqa: E402
from grasp_cell.errors import ConfigError  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


@pytest.fixture(scope="module")
def env():
    e = GraspCellEnv(env_spec(["o2", "cup"]))
    yield e
    e.close()


def _same_info(a: dict, b: dict) -> None:
    assert a.keys() == b.keys()
    for k in a:
        assert a[k] == b[k] or (isinstance(a[k], float) and math.isnan(a[k]) and math.isnan(b[k])), k


@pytest.mark.parametrize("kwargs", [{}, {"action": "points"}, {"observation": "vector"},
                                    {"render_mode": "rgb_array", "attempts": 2}],
                         ids=["params", "points", "vector-only", "render-attempts"])
def test_check_env_passes(kwargs):
    e = make_env(objects=["o2"], **kwargs)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # e.g. "use a [-1, 1] Box": f2 is the paper's +-90 deg
            check_env(e, skip_render_check=False)
    finally:
        e.close()


def test_registration_and_make():
    gymnasium.register_envs(grasp_cell.env)
    assert ENV_ID in gymnasium.registry
    e = gymnasium.make(ENV_ID, objects=["o2"], observation="vector")
    try:
        obs, info = e.reset(seed=0)
        assert info == {"object": "o2", "attempt": 0}
        assert e.observation_space.contains(obs)
    finally:
        e.close()


def test_make_by_module_path_without_import_and_missing_extra_message():
    """``make("grasp_cell.env:...")`` imports the package itself; without gymnasium the import is
    one line saying what to install."""
    env_vars = {**os.environ, "PYTHONPATH": ROOT}
    ok = subprocess.run(
        [sys.executable, "-c", "import gymnasium; e = gymnasium.make('grasp_cell.env:grasp_cell/GraspCell-v0', "
         "objects=['o2']); print(type(e.unwrapped).__name__); e.close()"],
        capture_output=True, text=True, env=env_vars, timeout=120)
    assert ok.returncode == 0, ok.stderr
    assert ok.stdout.strip() == "GraspCellEnv"
    missing = subprocess.run(
        [sys.executable, "-c", "import sys; sys.modules['gymnasium'] = None\n"
         "try:\n import grasp_cell.env\nexcept ImportError as e:\n print(e)"],
        capture_output=True, text=True, env=env_vars, timeout=60)
    assert missing.stdout.strip() == 'grasp_cell.env needs gymnasium: pip install -e ".[env]"'


def test_observation_and_reward(env):
    obs, info = env.reset(seed=0, options={"object": "o2"})
    assert obs["image"].shape == (576, 768) and obs["image"].dtype == np.uint8
    vec = obs["vector"]
    assert vec.dtype == np.float32 and vec.shape == (6,)
    assert 0 < vec[0] < 767 and 0 < vec[1] < 575 and 0 <= vec[2] < math.pi
    assert 0 < vec[3] <= vec[4] and vec[5] > 1000  # h1 is the shorter side; area in px
    _, reward, terminated, truncated, info = env.step(np.array([0.0, 0.0], np.float32))
    assert terminated and not truncated
    assert reward == pytest.approx(info["grade"] / 100) and 0 < reward <= 1
    assert info["object"] == "o2" and info["safe"] is True and info["reason"] is None
    for k in ("a1", "a2", "d9", "min_height"):
        assert isinstance(info[k], float) and math.isfinite(info[k]), k


def test_placement_is_the_experiments_placement(env):
    """reset(seed=s) with the object fixed places it as a runner trial seeded s does."""
    obs, _ = env.reset(seed=1234, options={"object": "cup"})
    world = CellWorld()
    try:
        direct = world.observe("cup", np.random.default_rng(1234))
    finally:
        world.close()
    assert np.array_equal(obs["image"], direct.image)


def test_same_seed_and_action_give_identical_results(env):
    other = make_env(objects=["o2", "cup"])
    try:
        runs = []
        for e in (env, other, env):
            obs, info0 = e.reset(seed=7)
            step = e.step([0.3, 0.1])
            runs.append((obs, info0, step))
            e.reset(seed=99)  # another trial in between must not leak into the next
            e.step([-0.2, 0.0])
    finally:
        other.close()
    (o1, i1, s1) = runs[0]
    for o2, i2, s2 in runs[1:]:
        assert np.array_equal(o1["image"], o2["image"]) and np.array_equal(o1["vector"], o2["vector"])
        assert i1 == i2
        assert s1[1] == s2[1] and s1[2:4] == s2[2:4]
        assert np.array_equal(s1[0]["image"], s2[0]["image"])
        _same_info(s1[4], s2[4])


@pytest.mark.parametrize("action, field", [([math.nan, 0.0], "f1"), ([0.0, 2.0], "f2"),
                                           ([1.5, 0.0], "f1"), ([0.0, -math.inf], "f2")])
def test_bad_action_is_a_value_error_naming_the_field(env, action, field):
    env.reset(seed=0, options={"object": "o2"})
    with pytest.raises(ValueError, match=rf"action {field} = "):
        env.step(action)
    # still usable: the same trial as a fresh episode gives
    _, reward, terminated, _, info = env.step([0.0, 0.0])
    env.reset(seed=0, options={"object": "o2"})
    _, reward2, _, _, info2 = env.step([0.0, 0.0])
    assert terminated and reward == reward2
    _same_info(info, info2)


def test_bad_action_shape_and_points_field():
    e = make_env(objects=["o2"], action="points")
    try:
        e.reset(seed=0)
        with pytest.raises(ValueError, match=r"shape \(2,\), expected \(4,\)"):
            e.step([1.0, 2.0])
        with pytest.raises(ValueError, match="action y2 = "):
            e.step([100.0, 100.0, 200.0, 576.0])
        with pytest.raises(ValueError, match="expected 4 real numbers"):
            e.step(["a", "b", "c", "d"])
        _, reward, terminated, _, info = e.step([0.0, 0.0, 0.0, 0.0])  # both snap to one pixel
        assert terminated and reward == 0.0 and "same boundary pixel" in info["reason"]
    finally:
        e.close()


def test_points_action_grasps_between_two_image_points(env):
    e = make_env(objects=["o2"], action="points")
    try:
        obs, _ = e.reset(seed=0)
        cx, cy, angle = (float(v) for v in obs["vector"][:3])
        # across the main axis through the centre of mass: the points snap to the two sides
        nx, ny = -math.sin(angle), math.cos(angle)
        a = [cx + 200 * nx, cy + 200 * ny, cx - 200 * nx, cy - 200 * ny]
        _, reward, _, _, info = e.step(np.clip(a, 0, [767, 575, 767, 575]))
        assert info["path"] == "points" and info["p1_px"] is not None
        assert reward > 0.5, info
    finally:
        e.close()


def test_unlocatable_and_unsafe_are_outcomes_not_exceptions(env):
    env.reset(seed=0, options={"object": "o2"})
    _, reward, terminated, _, info = env.step([0.5, -0.2])
    assert terminated and reward == 0.0 and info["reason"].startswith("unsafe grasp") and info["safe"] is False


def test_attempts_put_the_object_back_where_it_lay():
    e = make_env(objects=["o2"], attempts=3)
    try:
        obs0, _ = e.reset(seed=5)
        obs1, r, terminated, truncated, info = e.step([0.5, -0.2])  # unsafe: another attempt
        assert (r, terminated, truncated, info["attempt"]) == (0.0, False, False, 1)
        assert np.array_equal(obs0["image"], obs1["image"])
        obs2, r, terminated, _, info = e.step([0.0, 0.0])
        assert terminated and info["success"] and info["attempt"] == 2 and r > 0.8
        with pytest.raises(gymnasium.error.ResetNeeded):
            e.step([0.0, 0.0])
        e.reset(seed=5)
        for i in range(3):
            _, r, terminated, _, info = e.step([0.5, -0.2])
        assert terminated and info["attempt"] == 3 and not info["success"]
    finally:
        e.close()


def test_options_and_constructor_errors(env):
    with pytest.raises(ValueError, match="unknown key"):
        env.reset(options={"obj": "o2"})
    with pytest.raises(ValueError, match=r"options\['object'\]='o9'"):
        env.reset(options={"object": "o9"})
    with pytest.raises(ConfigError, match="action='xy'"):
        make_env(objects=["o2"], action="xy")
    with pytest.raises(ConfigError, match="attempts=0"):
        make_env(objects=["o2"], attempts=0)
    with pytest.raises(ConfigError, match="nosuch"):
        make_env(objects="nosuch")


@pytest.mark.parametrize("kwargs, message", [
    ({"success_grade": -5}, r"success_grade=-5: must be a grade in \(0, 100\]"),
    ({"success_grade": float("nan")}, r"success_grade=nan"),
    ({"success_grade": 500}, r"success_grade=500"),
    ({"success_grade": "80"}, r"success_grade='80'"),
    ({"objects": 42}, r"objects=42: give an object set's name, a TOML file or a list of object names"),
    ({"objects": ["o2", 7]}, r"objects: 7 is not an object name"),
])
def test_bad_constructor_values_are_one_line_errors(kwargs, message):
    """Regression: these were accepted (success_grade) or a bare TypeError (objects=42)."""
    with pytest.raises(ConfigError, match=r"^GraspCellEnv " + message):
        make_env(**{"objects": ["o2"], **kwargs})
    assert make_env(objects=["o2"], success_grade=100).success_grade == 100.0


def test_render_is_the_overview_frame():
    e = make_env(objects=["o2"], render_mode="rgb_array")
    try:
        e.reset(seed=0)
        frame = e.render()
        assert frame.ndim == 3 and frame.shape[2] == 3 and frame.dtype == np.uint8 and frame.std() > 0
    finally:
        e.close()


def test_make_vec_async_spawn_runs_and_leaves_no_process():
    gymnasium.register_envs(grasp_cell.env)
    # same-step autoreset: every step is a grasp (one-step episodes)
    venv = gymnasium.make_vec(ENV_ID, num_envs=2, vectorization_mode="async",
                              vector_kwargs={"context": "spawn",
                                             "autoreset_mode": gymnasium.vector.AutoresetMode.SAME_STEP},
                              objects=["o2", "cup"], observation="vector")
    pids = [p.pid for p in venv.processes]
    try:
        obs, _ = venv.reset(seed=[0, 1])
        assert obs.shape == (2, 6)
        for _ in range(4):
            obs, reward, terminated, truncated, info = venv.step(np.zeros((2, 2), np.float32))
            assert reward.shape == (2,) and terminated.all() and obs.shape == (2, 6)
            assert (reward > 0).all(), info["reason"]  # (0, 0): mid-axis, straight: these grasp
        assert set(info["object"]) <= {"o2", "cup"}
    finally:
        venv.close()
    assert not multiprocessing.active_children()
    for pid in pids:
        with pytest.raises(ProcessLookupError):
            os.kill(pid, 0)


@pytest.mark.filterwarnings("ignore::UserWarning")  # gymnasium logs the worker's error as it raises it
def test_forked_workers_refuse_to_render(env):
    """This process has built cells (the module's fixture): a forked worker must not render."""
    env.reset(seed=0)
    if "fork" not in multiprocessing.get_all_start_methods():
        pytest.skip("no fork on this platform")
    venv = gymnasium.vector.AsyncVectorEnv([lambda: make_env(objects=["o2"], observation="vector")],
                                           context="fork")
    try:
        with pytest.raises(Exception, match="spawn"):
            venv.reset(seed=0)
    finally:
        venv.close(terminate=True)


# ---- what a Gymnasium user expects ---------------------------------------------------------------


def test_valid_actions_are_sampled_and_masked(env):
    """85 % of uniform actions were refused: action_valid agrees with what step does, and
    sample_valid_action / action_mask find the valid ones without running physics."""
    env.reset(seed=3, options={"object": "o2"})
    rng = np.random.default_rng(0)
    uniform = [env.action_space.sample() for _ in range(40)]
    share = np.mean([env.action_valid(a) for a in uniform])
    mask = env.action_mask(9)
    grid = env.action_grid(9)
    assert grid.shape == (81, 2) and mask.shape == (81,) and 0 < mask.sum() < 81
    a = env.sample_valid_action(rng)
    assert a is not None and env.action_space.contains(a) and env.action_valid(a)
    bad = grid[np.flatnonzero(~mask)[0]]
    _, _, _, _, info = env.step(bad)  # a masked-out action is refused by the cell too
    assert info["reason"] is not None and info["grade"] == 0.0
    env.reset(seed=3, options={"object": "o2"})
    _, _, _, _, info = env.step(a)
    assert info["reason"] is None or "safe" not in str(info["reason"]), info["reason"]
    assert 0.0 <= share < 1.0


def test_normalised_spaces_channel_axis_and_resize():
    e = make_env(objects=["o2"], normalize=True, channel_axis=True, image_size=(96, 128))
    try:
        assert e.observation_space["image"].shape == (96, 128, 1)
        assert e.observation_space["vector"].low.min() == -1.0 and e.observation_space["vector"].high.max() == 1.0
        assert (e.action_space.low == -1).all() and (e.action_space.high == 1).all()
        obs, _ = e.reset(seed=1)
        assert e.observation_space.contains(obs) and obs["image"].dtype == np.uint8
        assert obs["image"].max() > 100  # the object is still there after the resize
        np.testing.assert_allclose(e.to_native([1.0, 0.0]), [1.0, 0.0], atol=1e-12)
        np.testing.assert_allclose(e.to_native([0.0, -1.0]), [0.0, -np.pi / 2], atol=1e-7)
        np.testing.assert_allclose(e.from_native(e.to_native([0.3, -0.2])), [0.3, -0.2], atol=1e-12)
        with pytest.raises(ValueError, match=r"must be a finite number in \[-1, 1\]"):
            e.step([0.0, 1.5])
        from gymnasium.utils.env_checker import check_env

        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # "the environment is different from the unwrapped version"
            check_env(e, skip_render_check=True)
    finally:
        e.close()
    with pytest.raises(ConfigError, match="image_size"):
        make_env(objects=["o2"], image_size=(4, 4))


def test_the_wrappers_are_the_presentation_and_keep_the_spaces_right():
    """Each wrapper alone: its space holds what it returns; the base env is the same numbers."""
    from grasp_cell.env.wrappers import ChannelAxis, NormalizeAction, NormalizeVector, ResizeImage

    base = GraspCellEnv(env_spec(["o2"]))
    raw, _ = base.reset(seed=2)
    for wrap in (NormalizeVector, lambda e: ResizeImage(e, (64, 80)), ChannelAxis, NormalizeAction,
                 lambda e: ChannelAxis(ResizeImage(e, (64, 80)))):
        w = wrap(base)
        obs, _ = w.reset(seed=2)
        assert w.observation_space.contains(obs), w
        assert w.action_space.contains(w.action_space.sample())
    assert ResizeImage(base, (64, 80)).observation_space["image"].shape == (64, 80)
    assert np.array_equal(NormalizeVector(base).observation(raw)["image"], raw["image"])
    vec = GraspCellEnv(env_spec(["o2"]), observation="vector")
    assert NormalizeVector(vec).observation_space.shape == (6,)
    for wrapper in (ChannelAxis, lambda e: ResizeImage(e, (64, 80))):
        with pytest.raises(ConfigError, match="no image"):
            wrapper(vec)
    with pytest.raises(ConfigError, match="size=5"):
        ResizeImage(base, 5)
    base.close()


def test_the_env_takes_the_runs_description():
    """GraspCellEnv(spec): the objects, realism, engine, success grade of a RunSpec; bad specs
    are refused by the run's own rules, naming the env's arguments."""
    import inspect

    from grasp_cell.cell.objects.sets import refs_for_names
    from grasp_cell.config import LearningConfig
    from grasp_cell.experiments.spec import RunSpec

    assert len(inspect.signature(GraspCellEnv).parameters) <= 10
    run = RunSpec(objects=refs_for_names(["o2"]), learning=LearningConfig(success_grade=90.0))
    e = GraspCellEnv(run, attempts=2)
    assert e.object_names == ("o2",) and e.success_grade == 90.0 and e.run_spec == EnvRunSpec(run)
    assert GraspCellEnv().object_names == tuple(r.name for r in env_spec().run.objects)
    from grasp_cell.experiments.registry import EXPERIMENTS

    one = EXPERIMENTS["1"].config  # no objects given: the experiment's
    assert GraspCellEnv(RunSpec(one)).object_names == tuple(one.objects)
    for bad, message in ((RunSpec(world="mechanical"), "world='mechanical'"),
                         (RunSpec(engine="warp", batch=BatchConfig(worlds=1), objects=run.objects),
                          None), ("o2", "spec='o2'")):
        if message is None:
            with pytest.raises(ConfigError, match="max_cells=3: not with engine='warp'"):
                GraspCellEnv(bad, max_cells=3)
            continue
        with pytest.raises(ConfigError, match=message):
            GraspCellEnv(bad)
    with pytest.raises(ConfigError, match="spec= with objects="):
        make_env(spec=EnvRunSpec(run), objects=["o2"])


def test_overview_frame_is_lit_and_the_trial_images_are_not_changed():
    e = make_env(objects=["o2"], render_mode="rgb_array")
    try:
        e.reset(seed=0)
        cell = e._world_now().trial("o2").cell
        top, side, dark = cell.render_top(), cell.render_side(), cell.render("overview")
        lit = e.render()
        assert lit.mean() > 1.4 * dark.mean()
        assert np.array_equal(cell.render_top(), top) and np.array_equal(cell.render_side(), side)
        assert np.array_equal(cell.render("overview"), dark)  # the model's light is put back
    finally:
        e.close()


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"engine": "bullet"}, "engine='bullet': choose one of mujoco, warp"),
    ({"engine": "warp", "render_mode": "rgb_array"}, "render_mode='rgb_array': not with engine='warp'"),
    ({"engine": "warp", "realism": "paper"}, "realism="),
    ({"engine": "warp", "max_cells": 2}, "max_cells=2: not with engine='warp'"),
    ({"batch": BatchConfig()}, "batch=: only with engine='warp'"),
    ({"engine": "warp", "batch": BatchConfig(worlds=0)}, "--worlds 0: must be >= 1"),
])
def test_engine_arguments_are_checked(kwargs, message):
    with pytest.raises(ConfigError) as err:
        make_env(objects=["o2"], **kwargs)
    assert message in str(err.value) and "\n" not in str(err.value)


@pytest.mark.slow
def test_warp_engine_env_steps_like_the_c_path():
    """The env on MuJoCo Warp (Warp's CPU device): the same placement and image-derived
    observation as the C path within the agreement tolerances, and a graded grasp."""
    pytest.importorskip("mujoco_warp", reason='the warp engine needs pip install -e ".[warp]"')
    c, w = make_env(objects=["o2"]), make_env(objects=["o2"], engine="warp")
    try:
        oc, _ = c.reset(seed=3)
        ow, _ = w.reset(seed=3)
        assert np.allclose(ow["vector"], oc["vector"], rtol=0.05, atol=2.0)
        action = np.array([0.0, 0.0], np.float32)
        _, rc, *_ , ic = c.step(action)
        _, rw, *_ , iw = w.step(action)
        assert iw["success"] == ic["success"] and iw["reason"] == ic["reason"] and abs(rw - rc) <= 0.1
    finally:
        c.close()
        w.close()


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"normalize": "no"}, "normalize='no': must be True or False"),
    ({"normalize": 1}, "normalize=1: must be True or False"),
    ({"channel_axis": 2}, "channel_axis=2: must be True or False"),
    ({"channel_axis": "no"}, "channel_axis='no': must be True or False"),
    ({"image_size": 5}, "image_size=5: give (height, width)"),
    ({"image_size": "96x128"}, "image_size='96x128': give (height, width)"),
    ({"objects": "nosuch"}, "objects='nosuch': give an object set"),
    ({"realism": "papr"}, "realism='papr': give a profile"),
    ({"realism": 5}, "realism=5: give a profile name"),
    ({"engine": "warp", "realism": "paper"}, "realism='paper': not with engine='warp'"),
])
def test_constructor_values_are_checked_and_errors_name_the_envs_arguments(kwargs, message):
    with pytest.raises(ConfigError) as err:
        make_env(**{"objects": ["o2"], **kwargs})
    text = str(err.value)
    assert text.startswith("GraspCellEnv ") and message in text, text
    assert "--" not in text and "RealismProfile(" not in text and "\n" not in text, text


@pytest.mark.parametrize("action", [["0", "0"], [True, False], [1 + 1j, 0.0], np.array([1, 0], complex),
                                    [0.0, None], "00"])
def test_an_action_of_anything_but_real_numbers_is_refused(env, action):
    env.reset(seed=0, options={"object": "o2"})
    with pytest.raises(ValueError, match="expected 2 real numbers"):
        env.step(action)
    with pytest.raises(ValueError, match="expected 2 real numbers"):
        env.action_valid(action)


def test_helper_arguments_are_one_line_errors_naming_the_value():
    e = make_env(objects=["o2"])
    for call, message in ((lambda: e.action_grid(-1), "action_grid n=-1"), (lambda: e.action_grid(2.5), "n=2.5"),
                          (lambda: e.action_mask(0), "n=0"),
                          (lambda: e.sample_valid_action(None), "sample_valid_action rng=None"),
                          (lambda: e.sample_valid_action(np.random.default_rng(0), tries=0), "tries=0")):
        with pytest.raises(ConfigError, match=message.replace("(", r"\(")):
            call()
    assert e.action_grid(1).shape == (1, 2)


def test_make_refuses_a_render_mode_the_env_does_not_declare():
    assert GraspCellEnv.metadata["render_modes"] == ["rgb_array"]
    with pytest.raises(ConfigError, match="render_mode='human': choose one of None, rgb_array"):
        gymnasium.make(ENV_ID, objects=["o2"], render_mode="human")
    e = gymnasium.make(ENV_ID, objects=["o2"], render_mode="rgb_array_list")  # Gymnasium's frame collection
    assert e.unwrapped.render_mode == "rgb_array" and e.render_mode == "rgb_array_list"
    e.close()
