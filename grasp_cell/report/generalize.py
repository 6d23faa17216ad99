"""Does learning generalise to new objects? Section 4.2's last claim, measured.

The paper: "after completing the experiment described above, the system successfully grasped new
objects, for which it did not have previous experience, which confirmed the ability to generalize
to new objects." Here (:func:`run_generalize`), each learning policy

1. learns on the *train* set with Experiment 2's protocol (one session, objects in random order,
   ``train_iterations`` iterations, no baseline): ``train/<policy>/`` (a run of
   :func:`~grasp_cell.experiments.runner.run_experiment`); each seed's final state is written to
   ``train/<policy>/policies/seed<K>.json`` (what the policy's ``save()`` writes);
2. is tried on the unseen *test* set, starting from that state (through the policy's ``load()``,
   in the worker), for ``test_iterations`` iterations, once with its memory **frozen**
   (``test/<policy>-frozen/``) and once **still learning** (``test/<policy>-learning/``);
3. the s5 heuristic runs the same test trials (same run seed: the same objects in the same poses,
   :func:`~grasp_cell.experiments.runner.trial_seed`) as the baseline (``test/s5/``); a policy that
   learns nothing (a heuristic named in ``policies``) runs the test only, like s5.

The test runs use a seed derived from the run seed (:func:`held_out_seed`), so the test trials are
not the train trials' placements. Per seed: the mean grade and the success rate [%] (grade >=
``LearningConfig.success_grade``) over all test trials; the table gives mean and 95 % CI over
seeds, the paired gain over s5 (same trials, per seed) with its CI, and Welch's t and
Mann-Whitney U against s5 (:func:`grasp_cell.report.comparison.tests_against`). Files:
``generalize.json``, ``.md``, ``.csv``, ``.png``. Everything resumes (each run from its own
``trials.csv``; ``run.json`` holds the parameters) and runs on any executor.
"""

from __future__ import annotations

import json
import os
import re
import textwrap
from collections import defaultdict
from collections.abc import Sequence
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from grasp_cell._io import csv_text, figure_png, write_atomic
from grasp_cell.config import ExperimentConfig
from grasp_cell.errors import ConfigError
from grasp_cell.experiments.executors import Executor
from grasp_cell.experiments.registry import EXPERIMENTS, WORLDS
from grasp_cell.experiments.results import read_trials
from grasp_cell.experiments.runner import RunResult, check_params, run_experiment
from grasp_cell.experiments.spec import Execution, RunSpec
from grasp_cell.experiments.summary import KIND_LEARN, ci95, integer_xticks
from grasp_cell.grasping.policies import make_policy

__all__ = ["BASELINE", "DEFAULT_POLICIES", "HELD_OUT_CONES", "MODES", "GeneralizeProtocol", "generalize_markdown",
           "held_out_seed", "resolve_set", "run_generalize", "summarize_generalize"]

BASELINE = "s5"
DEFAULT_POLICIES = ("learner", "designed", BASELINE)
MODES = ("frozen", "learning")
#: on the mechanical model: the section 2 cones Experiment 2 does not use
HELD_OUT_CONES = "held-out-cones"
_CONE = re.compile(r"cone\d\d")


def held_out_seed(run_seed: int) -> int:
    """The test runs' seed: a function of the run seed, so test placements are not the train's."""
    return int(np.random.SeedSequence(run_seed, spawn_key=(19,)).generate_state(1, np.uint64)[0] >> 1)


@dataclass(frozen=True)
class ObjectSetChoice:
    """A set as the runs need it: the names, and how the cell loads them (ObjectRef)."""

    label: str
    names: tuple[str, ...]
    refs: tuple[Any, ...] = ()


def _check_once(names: Sequence[str], spec: str, option: str) -> None:
    twice = sorted({n for n in names if list(names).count(n) > 1})
    if twice:
        raise ConfigError(f"{option} {spec}: {', '.join(twice)} given twice (each object is one of the set)")


