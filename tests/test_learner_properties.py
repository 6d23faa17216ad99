"""Property tests of the learning rules of section 3.7 (grasp_cell.grasping.learner.memory, hypothesis).

- Box matching is monotone in the box size: a quality point inside a box stays inside every
  larger box around the same centre; a duplicate at one size is one at every larger size; a
  point matched with the sizes (3, 6, 9) is matched by the smallest size that contains it.
- The acceptable ranges (section 3.7.3) contain every stored example, lie within the possible
  extremes, and only narrow as good trials accumulate (Portion = exp(-n / 10) falls).
- The running average and the neighbourhood cap behave as written.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import given  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from grasp_cell.config import LearningConfig  # noqa: E402
from grasp_cell.errors import MemoryFileError  # noqa: E402
from grasp_cell.grasping.learner import memory as L  # noqa: E402

CFG = LearningConfig()
ang = st.floats(-0.5, 0.5, allow_nan=False)  # rad
d9 = st.floats(-0.5, 0.5, allow_nan=False)
quality = st.tuples(ang, ang, d9)
box = st.floats(0.5, 30.0, allow_nan=False)


def example(i: int, q, average: float = 95.0, neighbourhood: float = 9.0) -> L.StoredGrasp:
    return L.StoredGrasp(i, 0.0, 0.0, *q, average=average, matched=1, neighbourhood=neighbourhood)


@given(quality, quality, box, box)
def test_in_box_is_monotone_in_the_box_size(q, centre, b1, b2):
    small, large = min(b1, b2), max(b1, b2)
    if L.in_box(q, centre, small):
        assert L.in_box(q, centre, large)
    if not L.in_box(q, centre, large):
        assert not L.in_box(q, centre, small)
    # the box is centred: symmetric in the point and the centre
    assert L.in_box(q, centre, small) == L.in_box(centre, q, small)
    # half-widths in the paper's units: degrees for a1, a2, percent for d9
    hw = L.box_half_widths(small)
    assert hw == pytest.approx([math.radians(small), math.radians(small), small / 100.0])
    inside = np.asarray(centre) + 0.999 * hw * np.sign(np.asarray(q) - centre)
    outside = np.asarray(centre) + [1.01 * hw[0], 0.0, 0.0]
    assert L.in_box(tuple(inside), centre, small) and not L.in_box(tuple(outside), centre, small)


@given(st.lists(quality, min_size=1, max_size=6), quality, box, box)
def test_duplicates_are_monotone_in_the_box_size(stored, q, b1, b2):
    examples = [example(i, s) for i, s in enumerate(stored)]
    small, large = min(b1, b2), max(b1, b2)
    if L.is_duplicate(examples, q, small):
        assert L.is_duplicate(examples, q, large)
    assert L.is_duplicate(examples, q, small) == any(L.in_box(q, e.quality, small) for e in examples)


@given(st.lists(st.tuples(quality, st.sampled_from([3.0, 6.0, 9.0])), min_size=1, max_size=6), quality)
def test_match_takes_the_smallest_box_then_list_order(stored, q):
    examples = [example(i, s, neighbourhood=n) for i, (s, n) in enumerate(stored)]
    m = L.match_example(examples, q, CFG.box_sizes)
    allowed = [(b, e) for b in CFG.box_sizes for e in examples if b <= e.neighbourhood and L.in_box(q, e.quality, b)]
    if not allowed:
        assert m is None
        return
    b, e = allowed[0]
    assert m is not None and (m.box, m.example_id, m.expected_grade) == (b, e.id, e.average)
    # a larger neighbourhood for everyone never loses the match nor enlarges its box
    wider = [example(x.id, x.quality, neighbourhood=9.0) for x in examples]
    m2 = L.match_example(wider, q, CFG.box_sizes)
    assert m2 is not None and m2.box <= m.box


@given(st.lists(quality, min_size=1, max_size=8), st.integers(0, 60), st.integers(1, 30))
def test_acceptable_ranges_contain_examples_and_narrow_with_good_trials(stored, n_good, more):
    examples = [example(i, s) for i, s in enumerate(stored)]
    lo_ext, hi_ext = L.quality_extremes(CFG)
    r = L.acceptable_ranges(examples, n_good, CFG)
    later = L.acceptable_ranges(examples, n_good + more, CFG)
    q = np.array(stored)
    assert np.all(np.asarray(r.low) <= q.min(axis=0) + 1e-12) and np.all(np.asarray(r.high) >= q.max(axis=0) - 1e-12)
    assert np.all(np.asarray(r.low) >= lo_ext - 1e-12) and np.all(np.asarray(r.high) <= hi_ext + 1e-12)
    assert np.all(np.asarray(later.low) >= np.asarray(r.low) - 1e-12)
    assert np.all(np.asarray(later.high) <= np.asarray(r.high) + 1e-12)
    assert all(r.contains(s) for s in stored)
    p = math.exp(-n_good / CFG.portion_trials)
    assert L.portion(n_good, CFG) == pytest.approx(p)
    assert r.low == pytest.approx(tuple(q.min(axis=0) - p * (q.min(axis=0) - lo_ext)))
    # no examples yet: the whole space
    empty = L.acceptable_ranges([], n_good, CFG)
    assert empty.low == pytest.approx(tuple(lo_ext)) and empty.high == pytest.approx(tuple(hi_ext))


@given(st.floats(0.0, 100.0), st.integers(1, 50), st.floats(0.0, 100.0))
def test_running_average_and_removal(average, matched, grade):
    new, n = L.updated_average(average, matched, grade)
    assert n == matched + 1 and min(average, grade) - 1e-9 <= new <= max(average, grade) + 1e-9
    assert new == pytest.approx((average * matched + grade) / (matched + 1))
    removed = L.should_remove(new, grade, CFG)
    assert removed == (new < CFG.remove_average or grade < CFG.remove_trial_grade)


@given(st.sampled_from([3.0, 6.0, 9.0]), st.sampled_from([3.0, 6.0, 9.0]), st.floats(0.0, 100.0), st.floats(0.0, 100.0))
def test_neighbourhood_cap_only_shrinks(neighbourhood, matched_box, before, grade):
    after = L.limited_neighbourhood(neighbourhood, matched_box, before, grade, CFG)
    assert after <= neighbourhood
    if abs(grade - before) <= CFG.contradiction_grade:
        assert after == neighbourhood
    else:
        assert after < matched_box  # a contradicted example no longer matches at that box


# ---- memory-file checks the mutation run found unpinned -----------------------------------------


def _memory_dict() -> dict:
    m = L.Memory()
    for i in range(3):
        m.record(grade=97.0, quality=(0.02 * i, -0.03 * i, 0.1 * i), f1=0.01 * i, f2=0.1 * i)
    return json.loads(json.dumps(m.to_dict()))


@pytest.mark.parametrize(("edit", "message"), [
    (lambda d: d["config"].__setitem__("angle_limit", 0.0), r"config\.angle_limit: 0 is out of range \(0, 3\.14"),
    (lambda d: d["examples"][1].__setitem__("f2", 3.5), r"examples\[1\]\.f2: 3\.5 is out of range \[-3\.14\d*, 3\.14"),
    (lambda d: d["examples"][0].pop("matched"), r"examples\[0\]\.matched: missing"),
])
def test_memory_bounds_and_missing_fields(edit, message):
    data = _memory_dict()
    edit(data)
    with pytest.raises(MemoryFileError, match=message):
        L.Memory.from_dict(data)


def test_saved_memory_is_indented_json(tmp_path):
    m = L.Memory.from_dict(_memory_dict())
    path = m.save(tmp_path / "memory.json")
    text = path.read_text()
    assert text == json.dumps(m.to_dict(), indent=1) + "\n"  # one field a line: diffs stay readable
