"""Experiments 1 and 2 (paper, section 4): sessions x iterations x objects, with learning.

The engine is generic over a trial backend (:class:`TrialBackend`): the MuJoCo cell of issue 5,
or the mechanical model on synthetic cones of section 2 (:class:`MechanicalBackend`). A run is
split into independent *units* (one seed's session, or one seed's heuristic-only baseline); each
unit starts with an empty memory, and every trial draws from its own generator, derived from
(run seed, seed index, unit, iteration, object) with :class:`numpy.random.SeedSequence`. So the
results depend neither on the number of workers nor on the order units run in, and a run
resumes from ``trials.csv`` by replaying its rows into the memory
(:meth:`grasp_cell.learning.Memory.record` is a pure function of a row).

Outputs in the run folder: ``run.json`` (the parameters, checked on resume), ``trials.csv``,
``summary.json``, ``memory.json`` (seed 0, last session) and ``memories/``, ``table2.csv``/``.md``,
``grades.png`` (Figures 13/17) and ``success_examples.png`` (Figures 14/18).
"""

from __future__ import annotations

import atexit
import csv
import io
import json
import math
import multiprocessing
import os
import queue as queue_mod
from collections import defaultdict
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from grasp_cell._io import csv_text, figure_png, write_atomic
from grasp_cell.config import EXPERIMENT1, EXPERIMENT2, ExperimentConfig, LearningConfig
from grasp_cell.errors import ConfigError
from grasp_cell.learning import (
    PATH_NONE,
    Chooser,
    GraspChoice,
    GraspLocator,
    HeuristicProposer,
    Memory,
    QualityFunction,
    heuristic_grasp,
    select_grasp,
)

EXPERIMENTS: dict[str, ExperimentConfig] = {"1": EXPERIMENT1, "2": EXPERIMENT2}

#: The paper's Table 2 (learned in Experiment 2): (min, max) in degrees / percent.
PAPER_TABLE2 = {"a1": (-20.0, 17.0), "a2": (-12.0, 24.0), "d9": (-20.0, 14.0)}

KIND_LEARN = "learn"
KIND_BASELINE = "baseline"
_KIND_CODE = {KIND_LEARN: 0, KIND_BASELINE: 1}
_ORDER_KEY = 1_000_000  # spawn-key slot of the per-iteration object order (never an object index)

CSV_FIELDS = (
    "seed_index", "kind", "session", "iteration", "position", "object", "grade", "path",
    "matched_example", "match_box", "source_example", "stored_example", "removed_example",
    "a1_rad", "a2_rad", "d9", "f1", "f2_rad", "n_examples", "trial_seed", "reason",
)


# ---- the trial backend --------------------------------------------------------------------------


@dataclass(frozen=True)
class TrialRecord:
    """What a backend reports of one trial. Angles [rad], d9 [fraction of h1]."""

    grade: float
    a1: float | None = None
    a2: float | None = None
    d9: float | None = None
    f1: float | None = None
    f2: float | None = None
    reason: str | None = None  # None when the trial ran; else why it ended with grade 0
    extra: dict[str, Any] = field(default_factory=dict)


class TrialBackend(Protocol):
    """Runs grasping trials. ``locate``, ``quality`` and ``propose`` code grasps on the
    backend's silhouettes; ``run_trial`` sees the object, calls ``choose(silhouette)`` once and
    performs and grades the chosen grasp. It never raises for a failed trial (grade 0, reason).
    An optional attribute ``feasible(silhouette, p1, p2) -> bool`` (the safety checks) lets the
    selection loop skip grasps that would not be performed."""

    locate: GraspLocator
    quality: QualityFunction
    propose: HeuristicProposer

    def run_trial(self, object_name: str, choose: Chooser, rng: np.random.Generator
                  ) -> TrialRecord: ...


#: A picklable zero-argument callable that builds a backend in a worker process.
BackendFactory = Callable[[], TrialBackend]


# ---- seeds and units ----------------------------------------------------------------------------


def trial_seed(run_seed: int, seed_index: int, kind: str, session: int, iteration: int,
               object_index: int) -> int:
    """The integer seed of one trial, a function of its coordinates only (not of order)."""
    ss = np.random.SeedSequence(run_seed, spawn_key=(seed_index, _KIND_CODE[kind], session,
                                                     iteration, object_index))
    return int(ss.generate_state(1, np.uint64)[0])


