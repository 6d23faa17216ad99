"""Tests of grasp_cell.study.compare (Table 3, section 5.3)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from grasp_cell.errors import MemoryFileError
from grasp_cell.grasping.learner.memory import Memory
from grasp_cell.study.compare import compare, judge, table3_rows

D = math.radians


def memory() -> Memory:
    m = Memory()
    m.record(grade=98, quality=(0.0, 0.0, 0.0), f1=0, f2=0)
    m.record(grade=96, quality=(D(10), D(-10), 0.1), f1=0, f2=0)
    m.n_trials = m.n_good = 1000  # no margins: the ranges are the examples' hull
    return m


def test_judge_range_then_match():
    m = memory()
    assert not judge(m, (D(-1), 0.0, 0.0)).acceptable  # a1 below the hull
    j = judge(m, (D(1), D(-1), 0.01))
    assert j.acceptable and j.learned_grade == 98
    j = judge(m, (D(5), D(-5), 0.05))  # inside the hull, 5 deg from both: no 3-box, 6-box hits
    assert j.acceptable and j.learned_grade == 98
    j = judge(m, (D(5), D(-9.9), 0.099))  # far from example 0, within 6 of example 1
    assert j.learned_grade == 96


def test_table3_rows_known_answer():
    m = memory()
    q = np.array([
        (D(-5), 0, 0),  # grade 30: out of range
        (D(5), D(-5), 0.05),  # grade 70: accepted, matched 98 -> diff 28 (no column)
        (D(1), D(-1), 0.0),  # grade 94: matched 98 -> diff 4
        (D(9.5), D(-9.5), 0.095),  # grade 97.6: matched 96 -> diff 1.6 (rounds to 98: 96-100)
        (D(9.5), D(-9.5), 0.095),  # grade 87: matched 96 -> diff 9
        (D(2), D(-8), 0.02),  # grade 85: a2 8 deg from example 0: the 9-box, diff 13
    ])
    g = np.array([30, 70, 94, 97.6, 87, 85])
    rows = {r["range"]: r for r in table3_rows(m, q, g)}
    assert rows["0-60"]["grasps"] == 1 and rows["0-60"]["not_acceptable"] == 100
    assert rows["61-80"]["acceptable"] == 100 and rows["61-80"]["diff5"] == 0
    assert rows["91-95"]["diff5"] == 100
    assert rows["96-100"]["diff5"] == 100
    assert rows["81-90"]["grasps"] == 2 and rows["81-90"]["diff10"] == 50
    assert rows["81-90"]["diff15"] == 50 and rows["81-90"]["diff5"] == 0


def test_compare_writes_tables(tmp_path):
    p = memory().save(tmp_path / "memory.json")
    rows = compare(p, tmp_path)
    assert sum(r["grasps"] for r in rows) > 1900  # the study's located s5 grasps of 2000
    md = (tmp_path / "table3.md").read_text()
    assert "| 0-60 |" in md and "(100)" in md
    assert (tmp_path / "table3.csv").read_text().startswith("range,grasps,not_acceptable")
    with pytest.raises(MemoryFileError):
        compare(tmp_path / "none.json", tmp_path)


def test_cli_bad_memory_leaves_no_out_folder(tmp_path, capsys) -> None:
    from grasp_cell.cli import main

    for name, data in (("bin.json", bytes(range(256))), ("nan.json", None)):
        path = tmp_path / name
        if data is None:
            d = memory().to_dict()
            d["examples"][0]["a1"] = float("nan")
            path.write_text(json.dumps(d))
        else:
            path.write_bytes(data)
        out = tmp_path / f"out_{name}"
        assert main(["study", "compare", "--memory", str(path), "--out", str(out)]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and err.startswith("grasp-cell study compare: error: ") and name in err
        assert not out.exists()
