"""Tests of grasp_cell.grasping.learner: each rule of section 3.7, the memory file, the selection loop.

The selection loop is exercised with tiny fakes of the locator / quality / proposer protocols:
a "silhouette" here is a dict whose quality parameters are a known function of (f1, f2).
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from grasp_cell.config import LearningConfig
from grasp_cell.errors import MemoryFileError
from grasp_cell.grasping.learner.memory import (
    Memory,
    StoredGrasp,
    acceptable_ranges,
    box_half_widths,
    in_box,
    limited_neighbourhood,
    match_example,
    portion,
    should_remove,
    sort_examples,
    updated_average,
)

CFG = LearningConfig()
D = math.radians


def ex(i: int, a1: float = 0.0, a2: float = 0.0, d9: float = 0.0, average: float = 97.0,
       matched: int = 1, nb: float = 9.0, f1: float = 0.0, f2: float = 0.0) -> StoredGrasp:
    """An example with a1, a2 in degrees and d9 in percent, as the paper writes them."""
    return StoredGrasp(id=i, f1=f1, f2=f2, a1=D(a1), a2=D(a2), d9=d9 / 100, average=average,
                       matched=matched, neighbourhood=nb)


# ---- the rules ----------------------------------------------------------------------------------


def test_box_units_are_degrees_and_percent():
    np.testing.assert_allclose(box_half_widths(3), [D(3), D(3), 0.03])
    assert in_box((D(2.9), D(-2.9), 0.029), (0, 0, 0), 3)
    assert not in_box((D(3.1), 0, 0), (0, 0, 0), 3)
    assert not in_box((0, 0, 0.031), (0, 0, 0), 3)
    assert in_box((0, 0, 0.031), (0, 0, 0), 6)


def test_sorted_by_average_then_matched():
    es = [ex(0, average=96, matched=5), ex(1, average=98, matched=1),
          ex(2, average=96, matched=9), ex(3, average=98, matched=2)]
    assert [e.id for e in sort_examples(es)] == [3, 1, 2, 0]


def test_match_grows_box_3_6_9_and_scans_in_list_order():
    es = sort_examples([ex(0, a1=5, average=99), ex(1, a1=-2, average=96)])
    # 2 deg from example 1 but 3 from example 0: the 3-box search finds example 1 first even
    # though example 0 comes first in the list.
    m = match_example(es, (D(0.0), 0, 0), CFG.box_sizes)
    assert (m.example_id, m.box) == (1, 3.0)
    m = match_example(es, (D(10.5), 0, 0), CFG.box_sizes)
    assert (m.example_id, m.box) == (0, 6.0)
    m = match_example(es, (D(13.5), 0, 0), CFG.box_sizes)
    assert (m.example_id, m.box) == (0, 9.0)
    assert match_example(es, (D(14.5), 0, 0), CFG.box_sizes) is None
    # Both contain the point at box 6: list order (higher average first) decides.
    m = match_example(es, (D(2.0), 0, 0), CFG.box_sizes)
    assert (m.example_id, m.box) == (0, 3.0)
    m = match_example(es, (D(1.5), 0, 0), (6.0,))
    assert m.example_id == 0


def test_neighbourhood_limits_the_box():
    es = [ex(0, nb=3.0)]
    assert match_example(es, (D(2), 0, 0), CFG.box_sizes).box == 3.0
    assert match_example(es, (D(4), 0, 0), CFG.box_sizes) is None


def test_average_update_and_removal():
    assert updated_average(97.0, 1, 91.0) == (94.0, 2)
    assert should_remove(89.9, 95, CFG)
    assert should_remove(95.0, 69.9, CFG)
    assert not should_remove(90.0, 70.0, CFG)


def test_contradiction_caps_below_the_matching_box():
    assert limited_neighbourhood(9.0, 9.0, 97.0, 75.0, CFG) == 6.0
    assert limited_neighbourhood(9.0, 6.0, 97.0, 75.0, CFG) == 3.0
    assert limited_neighbourhood(9.0, 3.0, 97.0, 75.0, CFG) == 1.5
    assert limited_neighbourhood(9.0, 9.0, 97.0, 85.0, CFG) == 9.0  # within 15: agrees
    assert limited_neighbourhood(3.0, 9.0, 97.0, 75.0, CFG) == 3.0  # never grows


def test_portion_and_ranges():
    assert portion(0, CFG) == 1.0
    assert portion(10, CFG) == pytest.approx(math.exp(-1))
    r = acceptable_ranges([], 0, CFG)
    assert r.low == (-CFG.angle_limit, -CFG.angle_limit, -CFG.d9_limit)
    es = [ex(0, a1=-10, a2=5, d9=-5), ex(1, a1=10, a2=15, d9=8)]
    r = acceptable_ranges(es, 0, CFG)  # Portion 1: still the whole space
    assert r.low[0] == pytest.approx(-CFG.angle_limit) and r.high[2] == pytest.approx(1.0)
    r = acceptable_ranges(es, 20, CFG)
    p = math.exp(-2)
    assert r.low[0] == pytest.approx(D(-10) - p * (D(-10) + CFG.angle_limit))
    assert r.high[1] == pytest.approx(D(15) + p * (CFG.angle_limit - D(15)))
    assert r.high[2] == pytest.approx(0.08 + p * (1.0 - 0.08))
    assert r.contains((0.0, D(10), 0.0))
    assert not r.contains((D(-40), D(10), 0.0))
    # Many good trials: the ranges shrink to the examples' hull.
    r = acceptable_ranges(es, 1000, CFG)
    assert r.low[0] == pytest.approx(D(-10)) and r.high[2] == pytest.approx(0.08)


# ---- the memory ---------------------------------------------------------------------------------


def test_record_stores_only_grades_of_95_and_up_and_counts_good_trials():
    m = Memory()
    assert m.record(grade=94.9, quality=(0, 0, 0), f1=0, f2=0).stored is None
    assert m.record(grade=95, quality=(0, 0, 0), f1=1, f2=0).stored == 0
    assert m.n_trials == 2 and m.n_good == 2
    m.record(grade=50, quality=None, f1=None, f2=None)
    assert m.n_good == 2 and len(m.examples) == 1


def test_record_duplicate_does_not_add_but_matched_updates():
    m = Memory()
    m.record(grade=96, quality=(0, 0, 0), f1=0, f2=0)
    u = m.record(grade=100, quality=(D(1), 0, 0), f1=0, f2=0, matched_id=0, match_box=3.0)
    assert u.updated == 0 and u.stored is None
    assert m.examples[0].average == 98 and m.examples[0].matched == 2
    # Matched at box 9 with 100: a new example (not within the duplicate box).
    u = m.record(grade=100, quality=(D(8), 0, 0), f1=0, f2=0, matched_id=0, match_box=9.0)
    assert u.stored == 1 and len(m.examples) == 2
    assert [e.id for e in m.examples] == [1, 0]  # 100 > 98.67


def test_record_removes_and_limits():
    m = Memory()
    m.record(grade=96, quality=(0, 0, 0), f1=0, f2=0)
    u = m.record(grade=78, quality=(D(7), 0, 0), f1=0, f2=0, matched_id=0, match_box=9.0)
    # average 87 < 90: removed
    assert u.removed == 0 and m.examples == []
    m.record(grade=100, quality=(0, 0, 0), f1=0, f2=0)
    m.record(grade=100, quality=(D(0.5), 0, 0), f1=0, f2=0, matched_id=1, match_box=3.0)
    u = m.record(grade=80, quality=(D(8), 0, 0), f1=0, f2=0, matched_id=1, match_box=9.0)
    assert u.limited == 1 and u.removed is None
    assert m.example(1).neighbourhood == 6.0
    u = m.record(grade=65, quality=(0, 0, 0), f1=0, f2=0, matched_id=1, match_box=3.0)
    assert u.removed == 1 and m.examples == []
    assert m.next_id == 2  # ids are never reused


def test_memory_file_round_trip_and_errors(tmp_path):
    m = Memory()
    m.record(grade=97, quality=(D(3), D(-4), 0.05), f1=0.01, f2=D(3))
    m.record(grade=99, quality=(D(30), D(-4), 0.05), f1=-0.02, f2=D(30))
    p = m.save(tmp_path / "sub" / "memory.json")
    back = Memory.load(p)
    assert back.examples == m.examples and back.n_good == 2 and back.next_id == 2
    assert back.ranges() == m.ranges()
    assert not list(p.parent.glob("*.tmp"))

    p.write_text("{not json")
    with pytest.raises(MemoryFileError, match=r"memory.json: corrupt memory file \(line 1"):
        Memory.load(p)
    data = m.to_dict()
    data["version"] = 99
    p.write_text(json.dumps(data))
    with pytest.raises(MemoryFileError, match="version 99 is not supported"):
        Memory.load(p)
    data = m.to_dict()
    del data["examples"][0]["average"]
    p.write_text(json.dumps(data))
    with pytest.raises(MemoryFileError, match=r"examples\[0\]\.average: missing"):
        Memory.load(p)
    p.write_text(json.dumps({"format": "other"}))
    with pytest.raises(MemoryFileError, match="not a grasp_cell memory file"):
        Memory.load(p)
    with pytest.raises(MemoryFileError, match="cannot read"):
        Memory.load(tmp_path / "missing.json")


def test_save_is_atomic_when_serialisation_fails(tmp_path, monkeypatch):
    m = Memory()
    p = m.save(tmp_path / "memory.json")
    before = p.read_text()
    m.record(grade=97, quality=(0, 0, 0), f1=0, f2=0)
    monkeypatch.setattr(json, "dump", lambda *a, **k: (_ for _ in ()).throw(RuntimeError("x")))
    with pytest.raises(RuntimeError):
        m.save(p)
    assert p.read_text() == before and not list(tmp_path.glob(".*tmp"))


# ---- the memory file, field by field -------------------------------------------------------------


def _memory_dict() -> dict:
    m = Memory()
    for i in range(3):
        m.record(grade=97.0, quality=(0.02 * i, -0.03 * i, 0.1 * i), f1=0.01 * i, f2=0.1 * i)
    return json.loads(json.dumps(m.to_dict()))


def _set(data: dict, path: str, value) -> dict:
    *head, last = path.split(".")
    node = data
    for key in head:
        node = node[int(key)] if key.isdigit() else node[key]
    node[int(last) if last.isdigit() else last] = value
    return data


@pytest.mark.parametrize(("path", "value", "message"), [
    ("examples.0.a1", float("nan"), r"examples\[0\]\.a1: must be a finite number, got nan"),
    ("examples.1.d9", float("inf"), r"examples\[1\]\.d9: must be a finite number, got inf"),
    ("examples.0.a2", 2.0, r"examples\[0\]\.a2: 2 is out of range \[-1.5708, 1.5708\]"),
    ("examples.0.average", 120.0, r"examples\[0\]\.average: 120 is out of range \[0, 100\]"),
    ("examples.0.f1", "0.1", r"examples\[0\]\.f1: expected a number, got \"0.1\""),
    ("examples.0.id", 1.5, r"examples\[0\]\.id: expected an integer, got 1.5"),
    ("examples.0.id", True, r"examples\[0\]\.id: expected an integer, got true"),
    ("examples.2.id", 0, r"examples\[2\]\.id: 0 is used by an earlier example"),
    ("examples.0.matched", 0, r"examples\[0\]\.matched: must be >= 1, got 0"),
    ("examples.0.neighbourhood", 0.0, r"examples\[0\]\.neighbourhood: 0 is out of range \(0, inf\]"),
    ("examples.0", [1, 2], r"examples\[0\]: expected an object, got list"),
    ("examples", {}, r"examples: expected a list, got dict"),
    ("n_trials", -1, r"n_trials: must be >= 0, got -1"),
    ("n_good", 99, r"n_good: 99 is more than n_trials \(3\)"),
    ("next_id", 1, r"examples\[\d\]\.id: \d is not below next_id \(1\)"),
    ("config.store_grade", float("nan"), r"config\.store_grade: must be a finite number"),
    ("config.box_sizes", [3, -6, 9], r"config\.box_sizes\[1\]: -6 is out of range \(0, inf\]"),
    ("config.box_sizes", [], r"config\.box_sizes: must not be empty"),
    ("config.max_heuristic_tries", 0, r"config\.max_heuristic_tries: must be >= 1"),
    ("config.colour", 1, r"config\.colour: unknown field"),
])
def test_memory_fields_are_validated_one_by_one(tmp_path, path, value, message) -> None:
    p = tmp_path / "memory.json"
    p.write_text(json.dumps(_set(_memory_dict(), path, value)))
    with pytest.raises(MemoryFileError, match=message) as info:
        Memory.load(p)
    assert "\n" not in str(info.value) and str(p) in str(info.value)


def test_a_binary_memory_file_is_one_line(tmp_path) -> None:
    p = tmp_path / "memory.bin"
    p.write_bytes(bytes(range(256)) * 4)
    with pytest.raises(MemoryFileError, match=r"memory.bin: not a memory file: byte 128 is not UTF-8"):
        Memory.load(p)
    p.write_text("[" * 100_000)
    with pytest.raises(MemoryFileError, match="corrupt memory file"):
        Memory.load(p)


def test_a_valid_memory_still_round_trips(tmp_path) -> None:
    data = _memory_dict()
    p = tmp_path / "memory.json"
    p.write_text(json.dumps(data))
    assert json.loads(json.dumps(Memory.load(p).to_dict())) == data
