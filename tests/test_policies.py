"""The grasp-policy interface: every registered policy runs in both worlds; policies by import
path; a learner's state saved and loaded through the policy; clear errors for bad names."""

from __future__ import annotations

import csv
import json
import sys
import textwrap
from dataclasses import replace

import numpy as np
import pytest
from _runs import run as run_kw

from grasp_cell.cell import control
from grasp_cell.cli import main
from grasp_cell.config import LearningConfig
from grasp_cell.errors import ConfigError, MemoryFileError
from grasp_cell.experiments import registry
from grasp_cell.experiments.worlds import world_factory
from grasp_cell.grasping.policies import DESIGNED, POLICIES, GraspPolicy, PaperLearner, make_policy
from grasp_cell.study.world import MechanicalWorld
from grasp_cell.trial import GraspProposal, Observation, TrialRecord, run_trial

EXPLICIT = {"f1f2": {"f1": 0.0, "f2": 0.0}, "points": {"p1": (300.0, 250.0), "p2": (420.0, 330.0)}}


def policy(name: str) -> GraspPolicy:
    return make_policy(name, **EXPLICIT.get(name, {}))


@pytest.fixture(scope="module")
def cell_world():
    world = control.CellWorld()
    yield world
    world.close()


#: the trials below that fail, and the step they fail at, for these seeds: every other policy's
#: trial must run to the end (a policy that always fails must not pass)
MECHANICAL_FAILS = {"points": "no grasp located"}  # the explicit pixels lie off the model's image
CELL_FAILS = {"s1": "no safe grasp in 20 s1 draws", "points": "unsafe grasp: finger at p1",
              "knn": "unsafe grasp: finger at p2"}  # knn: its warm-up's uniform draw


@pytest.mark.parametrize("name", list(POLICIES))
def test_every_policy_runs_on_the_mechanical_model(name):
    world = MechanicalWorld()
    pol = policy(name)
    for seed in range(3):
        res = run_trial(world, "cone03", pol, np.random.default_rng(seed), np.random.default_rng((seed, 1)))
        assert isinstance(res.proposal, GraspProposal) and isinstance(res.record, TrialRecord)
        rec = res.record
        assert 0.0 <= rec.grade <= 100.0 and rec.path == res.proposal.path
        if name in MECHANICAL_FAILS:
            assert rec.reason.startswith(MECHANICAL_FAILS[name]) and rec.grade == 0.0
        else:
            assert rec.reason is None and res.proposal.located, rec.reason


@pytest.mark.parametrize("name", list(POLICIES))
def test_every_policy_runs_one_cell_trial(cell_world, name):
    res = run_trial(cell_world, "o2", policy(name), np.random.default_rng(4), np.random.default_rng(5))
    rec = res.record
    assert 0.0 <= rec.grade <= 100.0 and rec.object == "o2"
    if name in CELL_FAILS:
        assert rec.reason.startswith(CELL_FAILS[name]) and rec.grade == 0.0
    else:
        assert rec.path == res.proposal.path
        # o2 is easy: every other policy's grasp closes on it and lifts it to the side camera
        assert rec.reason is None, rec.reason
        assert rec.gripper == "closed_on_object" and rec.held and rec.grade > 50.0


def test_same_policies_same_seed_same_trial(cell_world):
    a = run_trial(cell_world, "o2", policy("s5"), np.random.default_rng(1)).record
    b = run_trial(cell_world, "o2", policy("s5"), np.random.default_rng(1)).record
    assert a.to_json(wall=False) == b.to_json(wall=False)


def test_learner_state_goes_through_the_policy(tmp_path):
    world = MechanicalWorld()
    learner = PaperLearner()
    for seed in range(30):
        run_trial(world, f"cone{seed % 5:02d}", learner, np.random.default_rng(seed))
    assert learner.memory.examples, "30 s5 trials store some grasps"
    learner.save(tmp_path / "memory.json")
    again = make_policy("learner")
    again.load(tmp_path / "memory.json")
    assert again.state() == learner.state()
    assert make_policy("s3").state() is None
    with pytest.raises(ConfigError, match="no state to save"):
        make_policy("s3").save(tmp_path / "x.json")


def test_unknown_policy_lists_the_valid_ones():
    with pytest.raises(ConfigError, match=r"policy 'nope': choose one of s1, s2, s3, s4, s5, .*learner"):
        make_policy("nope")
    with pytest.raises(ConfigError, match="cannot import"):
        make_policy("no_such_module_xyz:P")
    with pytest.raises(ConfigError, match="finite"):
        make_policy("f1f2", f1=float("nan"), f2=0.0)


# ---- a researcher's own policy, given by import path ---------------------------------------------

MY_POLICY = '''
from grasp_cell.grasping.policies import GraspPolicy
from grasp_cell.trial import GraspProposal


class Widest(GraspPolicy):
    """Grasps across the main axis through the centre of mass, and counts what it was told."""

    name = "widest"

    def __init__(self):
        self.told = 0

    def propose(self, obs, rng):
        ij = obs.kit.locate(obs.silhouette, 0.0, 0.0)
        if ij is None:
            return GraspProposal(path=self.name, reason="nothing across the centre")
        return GraspProposal(path=self.name, f1=0.0, f2=0.0, p1=ij[0], p2=ij[1])

    def update(self, obs, proposal, record):
        self.told += 1
        return {}
'''


