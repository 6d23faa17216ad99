"""The learning subsystem (paper, section 3.7): stored grasps, matching, ranges, the memory file.

A grasp is coded by its *location parameters* (f1, f2), which place the two points on an
object's boundary, and its *quality parameters* (a1, a2, d9), which predict its grade. The
memory is a list of :class:`StoredGrasp` kept sorted by average grade, then matched count.

Units: a1, a2, f2 in radians, d9 as a signed fraction of h1; f1 in pixels of the top image
along the main axis (the strategies' unit, in the cell as on the synthetic cones: the world's
:class:`~grasp_cell.grasping.kit.GraspKit` locates grasps in pixels). The paper's box sizes 3, 6, 9
(degrees / percent) are converted by :func:`box_half_widths`.

Rules, each a function below:

* store a trial graded >= ``store_grade`` (95) unless it duplicates an example
  (:func:`is_duplicate`);
* sort by average grade then matched count (:func:`sort_examples`);
* match a quality point to the first example whose box contains it, scanning the list with
  boxes 3, then 6, then 9 (:func:`match_example`); an example only matches with boxes up to
  its ``neighbourhood``;
* on each matched trial update that example's average (:func:`updated_average`);
* remove it when the average falls below 90 or the trial grades below 70 (:func:`should_remove`);
* *contradiction*: when a trial matched at box b grades more than ``contradiction_grade``
  away from the example's average (and the example survives), cap the example's neighbourhood
  to the next smaller box size, or b / 2 below the smallest (:func:`limited_neighbourhood`);
* acceptable ranges with margins ``Portion = exp(-n/10)``, n = good trials (grade >= 80),
  Minimum/Maximum = -/+ ``angle_limit`` for a1, a2 and -/+ ``d9_limit`` for d9
  (:func:`acceptable_ranges`);
* the selection loop of section 3.7 (:func:`select_grasp`).
"""

from __future__ import annotations

import io
import json
import math
import os
from collections.abc import Iterable, Sequence
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from grasp_cell._io import write_atomic
from grasp_cell.config import LearningConfig
from grasp_cell.errors import MemoryFileError

MEMORY_FORMAT = "grasp_cell.memory"
MEMORY_VERSION = 1

#: Which path of the selection loop chose a grasp.
PATH_STORED = "stored"  # a stored grasp's (f1, f2) applied to the new object, and matched
PATH_MATCHED_HEURISTIC = "matched-heuristic"  # an s5 candidate that matched and was in range
PATH_FALLBACK = "heuristic-fallback"  # K candidates failed: s5 without the stored knowledge
PATH_HEURISTIC = "heuristic"  # no stored knowledge yet (or a heuristic-only run)
PATH_NONE = "none"  # no candidate could even be located on the object
PATHS = (PATH_STORED, PATH_MATCHED_HEURISTIC, PATH_FALLBACK, PATH_HEURISTIC, PATH_NONE)

Quality = tuple[float, float, float]  # (a1 [rad], a2 [rad], d9 [fraction of h1])
Points = tuple[Any, Any]  # (p1, p2): image points (x, y) or boundary indices (backend's choice)


# ---- the stored grasp and the pure rules ---------------------------------------------------------


@dataclass(frozen=True)
class StoredGrasp:
    """One stored example (section 3.7.2)."""

    id: int  # unique within a memory, never reused: trials.csv refers to it
    f1: float  # location parameters: f1 [px], f2 [rad]
    f2: float  # [rad]
    a1: float  # quality parameters [rad]
    a2: float  # [rad]
    d9: float  # [fraction of h1]
    average: float  # average grade over the storing trial and every matched trial
    matched: int  # number of trials averaged (the storing trial counts as the first)
    neighbourhood: float  # the largest box size (paper units) this example may match with

    @property
    def quality(self) -> Quality:
        """(a1, a2, d9)."""
        return (self.a1, self.a2, self.d9)


@dataclass(frozen=True)
class Match:
    """A quality point matched an example with a box of the given size (paper units)."""

    example_id: int
    box: float
    expected_grade: float


@dataclass(frozen=True)
class Ranges:
    """Acceptable ranges of (a1, a2, d9) [rad, rad, fraction]."""

    low: tuple[float, float, float]
    high: tuple[float, float, float]

    def contains(self, q: Quality) -> bool:
        """True when every quality parameter lies within its range (bounds included)."""
        return all(lo <= v <= hi for v, lo, hi in zip(q, self.low, self.high))


def box_half_widths(box: float) -> np.ndarray:
    """Half-widths (a1 [rad], a2 [rad], d9 [fraction]) of the paper's box size ``box``.

    The paper's units are degrees for the angles and percent for the normalised distance.
    """
    return np.array([math.radians(box), math.radians(box), box / 100.0])


