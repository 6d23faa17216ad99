"""``grasp-cell reproduce``: every table and figure of the paper from one command, with a report.

Parts, in order, each written into its own place under the output folder:

=============  ===================================  =============================================
part           what                                 files
=============  ===================================  =============================================
table1         section 2.1, strategies s1..s5       ``study/table1.csv``, ``.md``
tables45       sections 2.2-2.3, Tables 4 and 5     ``study/table4.*``, ``study/table5.*``
experiment1    section 4.1, Figures 13/14           ``experiment1/`` (see :mod:`.experiments`)
experiment2    section 4.2, Figures 17/18, Table 2  ``experiment2/``
table3         section 5.3, Experiment 2's memory   ``table3/table3.csv``, ``.md``
report         everything beside the paper          ``report.md``, ``reproduce.json``
=============  ===================================  =============================================

Rerunning into the same folder resumes: the study tables are recomputed only where missing,
the experiments resume from their ``trials.csv`` (finished trials are replayed, not rerun),
Table 3 is recomputed when missing or when Experiment 2's ``memory.json`` changed, and the report
is always rewritten. ``reproduce.json`` holds the run's parameters (a rerun with others is
refused) and each part's wall time.

The experiments run on a trial *backend*: ``"cell"`` is the MuJoCo workcell
(:mod:`grasp_cell.cell.control`), ``"mechanical"`` the Appendix A model on the section 2 cones
(:class:`grasp_cell.experiments.runner.MechanicalBackend`), fast and without rendering.
"""

from __future__ import annotations

import contextlib
import hashlib
import importlib
import importlib.metadata
import json
import os
import platform
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import asdict, dataclass, field, replace
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

from grasp_cell import __version__
from grasp_cell.experiments import runner as E
from grasp_cell._io import write_atomic
from grasp_cell.config import (
    REPRODUCE_FULL,
    REPRODUCE_QUICK,
    ExperimentConfig,
    LearningConfig,
    ReproduceConfig,
    StudyConfig,
)
from grasp_cell.errors import ConfigError
from grasp_cell.learning import Memory

BACKENDS = ("cell", "mechanical")
PARTS = ("table1", "tables45", "experiment1", "experiment2", "table3", "report")
STATE_FILE = "reproduce.json"

#: The paper's statements on the experiments (section 4), quoted beside our numbers; its
#: Figures 13, 14, 17, 18 are plots without tabulated values.
PAPER_EXPERIMENTS = {
    "1": ("Figures 13/14: \"The average (minimal) grades increased as the system gained "
          "experience\"; the third session needed more trials \"to stabilize on a high level of "
          "performance\". Baseline: 10 heuristic-only iterations (50 trials)."),
    "2": ("Figures 17/18: \"The average (minimal) grade increased as the system gained "
          "experience\"; \"the number of new examples added decreased as the system gained more "
          "experience\"; 52 stored examples after 199 successful trials. The baseline is high "
          "\"because many of the target objects in experiment 2 were light\". Baseline: 5 "
          "heuristic-only iterations (75 trials)."),
}

#: The issue's targets for the experiments: last five iterations minus the baseline.
TARGET_GAIN_GRADE = 10.0  # points of average grade
TARGET_GAIN_SUCCESS = 20.0  # points of success rate [%]
TARGET_WALL_S = 15 * 60.0  # a full reproduce on the 2-core machine
#: Seeds of a full reproduce: the targets are measured over >= 5 (about 5 min on 2 cores).
FULL_SEEDS = 5
#: Sessions shorter than this say nothing about the examples levelling off (quick runs).
MIN_LEVEL_ITERATIONS = 6


#: Thread pools each worker process should keep to one thread: Mesa's llvmpipe renders with a
#: thread per CPU (EGL/OSMesa here), and BLAS likewise, so N workers would oversubscribe the
#: cores. Measured on the 2-core machine: --workers 2 took 39.5 s with llvmpipe's default
#: threads against 31.9 s with one (Experiment 1, one seed; --workers 1: 52 s either way).
WORKER_THREAD_VARS = ("LP_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS",
                      "MKL_NUM_THREADS")


@contextlib.contextmanager
def single_threaded_workers(workers: int) -> Iterator[None]:
    """While spawning more than one worker, give them one render/BLAS thread each (a value
    the user set wins); the environment is restored afterwards."""
    if workers <= 1:
        yield
        return
    saved = {k: os.environ.get(k) for k in WORKER_THREAD_VARS}
    for k in WORKER_THREAD_VARS:
        os.environ.setdefault(k, "1")
    try:
        yield
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


