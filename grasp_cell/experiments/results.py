"""The trial log of an experiment: ``trials.csv``, one row per trial, appended and fsynced.

The driver alone writes it (workers send rows), a row at a time, so an interrupted run loses at
most the row being written; a resumed run reads the finished rows back (:func:`read_trials`) and
replays them into its policies. Floats are written with ``repr`` so they round-trip exactly.
"""

from __future__ import annotations

import csv
import io
import os
from pathlib import Path
from typing import Any

from grasp_cell.errors import ConfigError

__all__ = ["CSV_FIELDS", "CsvSink", "read_trials"]

CSV_FIELDS = (
    "seed_index", "kind", "session", "iteration", "position", "object", "grade", "path",
    "matched_example", "match_box", "source_example", "stored_example", "removed_example",
    "a1_rad", "a2_rad", "d9", "f1", "f2_rad", "n_examples", "trial_seed", "reason",
)


def _fmt(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        return repr(v)  # round-trips exactly, which the resume replay relies on
    return str(v)


def _opt_float(s: str) -> float | None:
    return None if s == "" else float(s)


def _opt_int(s: str) -> int | None:
    return None if s == "" else int(s)


def read_trials(path: Path) -> list[dict[str, Any]]:
    """Rows of a trials.csv, typed; a truncated last line (interrupted write) is dropped."""
    if not path.exists():
        return []
    text = path.read_text(encoding="utf-8")
    if text and not text.endswith("\n"):
        text = text[: text.rfind("\n") + 1]  # an unterminated last line is an interrupted write
    rows = []
    with io.StringIO(text, newline="") as f:
        reader = csv.DictReader(f)
        if reader.fieldnames is not None and tuple(reader.fieldnames) != CSV_FIELDS:
            raise ConfigError(f"{path}: unexpected columns; was it written by another version?")
        for line, raw in enumerate(reader, start=2):
            if None in raw or any(raw.get(k) is None for k in CSV_FIELDS):
                raise ConfigError(f"{path}: line {line} has {len(raw)} fields, expected "
                                  f"{len(CSV_FIELDS)}")
            try:
                rows.append({
                    "seed_index": int(raw["seed_index"]), "kind": raw["kind"],
                    "session": int(raw["session"]), "iteration": int(raw["iteration"]),
                    "position": int(raw["position"]), "object": raw["object"],
                    "grade": float(raw["grade"]), "path": raw["path"],
                    "matched_example": _opt_int(raw["matched_example"]),
                    "match_box": _opt_float(raw["match_box"]),
                    "source_example": _opt_int(raw["source_example"]),
                    "stored_example": _opt_int(raw["stored_example"]),
                    "removed_example": _opt_int(raw["removed_example"]),
                    "a1_rad": _opt_float(raw["a1_rad"]), "a2_rad": _opt_float(raw["a2_rad"]),
                    "d9": _opt_float(raw["d9"]), "f1": _opt_float(raw["f1"]),
                    "f2_rad": _opt_float(raw["f2_rad"]), "n_examples": int(raw["n_examples"]),
                    "trial_seed": int(raw["trial_seed"]), "reason": raw["reason"] or None,
                })
            except ValueError as exc:
                raise ConfigError(f"{path}: line {line}: invalid value ({exc})") from exc
    return rows


class CsvSink:
    """Appends rows to trials.csv (or another log with its own ``fields``), each flushed and
    fsynced so a crash loses at most one row."""

    def __init__(self, path: Path, fields: tuple[str, ...] = CSV_FIELDS) -> None:
        self.fields = fields
        new = not path.exists() or path.stat().st_size == 0
        if not new:
            _truncate_partial_line(path)
        self._f = path.open("a", newline="", encoding="utf-8")
        self._w = csv.writer(self._f)
        if new:
            self._w.writerow(fields)
            self._sync()

    def _sync(self) -> None:
        self._f.flush()
        os.fsync(self._f.fileno())

    def write(self, row: dict[str, Any]) -> None:
        self._w.writerow([_fmt(row[k]) for k in self.fields])
        self._sync()

    def close(self) -> None:
        self._f.close()


def _truncate_partial_line(path: Path) -> None:
    """Drop an unterminated last line so that appended rows start on a fresh line."""
    data = path.read_bytes()
    if data and not data.endswith(b"\n"):
        with path.open("r+b") as f:
            f.truncate(data.rfind(b"\n") + 1)
