"""Section 5.4's designed policy: canonical grasp first, the search order, recognition, and that
each of the four parts changes the proposals where it matters."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest
from _runs import run as run_kw

from grasp_cell import vision
from grasp_cell.config import SafetyConfig, StudyConfig
from grasp_cell.errors import ConfigError
from grasp_cell.experiments.registry import experiment_config
from grasp_cell.experiments.worlds import world_factory
from grasp_cell.grasping import designed as D
from grasp_cell.grasping.policies import designed_policy, make_policy
from grasp_cell.study import knowledge as K
from grasp_cell.study.world import MechanicalWorld
from grasp_cell.trial import GraspKit, Observation, TrialRecord

KIT = GraspKit(m_per_px=StudyConfig().cones.m_per_px, safety=SafetyConfig())


def observe(img: np.ndarray, name: str = "x") -> Observation:
    return Observation(object=name, image=img, silhouette=vision.analyse(img), kit=KIT)


def poly(points, shape=(300, 400)) -> np.ndarray:
    img = np.full(shape, 30, np.uint8)
    cv2.fillPoly(img, [np.round(np.asarray(points, float)).astype(np.int32)], 200)
    return img


@pytest.fixture(scope="module")
def box():
    return observe(poly([(140, 120), (260, 120), (260, 180), (140, 180)]), "box")


@pytest.fixture(scope="module")
def bar():
    return observe(poly(cv2.boxPoints(((200, 150), (260, 44), 25.0))), "bar")


@pytest.fixture(scope="module")
def wedge():
    """A trapezoid whose long faces lean 15 deg: the canonical line meets them off their normals
    (a1 = 18.4 deg on the pixel grid), safe but outside the study's embedded range of a1."""
    t = math.tan(math.radians(15.0))
    return observe(poly([(250, 100), (150, 100 + 100 * t), (150, 200 - 100 * t), (250, 200)]), "wedge")


@pytest.fixture(scope="module")
def notched():
    """A bar with two bumps beside the centre of its top face: a finger closing on the canonical
    contact sweeps through them (Appendix B), so the canonical grasp is unsafe."""
    img = poly([(100, 130), (300, 130), (300, 180), (100, 180)])
    for x in (188, 208):
        cv2.rectangle(img, (x, 120), (x + 4, 130), 200, -1)
    return observe(img, "notched")


def perform(policy, obs, grade, rng_seed=0):
    prop = policy.propose(obs, np.random.default_rng(rng_seed))
    a1, a2, d9 = prop.quality
    rec = TrialRecord(
        object=obs.object, seed=None, grade=grade, path=prop.path, f1=prop.f1, f2=prop.f2, a1=a1, a2=a2, d9=d9
    )
    policy.update(obs, prop, rec)
    return prop


def test_embedded_ranges_come_from_the_study_and_hold_the_canonical_grasp():
    r = K.embedded_ranges()
    assert all(lo < 0.0 < hi for lo, hi in zip(r.low, r.high))  # the canonical (0, 0, 0) is good
    wider = K.embedded_ranges(coverage=0.99)
    assert all(w <= lo for w, lo in zip(wider.low, r.low)) and all(
        w >= hi for w, hi in zip(wider.high, r.high)
    )
    with pytest.raises(ConfigError):
        K.embedded_ranges(coverage=0.0)


@pytest.mark.parametrize("name", ["box", "bar"])
def test_canonical_grasp_is_the_first_proposal(name, request):
    obs = request.getfixturevalue(name)
    prop = make_policy("designed").propose(obs, np.random.default_rng(0))
    assert prop.path == "canonical" and prop.candidates == 1
    a1, a2, d9 = prop.quality
    assert abs(a1) < math.radians(4) and abs(a2) < math.radians(4) and abs(d9) < 0.03
    sil = obs.silhouette
    p1, p2 = sil.boundary[prop.p1].astype(float), sil.boundary[prop.p2].astype(float)
    line = (p2 - p1) / np.linalg.norm(p2 - p1)
    assert abs(line @ sil.axis) < math.sin(math.radians(4))  # perpendicular to the main axis
    # p1 lies on the +Y side, where (f1, f2) locate it: the stored grasp relocates to the same one
    assert KIT.locate(sil, prop.f1, prop.f2) == (prop.p1, prop.p2)


def test_search_order_angles_then_offsets(box):
    lines = list(D.search_lines(box.silhouette, D.DesignedConfig()))
    paths = [p for p, _, _ in lines]
    n_angles = 1 + 2 * 6
    assert paths[0] == "canonical" and paths[1:n_angles] == ["search-angle"] * 12
    assert set(paths[n_angles:]) == {"search-offset"}
    perp = np.array([-box.silhouette.axis[1], box.silhouette.axis[0]])
    angles = [
        math.degrees(math.atan2(perp[0] * d[1] - perp[1] * d[0], perp @ d)) for _, _, d in lines[:n_angles]
    ]
    assert np.allclose(angles, [0, 10, -10, 20, -20, 30, -30, 40, -40, 50, -50, 60, -60])
    offsets = [float((o - box.silhouette.center) @ box.silhouette.axis) for _, o, _ in lines[n_angles:]]
    assert np.all(np.diff(np.abs(offsets)) >= -1e-9) and offsets[0] > 0 > offsets[1]