def in_box(q: Quality, centre: Quality, box: float) -> bool:
    """True when ``q`` lies in the box of size ``box`` (paper units) centred at ``centre``."""
    # A tiny tolerance so that points exactly on the box surface, as written in degrees, match.
    # Plain floats (the same IEEE operations as box_half_widths' array): a match tests every
    # stored example, so numpy's per-call set-up would dominate.
    if len(q) != 3 or len(centre) != 3:
        raise ValueError(f"in_box: qualities have 3 values, got {len(q)} and {len(centre)}")
    angle = math.radians(box) * (1 + 1e-12)
    a1, a2, d9 = (float(v) for v in q)
    c1, c2, c9 = (float(v) for v in centre)
    return abs(a1 - c1) <= angle and abs(a2 - c2) <= angle and abs(d9 - c9) <= box / 100.0 * (1 + 1e-12)


def sort_examples(examples: Iterable[StoredGrasp]) -> list[StoredGrasp]:
    """Sorted by average grade, then by matched count, both descending; ties keep id order."""
    return sorted(examples, key=lambda e: (-e.average, -e.matched, e.id))


def match_example(
    examples: Sequence[StoredGrasp], q: Quality, box_sizes: Sequence[float]
) -> Match | None:
    """The nearest neighbour of section 3.7.1: for each box size in turn, the first example in
    list order whose box contains ``q`` and whose neighbourhood allows that box."""
    for box in box_sizes:
        for e in examples:
            if box <= e.neighbourhood + 1e-9 and in_box(q, e.quality, box):
                return Match(e.id, float(box), e.average)
    return None


def is_duplicate(examples: Sequence[StoredGrasp], q: Quality, box: float) -> bool:
    """True when ``q`` lies within the box of size ``box`` of any example."""
    return any(in_box(q, e.quality, box) for e in examples)


def updated_average(average: float, matched: int, grade: float) -> tuple[float, int]:
    """The running average after one more matched trial, and the new count."""
    return (average * matched + grade) / (matched + 1), matched + 1


def should_remove(average: float, grade: float, config: LearningConfig) -> bool:
    """Section 3.7.2: removed when the average is below 90 or the current trial below 70."""
    return average < config.remove_average or grade < config.remove_trial_grade


def limited_neighbourhood(
    neighbourhood: float, box: float, average_before: float, grade: float, config: LearningConfig
) -> float:
    """The neighbourhood after a trial matched at ``box``: capped below ``box`` when the trial's
    grade contradicts the example's average by more than ``contradiction_grade``."""
    if abs(grade - average_before) <= config.contradiction_grade:
        return neighbourhood
    smaller = [b for b in config.box_sizes if b < box - 1e-9]
    cap = max(smaller) if smaller else box / 2.0
    return min(neighbourhood, cap)


def portion(n_good: int, config: LearningConfig) -> float:
    """Margin portion of section 3.7.3: exp(-n / 10), n = number of good trials so far."""
    return math.exp(-n_good / config.portion_trials)


def quality_extremes(config: LearningConfig) -> tuple[np.ndarray, np.ndarray]:
    """The possible Minimum and Maximum of (a1, a2, d9)."""
    hi = np.array([config.angle_limit, config.angle_limit, config.d9_limit])
    return -hi, hi


def acceptable_ranges(
    examples: Sequence[StoredGrasp], n_good: int, config: LearningConfig
) -> Ranges:
    """Section 3.7.3: example min/max widened by Portion of the gap to the possible extremes;
    the whole space while there are no examples."""
    minimum, maximum = quality_extremes(config)
    if not examples:
        return Ranges(tuple(minimum.tolist()), tuple(maximum.tolist()))
    q = np.array([e.quality for e in examples])
    ex_min, ex_max = q.min(axis=0), q.max(axis=0)
    p = portion(n_good, config)
    low = ex_min - p * (ex_min - minimum)
    high = ex_max + p * (maximum - ex_max)
    return Ranges(tuple(low.tolist()), tuple(high.tolist()))


# ---- the memory file's fields -------------------------------------------------------------------