# ---- experiments: configuration and backends ----------------------------------------------------


def parse_iterations(text: str) -> tuple[int, ...]:
    """``"20,20,25"`` -> (20, 20, 25); each a positive integer."""
    try:
        values = tuple(int(v) for v in text.split(","))
    except ValueError:
        raise ConfigError(f"--iterations {text!r}: expected comma-separated integers, "
                          "e.g. 20,20,25") from None
    if not values or min(values) < 1:
        raise ConfigError(f"--iterations {text!r}: every session needs >= 1 iteration")
    return values


def experiment_config(
    number: str,
    backend: str = "cell",
    *,
    sessions: int | None = None,
    iterations: Sequence[int] | None = None,
    baseline_iterations: int | None = None,
    object_indices: Sequence[int] | None = None,
) -> ExperimentConfig:
    """Experiment ``number`` ("1" or "2") for ``backend``, with the paper's sizes overridden.

    ``iterations`` gives each session's iterations; a single value is used for every session
    (``sessions`` of them, else the paper's number). ``sessions`` alone keeps the paper's first
    sessions (repeating the last one's size when more are asked). ``object_indices`` selects
    objects by index into the experiment's list (the mechanical backend has cone i in place of
    object i).
    """
    check_backend(backend)
    if number not in E.EXPERIMENTS:
        raise ConfigError(f"experiment {number!r}: choose 1 or 2")
    cfg = E.mechanical_experiment(number) if backend == "mechanical" else E.EXPERIMENTS[number]
    if sessions is not None and sessions < 1:
        raise ConfigError(f"--sessions {sessions}: must be >= 1")
    its = tuple(cfg.iterations)
    if iterations is not None:
        its = tuple(int(v) for v in iterations)
        if not its or min(its) < 1:
            raise ConfigError(f"--iterations {its}: every session needs >= 1 iteration")
        if len(its) == 1:
            its = its * (len(cfg.iterations) if sessions is None else sessions)
        elif sessions is not None and len(its) != sessions:
            raise ConfigError(f"--iterations {','.join(map(str, its))}: {len(its)} values for "
                              f"--sessions {sessions}")
    elif sessions is not None:
        its = (its + (its[-1],) * sessions)[:sessions]
    base = cfg.baseline_iterations if baseline_iterations is None else int(baseline_iterations)
    if base < 0:
        raise ConfigError(f"--baseline-iterations {base}: must be >= 0")
    objects = cfg.objects
    if object_indices is not None:
        bad = [i for i in object_indices if not 0 <= i < len(cfg.objects)]
        if bad or not object_indices:
            raise ConfigError(f"experiment {number} object indices {list(object_indices)}: "
                              f"each must be in 0..{len(cfg.objects) - 1}")
        objects = tuple(cfg.objects[i] for i in object_indices)
    return replace(cfg, objects=objects, iterations=its, baseline_iterations=base)


def check_backend(name: str) -> None:
    """Raise ConfigError unless ``name`` is a known backend."""
    if name not in BACKENDS:
        raise ConfigError(f"--backend {name!r}: choose one of {', '.join(BACKENDS)}")


def backend_factory(name: str) -> E.BackendFactory:
    """The picklable zero-argument factory of trial backend ``name`` ("cell" | "mechanical").

    The cell's backend is :class:`grasp_cell.cell.control.CellBackend`, imported only when asked for
    (it brings in MuJoCo and OpenGL); if it cannot be imported this raises a ConfigError that
    points to ``--backend mechanical``.
    """
    check_backend(name)
    if name == "mechanical":
        return E.MechanicalBackend
    try:
        control = importlib.import_module("grasp_cell.cell.control")
    except ModuleNotFoundError as exc:
        if exc.name != "grasp_cell.cell.control":
            raise
        raise ConfigError("--backend cell: the MuJoCo trial backend (grasp_cell.cell.control) is not "
                          "available in this installation; use --backend mechanical") from None
    return control.CellBackend


def cell_backend_available() -> bool:
    """True when the MuJoCo cell's trial backend can be built (``--backend cell`` works)."""
    try:
        backend_factory("cell")
    except ConfigError:
        return False
    return True