def test_unsafe_canonical_grasp_moves_on_in_search_order(notched):
    # without embedded ranges every safe line is acceptable: the order alone decides
    sil, pol = notched.silhouette, make_policy("designed-no-knowledge")
    canonical = D.line_grasp(sil, *list(D.search_lines(sil, pol.design))[0][1:], KIT.side)
    assert not KIT.safety_check(sil, *canonical).ok
    prop = pol.propose(notched, np.random.default_rng(0))
    assert prop.path in ("search-angle", "search-offset") and prop.candidates > 1
    # it is the first line of the search order that is safe and inside the ranges
    for n, (path, o, d) in enumerate(D.search_lines(sil, pol.design), start=1):
        pts = D.line_grasp(sil, o, d, KIT.side)
        q = None if pts is None else KIT.quality(sil, *pts)
        if q is not None and KIT.feasible(sil, *pts) and pol.ranges().contains(q):
            break
    assert (prop.candidates, prop.path, (prop.p1, prop.p2)) == (n, path, pts)


def test_recognition_same_object_other_pose_matches_different_objects_do_not():
    world, pol = MechanicalWorld(), make_policy("designed")
    first = world.observe("cone03", np.random.default_rng(1))
    pol.update(
        first, pol.propose(first, np.random.default_rng(0)), TrialRecord(object="cone03", seed=1, grade=50.0)
    )
    for seed in (2, 3, 4):
        again = world.observe("cone03", np.random.default_rng(seed))
        assert pol.recognise(again)[0] == 0
    for other in ("cone00", "cone07", "cone12"):
        assert pol.recognise(world.observe(other, np.random.default_rng(2)))[0] is None


def test_knowledge_switch(wedge):
    sil = wedge.silhouette
    canonical = D.line_grasp(sil, *list(D.search_lines(sil, D.DesignedConfig()))[0][1:], KIT.side)
    assert KIT.feasible(sil, *canonical) and not K.embedded_ranges().contains(KIT.quality(sil, *canonical))
    with_k = make_policy("designed").propose(wedge, np.random.default_rng(0))
    without = make_policy("designed-no-knowledge").propose(wedge, np.random.default_rng(0))
    assert without.path == "canonical"  # nothing known: the canonical grasp is acceptable
    assert with_k.path != "canonical"


def test_search_switch(box):
    assert make_policy("designed").propose(box, np.random.default_rng(0)).path == "canonical"
    assert make_policy("designed-no-search").propose(box, np.random.default_rng(0)).path == "s5-search"


def test_memory_switch(box):
    props = {}
    for name in ("designed", "designed-no-memory"):
        pol = make_policy(name)
        first = perform(pol, box, grade=10.0)
        props[name] = (first, pol.propose(box, np.random.default_rng(1)))
    first, again = props["designed"]
    assert first.path == "canonical" and again.path != "canonical"  # it failed here: not again
    first, again = props["designed-no-memory"]
    assert again.path == "canonical" and (again.p1, again.p2) == (first.p1, first.p2)


def test_recognition_switch_keeps_grasps_with_their_object(box, bar):
    for name, path_on_bar, survives in (
        ("designed", "canonical", True),
        ("designed-no-recognition", "stored", False),
    ):
        pol = make_policy(name)
        perform(pol, box, grade=100.0)  # stored on the box
        prop = perform(pol, bar, grade=20.0)
        assert prop.path == path_on_bar
        # a failure on the bar removes the box's example only when both share one memory
        assert (len(pol.objects[0].memory.examples) == 1) is survives


def test_state_round_trip_and_names(box, tmp_path):
    pol = make_policy("designed")
    perform(pol, box, grade=100.0)
    pol.save(tmp_path / "d.json")
    other = make_policy("designed")
    other.load(tmp_path / "d.json")
    assert other.propose(box, np.random.default_rng(0)).path == "stored"
    assert designed_policy("designed-no-memory-no-search").name == "designed-no-search-no-memory"
    with pytest.raises(ConfigError):
        make_policy("designed-no-eyes")


def test_interrupted_designed_run_resumes_exactly(tmp_path):
    """A resumed run replays the logged trials with their observations again (recognition needs
    the silhouette), and finishes with the same trial log as an uninterrupted run."""
    cfg = experiment_config(
        "2", "mechanical", iterations=[3], baseline_iterations=0, object_indices=[0, 5, 9], policy="designed"
    )
    run_kw(cfg, world_factory("mechanical"), tmp_path / "a", progress=False, figures=False)
    lines = (tmp_path / "a" / "trials.csv").read_text().splitlines(keepends=True)
    (tmp_path / "b").mkdir()
    (tmp_path / "b" / "trials.csv").write_text("".join(lines[:6]))  # header + 5 trials
    res = run_kw(cfg, world_factory("mechanical"), tmp_path / "b", progress=False, figures=False)
    assert res.trials == len(lines) - 6
    assert (tmp_path / "b" / "trials.csv").read_text() == "".join(lines)
    assert res.summary["paths"] and all(not p.startswith("heuristic") for p in res.summary["paths"])


class _NothingFeasible(GraspKit):
    """A kit whose gripper can perform no grasp at all."""

    def feasible(self, sil, i1, i2) -> bool:
        return False


def test_no_feasible_candidate_falls_back_to_the_heuristic_and_proposes_nothing(box):
    kit = _NothingFeasible(m_per_px=KIT.m_per_px, safety=KIT.safety)
    obs = Observation(object="box", image=box.image, silhouette=box.silhouette, kit=kit)
    for name in ("designed", "designed-no-search"):
        prop = make_policy(name).propose(obs, np.random.default_rng(0))
        assert not prop.located and prop.path == "none" and prop.candidates > 0