def object_order(config: ExperimentConfig, run_seed: int, seed_index: int, kind: str,
                 session: int, iteration: int) -> list[int]:
    """Indices into ``config.objects`` in presentation order for one iteration."""
    n = len(config.objects)
    if not config.random_order:
        return list(range(n))
    ss = np.random.SeedSequence(run_seed, spawn_key=(seed_index, _KIND_CODE[kind], session,
                                                     iteration, _ORDER_KEY))
    return np.random.default_rng(ss).permutation(n).tolist()


@dataclass(frozen=True)
class Unit:
    """An independent part of a run: one seed's session or one seed's baseline."""

    seed_index: int
    kind: str
    session: int
    iterations: int

    @property
    def key(self) -> tuple[int, str, int]:
        return (self.seed_index, self.kind, self.session)


def plan_units(config: ExperimentConfig, seeds: int, baseline: bool = True) -> list[Unit]:
    """Every unit of a run, learning sessions first."""
    units = [Unit(k, KIND_LEARN, s, n) for k in range(seeds)
             for s, n in enumerate(config.iterations)]
    if baseline and config.baseline_iterations > 0:
        units += [Unit(k, KIND_BASELINE, 0, config.baseline_iterations) for k in range(seeds)]
    return units


# ---- trials.csv ---------------------------------------------------------------------------------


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


class _CsvSink:
    """Appends rows to trials.csv, each flushed and fsynced so a crash loses at most one row."""

    def __init__(self, path: Path) -> None:
        new = not path.exists() or path.stat().st_size == 0
        if not new:
            _truncate_partial_line(path)
        self._f = path.open("a", newline="", encoding="utf-8")
        self._w = csv.writer(self._f)
        if new:
            self._w.writerow(CSV_FIELDS)
            self._sync()

    def _sync(self) -> None:
        self._f.flush()
        os.fsync(self._f.fileno())

    def write(self, row: dict[str, Any]) -> None:
        self._w.writerow([_fmt(row[k]) for k in CSV_FIELDS])
        self._sync()

    def close(self) -> None:
        self._f.close()


def _truncate_partial_line(path: Path) -> None:
    """Drop an unterminated last line so that appended rows start on a fresh line."""
    data = path.read_bytes()
    if data and not data.endswith(b"\n"):
        with path.open("r+b") as f:
            f.truncate(data.rfind(b"\n") + 1)


# ---- running one unit ---------------------------------------------------------------------------


@dataclass(frozen=True)
class UnitJob:
    """Everything a worker needs to run (or finish) one unit."""

    unit: Unit
    experiment: ExperimentConfig
    run_seed: int
    learning: LearningConfig
    done: tuple[dict[str, Any], ...]  # this unit's rows already in trials.csv


def replay(rows: Sequence[dict[str, Any]], learning: LearningConfig) -> Memory:
    """Rebuild a unit's memory from its trials.csv rows (in trial order), checking each row."""
    memory = Memory(config=learning)
    for r in rows:
        q = (r["a1_rad"], r["a2_rad"], r["d9"])
        memory.record(grade=r["grade"], quality=None if None in q else q, f1=r["f1"],
                      f2=r["f2_rad"], matched_id=r["matched_example"], match_box=r["match_box"])
        if len(memory.examples) != r["n_examples"]:
            raise ConfigError(
                f"trials.csv: row (seed {r['seed_index']}, session {r['session']}, iteration "
                f"{r['iteration']}, {r['object']}) does not replay: n_examples "
                f"{r['n_examples']} != {len(memory.examples)} (different learning config?)")
    return memory


def _trial_rows(job: UnitJob) -> Iterator[tuple[int, int, int, int]]:
    """(iteration, position, object index, trial seed) of every trial of the unit, in order."""
    u = job.unit
    for it in range(u.iterations):
        order = object_order(job.experiment, job.run_seed, u.seed_index, u.kind, u.session, it)
        for pos, oi in enumerate(order):
            yield it, pos, oi, trial_seed(job.run_seed, u.seed_index, u.kind, u.session, it, oi)