# ---- summaries as Markdown (shared by the experiment CLI and the report) -----------------------


def _pm(mean: float, ci: float, nd: int = 1) -> str:
    return f"{mean:.{nd}f}" + (f" ± {ci:.{nd}f}" if ci > 0 else "")


def examples_growth(summary: dict[str, Any]) -> list[tuple[float, float]]:
    """Per session: stored examples added in the first and in the second half of its
    iterations (mean over seeds); levelling off means the second is the smaller."""
    out = []
    for s in summary["sessions"]:
        ex = s["curves"]["examples"]["mean"]
        half = len(ex) // 2
        mid = ex[half - 1] if half >= 1 else 0.0
        out.append((float(mid), float(ex[-1] - mid)))
    return out


def experiment_table(summary: dict[str, Any]) -> str:
    """Markdown: each session's last five iterations, the baseline and the gains."""
    seeds = summary["seeds"]
    band = " (mean ± 95% CI over seeds)" if seeds > 1 else ""
    lines = [f"| {summary['experiment']}{band} | average grade | minimal grade | "
             "success rate [%] | stored examples (end) |", "|---|---|---|---|---|"]
    for s, (first, second) in zip(summary["sessions"], examples_growth(summary)):
        c = s["curves"]
        n = min(5, s["iterations"])
        cells = []
        for m in ("average", "minimum", "success"):
            cells.append(f"{s['last5'][m]:.1f}")
        ex_end = c["examples"]["mean"][-1]
        lines.append(f"| session {s['session'] + 1} ({s['iterations']} iterations), last {n} | "
                     + " | ".join(cells) + f" | {ex_end:.1f} ({first:+.1f}, then {second:+.1f}) |")
    if "baseline" in summary:
        b = summary["baseline"]
        cells = [_pm(b[m]["mean"], b[m]["ci95"]) for m in ("average", "minimum", "success")]
        lines.append("| heuristic baseline | " + " | ".join(cells) + " | – |")
    if "gain_last5" in summary:
        g = summary["gain_last5"]
        lines.append(
            f"| gain over baseline (target ≥ {TARGET_GAIN_GRADE:g} / ≥ {TARGET_GAIN_SUCCESS:g}) | "
            f"{_pm(g['average']['mean'], g['average']['ci95'])} (worst {g['average']['min']:.1f}) "
            f"| | {_pm(g['success']['mean'], g['success']['ci95'])} "
            f"(worst {g['success']['min']:.1f}) | |")
    paths = ", ".join(f"{k} {v}" for k, v in summary.get("paths", {}).items())
    lines += ["", f"Stored examples: added in the first half of each session, then in the second "
              f"half. Learning trials by the path that chose the grasp: {paths}."]
    return "\n".join(lines) + "\n"


def targets_met(summary: dict[str, Any]) -> dict[str, bool]:
    """The issue's targets on one experiment's summary: gains are means over seeds and
    sessions; levelling off is judged only on sessions of >= MIN_LEVEL_ITERATIONS."""
    met: dict[str, bool] = {}
    if "gain_last5" in summary:
        g = summary["gain_last5"]
        met["grade gain ≥ 10"] = g["average"]["mean"] >= TARGET_GAIN_GRADE
        met["success gain ≥ 20"] = g["success"]["mean"] >= TARGET_GAIN_SUCCESS
    if min(s["iterations"] for s in summary["sessions"]) >= MIN_LEVEL_ITERATIONS:
        growth = examples_growth(summary)
        met["examples level off"] = all(second < first for first, second in growth)
    return met


# ---- the run ------------------------------------------------------------------------------------


@dataclass(frozen=True)
class ReproduceResult:
    """Where the report went, this invocation's wall time and every part's record."""

    out: Path
    report: Path
    seconds: float
    parts: dict[str, dict[str, Any]] = field(default_factory=dict)


def versions() -> dict[str, str]:
    """Versions of what shaped the results (Python, the package, its main dependencies, GL)."""
    v = {"python": platform.python_version(), "grasp_cell": __version__}
    for dist in ("mujoco", "numpy", "scipy", "opencv-python-headless"):
        try:
            v[dist] = importlib.metadata.version(dist)
        except importlib.metadata.PackageNotFoundError:
            v[dist] = "not installed"
    v["MUJOCO_GL"] = os.environ.get("MUJOCO_GL", "")
    v["platform"] = f"{platform.system()} {platform.machine()}, {os.cpu_count()} CPUs"
    return v