@pytest.fixture()
def my_policy_module(tmp_path, monkeypatch):
    (tmp_path / "my_grasping.py").write_text(textwrap.dedent(MY_POLICY))
    monkeypatch.syspath_prepend(str(tmp_path))
    yield "my_grasping:Widest"
    sys.modules.pop("my_grasping", None)


def test_import_path_policy_runs_in_trial(my_policy_module, capsys):
    assert main(["trial", "--object", "o2", "--seed", "3", "--policy", my_policy_module, "--json"]) in (0, 1)
    out = json.loads(capsys.readouterr().out)
    # the policy's grasp (across the main axis through the centre) was located and ran to the end
    assert out["path"] == "widest" and out["reason"] is None, out["reason"]
    assert out["p1_px"] is not None and out["held"] and out["grade"] > 0.0


def test_import_path_policy_runs_in_experiment(my_policy_module, tmp_path, capsys):
    args = ["experiment", "1", "--backend", "mechanical", "--iterations", "2", "--baseline-iterations", "1",
            "--policy", my_policy_module, "--out", str(tmp_path / "x"), "--no-progress"]
    assert main(args) == 0
    rows = (tmp_path / "x" / "trials.csv").read_text().splitlines()
    learn = [r for r in rows[1:] if ",learn," in r]
    assert learn and all(",widest," in r for r in learn)
    assert not (tmp_path / "x" / "memory.json").exists()  # no memory: nothing to save
    summary = capsys.readouterr().out.strip().splitlines()[-1]
    assert "wrote " in summary and "memory.json" not in summary and "table2.md" not in summary  # only the files written
    assert main(["experiment", "1", "--backend", "mechanical", "--policy", "nope", "--out",
                 str(tmp_path / "y"), "--no-progress"]) == 2
    assert "policy 'nope'" in capsys.readouterr().err and not (tmp_path / "y").exists()


class _Bad(GraspPolicy):
    """Proposes what it is given, whatever the object."""

    name = "bad"

    def __init__(self, p1, p2, none=False):
        self.p1, self.p2, self.none = p1, p2, none

    def propose(self, obs, rng):
        return None if self.none else GraspProposal(path=self.name, f1=0.0, f2=0.0, p1=self.p1, p2=self.p2)


@pytest.mark.parametrize("p1, p2, none, message", [
    (float("nan"), 3, False, r"p1 = nan is not an integer index into the object's boundary \(0\.\.\d+\)"),
    (2.0, 3, False, r"p1 = 2.0 is not an integer index"),
    (1, 10**9, False, r"p2 = 1000000000 is outside the object's boundary \(0\.\.\d+\)"),
    (-1, 3, False, r"p1 = -1 is outside the object's boundary"),  # Python would wrap it to a real pixel
    (np.int64(-5), 3, False, r"p1 = -5 is outside"),
    (True, 3, False, r"p1 = True is not an integer index"),
    (4, None, False, r"p1 = 4 and p2 = None: give both"),
    (None, None, True, r"propose\(\) returned None, not a GraspProposal"),
])
def test_a_bad_proposal_is_one_line_naming_the_policy_and_value(p1, p2, none, message):
    with pytest.raises(ConfigError, match=r"^policy 'bad': " + message) as info:
        run_trial(MechanicalWorld(), "cone03", _Bad(p1, p2, none), np.random.default_rng(0))
    assert "\n" not in str(info.value)
    # a good proposal of the same policy still runs, with any integer type
    res = run_trial(MechanicalWorld(), "cone03", _Bad(np.int64(0), 5), np.random.default_rng(0))
    assert res.proposal.p1 == 0


def test_a_bad_policy_in_the_cli_is_one_line(tmp_path, monkeypatch, capsys):
    (tmp_path / "badpol.py").write_text(textwrap.dedent('''
        from grasp_cell.grasping.policies import GraspPolicy
        from grasp_cell.trial import GraspProposal

        class NanPolicy(GraspPolicy):
            name = "nanpol"

            def propose(self, obs, rng):
                return GraspProposal(path=self.name, p1=float("nan"), p2=1)
    '''))
    monkeypatch.syspath_prepend(str(tmp_path))
    try:
        code = main(["experiment", "1", "--backend", "mechanical", "--iterations", "2", "--baseline-iterations", "1",
                     "--policy", "badpol:NanPolicy", "--out", str(tmp_path / "x"), "--no-progress"])
    finally:
        sys.modules.pop("badpol", None)
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "policy 'nanpol': p1 = nan" in err, err


# ---- experiments as data -------------------------------------------------------------------------


