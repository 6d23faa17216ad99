"""Results against stored fixtures (tests/fixtures/make_golden.py wrote them, on an Intel machine).

A refactor changes no result: the same commands with the same seeds must give the same trials.csv,
memory.json, summaries and tables, and the same trial JSON (wall times aside).

**Tolerance.** MuJoCo and numpy promise bit identity on one machine and one build only: an AMD
EPYC and an Intel Xeon round the last bit of some float operations differently (fused
multiply-add, vectorised sums, libm), e.g. ``63.482156244098604`` against ``63.48215624409861``
(relative 3.2e-16). Fixtures written elsewhere are therefore compared

- **exactly** on every discrete field: file names, CSV column names and row count, JSON keys and
  list lengths, strings (object, path, reason, gripper state, ...), booleans (held, safe, ...),
  integers (seeds, counts, iteration indices), empty cells and nulls; so the set of trials and
  every decision they took must be the same;
- on floats with ``rel=1e-9`` and ``abs=1e-9`` (``math.isclose``): six orders of magnitude above the
  cross-vendor differences seen (<= 4e-16 relative), many orders below any change of a result;
- on a number printed rounded (markdown tables, the trial JSON's rounded fields) to within one
  unit of its last printed digit (a last-bit difference can flip a rounding);
- on ``sim_s`` (simulated seconds of a cell trial) within ``SIM_S_ABS`` = 0.05 s: the trial's phases
  end when a settling threshold is crossed, so a last-bit difference moves an end by a few control
  steps (4.83 s on Intel, 4.85 s here for ``trial_o3_f1f2_seed2``) with no other field changed.

Byte identity where it is promised (one machine) is tested by running twice here:
:func:`test_same_command_twice_is_byte_identical` below; 1 vs N workers in
tests/test_experiments.py and tests/test_cli_experiment.py, local vs Ray in
tests/test_executors.py, resume in tests/test_experiments.py and tests/test_reproduce.py.
"""

from __future__ import annotations

import csv
import importlib.util
import io
import json
import math
import re
from pathlib import Path
from typing import Any

import pytest
from _runs import run as run_kw

from grasp_cell.cli import main
from grasp_cell.experiments.registry import experiment_config
from grasp_cell.experiments.worlds import world_factory

ROOT = Path(__file__).resolve().parents[1]
GOLDEN = ROOT / "tests" / "fixtures" / "golden"

#: float tolerance against fixtures from another machine (module docstring)
REL, ABS = 1e-9, 1e-9
#: simulated-time fields: a settling threshold crossed a few steps earlier or later [s]
SIM_S_ABS = 0.05
SIM_TIME_KEYS = frozenset({"sim_s"})