def resolve_set(spec: str, backend: str, limit: int | None = None, option: str = "--objects") -> ObjectSetChoice:
    """``spec`` on ``backend``: on the cell an object set (a registry set, a shipped set or a TOML
    file, :func:`~grasp_cell.cell.objects.sets.load_object_set`, or registry names with commas); on the mechanical model
    ``experiment2`` (its 15 cones), ``held-out-cones`` (the other section 2 cones) or cone names
    (``cone15,cone16``). ``limit``: the set's first objects only; ``option``: the flag that gave
    ``spec``, named in errors."""
    if backend not in WORLDS:
        raise ConfigError(f"--backend {backend!r}: choose one of {', '.join(WORLDS)}")
    if limit is not None and limit < 1:
        raise ConfigError(f"object limit {limit}: must be >= 1")
    if backend == "mechanical":
        exp2 = EXPERIMENTS["2"].model_objects
        if spec == "experiment2":
            names = exp2
        elif spec == HELD_OUT_CONES:
            from grasp_cell.config import StudyConfig  # noqa: PLC0415

            names = tuple(f"cone{i:02d}" for i in range(StudyConfig().objects) if f"cone{i:02d}" not in exp2)
        else:
            names = tuple(n.strip() for n in spec.split(",") if n.strip())
            bad = [n for n in names if not _CONE.fullmatch(n)]
            if bad or not names:
                raise ConfigError(f"{option} {spec}: on the mechanical model give experiment2, {HELD_OUT_CONES} "
                                  "or cone names (cone00..cone19)")
        _check_once(names, spec, option)
        return ObjectSetChoice(spec, names[:limit])
    from grasp_cell.cell.objects.lookup import object_names  # noqa: PLC0415
    from grasp_cell.cell.objects.sets import load_object_set, refs_for_names, set_names  # noqa: PLC0415 (the cell's imports)

    names = tuple(n.strip() for n in spec.split(",") if n.strip())
    if "," in spec or (names and names[0] in object_names() and spec not in set_names()):
        # registry names: a subset of a registry set (reproduce --quick's Experiment 2)
        bad = [n for n in names if n not in object_names()]
        if bad or not names:
            raise ConfigError(f"{option} {spec}: unknown object(s) {', '.join(bad)} (registry names, "
                              f"comma-separated, or a set: {', '.join(set_names())}, or a .toml file)")
        _check_once(names, spec, option)
        refs = refs_for_names(tuple(names))[:limit]
    else:
        refs = load_object_set(spec, limit, option)
    return ObjectSetChoice(spec, tuple(r.name for r in refs), tuple(refs))


def _check_unseen(tr: ObjectSetChoice, te: ObjectSetChoice, train: str, test: str) -> None:
    """Refuse a test object the train set holds, by name or by content: the same mesh bytes (or
    registry geometry) under another name are the same object (the sha256 run.json records)."""
    both = sorted(set(tr.names) & set(te.names))
    if both:
        raise ConfigError(f"--train {train} and --test {test} share object(s) {', '.join(both)}: "
                          "the test set must be objects the policies never saw")
    from grasp_cell.experiments.provenance import object_records  # noqa: PLC0415 (the cell's imports)

    seen = {r["sha256"]: r["name"] for r in object_records(tr.names, tr.refs)}
    same = [(seen[r["sha256"]], r["name"]) for r in object_records(te.names, te.refs) if r["sha256"] in seen]
    if same:
        pairs = ", ".join(f"{a} = {b}" for a, b in same[:3]) + (f" (+{len(same) - 3} more)" if len(same) > 3 else "")
        raise ConfigError(f"--train {train} and --test {test} share {len(same)} object(s) by content "
                          f"(same sha256, train = test: {pairs}): the test set must be objects the policies never saw")


def _state_text(state: dict[str, Any]) -> str:
    # what the learners' save() writes (json.dump(state, indent=1) + newline), read by their load()
    return json.dumps(state, indent=1) + "\n"


@dataclass(frozen=True)
class GeneralizeProtocol:
    """The generalisation test's sizes: the ``train`` and ``test`` sets (:func:`resolve_set`), each
    one's iterations and first objects (None: all), and the ``policies`` (s5 is always added as
    the baseline)."""

    train: str
    test: str
    train_iterations: int = 15
    test_iterations: int = 5
    policies: tuple[str, ...] = DEFAULT_POLICIES
    train_objects: int | None = None
    test_objects: int | None = None