def run_unit(job: UnitJob, backend: TrialBackend, sink: Callable[[dict[str, Any]], None]
             ) -> dict[str, Any]:
    """Replay the unit's finished rows, run the rest (each row goes to ``sink`` as it ends) and
    return the final memory as a dict."""
    u = job.unit
    done = sorted(job.done, key=lambda r: (r["iteration"], r["position"]))
    schedule = list(_trial_rows(job))
    if [(r["iteration"], r["position"]) for r in done] != [t[:2] for t in schedule[:len(done)]]:
        # Rows are written in trial order, so a gap means the file was edited or mixed up.
        raise ConfigError(f"trials.csv: seed {u.seed_index} {u.kind} session {u.session}: the "
                          "finished trials are not the first ones of the unit; cannot resume")
    memory = replay(done, job.learning) if u.kind == KIND_LEARN else Memory(config=job.learning)
    finished = {(r["iteration"], r["position"]) for r in done}
    feasible = getattr(backend, "feasible", None)
    for it, pos, oi, seed in schedule:
        if (it, pos) in finished:
            continue
        sel_rng = np.random.default_rng((seed, 1))
        if u.kind == KIND_LEARN:
            def choose(sil: Any, _m: Memory = memory) -> GraspChoice:
                return select_grasp(_m, sil, backend.locate, backend.quality, backend.propose,
                                    sel_rng, feasible)
        else:
            def choose(sil: Any) -> GraspChoice:
                return heuristic_grasp(sil, backend.locate, backend.quality, backend.propose,
                                       sel_rng, max_tries=job.learning.max_heuristic_tries,
                                       feasible=feasible)
        chosen: list[GraspChoice] = []

        def recording_choose(sil: Any) -> GraspChoice:
            c = choose(sil)
            chosen.append(c)
            return c

        rec = backend.run_trial(job.experiment.objects[oi], recording_choose,
                                np.random.default_rng(seed))
        c = chosen[-1] if chosen else GraspChoice(path=PATH_NONE)
        cq = c.quality or (None, None, None)
        a1 = rec.a1 if rec.a1 is not None else cq[0]
        a2 = rec.a2 if rec.a2 is not None else cq[1]
        d9 = rec.d9 if rec.d9 is not None else cq[2]
        f1 = rec.f1 if rec.f1 is not None else c.f1
        f2 = rec.f2 if rec.f2 is not None else c.f2
        fl = lambda v: None if v is None else float(v)  # noqa: E731
        row: dict[str, Any] = {
            "seed_index": u.seed_index, "kind": u.kind, "session": u.session, "iteration": it,
            "position": pos, "object": job.experiment.objects[oi], "grade": float(rec.grade),
            "path": c.path, "matched_example": c.matched_id, "match_box": fl(c.match_box),
            "source_example": c.source_id, "stored_example": None, "removed_example": None,
            "a1_rad": fl(a1), "a2_rad": fl(a2), "d9": fl(d9), "f1": fl(f1), "f2_rad": fl(f2),
            "n_examples": 0, "trial_seed": seed, "reason": rec.reason,
        }
        if u.kind == KIND_LEARN:
            q = (row["a1_rad"], row["a2_rad"], row["d9"])
            upd = memory.record(grade=row["grade"], quality=None if None in q else q,
                                f1=row["f1"], f2=row["f2_rad"], matched_id=c.matched_id,
                                match_box=row["match_box"])
            row["stored_example"], row["removed_example"] = upd.stored, upd.removed
            row["n_examples"] = len(memory.examples)
        sink(row)
    return memory.to_dict()


# ---- worker processes ---------------------------------------------------------------------------

_WORKER: dict[str, Any] = {}


def _close(backend: Any) -> None:
    """Close a backend that holds resources (the cell's renderers); others have no close()."""
    close = getattr(backend, "close", None)
    if callable(close):
        close()


def _worker_init(factory: BackendFactory, rows: Any) -> None:
    _WORKER["factory"], _WORKER["queue"], _WORKER["backend"] = factory, rows, None
    # the worker's backend lives as long as the process: close its renderers when it exits
    atexit.register(lambda: _close(_WORKER["backend"]))