def _golden_module():
    """The script that wrote the fixtures: its command lists and cell-experiment settings (one
    list, not two)."""
    spec = importlib.util.spec_from_file_location("make_golden", ROOT / "tests" / "fixtures" / "make_golden.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


MAKE_GOLDEN = _golden_module()
RUNS, TRIALS = MAKE_GOLDEN.RUNS, MAKE_GOLDEN.TRIALS

_INT = re.compile(r"[+-]?\d+")
_NUMBER = re.compile(r"[+-]?(?:\d+\.\d*|\.\d+|\d+)(?:[eE][+-]?\d+)?")


def _decimals(text: str) -> int:
    """Digits after the point of a printed number (no exponent forms are printed rounded)."""
    return len(text.split(".", 1)[1]) if "." in text and "e" not in text.lower() else 0


#: files whose numbers are printed rounded (the rest hold full-precision floats, ``repr``)
ROUNDED_FILES = frozenset({"table1.csv", "table3.csv", "table4.csv", "table5.csv"})


def close(got: float, want: float, key: str = "", printed: tuple[str, str] | None = None) -> bool:
    """``got`` equals ``want`` within the stated tolerance (module docstring); ``printed``: the
    two numbers as printed rounded, which may then differ by one unit of the finer one's last digit."""
    if math.isnan(want) or math.isnan(got):
        return math.isnan(want) and math.isnan(got)
    if key in SIM_TIME_KEYS:
        return abs(got - want) <= SIM_S_ABS
    tol = max(ABS, REL * max(abs(got), abs(want)))
    if printed is not None:
        digits = max(_decimals(printed[0]), _decimals(printed[1]))
        tol = max(tol, 10.0 ** -digits * (1 + 1e-6))
    return abs(got - want) <= tol


def compare_json(got: Any, want: Any, where: str = "$", rounded: bool = False) -> list[str]:
    """Differences between two JSON values: exact on structure and discrete values, tolerant on
    floats; ``rounded``: the floats were rounded before writing (a trial record)."""
    key = where.rsplit(".", 1)[-1]
    if isinstance(want, bool) or want is None or isinstance(want, str):
        return [] if got == want and type(got) is type(want) else [f"{where}: {got!r} != {want!r}"]
    if isinstance(want, int) and isinstance(got, int) and not isinstance(got, bool):
        return [] if got == want else [f"{where}: {got} != {want}"]
    if isinstance(want, (int, float)):
        if isinstance(got, bool) or not isinstance(got, (int, float)):
            return [f"{where}: {got!r} != {want!r}"]
        if isinstance(want, int) != isinstance(got, int):
            return [f"{where}: {got!r} != {want!r} (int vs float)"]
        ok = close(float(got), float(want), key, printed=(repr(float(got)), repr(float(want))) if rounded else None)
        return [] if ok else [f"{where}: {got!r} != {want!r}"]
    if isinstance(want, list):
        if not isinstance(got, list) or len(got) != len(want):
            return [f"{where}: length {len(got) if isinstance(got, list) else type(got).__name__} != {len(want)}"]
        return [d for i, (g, w) in enumerate(zip(got, want, strict=True)) for d in compare_json(g, w, f"{where}[{i}]", rounded)]
    if isinstance(want, dict):
        if not isinstance(got, dict) or sorted(got) != sorted(want):
            return [f"{where}: keys {sorted(got) if isinstance(got, dict) else got!r} != {sorted(want)}"]
        return [d for k in sorted(want) for d in compare_json(got[k], want[k], f"{where}.{k}", rounded)]
    raise TypeError(f"{where}: unexpected JSON value {want!r}")


def _compare_cell(got: str, want: str, where: str, rounded: bool) -> list[str]:
    if got == want:
        return []
    if _INT.fullmatch(want) or _INT.fullmatch(got) or not (_NUMBER.fullmatch(want) and _NUMBER.fullmatch(got)):
        return [f"{where}: {got!r} != {want!r}"]  # integers, strings, empty cells: exact
    ok = close(float(got), float(want), printed=(got, want) if rounded else None)
    return [] if ok else [f"{where}: {got!r} != {want!r}"]


def compare_csv(got: str, want: str, name: str) -> list[str]:
    """Same column names and rows, in order; each cell exact unless both are non-integer numbers
    (rounded ones in :data:`ROUNDED_FILES`)."""
    g, w = list(csv.reader(io.StringIO(got))), list(csv.reader(io.StringIO(want)))
    if not w or not g or g[0] != w[0]:
        return [f"{name}: columns {g[:1]} != {w[:1]}"]
    if len(g) != len(w):
        return [f"{name}: {len(g) - 1} rows != {len(w) - 1}"]
    header, diffs = w[0], []
    for i, (rg, rw) in enumerate(zip(g[1:], w[1:], strict=True), start=1):
        if len(rg) != len(rw):
            diffs.append(f"{name} row {i}: {len(rg)} cells != {len(rw)}")
            continue
        for col, cg, cw in zip(header, rg, rw, strict=True):
            diffs += _compare_cell(cg, cw, f"{name} row {i} {col}", name in ROUNDED_FILES)
    return diffs


def compare_text(got: str, want: str, name: str) -> list[str]:
    """Markdown: the same text between numbers; numbers within one unit of their last printed digit."""
    g, w = got.splitlines(), want.splitlines()
    if len(g) != len(w):
        return [f"{name}: {len(g)} lines != {len(w)}"]
    diffs = []
    for i, (lg, lw) in enumerate(zip(g, w, strict=True), start=1):
        if lg == lw:
            continue
        ng, nw = _NUMBER.findall(lg), _NUMBER.findall(lw)
        if _NUMBER.split(lg) != _NUMBER.split(lw) or len(ng) != len(nw) or not all(
                close(float(a), float(b), printed=(a, b)) for a, b in zip(ng, nw, strict=True)):
            diffs.append(f"{name} line {i}: {lg!r} != {lw!r}")
    return diffs


def compare_file(got: Path, want: Path) -> list[str]:
    """Differences between a file written here and its fixture, by the file's kind."""
    if not got.exists():
        return [f"{got.name}: not written"]
    g, w = got.read_text(encoding="utf-8"), want.read_text(encoding="utf-8")
    if g == w:
        return []
    if want.suffix == ".json":
        return [f"{want.name} {d}" for d in compare_json(json.loads(g), json.loads(w))]
    if want.suffix == ".csv":
        return compare_csv(g, w, want.name)
    return compare_text(g, w, want.name)


def assert_same_results(expected: Path, got: Path) -> None:
    """Every fixture file of ``expected`` is in ``got`` with the same results (module docstring)."""
    names = sorted(p.name for p in expected.iterdir())
    assert names, expected
    diffs = [d for name in names for d in compare_file(got / name, expected / name)]
    assert not diffs, f"{len(diffs)} difference(s) from {expected}:\n" + "\n".join(diffs[:20])


def trial_record(capsys, args: list[str]) -> dict[str, Any]:
    """``grasp-cell trial ARGS --json``'s record, wall times aside (as make_golden stores it)."""
    capsys.readouterr()  # what earlier commands printed
    status = main(["trial", *args, "--json"])
    assert status in (0, 1)
    return json.loads(MAKE_GOLDEN.trial_json(capsys.readouterr().out))


@pytest.mark.parametrize(("name", "args"), RUNS, ids=[r[0] for r in RUNS])
def test_runs_match_the_fixtures(tmp_path, capsys, name, args):
    assert main([*args, "--out", str(tmp_path)]) == 0
    assert_same_results(GOLDEN / name, tmp_path)


@pytest.mark.parametrize(("fname", "args"), TRIALS, ids=[t[0] for t in TRIALS])
def test_cell_trials_match_the_fixtures(capsys, fname, args):
    diffs = compare_json(trial_record(capsys, args), json.loads((GOLDEN / fname).read_text()), rounded=True)
    assert not diffs, "\n".join(diffs)


def test_cell_experiment_matches_the_fixture(tmp_path):
    cfg = experiment_config(*MAKE_GOLDEN.CELL_EXPERIMENT_ARGS, **MAKE_GOLDEN.CELL_EXPERIMENT_KWARGS)
    run_kw(cfg, world_factory("cell"), tmp_path, seeds=1, run_seed=MAKE_GOLDEN.CELL_EXPERIMENT_SEED,
                   progress=False, figures=False)
    assert_same_results(GOLDEN / "cell_exp1", tmp_path)


def test_table3_matches_the_fixture(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(ROOT)  # table3.md names the memory file by the path given
    assert main(["study", "compare", "--memory", MAKE_GOLDEN.TABLE3_MEMORY, "--out", str(tmp_path)]) == 0
    assert_same_results(GOLDEN / "study_compare", tmp_path)


def test_same_command_twice_is_byte_identical(tmp_path, capsys):
    """On one machine the promise is bit identity: the same command twice writes the same bytes."""
    name, args = RUNS[0]
    for out in ("a", "b"):
        assert main([*args, "--out", str(tmp_path / out)]) == 0
    for f in sorted(p.name for p in (GOLDEN / name).iterdir()):
        assert (tmp_path / "a" / f).read_bytes() == (tmp_path / "b" / f).read_bytes(), f
    _, trial_args = TRIALS[3]  # the one whose sim_s differs across vendors
    assert trial_record(capsys, trial_args) == trial_record(capsys, trial_args)


# ---- the comparison itself can fail ---------------------------------------------------------------

def test_a_changed_result_fails_the_comparison(tmp_path):
    """A changed grade, a changed discrete field, a missing row or a renamed column is caught."""
    src = GOLDEN / "mech_exp1"
    text = (src / "trials.csv").read_text()
    rows = list(csv.reader(io.StringIO(text)))
    header = rows[0]
    grade, reason, seed = header.index("grade"), header.index("path"), header.index("trial_seed")

    def changed(edit) -> list[str]:
        new = [list(r) for r in rows]
        edit(new)
        buf = io.StringIO()
        csv.writer(buf, lineterminator="\n").writerows(new)
        return compare_csv(buf.getvalue(), text, "trials.csv")

    assert changed(lambda r: None) == []
    assert changed(lambda r: r[1].__setitem__(grade, repr(float(r[1][grade]) * (1 + 1e-15)))) == []
    assert changed(lambda r: r[1].__setitem__(grade, repr(float(r[1][grade]) + 0.01)))
    assert changed(lambda r: r[1].__setitem__(reason, "stored"))
    assert changed(lambda r: r[1].__setitem__(seed, str(int(r[1][seed]) + 1)))
    assert changed(lambda r: r.pop())
    assert changed(lambda r: r[0].__setitem__(grade, "grade2"))
    record = json.loads((GOLDEN / "trial_o3_f1f2_seed2.json").read_text())
    assert compare_json({**record, "sim_s": record["sim_s"] + 0.02}, record, rounded=True) == []
    assert compare_json({**record, "sim_s": record["sim_s"] + 0.5}, record, rounded=True)
    assert compare_json({**record, "grade": round(record["grade"] + 0.01, 2)}, record, rounded=True) == []
    assert compare_json({**record, "grade": round(record["grade"] + 0.03, 2)}, record, rounded=True)
    assert compare_json({**record, "held": not record["held"]}, record, rounded=True)
    assert compare_json({**record, "reason": "dropped"}, record, rounded=True)
    assert compare_json({**record, "p1_px": record["p1_px"][:1]}, record, rounded=True)
    summary = json.loads((src / "summary.json").read_text())
    assert compare_json(summary, summary) == []
    assert compare_json({**summary, "trials": summary["trials"] + 1}, summary)
    table = (src / "table2.md").read_text()
    assert compare_text(table.replace("15.1 ± 0.4", "15.2 ± 0.4"), table, "table2.md") == []  # one last-digit unit
    assert compare_text(table.replace("15.1 ± 0.4", "15.4 ± 0.4"), table, "table2.md")
    assert compare_text(table.replace("a1 | deg", "a1 | rad"), table, "table2.md")