class _FieldCheck:
    """Reads one field of a memory file's JSON, or raises MemoryFileError naming it."""

    def __init__(self, source: str) -> None:
        self.source = source

    def fail(self, name: str, why: str) -> MemoryFileError:
        return MemoryFileError(f"{self.source}: {name}: {why}")

    def get(self, obj: dict, key: str, kind: type, where: str = "") -> Any:
        name = f"{where}.{key}" if where else key
        if key not in obj:
            raise self.fail(name, "missing")
        value = obj[key]
        if not isinstance(value, kind):
            raise self.fail(name, f"expected {'an object' if kind is dict else 'a list'}, "
                                  f"got {type(value).__name__}")
        return value

    def number(self, obj: dict, key: str | int, low: float | None = None, high: float | None = None,
               *, where: str = "", open_low: bool = False) -> float:
        """A finite JSON number (bools refused) in [low, high] (``open_low``: > low); an int
        ``key`` is a list index (``where[key]``)."""
        name = f"{where}[{key}]" if isinstance(key, int) else f"{where}.{key}" if where else key
        if key not in obj:
            raise self.fail(name, "missing")
        value = obj[key]
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.fail(name, f"expected a number, got {json.dumps(value)[:30]}")
        value = float(value)
        if not math.isfinite(value):
            raise self.fail(name, f"must be a finite number, got {value}")
        if (low is not None and (value <= low if open_low else value < low)) or (
                high is not None and value > high):
            lo = "-inf" if low is None else f"{low:g}"
            hi = "inf" if high is None else f"{high:g}"
            raise self.fail(name, f"{value:g} is out of range {'(' if open_low else '['}{lo}, {hi}]")
        return value

    def count(self, obj: dict, key: str, *, least: int = 0, most: int | None = None,
              most_name: str = "", where: str = "") -> int:
        """A JSON integer >= ``least`` (and <= ``most``)."""
        name = f"{where}.{key}" if where else key
        if key not in obj:
            raise self.fail(name, "missing")
        value = obj[key]
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.fail(name, f"expected an integer, got {json.dumps(value)[:30]}")
        if value < least:
            raise self.fail(name, f"must be >= {least}, got {value}")
        if most is not None and value > most:
            raise self.fail(name, f"{value} is more than {most_name} ({most})")
        return value


def _config_from(check: _FieldCheck, raw: dict) -> LearningConfig:
    """The memory's LearningConfig: every field present is checked; absent ones keep defaults."""
    known = LearningConfig.__dataclass_fields__
    unknown = sorted(set(raw) - set(known))
    if unknown:
        raise check.fail(f"config.{unknown[0]}", "unknown field")
    values: dict[str, Any] = {}
    for key in raw:
        if key == "box_sizes":
            sizes = check.get(raw, key, list, "config")
            if not sizes:
                raise check.fail("config.box_sizes", "must not be empty")
            values[key] = tuple(check.number(dict(enumerate(sizes)), i, 0.0, None,
                                             where="config.box_sizes", open_low=True)
                                for i in range(len(sizes)))
        elif key == "max_heuristic_tries":
            values[key] = check.count(raw, key, least=1, where="config")
        elif key == "angle_limit":
            values[key] = check.number(raw, key, 0.0, math.pi, where="config", open_low=True)
        elif key in ("portion_trials", "d9_limit", "duplicate_box"):
            values[key] = check.number(raw, key, 0.0, None, where="config", open_low=True)
        else:  # grades and grade differences
            values[key] = check.number(raw, key, 0.0, 100.0, where="config")
    return LearningConfig(**values)


# ---- the memory ---------------------------------------------------------------------------------


@dataclass(frozen=True)
class MemoryUpdate:
    """What one trial did to the memory."""

    updated: int | None = None  # id of the matched example whose average was updated
    removed: int | None = None  # id of the example removed
    limited: int | None = None  # id of the example whose neighbourhood was capped
    stored: int | None = None  # id of the new example