def _worker_run(job: UnitJob) -> tuple[tuple[int, str, int], dict[str, Any]]:
    if _WORKER["backend"] is None:  # one backend (one renderer) per worker process
        _WORKER["backend"] = _WORKER["factory"]()
    memory = run_unit(job, _WORKER["backend"], _WORKER["queue"].put)
    return job.unit.key, memory


# ---- the run ------------------------------------------------------------------------------------


@dataclass(frozen=True)
class RunResult:
    """Where a run wrote its outputs, and its summary."""

    out: Path
    summary: dict[str, Any]
    trials: int  # trials run now (not replayed)


def run_experiment(
    experiment: ExperimentConfig,
    backend_factory: BackendFactory,
    out: str | os.PathLike[str],
    *,
    seeds: int = 1,
    run_seed: int = 0,
    workers: int = 1,
    learning: LearningConfig | None = None,
    baseline: bool = True,
    backend_name: str = "",
    progress: bool = True,
    figures: bool = True,
) -> RunResult:
    """Run (or resume) an experiment into ``out``; see the module docstring for the outputs."""
    from grasp_cell.progress import progress_bar

    if seeds < 1 or workers < 1:
        raise ConfigError(f"seeds ({seeds}) and workers ({workers}) must be >= 1")
    learning = learning or LearningConfig()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    params = {
        "experiment": asdict(experiment), "seeds": seeds, "run_seed": run_seed,
        "baseline": baseline, "backend": backend_name, "learning": asdict(learning),
    }
    params = json.loads(json.dumps(params))  # tuples -> lists, as read back
    run_file = out / "run.json"
    if run_file.exists():
        old = json.loads(run_file.read_text(encoding="utf-8"))
        if old != params:
            diff = sorted(k for k in params if old.get(k) != params[k])
            raise ConfigError(f"{run_file}: {out} holds a run with other parameters "
                              f"({', '.join(diff)}); use another --out")
    else:
        _write_json(run_file, params)

    csv_path = out / "trials.csv"
    done_rows = read_trials(csv_path)
    units = plan_units(experiment, seeds, baseline)
    by_unit: dict[tuple[int, str, int], list[dict[str, Any]]] = defaultdict(list)
    for r in done_rows:
        by_unit[(r["seed_index"], r["kind"], r["session"])].append(r)
    jobs = [UnitJob(u, experiment, run_seed, learning, tuple(by_unit.get(u.key, ())))
            for u in units]
    total = sum(u.iterations for u in units) * len(experiment.objects)
    sink = _CsvSink(csv_path)
    bar = progress_bar(total, experiment.name, initial=len(done_rows), enabled=progress)
    memories: dict[tuple[int, str, int], dict[str, Any]] = {}
    ran = 0

    def take(row: dict[str, Any]) -> None:
        nonlocal ran
        sink.write(row)
        ran += 1
        bar.update(1)

    try:
        if workers == 1:
            backend = backend_factory()
            try:
                for job in jobs:
                    memories[job.unit.key] = run_unit(job, backend, take)
            finally:
                _close(backend)
        else:
            ctx = multiprocessing.get_context("spawn")
            rows_q = ctx.Queue()
            # Longest units first so the last worker is not left with a long tail.
            ordered = sorted(jobs, key=lambda j: -(j.unit.iterations - len(j.done)))
            pool = ProcessPoolExecutor(max_workers=min(workers, len(jobs)), mp_context=ctx,
                                       initializer=_worker_init,
                                       initargs=(backend_factory, rows_q))
            try:
                pending = {pool.submit(_worker_run, j) for j in ordered}
                while pending:
                    _drain(rows_q, take, timeout=0.2)
                    finished, pending = wait(pending, timeout=0, return_when=FIRST_COMPLETED)
                    for fut in finished:
                        key, mem = fut.result()
                        memories[key] = mem
                # Rows put just before a worker returned may still be in the pipe.
                while ran < total - len(done_rows):
                    if not _drain(rows_q, take, timeout=5.0):
                        break
            finally:
                # On an error or Ctrl-C do not wait for the queued units: resume redoes them.
                pool.shutdown(wait=True, cancel_futures=True)
    finally:
        bar.close()
        sink.close()

    rows = read_trials(csv_path)
    mem_dir = out / "memories"
    for (k, kind, s), mem in memories.items():
        if kind == KIND_LEARN:
            Memory.from_dict(mem).save(mem_dir / f"seed{k}-session{s}.json")
    last = len(experiment.iterations) - 1
    Memory.from_dict(memories[(0, KIND_LEARN, last)]).save(out / "memory.json")
    finals = [Memory.from_dict(memories[(k, KIND_LEARN, last)]) for k in range(seeds)]
    summary = summarize(rows, experiment, seeds, finals, learning)
    _write_json(out / "summary.json", summary)
    write_table2(finals, out)
    if figures:
        plot_figures(summary, experiment, out)
    return RunResult(out=out, summary=summary, trials=ran)