def study_config(sizes: ReproduceConfig, seed: int) -> StudyConfig:
    """The section 2 study's configuration for a reproduce run."""
    cfg = replace(StudyConfig(), seed=seed)
    if sizes.study_objects is not None:
        cfg = replace(cfg, objects=sizes.study_objects)
    if sizes.study_grasps_per_object is not None:
        cfg = replace(cfg, grasps_per_object=sizes.study_grasps_per_object)
    return cfg


def experiment_configs(sizes: ReproduceConfig, backend: str) -> dict[str, ExperimentConfig]:
    """Experiments 1 and 2 at the run's sizes."""
    def n(its: tuple[int, ...] | None) -> int | None:
        return None if its is None else len(its)

    return {
        "1": experiment_config("1", backend, sessions=n(sizes.experiment1_iterations),
                               iterations=sizes.experiment1_iterations,
                               baseline_iterations=sizes.experiment1_baseline),
        "2": experiment_config("2", backend, sessions=n(sizes.experiment2_iterations),
                               iterations=sizes.experiment2_iterations,
                               baseline_iterations=sizes.experiment2_baseline,
                               object_indices=sizes.experiment2_objects),
    }


def _load_state(path: Path, params: dict[str, Any]) -> dict[str, Any]:
    if not path.exists():
        return {"params": params, "parts": {}}
    try:
        state = json.loads(path.read_text(encoding="utf-8"))
        old = state["params"]
        state.setdefault("parts", {})
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise ConfigError(f"{path}: unreadable ({exc}); remove it or use another --out") from None
    if old != params:
        diff = sorted(k for k in set(params) | set(old) if old.get(k) != params.get(k))
        raise ConfigError(f"{path}: this folder holds a reproduce run with other parameters "
                          f"({', '.join(diff)}); use another --out")
    return state


def _save_state(path: Path, state: dict[str, Any]) -> None:
    write_atomic(path, json.dumps(state, indent=1) + "\n")


