"""``grasp-cell benchmark`` and ``leaderboard``: the protocol file and its sha256, the card and its
schema, resume, the leaderboard's ranking and refusals, the Python and env entry points, and the
one-line errors of bad input (nothing already written lost)."""

from __future__ import annotations

import copy
import hashlib
import json
import shutil
import tomllib
from pathlib import Path

import numpy as np
import pytest

from grasp_cell.cli import main
from grasp_cell.errors import ConfigError
from grasp_cell.experiments.spec import Execution
from grasp_cell.grasping.policies import POLICIES
from grasp_cell.grasping.simple import ExplicitParams
from grasp_cell.report.benchmark import (
    Sizes,
    benchmark,
    benchmark_env,
    load_protocol,
    protocol_path,
    read_card,
    run_benchmark,
    validate_card,
)
from grasp_cell.report.leaderboard import holm, leaderboard, run_board

ROOT = Path(__file__).resolve().parents[1]
#: the smallest protocol: the mechanical model, a few iterations (not comparable to v1's full cards)
TINY = Sizes(world="mechanical", seen_iterations=3, last_iterations=2, unseen_iterations=1, efficiency_trials=1)


def tiny(policy, out, seeds=2):
    return run_benchmark(policy, out, load_protocol("v1", TINY), seeds=seeds, execution=Execution(progress=False))


@pytest.fixture(scope="module")
def cards(tmp_path_factory):
    """Tiny cards of the learner, designed and s5 (one folder each, below one root)."""
    root = tmp_path_factory.mktemp("cards")
    return root, {p: tiny(p, root / p) for p in ("learner", "designed", "s5")}


def test_the_protocol_file_is_package_data_and_its_sha256_is_in_the_card(cards):
    path = protocol_path("v1")
    data = tomllib.loads(path.read_text(encoding="utf-8"))
    assert (data["seen"]["set"], data["seen"]["iterations"], data["seen"]["last_iterations"]) == ("experiment2", 15, 5)
    assert data["unseen"]["set"] == "random-test" and data["unseen"]["objects"] == 15
    assert data["realism"]["profiles"] == ["clean", "paper"] and data["difficulty"]["bins"] == 3
    sha = hashlib.sha256(path.read_bytes()).hexdigest()
    pr = load_protocol("v1")
    assert pr.sha256 == sha and pr.overrides == {} and pr.seeds == 10
    card = cards[1]["learner"]
    assert card["protocol"]["sha256"] == sha
    pyproject = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    assert "protocols/*.toml" in pyproject["tool"]["setuptools"]["package-data"]["grasp_cell.report"]
    assert any(d.startswith("jsonschema") for d in pyproject["project"]["dependencies"])


def test_a_tiny_card_records_what_it_measured_and_validates(cards):
    root, by = cards
    card = by["learner"]
    for f in ("card.json", "card.md", "card.png", "benchmark.json"):
        assert (root / "learner" / f).stat().st_size > 0
    validate_card(card)
    assert read_card(root / "learner") == card
    assert card["protocol"]["comparable"] is False and card["protocol"]["overrides"]["world"] == "mechanical"
    assert card["package"]["version"] and card["machine"]["cores"] >= 1 and card["wall_s"] >= 0
    assert len(card["object_sets"]["seen"]["objects"]) == 15 and len(card["object_sets"]["seen"]["sha256"]) == 64
    assert card["object_sets"]["unseen"]["name"] == "held-out-cones"
    assert list(card["seen"]) == ["clean"] and card["realism"] == {"clean": None}  # the model has no cameras
    seen = card["seen"]["clean"]
    assert len(seen["curve"]["mean"]) == 3 and len(seen["success"]["per_seed"]) == 2
    # three bins of the unseen objects, every object in one
    names = [n for b in card["difficulty"] for n in b["objects"]]
    assert sorted(names) == sorted(card["object_sets"]["unseen"]["objects"]) and len(card["difficulty"]) == 3
    # paired against s5: s5's own card has no gain, on the same trials
    s5 = by["s5"]
    assert s5["seen"]["clean"]["success"]["gain"]["mean"] == 0.0
    assert card["seen"]["clean"]["success"]["baseline"] == s5["seen"]["clean"]["success"]["baseline"]
    text = (root / "learner" / "card.md").read_text(encoding="utf-8")
    assert "not comparable" in text and "simulated MPPH" in text