def _drain(q: Any, take: Callable[[dict[str, Any]], None], timeout: float) -> bool:
    """Write every queued row; False when nothing arrived within ``timeout``."""
    got = False
    try:
        row = q.get(timeout=timeout)
        while True:
            take(row)
            got = True
            row = q.get_nowait()
    except queue_mod.Empty:
        return got


def _write_json(path: Path, data: Any) -> None:
    write_atomic(path, json.dumps(data, indent=1) + "\n")


# ---- summary, Table 2, figures ------------------------------------------------------------------


def _ci95(values: Sequence[float]) -> tuple[float, float]:
    """Mean and the half-width of its 95% confidence interval (Student t; 0 for one value)."""
    from scipy import stats

    v = np.asarray(values, float)
    if len(v) < 2:
        return float(v.mean()), 0.0
    return float(v.mean()), float(stats.t.ppf(0.975, len(v) - 1) * v.std(ddof=1)
                                  / math.sqrt(len(v)))


def iteration_stats(rows: Sequence[dict[str, Any]], success_grade: float
                    ) -> dict[tuple[int, str, int], list[dict[str, float]]]:
    """Per unit, per iteration: average and minimal grade, success rate [%], examples."""
    groups: dict[tuple[int, str, int], dict[int, list[dict[str, Any]]]] = defaultdict(
        lambda: defaultdict(list))
    for r in rows:
        groups[(r["seed_index"], r["kind"], r["session"])][r["iteration"]].append(r)
    result = {}
    for key, its in groups.items():
        stats_ = []
        for it in sorted(its):
            rs = sorted(its[it], key=lambda r: r["position"])
            g = np.array([r["grade"] for r in rs])
            stats_.append({"average": float(g.mean()), "minimum": float(g.min()),
                           "success": float(100.0 * np.mean(g >= success_grade)),
                           "examples": float(rs[-1]["n_examples"])})
        result[key] = stats_
    return result


def summarize(rows: Sequence[dict[str, Any]], experiment: ExperimentConfig, seeds: int,
              finals: Sequence[Memory], learning: LearningConfig) -> dict[str, Any]:
    """summary.json: curves (mean and 95% band over seeds), baseline, last-five targets."""
    st = iteration_stats(rows, learning.success_grade)
    measures = ("average", "minimum", "success", "examples")
    sessions = []
    for s, n in enumerate(experiment.iterations):
        curves = {}
        for m in measures:
            per_it = [[st[(k, KIND_LEARN, s)][i][m] for k in range(seeds)] for i in range(n)]
            ci = [_ci95(v) for v in per_it]
            curves[m] = {"mean": [c[0] for c in ci], "ci95": [c[1] for c in ci]}
        last5 = {m: _ci95([np.mean([x[m] for x in st[(k, KIND_LEARN, s)][-5:]])
                           for k in range(seeds)])[0] for m in ("average", "minimum", "success")}
        sessions.append({"session": s, "iterations": n, "curves": curves, "last5": last5})
    result: dict[str, Any] = {"experiment": experiment.name, "objects": list(experiment.objects),
                              "seeds": seeds, "trials": len(rows), "sessions": sessions}
    base_keys = [(k, KIND_BASELINE, 0) for k in range(seeds) if (k, KIND_BASELINE, 0) in st]
    if base_keys:
        base = {m: _ci95([np.mean([x[m] for x in st[key]]) for key in base_keys])
                for m in ("average", "minimum", "success")}
        result["baseline"] = {m: {"mean": v[0], "ci95": v[1]} for m, v in base.items()}
        # The targets, per seed: last five iterations of each session minus baseline.
        gains: dict[str, list[float]] = {"average": [], "success": []}
        for k in range(seeds):
            b = {m: np.mean([x[m] for x in st[(k, KIND_BASELINE, 0)]]) for m in gains}
            for s in range(len(experiment.iterations)):
                for m in gains:
                    gains[m].append(float(np.mean([x[m] for x in st[(k, KIND_LEARN, s)][-5:]])
                                          - b[m]))
        result["gain_last5"] = {m: {"mean": _ci95(v)[0], "ci95": _ci95(v)[1], "min": min(v)}
                                for m, v in gains.items()}
    paths: dict[str, int] = defaultdict(int)
    for r in rows:
        if r["kind"] == KIND_LEARN:
            paths[r["path"]] += 1
    result["paths"] = dict(sorted(paths.items()))
    result["final_examples"] = [len(m.examples) for m in finals]
    result["final_ranges"] = [_ranges_paper_units(m) for m in finals]
    return result


