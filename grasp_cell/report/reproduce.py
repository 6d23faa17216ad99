"""``grasp-cell reproduce``: every table and figure of the paper from one command, with a report.

Parts, in order, each written into its own place under the output folder:

=============  ===================================  =============================================
part           what                                 files
=============  ===================================  =============================================
table1         section 2.1, strategies s1..s5       ``study/table1.csv``, ``.md``
tables45       sections 2.2-2.3, Tables 4 and 5     ``study/table4.*``, ``study/table5.*``
experimentK    each registry experiment (4.1, 4.2)  ``experimentK/`` (:mod:`grasp_cell.experiments`)
table3         section 5.3, Experiment 2's memory   ``table3/table3.csv``, ``.md``
vision         section 4.2: Experiment 2 under      ``vision/`` (:func:`~grasp_cell.report.realism_runs.write_vision`)
               ``paper`` beside clean (cell only)
comparison     section 5.4's policy, the ablation   ``comparison/`` (on the mechanical model)
generalize     section 4.2: new objects             ``generalize/`` (:mod:`grasp_cell.report.generalize`)
report         everything beside the paper          ``report.md``, ``reproduce.json``
=============  ===================================  =============================================

Rerunning into the same folder resumes: the study tables are recomputed only where missing,
the experiments resume from their ``trials.csv`` (finished trials are replayed, not rerun),
Table 3 is recomputed when missing or when Experiment 2's ``memory.json`` changed, and the report
is always rewritten. ``reproduce.json`` holds the run's parameters (a rerun with others is
refused) and each part's wall time.

The experiments run on a *world*: ``"cell"`` is the MuJoCo workcell
(:class:`grasp_cell.cell.control.CellWorld`), ``"mechanical"`` the Appendix A model on the section 2
cones (:class:`grasp_cell.study.world.MechanicalWorld`), fast and without rendering. The
experiments are those of the registry (:data:`grasp_cell.experiments.registry.EXPERIMENTS`) marked
for ``reproduce``; the report is :mod:`grasp_cell.report.markdown`.
"""

from __future__ import annotations

import hashlib
import importlib.metadata
import json
import os
import platform
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field, replace
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from grasp_cell import __version__
from grasp_cell._io import write_atomic
from grasp_cell.config import (
    REPRODUCE_FULL,
    REPRODUCE_QUICK,
    ExperimentConfig,
    ReproduceConfig,
    StudyConfig,
)
from grasp_cell.errors import ConfigError
from grasp_cell.experiments import registry
from grasp_cell.experiments.executors import Executor, single_threaded_workers
from grasp_cell.experiments.runner import realism_difference, run_experiment
from grasp_cell.experiments.spec import Execution, RunSpec
from grasp_cell.experiments.units import plan_units
from grasp_cell.experiments.worlds import WORLDS
from grasp_cell.grasping.learner.memory import Memory
from grasp_cell.progress import PartsProgress
from grasp_cell.report import claims, comparison
from grasp_cell.report.markdown import part_names, write_report
from grasp_cell.study import compare, cones
from grasp_cell.study import tables as study

BACKENDS = WORLDS
STATE_FILE = "reproduce.json"
#: Seeds of a full reproduce: the targets are measured over >= 5 (about 5 min on 2 cores).
FULL_SEEDS = 5
#: The policy comparison runs on the Appendix A model: 7 policies x both experiments on the cell
#: would take several times the rest of the run.
COMPARISON_BACKEND = "mechanical"
#: The generalisation part (section 4.2's last claim): the learner after Experiment 2 (its own
#: learning sessions' memories, replayed: no train trial runs again), tried on the first objects
#: of a shipped held-out set (cell) or on the section 2 cones Experiment 2 does not use
#: (mechanical), frozen and still learning, against s5 on the same trials.
GENERALIZE_TEST = {"cell": "random-test", "mechanical": "held-out-cones"}
GENERALIZE_POLICIES = ("learner", "s5")
#: (test objects, test iterations): default and --quick
GENERALIZE_SIZES = {False: (10, 2), True: (3, 1)}
#: The vision part (section 4.2's "tolerated instability of the vision subsystem"): Experiment 2
#: again at the run's own sizes and seeds (the same placements: paired trial for trial) under this
#: realism profile beside the run's clean one; a run under a profile gets the clean cell beside it.
#: Only the cell has cameras, and only the mujoco engine renders a profile.
VISION_PROFILE = "paper"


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
    """The registry's reproduce experiments at the run's sizes, by key."""
    out = {}
    for key, entry in registry.EXPERIMENTS.items():
        if not entry.reproduce:
            continue
        sz = sizes.sizes(key, entry.quick)
        out[key] = registry.experiment_config(
            key, backend, sessions=None if sz.iterations is None else len(sz.iterations),
            iterations=sz.iterations, baseline_iterations=sz.baseline, object_indices=sz.objects)
    return out