def reproduce(
    out: str | os.PathLike[str] = "report",
    *,
    quick: bool = False,
    workers: int = 1,
    seed: int = 0,
    seeds: int | None = None,
    backend: str = "cell",
    progress: bool = True,
    sizes: ReproduceConfig | None = None,
    learning: LearningConfig | None = None,
) -> ReproduceResult:
    """Run (or resume) every part into ``out`` and write ``report.md``; see the module doc.

    ``quick`` uses :data:`grasp_cell.config.REPRODUCE_QUICK` (``sizes`` overrides both presets).
    ``seeds`` defaults to :data:`FULL_SEEDS` (the issue's targets are over >= 5 seeds), or 1
    with ``quick``. The cell backend is checked before anything runs, so a missing one fails
    at once.
    """
    from grasp_cell.progress import PartsProgress, reproduce_weights
    from grasp_cell.study import compare, tables as study

    t_start = time.perf_counter()
    if seeds is None:
        seeds = 1 if quick else FULL_SEEDS
    if workers < 1 or seeds < 1:
        raise ConfigError(f"--workers {workers} / --seeds {seeds}: must be >= 1")
    sizes = sizes if sizes is not None else (REPRODUCE_QUICK if quick else REPRODUCE_FULL)
    factory = backend_factory(backend)
    learning = learning or LearningConfig()
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise ConfigError(f"--out {out}: exists and is not a directory")
    out.mkdir(parents=True, exist_ok=True)
    params = json.loads(json.dumps({
        "quick": quick, "seed": seed, "seeds": seeds, "backend": backend,
        "sizes": asdict(sizes), "grasp_cell": __version__,
    }))
    state_path = out / STATE_FILE
    state = _load_state(state_path, params)
    _save_state(state_path, state)
    study_cfg = study_config(sizes, seed)
    exps = experiment_configs(sizes, backend)
    parts: dict[str, dict[str, Any]] = state["parts"]

    def done(name: str, seconds: float, **extra: Any) -> None:
        parts[name] = {"seconds": round(seconds, 2), "ran": True,
                       "finished": datetime.now(timezone.utc).isoformat(timespec="seconds"),
                       **extra}
        _save_state(state_path, state)

    def reused(name: str) -> None:
        parts.setdefault(name, {})["ran"] = False
        _save_state(state_path, state)

    study_dir = out / "study"
    bar = PartsProgress(reproduce_weights(PARTS, exps, seeds, study_cfg, backend), enabled=progress)
    objects: list[Any] | None = None
    try:
        # -- Table 1
        bar.set_postfix_str("Table 1")
        if not all((study_dir / f).exists() for f in ("table1.csv", "table1.md")):
            t = time.perf_counter()
            objects = study.prepare_objects(study_cfg)
            rows, test, sets = study.table1(study_cfg, objects)
            study.write_table1(study_dir, rows, test, sets, study_cfg)
            done("table1", time.perf_counter() - t)
        else:
            reused("table1")
        if not (study_dir / "figure3.png").exists():
            # Figure 3: the same cones as Table 1 (same seed and generator stream)
            from grasp_cell.study import cones as cones_mod

            study_dir.mkdir(parents=True, exist_ok=True)
            drawn = study.study_cones(study_cfg) if objects is None else [o.cone for o in objects]
            cones_mod.figure3(drawn, study_dir / "figure3.png")
        bar.update(1)

        # -- Tables 4 and 5
        bar.set_postfix_str("Tables 4, 5")
        names45 = [f"table{k}.{x}" for k in (4, 5) for x in ("csv", "md")]
        if not all((study_dir / f).exists() for f in names45):
            t = time.perf_counter()
            s5, (rows4, full, rank), t5 = study.run_features(study_cfg, objects)
            n = study.located(s5)
            study.write_table4(study_dir, rows4, full, rank, n)
            study.write_table5(study_dir, t5, n, study_cfg.pair_bins, study_cfg.triplet_bins,
                               study_cfg.angle_bin)
            done("tables45", time.perf_counter() - t)
        else:
            reused("tables45")
        bar.update(1)

        # -- Experiments 1 and 2 (each resumes from its own trials.csv)
        for number in ("1", "2"):
            name = f"experiment{number}"
            bar.set_postfix_str(f"Experiment {number}")
            t = time.perf_counter()
            with single_threaded_workers(workers):
                res = E.run_experiment(exps[number], factory, out / name, seeds=seeds,
                                       run_seed=seed, workers=workers, learning=learning,
                                       backend_name=backend, progress=progress)
            if res.trials or "seconds" not in parts.get(name, {}):
                # A resumed experiment's time is the sum over the invocations that ran trials.
                prev = parts.get(name, {}).get("seconds", 0.0) if res.trials else 0.0
                done(name, prev + time.perf_counter() - t, trials=res.summary["trials"])
            else:
                reused(name)
            bar.update(1)

        # -- Table 3 from Experiment 2's memory
        bar.set_postfix_str("Table 3")
        memory_path = out / "experiment2" / "memory.json"
        # The experiment rewrites memory.json on every call, so staleness is by content.
        digest = hashlib.sha256(memory_path.read_bytes()).hexdigest()
        t3 = [out / "table3" / f"table3.{x}" for x in ("csv", "md")]
        if not all(p.exists() for p in t3) or parts.get("table3", {}).get("memory") != digest:
            t = time.perf_counter()
            q, g = compare.study_grasps(study_cfg)
            rows3 = compare.table3_rows(Memory.load(memory_path), q, g)
            # Named relative to the report, so the folder can be moved or published.
            compare.write_table3(rows3, out / "table3", "experiment2/memory.json (seed 0)")
            done("table3", time.perf_counter() - t, memory=digest)
        else:
            reused("table3")
        bar.update(1)

        # -- the report
        bar.set_postfix_str("report")
        total = time.perf_counter() - t_start
        state["last_run"] = {
            "seconds": round(total, 2), "workers": workers,
            "finished": datetime.now(timezone.utc).isoformat(timespec="seconds"),
            "versions": versions(),
        }
        _save_state(state_path, state)
        report = write_report(out, state, exps, study_cfg)
        bar.update(1)
    finally:
        bar.close()
    return ReproduceResult(out=out, report=report, seconds=time.perf_counter() - t_start,
                           parts=dict(parts))


# ---- report.md ----------------------------------------------------------------------------------


def _include(path: Path, level: int = 3) -> str:
    """A written table's Markdown with its headings moved down to ``level``."""
    if not path.exists():
        return f"*missing: {path.name}*\n"
    lines = []
    for line in path.read_text(encoding="utf-8").splitlines():
        if line.startswith("#"):
            hashes = len(line) - len(line.lstrip("#"))
            line = "#" * (level + hashes - 1) + line[hashes:]
        lines.append(line)
    return "\n".join(lines).strip() + "\n"


