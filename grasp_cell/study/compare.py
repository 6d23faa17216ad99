"""Table 3 (section 5.3): learned knowledge against the mechanical model.

The study's 2000 s5 grasps (20 cones x 100) are judged by a memory file's acceptable ranges and
stored examples, exactly as the paper describes: out of range -> "not acceptable"; in range and
matching an example (boxes 3, 6, 9) -> that example's average grade; in range without a match ->
"acceptable". Rows bin the mechanical-model grade; the diff columns give the percentage of the
row's grasps that matched with |learned - model| in [0, 5], (5, 10] and (10, 15].
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from grasp_cell._io import csv_text, write_atomic
from grasp_cell.config import StudyConfig
from grasp_cell.grasping import features
from grasp_cell.grasping.learner.memory import Memory, Ranges
from grasp_cell.study import tables as study

#: Rows: model-grade bins (inclusive low, inclusive high) as the paper labels them; a grade g
#: falls in the first row whose rounded bounds hold round(g).
GRADE_BINS = ((0, 60), (61, 80), (81, 90), (91, 95), (96, 100))
DIFF_EDGES = (5.0, 10.0, 15.0)
COLUMNS = ("range", "grasps", "not_acceptable", "acceptable", "diff5", "diff10", "diff15")

#: The paper's Table 3 [%]: not acceptable, acceptable, diff 5, diff 10, diff 15.
PAPER_TABLE3 = {
    "0-60": (100, 0, 0, 0, 0),
    "61-80": (80, 20, 0, 0, 1),
    "81-90": (41, 59, 2, 21, 23),
    "91-95": (39, 61, 40, 16, 0),
    "96-100": (21, 79, 73, 0, 0),
}


@dataclass(frozen=True)
class Judgement:
    """The learning system's verdict on one grasp."""

    acceptable: bool
    learned_grade: float | None  # the matched example's average, None without a match


def judge(memory: Memory, quality: tuple[float, float, float], ranges: Ranges | None = None) -> Judgement:
    """Range check, then nearest-neighbour match (section 5.3); ``ranges`` in place of the
    memory's own (None: its own)."""
    if not (memory.ranges() if ranges is None else ranges).contains(quality):
        return Judgement(False, None)
    m = memory.match(quality)
    return Judgement(True, None if m is None else m.expected_grade)


def table3_rows(memory: Memory, quality: np.ndarray, model_grade: np.ndarray, ranges: Ranges | None = None
                ) -> list[dict[str, float | str | int]]:
    """Table 3 from quality parameters ((n, 3): a1, a2 [rad], d9) and model grades ((n,));
    ``ranges`` in place of the memory's acceptable ranges (None: its own)."""
    quality = np.asarray(quality, float)
    model_grade = np.asarray(model_grade, float)
    own = memory.ranges() if ranges is None else ranges
    judged = [judge(memory, tuple(q), own) for q in quality]
    acceptable = np.array([j.acceptable for j in judged])
    learned = np.array([np.nan if j.learned_grade is None else j.learned_grade for j in judged])
    diff = np.abs(learned - model_grade)
    rounded = np.rint(model_grade)
    rows: list[dict[str, float | str | int]] = []
    for lo, hi in GRADE_BINS:
        sel = (rounded >= lo) & (rounded <= hi)
        n = int(sel.sum())
        pct = (lambda mask: float(100.0 * mask[sel].mean()) if n else float("nan"))  # noqa: E731, B023 (called in this iteration)
        d = diff
        rows.append({
            "range": f"{lo}-{hi}", "grasps": n,
            "not_acceptable": pct(~acceptable), "acceptable": pct(acceptable),
            "diff5": pct(d <= DIFF_EDGES[0]),
            "diff10": pct((d > DIFF_EDGES[0]) & (d <= DIFF_EDGES[1])),
            "diff15": pct((d > DIFF_EDGES[1]) & (d <= DIFF_EDGES[2])),
        })
    return rows


def study_grasps(config: StudyConfig = StudyConfig()) -> tuple[np.ndarray, np.ndarray]:
    """The study's located s5 grasps: quality parameters (n, 3) and mechanical grades (n,)."""

    objects = study.prepare_objects(config)
    s5 = study.run_strategy(objects, "s5", config)
    cols = [features.FEATURE_NAMES.index(name) for name in ("a1", "a2", "d9")]
    q = s5.features[:, cols]
    ok = np.isfinite(q).all(axis=1)  # grasps that could not be located have no features
    return q[ok], s5.grade[ok]


def write_table3(rows: Sequence[dict[str, float | str | int]], out: str | Path,
                 memory_name: str = "") -> tuple[Path, Path]:
    """table3.csv and table3.md (ours beside the paper's) in ``out``."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    csv_path, md_path = out / "table3.csv", out / "table3.md"
    write_atomic(csv_path, csv_text([
        [*COLUMNS, *(f"paper_{c}" for c in COLUMNS[2:])],
        *([r["range"], r["grasps"], *(f"{r[c]:.1f}" for c in COLUMNS[2:]), *PAPER_TABLE3[str(r["range"])]]
          for r in rows),
    ]))
    lines = [
        "| range of grades | grasps | not acceptable | acceptable | diff 5 | diff 10 | diff 15 |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        paper = PAPER_TABLE3[str(r["range"])]
        cells = [f"{r[c]:.0f} ({p})" if r["grasps"] else f"– ({p})"
                 for c, p in zip(COLUMNS[2:], paper)]
        lines.append(f"| {r['range']} | {r['grasps']} | " + " | ".join(cells) + " |")
    lines += ["", "Percent of each row's grasps; ours first, the paper's Table 3 in brackets."
              + (f" Memory: {memory_name}." if memory_name else "")]
    write_atomic(md_path, "\n".join(lines) + "\n")
    return csv_path, md_path


def compare(memory_path: str | Path, out: str | Path, config: StudyConfig = StudyConfig()
            ) -> list[dict[str, float | str | int]]:
    """Load a memory file, judge the study's s5 grasps, write table3.csv/.md; the rows."""
    memory = Memory.load(memory_path)
    q, g = study_grasps(config)
    rows = table3_rows(memory, q, g)
    write_table3(rows, out, str(memory_path))
    return rows