def _load_state(path: Path, params: dict[str, Any]) -> dict[str, Any]:
    if not path.exists():
        return {"params": params, "parts": {}}
    try:
        state = json.loads(path.read_text(encoding="utf-8"))
        old = state["params"]
        state.setdefault("parts", {})
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise ConfigError(f"{path}: unreadable ({exc}); remove it or use another --out") from None
    diff: list[str] = []
    if not isinstance(old, dict):
        raise ConfigError(f"{path}: unreadable (params is not a table); remove it or use another --out")
    if old != params:
        params, diff = realism_difference(old, params, path)
        diff += sorted(k for k in set(params) | set(old) if k != "realism" and old.get(k) != params.get(k))
    if diff:
        raise ConfigError(f"{path}: this folder holds a reproduce run with other parameters "
                          f"({', '.join(diff)}); use another --out")
    return state


def _save_state(path: Path, state: dict[str, Any]) -> None:
    write_atomic(path, json.dumps(state, indent=1) + "\n")


class _Parts:
    """The parts' records in reproduce.json: what ran, how long, what was reused."""

    def __init__(self, path: Path, state: dict[str, Any]) -> None:
        self.path, self.state = path, state
        self.parts: dict[str, dict[str, Any]] = state["parts"]

    def done(self, name: str, seconds: float, **extra: Any) -> None:
        self.parts[name] = {"seconds": round(seconds, 2), "ran": True,
                            "finished": datetime.now(UTC).isoformat(timespec="seconds"), **extra}
        _save_state(self.path, self.state)

    def reused(self, name: str) -> None:
        self.parts.setdefault(name, {})["ran"] = False
        _save_state(self.path, self.state)


def _study_parts(out: Path, study_cfg: StudyConfig, parts: _Parts,
                 between: Callable[[], None] = lambda: None) -> None:
    """Table 1 (and Figure 3), then (after ``between()``: the progress) Tables 4 and 5, each
    unless already written."""
    study_dir = out / "study"
    objects = None
    if not all((study_dir / f).exists() for f in ("table1.csv", "table1.md")):
        t = time.perf_counter()
        objects = study.prepare_objects(study_cfg)
        rows, test, sets = study.table1(study_cfg, objects)
        study.write_table1(study_dir, rows, test, sets, study_cfg)
        parts.done("table1", time.perf_counter() - t)
    else:
        parts.reused("table1")
    if not (study_dir / "figure3.png").exists():
        # Figure 3: the same cones as Table 1 (same seed and generator stream)
        study_dir.mkdir(parents=True, exist_ok=True)
        drawn = study.study_cones(study_cfg) if objects is None else [o.cone for o in objects]
        cones.figure3(drawn, study_dir / "figure3.png")
    between()
    names45 = [f"table{k}.{x}" for k in (4, 5) for x in ("csv", "md")]
    if not all((study_dir / f).exists() for f in names45):
        t = time.perf_counter()
        s5, (rows4, full, rank), t5 = study.run_features(study_cfg, objects)
        n = study.located(s5)
        study.write_table4(study_dir, rows4, full, rank, n)
        study.write_table5(study_dir, t5, n, study_cfg.pair_bins, study_cfg.triplet_bins, study_cfg.angle_bin)
        parts.done("tables45", time.perf_counter() - t)
    else:
        parts.reused("tables45")


def _table3_part(out: Path, source: str, study_cfg: StudyConfig, parts: _Parts) -> None:
    """Table 3 from an experiment's memory (seed 0), recomputed when the memory changed."""
    memory_path = out / source / "memory.json"
    if not memory_path.exists():
        return
    # The experiment rewrites memory.json on every call, so staleness is by content.
    digest = hashlib.sha256(memory_path.read_bytes()).hexdigest()
    t3 = [out / "table3" / f"table3.{x}" for x in ("csv", "md")]
    if all(p.exists() for p in t3) and parts.parts.get("table3", {}).get("memory") == digest:
        parts.reused("table3")
        return
    t = time.perf_counter()
    q, g = compare.study_grasps(study_cfg)
    rows3 = compare.table3_rows(Memory.load(memory_path), q, g)
    # Named relative to the report, so the folder can be moved or published.
    compare.write_table3(rows3, out / "table3", f"{source}/memory.json (seed 0)")
    parts.done("table3", time.perf_counter() - t, memory=digest)