def run_generalize(
    protocol: GeneralizeProtocol,
    out: str | os.PathLike[str],
    spec: RunSpec | None = None,
    *,
    execution: Execution | None = None,
    executor: Executor | None = None,
    train_runs: dict[str, tuple[ExperimentConfig, Path]] | None = None,
) -> dict[str, Any]:
    """Run (or resume) the generalisation test ``protocol`` into ``out`` (see the module docstring)
    and return its summary (``generalize.json``). ``spec`` gives what the runs share: world,
    seeds (default 10), run seed, learning, realism (its experiment is made here). ``train_runs``
    (policy -> (experiment, folder)) take a policy's train run from a finished experiment of the
    same protocol instead (``reproduce``: Experiment 2's own learning sessions, whose trials are the
    train run's, seed for seed): its states are replayed from that folder's ``trials.csv``, no
    trial runs again."""
    pr = protocol
    execution = execution or Execution()
    spec = (spec or RunSpec(seeds=10)).check(execution)
    backend, seeds, run_seed, learning = spec.world, spec.seeds, spec.run_seed, spec.learning
    if pr.train_iterations < 1 or pr.test_iterations < 1:
        raise ConfigError(f"--train-iterations {pr.train_iterations}, --test-iterations {pr.test_iterations}: "
                          "each must be >= 1")
    given = list(pr.policies)
    if not given or any(not isinstance(p, str) or not p.strip() for p in given):
        raise ConfigError(f"--policies {','.join(map(str, given))!r}: give one or more policy names "
                          f"(e.g. {','.join(DEFAULT_POLICIES)})")
    twice = sorted({p for p in given if given.count(p) > 1})
    if twice:
        raise ConfigError(f"--policies: {', '.join(twice)} given twice")
    policies = list(dict.fromkeys([*given, BASELINE]))  # s5 is always the baseline
    for p in policies:
        make_policy(p)  # an unknown policy fails before any trial runs
    tr = resolve_set(pr.train, backend, pr.train_objects, "--train")
    te = resolve_set(pr.test, backend, pr.test_objects, "--test")
    _check_unseen(tr, te, pr.train, pr.test)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    base = EXPERIMENTS["2"].config  # Experiment 2's protocol: one session, random order
    train_cfg = replace(base, name="generalize-train", objects=tr.names, iterations=(pr.train_iterations,),
                        baseline_iterations=0)
    test_cfg = replace(base, name="generalize-test", objects=te.names, iterations=(pr.test_iterations,),
                       baseline_iterations=0)
    tseed = held_out_seed(run_seed)
    params: dict[str, Any] = {"train": pr.train, "test": pr.test, "train_objects": list(tr.names),
              "test_objects": list(te.names), "train_iterations": pr.train_iterations,
              "test_iterations": pr.test_iterations, "policies": policies, "seeds": seeds,
              "run_seed": run_seed, "test_seed": tseed, "backend": backend, "learning": asdict(learning)}
    if spec.realism is not None:
        params["realism"] = spec.realism.to_dict()
    for p, (cfg, folder) in (train_runs or {}).items():
        if cfg.objects != tr.names or cfg.iterations != (pr.train_iterations,) or cfg.policy != p:
            raise ConfigError(f"train run {folder} of {p}: its experiment ({cfg.policy} on {len(cfg.objects)} objects, "
                              f"iterations {cfg.iterations}) is not this train run's")
        params.setdefault("train_runs", {})[p] = str(folder)
    check_params(out, params)
    train_spec = spec.replace(objects=tuple(tr.refs), baseline=False)
    test_spec = spec.replace(objects=tuple(te.refs), baseline=False, run_seed=tseed)

    def run(s: RunSpec, folder: Path) -> RunResult:
        return run_experiment(s, folder, execution=execution, executor=executor, figures=False)

    arms: dict[str, Path] = {}
    ran = 0
    for p in policies:
        if p != BASELINE:
            if train_runs and p in train_runs:  # a finished experiment's learning sessions, replayed
                cfg, folder = train_runs[p]
                res = run(train_spec.replace(experiment=cfg, baseline=True), folder)
            else:
                res = run(train_spec.replace(experiment=replace(train_cfg, policy=p)), out / "train" / p)
            ran += res.trials
            states = {k: st for (k, kind, _), st in (res.states or {}).items() if kind == KIND_LEARN and st}
            if states:
                texts = {k: _state_text(st) for k, st in sorted(states.items())}
                for k, text in texts.items():
                    write_atomic(out / "train" / p / "policies" / f"seed{k}.json", text)
                for mode in MODES:
                    d = out / "test" / f"{p}-{mode}"
                    ran += run(test_spec.replace(experiment=replace(test_cfg, policy=p),
                                                 start_states=tuple(texts.items()), frozen=mode == "frozen"), d).trials
                    arms[f"{p} ({mode})"] = d
                continue
        d = out / "test" / p  # learns nothing: the test trials only
        ran += run(test_spec.replace(experiment=replace(test_cfg, policy=p)), d).trials
        arms[p] = d
    summary = summarize_generalize(arms, out, learning.success_grade, baseline=BASELINE,
                                   meta={"train": pr.train, "test": pr.test, "train_objects": len(tr.names),
                                         "test_objects": len(te.names), "train_iterations": pr.train_iterations,
                                         "test_iterations": pr.test_iterations, "seeds": seeds,
                                         "run_seed": run_seed, "backend": backend})
    summary["trials_run_now"] = ran
    return summary