def test_a_finished_card_resumes_without_running_a_trial(cards, tmp_path):
    root, by = cards
    shutil.copytree(root / "learner", tmp_path / "learner")
    card = tiny("learner", tmp_path / "learner")
    walls = json.loads((tmp_path / "learner" / "wall.json").read_text())
    assert walls[-1]["trials_run"] == 0
    assert card["seen"] == by["learner"]["seen"] and card["efficiency"] == by["learner"]["efficiency"]


def broken(card):
    c = copy.deepcopy(card)
    c["seen"]["clean"]["success"]["mean"] = "high"
    return c


def test_the_schema_refuses_a_broken_card(cards, tmp_path):
    card = cards[1]["learner"]
    with pytest.raises(ConfigError, match=r"not a valid benchmark card \(at seen/clean/success/mean") as exc:
        validate_card(broken(card))
    assert "\n" not in str(exc.value)
    for drop in ("protocol", "score"):
        c = copy.deepcopy(card)
        del c[drop]
        with pytest.raises(ConfigError, match=f"'{drop}' is a required property"):
            validate_card(c)
    (tmp_path / "card.json").write_text(json.dumps(broken(card)))
    with pytest.raises(ConfigError, match="not a valid benchmark card"):
        read_card(tmp_path)


def test_the_leaderboard_ranks_with_holm_corrected_tests_against_the_best(cards, tmp_path):
    root, by = cards
    board = leaderboard([root], tmp_path / "board.md")
    rows = board["rows"]
    assert {r["policy"] for r in rows} == {"learner", "designed", "s5"}
    scores = [r["score"]["mean"] for r in rows]
    assert scores == sorted(scores, reverse=True) and "test" not in rows[0]
    assert all(r["test"] == "paired t" for r in rows[1:])
    assert all(r["p_holm"] is None or r["p_holm"] >= r["p"] for r in rows[1:])
    assert (tmp_path / "board.md").read_text().count("\n| ") == 4 and (tmp_path / "board.png").stat().st_size > 0


def test_holm():
    assert holm([0.01, 0.04, 0.03]) == pytest.approx([0.03, 0.06, 0.06])
    assert np.isnan(holm([float("nan"), 0.2])[0]) and holm([float("nan"), 0.2])[1] == 0.2