# What each part costs [s], measured with the default `grasp-cell reproduce` (5 seeds, 1 worker,
# OSMesa) on the 2-core AMD EPYC VM (Debian 12, Python 3.11.7) on 2026-12-19, other developers'
# runs sharing it (load 4-5): each part's seconds in reproduce.json against its trials or grasps;
# the fixed costs from `reproduce --quick` beside it. Only the ratios matter: the ETA scales them
# by how fast the machine running them did the parts done so far.
#: an experiment's cell trial: Experiment 1, 1875 trials in 198.6 s; Experiment 2, 1500 in 162.8 s
CELL_TRIAL_S = 0.107
#: a cell trial under the ``paper`` realism profile (the sensor model on both cameras, the lens
#: remap): 1.5x a clean one (Experiment 2, 1 worker, same seeds, 2026-12-22 on the same VM: 60
#: trials in 6.8 s against 4.4 s, 75 in 8.5 s against 5.6 s)
REALISM_TRIAL_S = 1.5 * CELL_TRIAL_S
#: an experiment's trial on the mechanical model (the policy, its memory, the trial log)
MECHANICAL_TRIAL_S = 0.0105
#: the policy comparison, per mechanical trial and per run (12 750 trials in 137.9 s)
COMPARISON_TRIAL_S, COMPARISON_FIXED_S = 0.0105, 4.0
#: a test trial of the generalisation part, its train run replayed and its new objects compiled
#: (300 test trials in 42.0 s)
GENERALIZE_TRIAL_S, GENERALIZE_FIXED_S = 0.137, 0.8
#: a Table 1 grasp (Appendix A grade only; 10 000 in 3.8 s)
TABLE1_GRASP_S = 0.00038
#: a grasp of Tables 4 and 5 (with its 20 features, and the regressions; 2000 in 7.7 s), of Table 3
#: (judged by the memory; 2000 in 1.0 s), and their fixed cost
FEATURE_GRASP_S, TABLE3_GRASP_S, FEATURE_FIXED_S = 0.0035, 0.00015, 0.7
#: the report part, per study grasp and seed: claims.md re-runs the study at every seed (2000
#: grasps at 5 seeds, claims and report.md, 15.1 s) and judges each seed's Experiment 2 memory
#: three ways for the diagnoses (2.7 s more CPU for the 5 memories, 2026-12-22: 17.8 s)
REPORT_GRASP_SEED_S, REPORT_FIXED_S = 0.00173, 0.5


def parallel(units: int, workers: int) -> int:
    """How many of a part's units run at once on ``workers``: its trials' time is divided by it
    (measured at 2 workers, idle, 2-core AMD VM, 2026-12-19: the experiments and the comparison
    ran 2.1-2.7x faster, the generalisation part 2.0x, the serial parts 1.1-1.4x)."""
    return max(1, min(workers, units))