def _per_seed(rows: Sequence[dict[str, Any]], success_grade: float) -> dict[str, list[float]]:
    by: dict[int, list[float]] = defaultdict(list)
    for r in rows:
        if r["kind"] == KIND_LEARN:
            by[r["seed_index"]].append(float(r["grade"]))
    seeds = sorted(by)
    return {"seed": [float(k) for k in seeds],
            "grade": [float(np.mean(by[k])) for k in seeds],
            "success": [float(100.0 * np.mean(np.asarray(by[k]) >= success_grade)) for k in seeds]}


def _curve(rows: Sequence[dict[str, Any]], success_grade: float) -> list[list[float]]:
    """Per seed, the success rate [%] of each test iteration."""
    by: dict[tuple[int, int], list[float]] = defaultdict(list)
    for r in rows:
        by[(r["seed_index"], r["iteration"])].append(float(r["grade"]) >= success_grade)
    seeds = sorted({k for k, _ in by})
    its = sorted({i for _, i in by})
    return [[100.0 * float(np.mean(by[(k, i)])) for i in its] for k in seeds]


def summarize_generalize(arms: dict[str, Path], out: Path, success_grade: float, *, baseline: str = BASELINE,
                         meta: dict[str, Any] | None = None) -> dict[str, Any]:
    """The table of the test runs in ``arms`` (label -> run folder) against ``baseline``'s:
    generalize.json/.md/.csv/.png in ``out``."""
    from grasp_cell.report.comparison import tests_against  # noqa: PLC0415

    rows = {a: read_trials(d / "trials.csv") for a, d in arms.items()}
    values = {a: _per_seed(r, success_grade) for a, r in rows.items()}
    ref = values[baseline]
    result: dict[str, Any] = {**(meta or {}), "success_grade": success_grade, "baseline": baseline, "arms": {}}
    for a, v in values.items():
        n = min(len(v["grade"]), len(ref["grade"]))
        entry: dict[str, Any] = {m: dict(zip(("mean", "ci95"), ci95(v[m]))) for m in ("grade", "success")}
        entry["seeds"] = len(v["grade"])
        if a != baseline and n:
            for m in ("grade", "success"):
                gain = np.asarray(v[m][:n]) - np.asarray(ref[m][:n])  # paired: same trials per seed
                entry[f"{m}_gain"] = dict(zip(("mean", "ci95"), ci95(gain)))
                entry[f"{m}_tests"] = tests_against(v[m], ref[m])
        result["arms"][a] = entry
    result["per_seed"] = values
    write_atomic(out / "generalize.json", json.dumps(result, indent=1) + "\n")
    write_atomic(out / "generalize.csv", csv_text(
        [["arm", "seed", "test_grade", "test_success_pct"],
         *([a, int(k), f"{g:.4f}", f"{s:.4f}"] for a, v in values.items()
           for k, g, s in zip(v["seed"], v["grade"], v["success"]))]))
    write_atomic(out / "generalize.md", generalize_markdown(result) + "\n")
    _plot(result, {a: _curve(r, success_grade) for a, r in rows.items()}, out / "generalize.png")
    return result