@dataclass
class Memory:
    """The stored grasps and the counters the ranges need."""

    config: LearningConfig = field(default_factory=LearningConfig)
    examples: list[StoredGrasp] = field(default_factory=list)
    n_trials: int = 0
    n_good: int = 0  # trials graded >= success_grade
    next_id: int = 0

    def ranges(self) -> Ranges:
        """The current acceptable ranges."""
        return acceptable_ranges(self.examples, self.n_good, self.config)

    def match(self, q: Quality) -> Match | None:
        """The nearest stored example of ``q``, or None."""
        return match_example(self.examples, q, self.config.box_sizes)

    def example(self, example_id: int) -> StoredGrasp | None:
        """The example with that id, or None if it was removed."""
        return next((e for e in self.examples if e.id == example_id), None)

    def record(
        self,
        *,
        grade: float,
        quality: Quality | None,
        f1: float | None,
        f2: float | None,
        matched_id: int | None = None,
        match_box: float | None = None,
    ) -> MemoryUpdate:
        """Apply one trial's outcome: update/remove/limit the matched example, then store.

        Pure in its inputs, so a run is rebuilt exactly by replaying trials.csv rows.
        """
        cfg = self.config
        self.n_trials += 1
        if grade >= cfg.success_grade:
            self.n_good += 1
        updated = removed = limited = stored = None
        if matched_id is not None:
            e = self.example(matched_id)
            if e is not None:
                avg, n = updated_average(e.average, e.matched, grade)
                rest = [x for x in self.examples if x.id != e.id]
                if should_remove(avg, grade, cfg):
                    removed = e.id
                    self.examples = rest
                else:
                    nb = limited_neighbourhood(
                        e.neighbourhood, match_box or max(cfg.box_sizes), e.average, grade, cfg
                    )
                    if nb < e.neighbourhood:
                        limited = e.id
                    updated = e.id
                    self.examples = sort_examples(
                        [*rest, replace(e, average=avg, matched=n, neighbourhood=nb)]
                    )
        if (
            grade >= cfg.store_grade
            and quality is not None
            and f1 is not None
            and f2 is not None
            and not is_duplicate(self.examples, quality, cfg.duplicate_box)
        ):
            a1, a2, d9 = (float(v) for v in quality)
            new = StoredGrasp(
                id=self.next_id, f1=float(f1), f2=float(f2), a1=a1, a2=a2, d9=d9,
                average=float(grade), matched=1, neighbourhood=float(max(cfg.box_sizes)),
            )
            self.next_id += 1
            stored = new.id
            self.examples = sort_examples([*self.examples, new])
        return MemoryUpdate(updated=updated, removed=removed, limited=limited, stored=stored)

    # -- the memory file --

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dict of the memory (radians and fractions inside)."""
        return {
            "format": MEMORY_FORMAT,
            "version": MEMORY_VERSION,
            "config": {k: list(v) if isinstance(v, tuple) else v
                       for k, v in asdict(self.config).items()},
            "n_trials": self.n_trials,
            "n_good": self.n_good,
            "next_id": self.next_id,
            "examples": [asdict(e) for e in self.examples],
            "ranges": asdict(self.ranges()),
        }

    @classmethod
    def from_dict(cls, data: Any, source: str = "memory") -> Memory:
        """Rebuild a memory from :meth:`to_dict`'s output, validated field by field;
        MemoryFileError names the first field that is wrong (``examples[3].a1``, ...)."""
        if not isinstance(data, dict) or data.get("format") != MEMORY_FORMAT:
            raise MemoryFileError(f"{source}: not a grasp_cell memory file (format field)")
        if data.get("version") != MEMORY_VERSION:
            raise MemoryFileError(
                f"{source}: memory version {data.get('version')!r} is not supported "
                f"(expected {MEMORY_VERSION})"
            )
        check = _FieldCheck(source)
        config = _config_from(check, check.get(data, "config", dict))
        n_trials = check.count(data, "n_trials")
        n_good = check.count(data, "n_good", most=n_trials, most_name="n_trials")
        next_id = check.count(data, "next_id")
        raw = check.get(data, "examples", list)
        examples, seen = [], set()
        for i, e in enumerate(raw):
            where = f"examples[{i}]"
            if not isinstance(e, dict):
                raise MemoryFileError(f"{source}: {where}: expected an object, got {type(e).__name__}")
            ex = StoredGrasp(
                id=check.count(e, "id", where=where),
                f1=check.number(e, "f1", where=where),
                f2=check.number(e, "f2", -math.pi, math.pi, where=where),
                a1=check.number(e, "a1", -config.angle_limit, config.angle_limit, where=where),
                a2=check.number(e, "a2", -config.angle_limit, config.angle_limit, where=where),
                d9=check.number(e, "d9", where=where),
                average=check.number(e, "average", 0.0, 100.0, where=where),
                matched=check.count(e, "matched", least=1, where=where),
                neighbourhood=check.number(e, "neighbourhood", 0.0, None, where=where, open_low=True),
            )
            if ex.id in seen:
                raise MemoryFileError(f"{source}: {where}.id: {ex.id} is used by an earlier example")
            if ex.id >= next_id:
                raise MemoryFileError(f"{source}: {where}.id: {ex.id} is not below next_id ({next_id})")
            seen.add(ex.id)
            examples.append(ex)
        return cls(config=config, examples=sort_examples(examples), n_trials=n_trials,
                   n_good=n_good, next_id=next_id)

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write the memory as JSON atomically (temp file in the same folder + os.replace)."""
        buf = io.StringIO()
        json.dump(self.to_dict(), buf, indent=1)
        buf.write("\n")
        return write_atomic(path, buf.getvalue())

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> Memory:
        """Read a memory file; a missing, corrupt or incompatible file raises MemoryFileError."""
        path = Path(path)
        try:
            text = path.read_text(encoding="utf-8")
        except OSError as exc:
            raise MemoryFileError(f"{path}: cannot read memory file ({exc.strerror})") from exc
        except UnicodeDecodeError as exc:
            raise MemoryFileError(f"{path}: not a memory file: byte {exc.start} is not UTF-8 text "
                                  "(a binary file?)") from None
        try:
            data = json.loads(text)
        except RecursionError:
            raise MemoryFileError(f"{path}: corrupt memory file (nested too deeply)") from None
        except json.JSONDecodeError as exc:
            raise MemoryFileError(f"{path}: corrupt memory file (line {exc.lineno}: {exc.msg})") \
                from exc
        return cls.from_dict(data, source=str(path))