def _fmt_s(seconds: float | None) -> str:
    if seconds is None:
        return "–"
    return f"{seconds:.0f} s" if seconds < 120 else f"{seconds / 60:.1f} min"


def _yes(flag: bool) -> str:
    return "yes" if flag else "**no**"


def write_report(out: Path, state: dict[str, Any], exps: dict[str, ExperimentConfig],
                 study_cfg: StudyConfig) -> Path:
    """``report.md`` in ``out``: our tables and figures beside the paper's values."""
    params = state["params"]
    run = state.get("last_run", {})
    parts = state.get("parts", {})
    summaries = {}
    for number in ("1", "2"):
        p = out / f"experiment{number}" / "summary.json"
        if p.exists():
            summaries[number] = json.loads(p.read_text(encoding="utf-8"))
    mode = "quick (CI)" if params["quick"] else "full"
    compute_s = sum(p.get("seconds", 0.0) for p in parts.values())
    lines = [
        "# Learning to Grasp Using Visual Information: reproduced",
        "",
        "Each table and figure of the paper from `grasp-cell reproduce`, ours beside the paper's.",
        "",
        "| run | |", "|---|---|",
        f"| mode | {mode} |",
        f"| trial backend | {params['backend']} "
        + ("(the MuJoCo workcell)" if params["backend"] == "cell"
           else "(Appendix A mechanical model on the section 2 cones, no rendering)") + " |",
        f"| seed / seeds | {params['seed']} / {params['seeds']} |",
        f"| workers (last run) | {run.get('workers', '–')} |",
        f"| wall time (last invocation) | {_fmt_s(run.get('seconds'))} |",
        f"| compute time, all parts | {_fmt_s(compute_s)} |",
        f"| finished | {run.get('finished', '–')} |",
    ]
    for k, v in run.get("versions", {}).items():
        lines.append(f"| {k} | {v} |")
    # The targets in one table.
    lines += ["", "## Claims and targets", "",
              "| claim (paper) | measure | ours | met |", "|---|---|---|---|"]
    for number, s in summaries.items():
        met = targets_met(s)
        if "gain_last5" in s:
            g = s["gain_last5"]
            lines.append(f"| Exp. {number}: performance improves with experience (sec. 4) | "
                         "average grade, last 5 iterations minus baseline (target ≥ 10) | "
                         f"{g['average']['mean']:+.1f} | {_yes(met['grade gain ≥ 10'])} |")
            lines.append(f"| Exp. {number}: more grasps succeed | success rate, last 5 "
                         f"iterations minus baseline (target ≥ 20 points) | "
                         f"{g['success']['mean']:+.1f} | {_yes(met['success gain ≥ 20'])} |")
        growth = examples_growth(s)
        txt = "; ".join(f"{a:+.1f} then {b:+.1f}" for a, b in growth)
        level = met.get("examples level off")
        lines.append(f"| Exp. {number}: new examples decrease with experience | examples added "
                     f"in the first / second half of each session | {txt} | "
                     + ("– (sessions too short)" if level is None else _yes(level)) + " |")
    if not params["quick"] and run.get("seconds") is not None:
        lines.append(f"| – | full reproduce wall time (target ≤ 15 min on 2 cores) | "
                     f"{_fmt_s(compute_s)} | {_yes(compute_s <= TARGET_WALL_S)} |")

    # Section 2
    lines += ["", "## Section 2: the study on synthetic cones", "",
              f"{study_cfg.objects} random generalized cones, {study_cfg.grasps_per_object} grasps "
              f"per cone and strategy, seed {study_cfg.seed}, graded by the Appendix A "
              "mechanical model. The paper: 20 cones x 100 grasps.", ""]
    if (out / "study" / "figure3.png").exists():
        lines += ["![Figure 3: the random generalized cones](study/figure3.png)", ""]
    lines.append(_include(out / "study" / "table1.md"))
    lines.append(_include(out / "study" / "table4.md"))
    lines.append(_include(out / "study" / "table5.md"))

    # Section 4
    for number, fig in (("1", (13, 14)), ("2", (17, 18))):
        cfg = exps[number]
        d = f"experiment{number}"
        its = ", ".join(map(str, cfg.iterations))
        lines += ["", f"## Section 4.{number}: Experiment {number}", "",
                  f"Objects: {', '.join(cfg.objects)} "
                  f"({'random order each iteration' if cfg.random_order else 'this order'}); "
                  f"{len(cfg.iterations)} session(s) of {its} iterations, each from an empty "
                  f"memory; heuristic-only baseline of {cfg.baseline_iterations} iterations.", "",
                  f"**Paper.** {PAPER_EXPERIMENTS[number]}", ""]
        if number in summaries:
            lines += [f"![Figure {fig[0]}: average and minimal grade]({d}/grades.png)", "",
                      f"![Figure {fig[1]}: success rate and stored examples]"
                      f"({d}/success_examples.png)", "", experiment_table(summaries[number])]
        else:
            lines.append(f"*missing: {d}/summary.json*")
        if number == "2":
            lines += ["### Table 2: acceptable ranges learned in Experiment 2", "",
                      _include(out / d / "table2.md")]
        lines.append(f"Files: [`{d}/trials.csv`]({d}/trials.csv) (one row per trial), "
                     f"[`{d}/summary.json`]({d}/summary.json), [`{d}/memory.json`]"
                     f"({d}/memory.json).")

    # Section 5.3
    lines += ["", "## Section 5.3: Table 3, learning against the mechanical model", "",
              f"Experiment 2's memory (`experiment2/memory.json`, seed 0) judges the study's s5 "
              f"grasps ({study_cfg.objects} cones x {study_cfg.grasps_per_object}) by its ranges "
              "and stored examples; the mechanical model grades the same grasps.", "",
              _include(out / "table3" / "table3.md")]

    # Timings
    lines += ["## Parts", "", "| part | wall time | computed in the last invocation |",
              "|---|---|---|"]
    for name in PARTS[:-1]:
        p = parts.get(name, {})
        lines.append(f"| {name} | {_fmt_s(p.get('seconds'))} | "
                     f"{'yes' if p.get('ran') else 'no (reused)'} |")
    lines += ["", f"Reproduce with: `grasp-cell reproduce --out {out.name}"
              + (" --quick" if params["quick"] else "")
              + f" --seed {params['seed']} --seeds {params['seeds']} --backend "
              f"{params['backend']}`.", ""]
    path = out / "report.md"
    write_atomic(path, "\n".join(lines))
    return path