def generalize_markdown(result: dict[str, Any]) -> str:
    """The table and the tests against s5 as Markdown."""

    def cell(s: dict[str, float] | None) -> str:
        return "–" if s is None else f"{s['mean']:.1f} ± {s['ci95']:.1f}"

    from grasp_cell.report.comparison import stat_text  # noqa: PLC0415

    def p(t: dict[str, float] | None, key: str) -> str:
        return "–" if t is None else stat_text(t[key])

    head = (f"**Generalisation to new objects** ({result.get('backend', '')} backend): trained on "
            f"{result.get('train')} ({result.get('train_objects')} objects, {result.get('train_iterations')} "
            f"iterations), tested on {result.get('test')} ({result.get('test_objects')} unseen objects, "
            f"{result.get('test_iterations')} iterations), {result.get('seeds')} seed(s); the baseline "
            f"{result['baseline']} on the same test trials.")
    lines = [head, "",
             "| policy on the test set | grade | success % | success gain over s5 [points] | grade gain | "
             "Welch p (success) | Mann-Whitney p (success) | Welch p (grade) |",
             "|---|---|---|---|---|---|---|---|"]
    for a, e in result["arms"].items():
        st, gt = e.get("success_tests"), e.get("grade_tests")
        lines.append(f"| {a} | {cell(e['grade'])} | {cell(e['success'])} | {cell(e.get('success_gain'))} | "
                     f"{cell(e.get('grade_gain'))} | {p(st, 'welch_p')} | {p(st, 'mannwhitney_p')} | "
                     f"{p(gt, 'welch_p')} |")
    lines += ["", f"Mean ± 95 % CI over seeds (Student t) of each seed's test trials; gains are paired "
              f"(per seed, the same trials as {result['baseline']}); tests two-sided on the per-seed values. "
              f"Success: grade >= {result['success_grade']:g}. frozen: the memory learned on the train set, "
              "unchanged; learning: the same start, still learning on the test objects."]
    return "\n".join(lines)


def _plot(result: dict[str, Any], curves: dict[str, list[list[float]]], path: Path) -> Path:
    # constrained layout keeps the title inside the figure; the legend sits below the axes
    fig = Figure(figsize=(11, 4.8), layout="constrained")
    ax_bar, ax_it = fig.subplots(1, 2)
    labels = list(result["arms"])
    means = [result["arms"][a]["success"]["mean"] for a in labels]
    errs = [result["arms"][a]["success"]["ci95"] for a in labels]
    ax_bar.bar(range(len(labels)), means, yerr=errs, capsize=4,
               color=["0.6" if a == result["baseline"] else f"C{i}" for i, a in enumerate(labels)])
    ax_bar.set_xticks(range(len(labels)), labels, rotation=20, ha="right", fontsize=8)
    ax_bar.set_ylabel(f"test-set success (grade ≥ {result['success_grade']:g}) [%]")
    ax_bar.set_ylim(0, 105)
    ax_bar.grid(axis="y", alpha=0.3)
    for i, a in enumerate(labels):
        data = np.asarray(curves[a], float)
        if data.size == 0:
            continue
        x = np.arange(1, data.shape[1] + 1)
        mean = data.mean(axis=0)
        half = np.array([ci95(col)[1] for col in data.T])
        color = "0.4" if a == result["baseline"] else f"C{i}"
        ax_it.plot(x, mean, marker="o", ms=3, label=a, color=color)
        ax_it.fill_between(x, np.clip(mean - half, 0, 100), np.clip(mean + half, 0, 100), color=color, alpha=0.12)
    ax_it.set_xlabel("test iteration (every test object once)")
    integer_xticks(ax_it, range(1, 1 + max((len(c[0]) for c in curves.values() if c), default=1)))
    ax_it.set_ylabel("success [%]")
    ax_it.set_ylim(0, 105)
    ax_it.grid(alpha=0.3)
    handles, names = ax_it.get_legend_handles_labels()
    fig.legend(handles, names, loc="outside lower center", ncols=min(len(names), 5), fontsize=8)
    # a train set given as a list of names can be longer than the figure is wide: wrapped
    train = ", ".join(str(result.get("train")).split(","))
    title = f"trained on {train}, tested on {result.get('test')} (mean and 95% CI over {result.get('seeds')} seed(s))"
    fig.suptitle(textwrap.fill(title, 120), fontsize=10)
    return figure_png(fig, path, dpi=110)