def _ranges_paper_units(memory: Memory) -> dict[str, list[float]]:
    r = memory.ranges()
    scale = (180.0 / math.pi, 180.0 / math.pi, 100.0)  # deg, deg, percent
    return {name: [r.low[i] * scale[i], r.high[i] * scale[i]]
            for i, name in enumerate(("a1", "a2", "d9"))}


def table2_rows(finals: Sequence[Memory]) -> list[dict[str, Any]]:
    """Learned ranges (mean over the seeds' final memories) beside the paper's Table 2."""
    ranges = [_ranges_paper_units(m) for m in finals]
    rows = []
    for name, (pmin, pmax) in PAPER_TABLE2.items():
        lo = [r[name][0] for r in ranges]
        hi = [r[name][1] for r in ranges]
        rows.append({"feature": name, "unit": "deg" if name != "d9" else "%",
                     "min": float(np.mean(lo)), "min_sd": float(np.std(lo)),
                     "max": float(np.mean(hi)), "max_sd": float(np.std(hi)),
                     "paper_min": pmin, "paper_max": pmax,
                     "examples": float(np.mean([len(m.examples) for m in finals])),
                     "good_trials": float(np.mean([m.n_good for m in finals]))})
    return rows


def write_table2(finals: Sequence[Memory], out: Path) -> list[dict[str, Any]]:
    """table2.csv and table2.md in ``out``."""
    rows = table2_rows(finals)
    write_atomic(out / "table2.csv", csv_text([list(rows[0]), *([r[k] for k in rows[0]] for r in rows)]))
    lines = ["| feature | unit | ours min | ours max | paper min | paper max |",
             "|---|---|---|---|---|---|"]
    sd = len(finals) > 1
    for r in rows:
        lo = f"{r['min']:.1f}" + (f" ± {r['min_sd']:.1f}" if sd else "")
        hi = f"{r['max']:.1f}" + (f" ± {r['max_sd']:.1f}" if sd else "")
        lines.append(f"| {r['feature']} | {r['unit']} | {lo} | {hi} | {r['paper_min']:g} | "
                     f"{r['paper_max']:g} |")
    lines += ["", f"Ours: {rows[0]['examples']:.1f} stored examples after "
              f"{rows[0]['good_trials']:.1f} good trials (mean over {len(finals)} seed(s)); "
              "paper: 52 examples after 199 good trials (Experiment 2)."]
    write_atomic(out / "table2.md", "\n".join(lines) + "\n")
    return rows