def test_adding_an_experiment_is_one_registry_entry(monkeypatch, tmp_path, capsys):
    entry = registry.ExperimentEntry(
        key="3", config=registry.ExperimentConfig(name="experiment3", objects=("o1", "o2"), iterations=(2,),
                                                  baseline_iterations=1, random_order=False,
                                                  baseline_policy="s4"),
        model_objects=("cone00", "cone01"), help="two cones, s4 as the baseline",
        quick=registry.ExperimentSizes(iterations=(1,), baseline=1))
    monkeypatch.setitem(registry.EXPERIMENTS, "3", entry)
    assert main(["experiment", "3", "--backend", "mechanical", "--out", str(tmp_path / "e3"),
                 "--no-progress"]) == 0
    with open(tmp_path / "e3" / "trials.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == (2 + 1) * 2
    # the entry's baseline policy (s4), not the default s5, ran the baseline trials
    baseline = [r for r in rows if r["kind"] == "baseline"]
    assert len(baseline) == 2 and {r["path"] for r in baseline} == {"s4"}, baseline
    from grasp_cell.config import ReproduceConfig
    from grasp_cell.report.reproduce import experiment_configs
    assert "3" in experiment_configs(ReproduceConfig(quick=True), "mechanical")
    assert experiment_configs(ReproduceConfig(quick=True), "mechanical")["3"].iterations == (1,)


def test_experiment_policies_are_recorded_and_checked_on_resume(tmp_path):
    cfg = registry.experiment_config("1", "mechanical", iterations=(2,), baseline_iterations=1)
    run_kw(cfg, world_factory("mechanical"), tmp_path, progress=False, figures=False)
    run_json = json.loads((tmp_path / "run.json").read_text())
    assert run_json["experiment"]["policy"] == "learner"
    other = replace(cfg, baseline_policy="s3")
    with pytest.raises(ConfigError, match="other parameters"):
        run_kw(other, world_factory("mechanical"), tmp_path, progress=False, figures=False)


def test_observation_type_is_what_policies_get():
    world = MechanicalWorld()
    obs = world.observe("cone00", np.random.default_rng(0))
    assert isinstance(obs, Observation) and obs.silhouette is not None and obs.calibration is None


# ---- the policy contract, checked when a policy is made ------------------------------------------

CONTRACT_BREAKERS = '''
from grasp_cell.trial import GraspPolicy, GraspProposal


class NotAPolicy:
    def propose(self, obs, rng):
        return GraspProposal(path="x")

    def update(self, obs, proposal, record):
        return {}


class BadReplay(GraspPolicy):
    replay = "everything"

    def propose(self, obs, rng):
        return GraspProposal(path="x")


class Broken(GraspPolicy):
    def __init__(self, width=1.0):
        raise TypeError("a bug inside the constructor")

    def propose(self, obs, rng):
        return GraspProposal(path="x")
'''


@pytest.fixture()
def breakers(tmp_path, monkeypatch):
    (tmp_path / "my_breakers.py").write_text(textwrap.dedent(CONTRACT_BREAKERS))
    monkeypatch.syspath_prepend(str(tmp_path))
    yield "my_breakers"
    sys.modules.pop("my_breakers", None)


def test_the_contract_is_checked_when_the_policy_is_made(breakers):
    with pytest.raises(ConfigError, match="NotAPolicy is not a GraspPolicy"):
        make_policy(f"{breakers}:NotAPolicy")
    with pytest.raises(ConfigError, match="replay = 'everything': choose one of outcomes, observations"):
        make_policy(f"{breakers}:BadReplay")
    with pytest.raises(ConfigError, match="unexpected keyword argument 'depth'"):
        make_policy(f"{breakers}:Broken", depth=2)
    with pytest.raises(TypeError, match="a bug inside"):  # a bug is not reported as a bad parameter
        make_policy(f"{breakers}:Broken", width=2.0)
    with pytest.raises(ConfigError, match="unexpected keyword argument"):
        make_policy("s3", f1=0.0)


def test_replay_and_learning_config_are_declared_not_guessed():
    from grasp_cell.trial import REPLAY_OBSERVATIONS, REPLAY_OUTCOMES

    assert make_policy("designed").replay == REPLAY_OBSERVATIONS
    assert make_policy("learner").replay == make_policy("s5").replay == REPLAY_OUTCOMES
    assert {n for n, e in POLICIES.items() if e.learning} == {"learner", "heuristic", *DESIGNED}
    cfg = LearningConfig(store_grade=90.0)
    assert make_policy("learner", learning_config=cfg).config == cfg
    assert make_policy("s5", learning_config=cfg).name == "s5"  # a heuristic ignores it


def test_state_save_load_through_the_contract(tmp_path):
    designed = make_policy("designed-no-knowledge")
    designed.save(tmp_path / "d.json")
    again = make_policy("designed-no-knowledge")
    again.load(tmp_path / "d.json")
    assert again.state() == designed.state()
    with pytest.raises(MemoryFileError, match="not a designed policy state file"):
        make_policy("designed-no-knowledge").load(_write(tmp_path / "m.json", make_policy("learner").state()))
    learner = make_policy("learner")
    assert learner.memory_of(learner.state()).to_dict() == learner.memory.to_dict()
    assert designed.memory_of(designed.state()) is None


def _write(path, data):
    path.write_text(json.dumps(data))
    return path
