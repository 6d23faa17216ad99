"""Tests of grasp_cell.grasping.learner.selection: section 3.7's selection loop, with fake protocols."""

from __future__ import annotations

import math

import numpy as np

from grasp_cell.config import LearningConfig
from grasp_cell.grasping.learner.memory import (
    PATH_FALLBACK,
    PATH_HEURISTIC,
    PATH_MATCHED_HEURISTIC,
    PATH_STORED,
    Memory,
)
from grasp_cell.grasping.learner.selection import select_grasp

D = math.radians


# ---- the selection loop with fake protocols -----------------------------------------------------


def locate(sil, f1, f2):
    """Fake locator: points encode (f1, f2); objects have a reach limit on f1."""
    if abs(f1) > sil["reach"]:
        return None
    return np.array([f1, 0.0]), np.array([f1, f2])


def quality(sil, p1, p2):
    """Fake quality: a1 = f2, a2 = f2 + skew, d9 = f1 / h (all exact)."""
    f1, f2 = p2
    return (f2, f2 + sil["skew"], f1 / sil["h"])


class Proposer:
    """Fake s5: Gaussian f1, f2; counts its calls."""

    def __init__(self):
        self.calls = 0

    def __call__(self, sil, rng):
        self.calls += 1
        return float(rng.normal(0, 0.3 * sil["h"])), float(rng.normal(0, D(20)))


SIL = {"reach": 1.0, "skew": D(2), "h": 1.0}


def test_empty_memory_uses_the_heuristic():
    c = select_grasp(Memory(), SIL, locate, quality, Proposer(), np.random.default_rng(0))
    assert c.path == PATH_HEURISTIC and c.matched_id is None and c.quality is not None


def test_stored_grasp_is_tried_first_and_matched():
    m = Memory()
    m.record(grade=99, quality=(D(1), D(3), 0.0), f1=0.0, f2=D(1))
    prop = Proposer()
    c = select_grasp(m, SIL, locate, quality, prop, np.random.default_rng(0))
    assert c.path == PATH_STORED and c.source_id == 0 and c.matched_id == 0
    assert c.match_box == 3.0 and c.expected_grade == 99 and prop.calls == 0
    # On an object where the stored (f1, f2) gives other quality parameters, no match.
    other = {"reach": 1.0, "skew": D(30), "h": 1.0}
    c = select_grasp(m, other, locate, quality, prop, np.random.default_rng(0))
    assert c.path != PATH_STORED


def test_stored_grasp_that_cannot_be_located_is_skipped():
    m = Memory()
    m.record(grade=99, quality=(0, D(2), 0.5), f1=0.5, f2=0.0)
    small = {"reach": 0.2, "skew": D(2), "h": 1.0}
    c = select_grasp(m, small, locate, quality, Proposer(), np.random.default_rng(1))
    assert c.path in (PATH_MATCHED_HEURISTIC, PATH_FALLBACK)


def test_matched_heuristic_must_match_and_be_in_range():
    m = Memory(config=LearningConfig(max_heuristic_tries=200))
    # The stored (f1, f2) cannot be located here, so step 2 runs.
    m.record(grade=99, quality=(0.0, D(2), 0.0), f1=5.0, f2=0.0)
    m.n_good = 10  # Portion exp(-1): the ranges have shrunk around the one example
    c = select_grasp(m, SIL, locate, quality, Proposer(), np.random.default_rng(2))
    assert c.path == PATH_MATCHED_HEURISTIC and c.matched_id == 0
    assert m.ranges().contains(c.quality)
    assert 1 <= c.candidates <= 200


def test_fallback_after_k_failures():
    cfg = LearningConfig(max_heuristic_tries=7)
    m = Memory(config=cfg)
    m.record(grade=99, quality=(D(80), D(80), 0.9), f1=5.0, f2=0.0)  # matches nothing here
    prop = Proposer()
    c = select_grasp(m, SIL, locate, quality, prop, np.random.default_rng(3))
    assert c.path == PATH_FALLBACK and c.matched_id is None and c.candidates == 7
    assert prop.calls == 7 and c.p1 is not None


def test_selection_is_deterministic_given_the_generator():
    m = Memory()
    m.record(grade=99, quality=(D(30), D(30), 0.5), f1=5.0, f2=0.0)
    a = select_grasp(m, SIL, locate, quality, Proposer(), np.random.default_rng(7))
    b = select_grasp(m, SIL, locate, quality, Proposer(), np.random.default_rng(7))
    assert (a.path, a.f1, a.f2) == (b.path, b.f1, b.f2)


def test_infeasible_grasps_are_skipped_and_redrawn():
    m = Memory()
    m.record(grade=99, quality=(0.0, D(2), 0.0), f1=0.0, f2=0.0)
    calls = []

    def unsafe_centre(sil, p1, p2):
        calls.append(p1[0])
        return abs(p1[0]) > 0.05  # a grasp at the centre "hits the object"

    c = select_grasp(m, SIL, locate, quality, Proposer(), np.random.default_rng(4), unsafe_centre)
    assert c.path != PATH_STORED and abs(c.f1) > 0.05 and calls[0] == 0.0
    c = select_grasp(Memory(), SIL, locate, quality, Proposer(), np.random.default_rng(4),
                     unsafe_centre)
    assert c.path == PATH_HEURISTIC and abs(c.f1) > 0.05