def reproduce_weights(parts: Sequence[str], experiments: dict[str, ExperimentConfig], seeds: int,
                      study: Any, backend: str,
                      comparison_experiments: dict[str, ExperimentConfig] | None = None,
                      quick: bool = False, workers: int = 1, realism: bool = False) -> dict[str, float]:
    """Each part of ``grasp-cell reproduce``'s expected cost [s on the reference machine].

    An experiment costs its trials times :data:`CELL_TRIAL_S` (:data:`REALISM_TRIAL_S` under a
    realism profile, ``realism``; :data:`MECHANICAL_TRIAL_S` on the mechanical model), the vision
    part Experiment 2's trials under the other profile, the policy comparison its mechanical
    trials, the generalisation part its test trials, a study table its graded grasps, the report
    its study claims at every seed (the constants above); the parts made of units (experiments,
    vision, comparison, generalisation) divided by how many of their units run at once on
    ``workers`` (:func:`parallel`).
    """
    trial = (REALISM_TRIAL_S if realism else CELL_TRIAL_S) if backend == "cell" else MECHANICAL_TRIAL_S
    grasps = study.objects * study.grasps_per_object
    weights: dict[str, float] = {}

    def experiment_s(exp: ExperimentConfig, per_trial: float) -> float:
        units = plan_units(exp, seeds, baseline=True)
        return per_trial * sum(u.iterations for u in units) * len(exp.objects) / parallel(len(units), workers)

    for name in parts:
        if name.startswith("experiment"):
            weights[name] = experiment_s(experiments[name.removeprefix("experiment")], trial)
        elif name == "vision" and "2" in experiments:
            weights[name] = experiment_s(experiments["2"], CELL_TRIAL_S if realism else REALISM_TRIAL_S)
        elif name == "table1":
            weights[name] = TABLE1_GRASP_S * grasps * 5  # s1..s5
        elif name == "tables45":
            weights[name] = FEATURE_FIXED_S + FEATURE_GRASP_S * grasps  # the s5 grasps, with features
        elif name == "table3":
            weights[name] = FEATURE_FIXED_S + TABLE3_GRASP_S * grasps
        elif name == "generalize" and "2" in experiments:
            weights[name] = GENERALIZE_FIXED_S + GENERALIZE_TRIAL_S * generalize_trials(
                experiments["2"], backend, seeds, quick) / parallel(seeds, workers)
        elif name == "comparison" and comparison_experiments:
            weights[name] = COMPARISON_FIXED_S + COMPARISON_TRIAL_S * comparison_trials(
                comparison_experiments, seeds) / parallel(seeds, workers)
        elif name == "report":
            weights[name] = REPORT_FIXED_S + REPORT_GRASP_SEED_S * grasps * seeds
        else:
            weights[name] = 0.0
    return weights


def comparison_trials(comparison_experiments: dict[str, ExperimentConfig], seeds: int) -> int:
    """The policy comparison's trials: learning sessions only, one run per policy."""
    return sum(len(comparison.policies_for(key)) * sum(u.iterations for u in plan_units(exp, seeds, False))
               * len(exp.objects) for key, exp in comparison_experiments.items())


def generalize_trials(train: ExperimentConfig, backend: str, seeds: int, quick: bool) -> int:
    """The generalisation part's test trials (its train run is Experiment 2's, replayed): each
    learning policy frozen and still learning, and s5, on every test object each iteration."""
    g = generalize_sizes(train, backend, quick)
    n_test = g["test_objects"] if backend == "cell" else 5
    return seeds * (2 * len(g["policies"]) - 1) * g["test_iterations"] * n_test