def run_experiment_command(
    number: str,
    *,
    sessions: int | None = None,
    iterations: Sequence[int] | None = None,
    baseline_iterations: int | None = None,
    seeds: int = 1,
    seed: int = 0,
    out: str | os.PathLike[str] | None = None,
    workers: int = 1,
    backend: str = "cell",
    progress: bool = True,
    echo: Callable[[str], None] = print,
) -> E.RunResult:
    """``grasp-cell experiment N``: run (or resume) one experiment and print its summary.

    The same entry point serves ``scripts/experiment1.py`` and ``scripts/experiment2.py``.
    ``out`` defaults to ``out/experiment<N>`` (``-mechanical`` appended on that backend).
    """
    cfg = experiment_config(number, backend, sessions=sessions, iterations=iterations,
                            baseline_iterations=baseline_iterations)
    factory = backend_factory(backend)
    if out is None:
        out = Path("out") / (f"experiment{number}" + ("-mechanical" if backend == "mechanical"
                                                        else ""))
    t = time.perf_counter()
    with single_threaded_workers(workers):
        res = E.run_experiment(cfg, factory, out, seeds=seeds, run_seed=seed, workers=workers,
                               backend_name=backend, progress=progress)
    wall = time.perf_counter() - t
    echo(experiment_table(res.summary))
    met = targets_met(res.summary)
    echo("targets: " + ", ".join(f"{k}: {'yes' if v else 'NO'}" for k, v in met.items()))
    echo(f"{res.trials} trial(s) run now, {res.summary['trials']} in all, in {wall:.1f} s "
         f"({workers} worker(s)); wrote {Path(out) / 'trials.csv'}, summary.json, memory.json, "
         "table2.md, grades.png, success_examples.png")
    return res


__all__ = [
    "BACKENDS", "PARTS", "ReproduceResult", "backend_factory", "cell_backend_available",
    "check_backend", "examples_growth", "experiment_config", "experiment_configs",
    "experiment_table", "parse_iterations", "reproduce", "run_experiment_command",
    "study_config", "targets_met", "versions", "write_report",
]