def test_cards_of_another_protocol_are_refused_naming_the_difference(cards, tmp_path, capsys):
    root, by = cards
    other = copy.deepcopy(by["designed"])
    other["protocol"]["sha256"] = "0" * 64
    (tmp_path / "a").mkdir()
    (tmp_path / "a" / "card.json").write_text(json.dumps(other))
    with pytest.raises(ConfigError, match=r"another protocol .*protocol sha256 c9|another protocol .*sha256"):
        leaderboard([root / "learner", tmp_path / "a"])
    sized = copy.deepcopy(by["designed"])
    sized["protocol"]["overrides"] = {**sized["protocol"]["overrides"], "seen_iterations": 9}
    (tmp_path / "a" / "card.json").write_text(json.dumps(sized))
    assert main(["leaderboard", str(root / "learner" / "card.json"), str(tmp_path / "a")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "size overrides" in err and "seen_iterations" in err
    (tmp_path / "a" / "card.json").write_text(json.dumps(broken(by["designed"])))
    assert main(["leaderboard", str(tmp_path / "a")]) == 2
    assert "not a valid benchmark card" in capsys.readouterr().err


def test_bad_input_is_one_line_and_loses_nothing(cards, tmp_path, capsys):
    root, by = cards
    with pytest.raises(ConfigError, match="unknown protocol 'v0'|'v0': unknown protocol"):
        load_protocol("v0")
    assert main(["benchmark", "--policy", "learner", "--protocol", "v0", "--out", str(tmp_path / "x")]) == 2
    assert capsys.readouterr().err.count("\n") == 1 and not (tmp_path / "x").exists()
    # a policy failing its contract: not a GraspPolicy
    with pytest.raises(ConfigError, match="is not a GraspPolicy"):
        tiny("collections:OrderedDict", tmp_path / "y")
    assert not (tmp_path / "y").exists()
    # an output folder that holds another policy's run: refused, every file as it was
    shutil.copytree(root / "learner", tmp_path / "learner")
    before = {p: p.read_bytes() for p in (tmp_path / "learner").rglob("*") if p.is_file()}
    with pytest.raises(ConfigError, match="holds another benchmark \\(policy\\)"):
        tiny("designed", tmp_path / "learner")
    assert {p: p.read_bytes() for p in (tmp_path / "learner").rglob("*") if p.is_file()} == before
    with pytest.raises(ConfigError, match="seen_iterations = 0"):
        load_protocol("v1", Sizes(seen_iterations=0))
    assert main(["benchmark", "--policy", "s5", "--sizes", "colour=3", "--out", str(tmp_path / "z")]) == 2
    assert "KEY one of" in capsys.readouterr().err


def test_the_command_writes_the_card_and_prints_it(tmp_path, capsys):
    sizes = "world=mechanical,seen_iterations=2,last_iterations=1,unseen_iterations=1,efficiency_trials=1"
    out = tmp_path / "s5"
    assert main(["benchmark", "--policy", "s5", "--sizes", sizes, "--seeds", "2", "--workers", "1", "--out", str(out),
                 "--no-progress"]) == 0
    text = capsys.readouterr().out
    assert "# Benchmark card: s5" in text and (out / "card.json").exists()
    assert read_card(out)["protocol"]["overrides"]["seen_iterations"] == 2
    assert main(["leaderboard", str(out), "--out", str(tmp_path / "board.md")]) == 0
    assert (tmp_path / "board.png").exists()


class Centre(ExplicitParams):
    """A grasp through the centre of mass, square to the axis: a policy object for the API."""

    name = "centre"

    def __init__(self) -> None:
        super().__init__(0.0, 0.0)


def test_benchmark_from_python_takes_a_policy_object_or_class(tmp_path):
    card = benchmark(Centre(), tmp_path / "obj", sizes=TINY, seeds=2)
    assert card["policy"] == "Centre@python" and "Centre@python" not in POLICIES
    by_class = benchmark(Centre, tmp_path / "cls", sizes=TINY, seeds=2)
    assert by_class["policy"] == "test_benchmark:Centre" and by_class["seen"] == card["seen"]
    with pytest.raises(ConfigError, match="runs in this process"):
        benchmark(Centre(), tmp_path / "w", sizes=TINY, execution=Execution(workers=2, progress=False))


def test_a_function_of_the_env_observation_is_benchmarked(tmp_path):
    pytest.importorskip("gymnasium")
    seen = []

    def act(observation):
        seen.append(observation)
        return np.array([0.0, 0.0], np.float32)  # f1 at the centre of mass, f2 along the normal

    card = benchmark_env(act, tmp_path / "env", env_kwargs={"observation": "vector"}, sizes=TINY, seeds=2)
    assert seen and seen[0].shape == (6,)
    centre = benchmark(Centre(), tmp_path / "obj", sizes=TINY, seeds=2)
    # the env's (f1, f2) = (0, 0) is the same grasp as the explicit policy's
    assert card["seen"]["clean"]["success"]["per_seed"] == centre["seen"]["clean"]["success"]["per_seed"]
    with pytest.raises(ConfigError, match="ObservationPolicy: GraspCellEnv action"):
        benchmark_env(lambda o: np.array([5.0, 0.0]), tmp_path / "bad", sizes=TINY, seeds=1)


@pytest.mark.slow
def test_a_tiny_card_on_the_cell_under_both_realism_profiles(tmp_path):
    sizes = Sizes(seen_objects=2, seen_iterations=2, last_iterations=1, unseen_objects=3, unseen_iterations=1,
                  efficiency_trials=1)
    card = benchmark("learner", tmp_path / "cell", sizes=sizes, seeds=2)
    assert list(card["seen"]) == ["clean", "paper"] and card["realism"]["paper"]
    assert card["object_sets"]["unseen"]["name"] == "random-test"
    assert card["efficiency"]["sim_s_per_trial"]["mean"] > 0 and card["efficiency"]["mpph"]["mean"] is not None


@pytest.mark.slow
def test_a_card_on_ray_has_the_local_runs_rows(cards, tmp_path):
    pytest.importorskip("ray")
    from grasp_cell.experiments.executors import make_executor

    execution = Execution(executor="ray", workers=2, progress=False)
    with make_executor("ray", workers=2) as executor:
        card = run_benchmark("learner", tmp_path / "ray", load_protocol("v1", TINY), seeds=2, execution=execution,
                             executor=executor)
    root, by = cards
    logs = sorted((root / "learner").rglob("trials.csv"))
    assert len(logs) == 5  # seen: the policy and s5; unseen: frozen, learning, s5
    for f in logs:
        assert (tmp_path / "ray" / f.relative_to(root / "learner")).read_bytes() == f.read_bytes()
    assert card["seen"] == by["learner"]["seen"] and card["unseen"] == by["learner"]["unseen"]


def test_an_observation_policy_sees_and_acts_through_the_envs_wrappers():
    """With ``normalize=True`` the function sees the normalised vector and answers in [-1, 1]: the
    grasp is the one its native action names without the wrappers."""
    from grasp_cell.cell.control import Trial
    from grasp_cell.env.observation_policy import ObservationPolicy

    native = np.array([0.3, 0.2], np.float32)
    seen = {}

    def plain(o):
        seen["plain"] = o
        return native

    norm = ObservationPolicy(lambda o: seen.setdefault("norm", o) is not None and wrapped.from_native(native),
                             observation="vector", normalize=True)
    wrapped = norm.env
    with Trial("o2") as t:
        obs = t.observe(0)
    a = ObservationPolicy(plain, observation="vector").propose(obs, np.random.default_rng(0))
    b = norm.propose(obs, np.random.default_rng(0))
    assert (a.p1, a.p2, a.f1, a.f2) == (b.p1, b.p2, b.f1, b.f2)
    assert np.all(np.abs(seen["norm"]) <= 1.0) and not np.allclose(seen["norm"], seen["plain"])


def test_a_board_makes_the_baselines_runs_once_and_each_card_as_alone(cards, tmp_path, capsys):
    """``run_board``: the cards of a board equal the cards run alone (the measures; wall times
    differ), the baseline's runs live in its own folder only, and the board ranks them."""
    root, by = cards
    board = run_board(["learner", "designed", "s5"], tmp_path / "board", load_protocol("v1", TINY), seeds=2,
                      execution=Execution(progress=False))
    for p in ("learner", "designed", "s5"):
        card = read_card(tmp_path / "board" / p / "card.json")
        for key in ("seen", "unseen", "difficulty", "score", "object_sets", "protocol"):
            assert card[key] == by[p][key], (p, key)
    assert not list((tmp_path / "board" / "learner").rglob("s5"))  # read from board/s5/, not made again
    profiles = list(by["s5"]["seen"])  # seen and unseen of s5 under each realism profile, nothing else
    assert sorted(f.parent.name for f in (tmp_path / "board" / "s5").rglob("trials.csv")) == ["s5"] * 2 * len(profiles)
    assert {r["policy"] for r in board["rows"]} == {"learner", "designed", "s5"}
    assert (tmp_path / "board" / "board.md").read_text().count("\n| ") >= 3
    assert (tmp_path / "board" / "board.png").stat().st_size > 10_000
    with pytest.raises(ConfigError, match="nosuch"):
        run_board(["learner", "nosuch"], tmp_path / "board2", load_protocol("v1", TINY), seeds=2)
    assert not (tmp_path / "board2").exists()


def test_the_knn_bandit_has_a_card(tmp_path):
    card = tiny("knn", tmp_path / "knn", seeds=2)
    assert card["policy"] == "knn" and card["seen"]["clean"]["success"]["mean"] is not None
    assert (tmp_path / "knn" / "clean" / "unseen" / "knn-frozen" / "trials.csv").exists()


@pytest.mark.slow
def test_a_board_on_ray_has_the_local_boards_bytes(tmp_path):
    """The built-in board's policies (a learning one, the bandit, a heuristic, the baseline) on Ray
    write every trials.csv and card measure as the local pool does."""
    pytest.importorskip("ray")
    from grasp_cell.experiments.executors import make_executor

    names, pr = ["learner", "knn", "s3", "s5"], load_protocol("v1", TINY)
    local = run_board(names, tmp_path / "local", pr, seeds=2, execution=Execution(workers=2, progress=False))
    execution = Execution(executor="ray", workers=2, progress=False)
    with make_executor("ray", workers=2) as executor:
        ray = run_board(names, tmp_path / "ray", pr, seeds=2, execution=execution, executor=executor)
    logs = sorted((tmp_path / "local").rglob("trials.csv"))
    assert len(logs) == 2 + 3 * 2 + 2  # s5's seen and unseen; learner and knn: seen, frozen, learning; s3's two
    for f in logs:
        assert (tmp_path / "ray" / f.relative_to(tmp_path / "local")).read_bytes() == f.read_bytes(), f
    assert [(r["policy"], r["score"]) for r in ray["rows"]] == [(r["policy"], r["score"]) for r in local["rows"]]