def plot_figures(summary: dict[str, Any], experiment: ExperimentConfig, out: Path
                 ) -> list[Path]:
    """grades.png (Figures 13/17) and success_examples.png (Figures 14/18)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n_obj = len(experiment.objects)
    titles = {"average": "average grade", "minimum": "minimal grade",
              "success": "success rate (grade ≥ 80) [%]", "examples": "stored examples"}
    paths = []
    for fname, pair in (("grades.png", ("average", "minimum")),
                        ("success_examples.png", ("success", "examples"))):
        fig, axes = plt.subplots(1, 2, figsize=(11, 4))
        for ax, m in zip(axes, pair):
            for s in summary["sessions"]:
                x = n_obj * (np.arange(s["iterations"]) + 1)
                mean = np.array(s["curves"][m]["mean"])
                ci = np.array(s["curves"][m]["ci95"])
                line, = ax.plot(x, mean, marker="o", ms=3, label=f"session {s['session'] + 1}")
                if np.any(ci > 0):
                    # grades and rates live in [0, 100]; a normal band would spill past them
                    lo, hi = (0.0, 100.0) if m != "examples" else (0.0, np.inf)
                    ax.fill_between(x, np.clip(mean - ci, lo, hi), np.clip(mean + ci, lo, hi),
                                    color=line.get_color(), alpha=0.2)
            if m in summary.get("baseline", {}):
                b = summary["baseline"][m]
                ax.axhline(b["mean"], color="k", ls="--", label="heuristic baseline")
                if b["ci95"] > 0:
                    ax.axhspan(b["mean"] - b["ci95"], b["mean"] + b["ci95"], color="k",
                               alpha=0.08)
            ax.set_xlabel("trials")
            ax.set_ylabel(titles[m])
            if m != "examples":
                ax.set_ylim(0, 105)
            ax.grid(alpha=0.3)
            ax.legend(fontsize=8)
        band = " (mean and 95% band over seeds)" if summary["seeds"] > 1 else ""
        fig.suptitle(f"{experiment.name}{band}")
        fig.tight_layout()
        p = out / fname
        figure_png(fig, p, dpi=110)
        plt.close(fig)
        paths.append(p)
    return paths


# ---- the mechanical-model backend (section 2's simulation) --------------------------------------


class MechanicalBackend:
    """Trials graded by the Appendix A mechanical model on the section 2 synthetic cones.

    Objects are named ``cone00`` .. ``cone19`` (the study's cones, :func:`grasp_cell.study.tables.
    prepare_objects`). Each trial places the cone "by hand": its image is turned about the
    cone's centre of mass by a random angle and shifted to near the image centre (the trial
    generator draws both; ``random_pose=False`` keeps the study's fixed image). It then analyses
    the image, asks the chooser for a grasp, runs the Appendix B safety checks (an unsafe grasp
    grades 0, as in the study) and grades the grasp. Grasp points are boundary indices; f1 [px]
    and f2 [rad] as in :mod:`grasp_cell.grasping.strategies`.
    """

    #: Standard deviation of the hand placement's offset from the image centre [px].
    placement_sigma_px = 6.0

    def __init__(self, study: Any = None, random_pose: bool = True) -> None:
        from grasp_cell.grasping import strategies
        from grasp_cell.study import tables as study_mod
        from grasp_cell.config import StudyConfig

        self.config = study if study is not None else StudyConfig()
        self._objects = {f"cone{i:02d}": o
                         for i, o in enumerate(study_mod.prepare_objects(self.config))}
        self._s5 = strategies.get_strategy("s5", self.config.strategies)
        self._side = 1 if self.config.strategies.p1_side != "-Y" else -1
        self.random_pose = random_pose

    def _placed(self, obj: Any, rng: np.random.Generator) -> tuple[Any, Any]:
        """(silhouette, mass properties) of the cone placed at a random pose; the study's
        fixed image where no drawn pose fits the image (after 20 draws)."""
        import cv2

        from grasp_cell.study import mechanics
        from grasp_cell import vision
        from grasp_cell.errors import VisionError

        h, w = obj.cone.image.shape
        com = obj.cone.com_xy()
        outline = obj.cone.outline()
        bg = self.config.cones.background_grey
        for _ in range(20):
            theta = float(rng.uniform(-180.0, 180.0))
            offset = rng.normal(0.0, self.placement_sigma_px, 2)
            m = cv2.getRotationMatrix2D((float(com[0]), float(com[1])), theta, 1.0)
            moved = outline @ m[:, :2].T + m[:, 2]
            lo, hi = moved.min(axis=0), moved.max(axis=0)
            m[:, 2] += np.array([w - 1, h - 1]) / 2.0 - (lo + hi) / 2.0 + offset
            moved = outline @ m[:, :2].T + m[:, 2]
            margin = self.config.cones.margin_px
            if moved.min() < margin or np.any(moved.max(axis=0) > np.array([w, h]) - 1 - margin):
                continue
            image = cv2.warpAffine(obj.cone.image, m, (w, h), flags=cv2.INTER_LINEAR,
                                   borderValue=bg)
            try:
                sil = vision.analyse(image)
            except VisionError:
                continue
            props = mechanics.mass_properties(sil.mask, sil.center, sil.axis,
                                              self.config.cones.m_per_px, self.config.mechanics)
            return sil, props
        return obj.sil, obj.props

    @property
    def object_names(self) -> tuple[str, ...]:
        """The objects this backend can run trials on."""
        return tuple(self._objects)

    def locate(self, sil: Any, f1: float, f2: float) -> tuple[int, int] | None:
        """Boundary indices of the grasp located by (f1 [px], f2 [rad]), or None."""
        from grasp_cell.grasping import strategies

        if not (math.isfinite(f1) and math.isfinite(f2)):
            return None
        g = strategies.locate(sil, f1, f2, self._side)
        return None if isinstance(g, strategies.Failure) else (g.i1, g.i2)

    def quality(self, sil: Any, i1: int, i2: int) -> tuple[float, float, float] | None:
        """(a1, a2, d9) of the grasp on boundary indices i1, i2 (features a1, a2, d9)."""
        from grasp_cell.grasping import features

        f = features.features(sil, i1, i2)
        q = (f["a1"], f["a2"], f["d9"])
        return q if all(math.isfinite(v) for v in q) else None

    def propose(self, sil: Any, rng: np.random.Generator) -> tuple[float, float] | None:
        """One s5 draw's (f1, f2), or None when the draw could not locate a grasp."""
        from grasp_cell.grasping import strategies

        g = self._s5.draw(sil, rng)
        return None if isinstance(g, strategies.Failure) else (g.f1, g.f2)

    def feasible(self, sil: Any, i1: int, i2: int) -> bool:
        """The Appendix B safety checks (always True when the study does not apply them)."""
        from grasp_cell.grasping import safety

        if not self.config.apply_safety:
            return True
        pts = sil.boundary.astype(float)
        return int(safety.check_batch(sil.mask, pts[i1], pts[i2], self.config.cones.m_per_px,
                                      self.config.safety)[0]) == safety.OK

    def run_trial(self, object_name: str, choose: Chooser, rng: np.random.Generator
                  ) -> TrialRecord:
        """Grade the chosen grasp on the named cone with the mechanical model."""
        from grasp_cell.study import mechanics
        from grasp_cell.grasping import safety

        obj = self._objects.get(object_name)
        if obj is None:
            raise ConfigError(f"object {object_name!r}: the mechanical backend has "
                              f"{', '.join(self._objects)}")
        sil, props = self._placed(obj, rng) if self.random_pose else (obj.sil, obj.props)
        c = choose(sil)
        if c.p1 is None or c.quality is None:
            return TrialRecord(0.0, f1=c.f1, f2=c.f2, reason="no grasp located")
        a1, a2, d9 = c.quality
        pts = sil.boundary.astype(float)
        p1, p2 = pts[c.p1], pts[c.p2]
        m_per_px = self.config.cones.m_per_px
        if self.config.apply_safety:
            code = int(safety.check_batch(sil.mask, p1, p2, m_per_px, self.config.safety)[0])
            if code != safety.OK:
                return TrialRecord(0.0, a1, a2, d9, c.f1, c.f2, reason=safety.REASONS[code])
        g = float(mechanics.grade_grasps(props, p1, p2, np.array([a1]), np.array([a2]),
                                         m_per_px, self.config.mechanics)[0])
        return TrialRecord(g, a1, a2, d9, c.f1, c.f2)


def mechanical_experiment(number: str) -> ExperimentConfig:
    """Experiment 1 or 2 with the study's cones in place of the cell's objects: Experiment 1
    on cones 0-4 in the paper's order (o5, o3, o4, o1, o2 -> cone04, cone02, cone03, cone00,
    cone01), Experiment 2 on cones 0-14 in random order."""
    from dataclasses import replace

    if number == "1":
        return replace(EXPERIMENT1, name="experiment1-mechanics",
                       objects=tuple(f"cone{int(o[1:]) - 1:02d}" for o in EXPERIMENT1.objects))
    if number == "2":
        return replace(EXPERIMENT2, name="experiment2-mechanics",
                       objects=tuple(f"cone{i:02d}" for i in range(len(EXPERIMENT2.objects))))
    raise ConfigError(f"experiment {number!r}: choose 1 or 2")