def reproduce(
    out: str | os.PathLike[str] = "report",
    *,
    quick: bool = False,
    spec: RunSpec | None = None,
    sizes: ReproduceConfig | None = None,
    execution: Execution | None = None,
) -> ReproduceResult:
    """Run (or resume) every part into ``out`` and write ``report.md``; see the module doc.

    ``quick`` uses :data:`grasp_cell.config.REPRODUCE_QUICK` (``sizes`` overrides both presets).
    ``spec`` gives what every part shares: the world of the experiments, seeds, run seed,
    learning and realism (:mod:`grasp_cell.cell.camera.realism`; the mechanical comparison has none);
    None: the cell, :data:`FULL_SEEDS` seeds (1 with ``quick``), run seed 0. ``execution``: where
    the experiments' units run (:class:`~grasp_cell.experiments.spec.Execution`).
    """
    t_start = time.perf_counter()
    execution = execution or Execution()
    spec = (spec or RunSpec(seeds=1 if quick else FULL_SEEDS)).check(execution)
    seeds, seed, backend, realism = spec.seeds, spec.run_seed, spec.world, spec.realism
    workers, progress = execution.workers, execution.progress
    sizes = sizes if sizes is not None else (REPRODUCE_QUICK if quick else REPRODUCE_FULL)
    units = execution.make_executor()
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise ConfigError(f"--out {out}: exists and is not a directory")
    out.mkdir(parents=True, exist_ok=True)
    params = json.loads(json.dumps({"quick": quick, "seed": seed, "seeds": seeds, "backend": backend,
                                    "sizes": asdict(sizes), "grasp_cell": __version__}))
    if realism is not None:
        params["realism"] = realism.to_dict()
    state_path = out / STATE_FILE
    state = _load_state(state_path, params)
    _save_state(state_path, state)
    parts = _Parts(state_path, state)
    study_cfg = study_config(sizes, seed)
    exps = experiment_configs(sizes, backend)
    comparison_exps = experiment_configs(sizes, COMPARISON_BACKEND)
    vision = vision_spec(spec, execution) if "2" in exps else None
    bar = PartsProgress(reproduce_weights(part_names(exps, vision is not None), exps, seeds, study_cfg, backend,
                                          comparison_exps, quick=quick, workers=workers,
                                          realism=realism is not None), enabled=progress)
    try:
        bar.set_postfix_str("Table 1")

        def tables45() -> None:
            bar.update(1)
            bar.set_postfix_str("Tables 4, 5")

        _study_parts(out, study_cfg, parts, between=tables45)
        bar.update(1)
        trial_weight = CELL_TRIAL_S if backend == "cell" else MECHANICAL_TRIAL_S
        with single_threaded_workers(workers), units:  # one Ray connection for every experiment
            for key, cfg in exps.items():
                bar.start_part(f"Experiment {key}",
                               unit_weight=trial_weight / parallel(len(plan_units(cfg, seeds, True)), workers))
                _experiment_part(out, key, spec.replace(experiment=cfg), parts, execution=execution,
                                 executor=units)
                bar.update(1)
            bar.set_postfix_str("Table 3")
            t2 = [k for k in exps if registry.EXPERIMENTS[k].table2]
            if t2:
                _table3_part(out, f"experiment{t2[0]}", study_cfg, parts)
            bar.update(1)
            sections: list[tuple[str, Path]] = []
            if vision is not None:
                bar.start_part("vision", unit_weight=(CELL_TRIAL_S if realism else REALISM_TRIAL_S)
                               / parallel(len(plan_units(exps["2"], seeds, True)), workers))
                sections += _vision_part(out, exps["2"], parts, spec, vision, sizes_text(exps["2"], seeds),
                                         execution=execution, executor=units)
                bar.update(1)
            bar.start_part("comparison", unit_weight=COMPARISON_TRIAL_S / parallel(seeds, workers))
            mechanical = spec.replace(world=COMPARISON_BACKEND, realism=None)
            sections += _comparison_part(out, comparison_exps, parts, mechanical, execution=execution,
                                         executor=units)
            bar.update(1)
            if "2" in exps:
                bar.set_postfix_str("generalize")
                sections += _generalize_part(out, exps["2"], parts, spec, quick=quick, execution=execution,
                                             executor=units)
            bar.update(1)
        bar.set_postfix_str("report")
        t_report = time.perf_counter()
        from grasp_cell.report.realism_runs import vision_claims  # noqa: PLC0415

        claims.write_claims(out, study_config=study_cfg, extra=vision_claims(out))
        # the report part's own time and the whole invocation's go into report.md: it is written
        # last, from the finished state
        parts.done("report", time.perf_counter() - t_report)
        state["last_run"] = {"seconds": round(time.perf_counter() - t_start, 2), "workers": workers,
                             "finished": datetime.now(UTC).isoformat(timespec="seconds"),
                             "versions": versions()}
        _save_state(state_path, state)
        report = write_report(out, state, exps, study_cfg, spec.learning)
        claims.append_to_report(report, [*sections, ("The paper's claims beside ours", out / "claims.md")])
        bar.update(1)
    finally:
        bar.close()
    return ReproduceResult(out=out, report=report, seconds=time.perf_counter() - t_start,
                           parts=dict(parts.parts))


def _comparison_part(out: Path, exps: dict[str, ExperimentConfig], parts: _Parts, spec: RunSpec, *,
                     execution: Execution, executor: Executor) -> list[tuple[str, Path]]:
    """Section 5.4's designed policy against the learner and s5, and its ablation, on
    :data:`COMPARISON_BACKEND` (``spec``'s world); the (title, comparison.md) sections for the report."""
    t = time.perf_counter()
    sections, ran = comparison.reproduce_comparisons(out / "comparison", exps, spec, execution=execution,
                                                     executor=executor)
    if ran or "seconds" not in parts.parts.get("comparison", {}):
        parts.done("comparison", time.perf_counter() - t)
    else:
        parts.reused("comparison")
    return sections


def generalize_sizes(train: ExperimentConfig, backend: str, quick: bool) -> dict[str, Any]:
    """The generalisation part's arguments of :func:`~grasp_cell.report.generalize.run_generalize`."""
    test_objects, test_iterations = GENERALIZE_SIZES[quick]
    return {"train": ",".join(train.objects), "test": GENERALIZE_TEST[backend], "train_iterations": train.iterations[0],
            "test_iterations": test_iterations, "test_objects": test_objects, "policies": GENERALIZE_POLICIES}


def _generalize_part(out: Path, train: ExperimentConfig, parts: _Parts, spec: RunSpec, *, quick: bool,
                     execution: Execution, executor: Executor) -> list[tuple[str, Path]]:
    """Section 4.2's "grasped new objects": :func:`generalize_sizes` into ``out/generalize``,
    the learner's train run being Experiment 2's (``out/experiment2``)."""
    from grasp_cell.report.generalize import GeneralizeProtocol, run_generalize  # noqa: PLC0415

    t = time.perf_counter()
    protocol = GeneralizeProtocol(**generalize_sizes(train, spec.world, quick))
    result = run_generalize(protocol, out / "generalize", spec, execution=execution, executor=executor,
                            train_runs={"learner": (train, out / "experiment2")})
    if result["trials_run_now"] or "seconds" not in parts.parts.get("generalize", {}):
        prev = parts.parts.get("generalize", {}).get("seconds", 0.0) if result["trials_run_now"] else 0.0
        parts.done("generalize", prev + time.perf_counter() - t)
    else:
        parts.reused("generalize")
    return [("Generalisation to new objects (section 4.2)", out / "generalize" / "generalize.md")]


def vision_spec(spec: RunSpec, execution: Execution | None = None) -> tuple[str, RunSpec] | None:
    """The vision part's run beside the reproduce run ``spec`` (checked): (its profile's name, its
    spec), :data:`VISION_PROFILE` beside a clean run and the clean cell beside a run under a profile;
    None where no profile can run (the mechanical model, the warp engine)."""
    from grasp_cell.cell.camera.realism import load_profile  # noqa: PLC0415 (the cell's imports)

    other = spec.replace(realism=None if spec.realism is not None else load_profile(VISION_PROFILE))
    if spec.world != "cell":
        return None
    try:
        checked = other.check(execution)
    except ConfigError:
        return None
    return ("clean" if spec.realism is not None else VISION_PROFILE), checked


def sizes_text(exp: ExperimentConfig, seeds: int) -> str:
    """An experiment's sizes in words, for the vision part's page."""
    return (f"{seeds} seed(s), {len(exp.objects)} objects, {' + '.join(map(str, exp.iterations))} iterations, "
            f"{exp.baseline_iterations} baseline iterations")


def _vision_part(out: Path, exp: ExperimentConfig, parts: _Parts, spec: RunSpec, vision: tuple[str, RunSpec],
                 sizes: str, *, execution: Execution, executor: Executor) -> list[tuple[str, Path]]:
    """Section 4.2's "tolerated instability of the vision subsystem": Experiment 2 (``exp``) as
    ``vision`` (:func:`vision_spec`) says into ``out/vision/experiment2-<profile>/``, resumed from its
    trials.csv, beside the run's own ``out/experiment2``; the (title, vision.md) section."""
    from grasp_cell.report.realism_runs import write_vision  # noqa: PLC0415

    name, other = vision
    folder = out / "vision" / f"experiment2-{name}"
    t = time.perf_counter()
    res = run_experiment(other.replace(experiment=exp), folder, execution=execution, executor=executor,
                         figures=False)
    if res.trials or "seconds" not in parts.parts.get("vision", {}):
        prev = parts.parts.get("vision", {}).get("seconds", 0.0) if res.trials else 0.0
        parts.done("vision", prev + time.perf_counter() - t, trials=res.summary["trials"])
    else:
        parts.reused("vision")
    own = spec.realism.name if spec.realism is not None else "clean"
    runs = {"clean": folder, own: out / "experiment2"} if name == "clean" else {"clean": out / "experiment2",
                                                                                  name: folder}
    write_vision(out / "vision", runs, sizes)
    profile = own if name == "clean" else name
    return [(f"Experiment 2 under the {profile} realism profile (section 4.2)", out / "vision" / "vision.md")]


def _experiment_part(out: Path, key: str, spec: RunSpec, parts: _Parts, *, execution: Execution,
                     executor: Executor) -> None:
    """One experiment, resumed from its own trials.csv; its time sums the invocations that ran."""
    name = f"experiment{key}"
    t = time.perf_counter()
    res = run_experiment(spec, out / name, execution=execution, executor=executor)
    if res.trials or "seconds" not in parts.parts.get(name, {}):
        prev = parts.parts.get(name, {}).get("seconds", 0.0) if res.trials else 0.0
        parts.done(name, prev + time.perf_counter() - t, trials=res.summary["trials"])
    else:
        parts.reused(name)


__all__ = [
    "BACKENDS", "ReproduceResult", "experiment_configs", "reproduce", "sizes_text", "study_config", "versions",
    "vision_spec",
]
