"""Running an experiment: sessions x iterations x objects, each trial observe / propose / act.

The engine is generic over a :class:`~grasp_cell.trial.World` (the MuJoCo cell, or the section 2
mechanical model) and over grasp policies (:mod:`grasp_cell.grasping.policies`, by name). The run
is planned as units (:mod:`.units`: one seed's session or baseline, each trial's seeds a function
of its coordinates) that an executor (:mod:`.executors`: the local pool by default, or Ray) runs;
the driver alone writes ``trials.csv``, and a run resumes from it by replaying its rows into the
policy (:meth:`~grasp_cell.trial.GraspPolicy.update`).

Outputs in the run folder: ``run.json`` (the parameters, checked on resume), ``trials.csv``
(:mod:`.results`), ``summary.json``, ``memory.json`` (seed 0, last session) and ``memories/``,
``table2.csv``/``.md``, ``grades.png`` and ``success_examples.png`` (:mod:`.summary`).
"""

from __future__ import annotations

import json
import os
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from grasp_cell._io import write_atomic
from grasp_cell.config import ExperimentConfig, LearningConfig
from grasp_cell.errors import ConfigError
from grasp_cell.experiments.executors import Executor
from grasp_cell.experiments.results import CsvSink, read_trials
from grasp_cell.experiments.spec import Execution, RunSpec
from grasp_cell.experiments.summary import KIND_LEARN, plot_figures, summarize, write_table2
from grasp_cell.experiments.units import PlanOrder, UnitJob, WorldFactory, plan_units
from grasp_cell.grasping.learner.memory import Memory
from grasp_cell.grasping.policies import make_policy
from grasp_cell.progress import progress_bar

__all__ = ["RunResult", "check_params", "realism_difference", "run_experiment"]


@dataclass(frozen=True)
class RunResult:
    """Where a run wrote its outputs, and its summary."""

    out: Path
    summary: dict[str, Any]
    trials: int  # trials run now (not replayed)
    #: each unit's final policy state, by (seed index, kind, session)
    states: dict[tuple[int, str, int], dict[str, Any] | None] | None = None


def _read_json(path: Path) -> Any:
    """A JSON file's data; None when it does not exist."""
    if not path.exists():
        return None
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise ConfigError(f"{path}: cannot read ({exc})") from None


def _write_json(path: Path, data: Any) -> None:
    write_atomic(path, json.dumps(data, indent=1) + "\n")


def realism_difference(old: dict[str, Any], params: dict[str, Any], source: Path
                       ) -> tuple[dict[str, Any], list[str]]:
    """Compare the realism profiles recorded in ``old`` and ``params`` by their parameters: a
    profile renamed or described anew is the same profile (``params`` then takes the recorded
    one, so the file is unchanged); otherwise ``["realism KEY: OLD -> NEW"]``, the first parameter
    that differs. Both records go through the profiles' validator."""
    a, b = old.get("realism"), params.get("realism")
    if a == b:
        return params, []
    if a is None or b is None:
        was = "clean" if a is None else a.get("name", "a profile")
        now = "clean" if b is None else b.get("name", "a profile")
        return params, [f"realism: {was} -> {now}"]
    from grasp_cell.cell.camera.realism import first_difference, profile_from_dict  # noqa: PLC0415 (cv2)

    recorded = profile_from_dict(a, f"{source} realism", a.get("name", "custom"))
    first = first_difference(recorded, profile_from_dict(b, "realism", b.get("name", "custom")))
    return ({**params, "realism": a}, []) if first is None else (params, [f"realism {first}"])


def check_params(out: Path, params: dict[str, Any], file_name: str = "run.json",
                 holds: str = "a run with other parameters") -> None:
    """Write ``file_name`` (run.json), or check that the run in ``out`` has the same parameters;
    ``holds`` names what a mismatch is in the error (e.g. "another sweep")."""
    params = json.loads(json.dumps(params))  # tuples -> lists, as read back
    run_file = out / file_name
    if run_file.exists():
        old = json.loads(run_file.read_text(encoding="utf-8"))
        if old != params:
            params, diff = realism_difference(old, params, run_file)
            diff += sorted(k for k in {*params, *old} if k != "realism" and old.get(k) != params.get(k))
            if diff:
                raise ConfigError(f"{run_file}: {out} holds {holds} ({', '.join(diff)}); use another --out")
    else:
        _write_json(run_file, params)


def _memories(states: dict[tuple[int, str, int], dict[str, Any] | None], policy: str,
              learning: LearningConfig) -> dict[tuple[int, int], Memory]:
    """The learning units' section 3.7 memories, for a policy that keeps one
    (:meth:`~grasp_cell.trial.GraspPolicy.memory_of` its final state)."""
    learner = make_policy(policy, learning_config=learning)
    out = {}
    for (k, kind, s), st in states.items():
        memory = None if kind != KIND_LEARN or st is None else learner.memory_of(st, f"seed {k} session {s}")
        if memory is not None:
            out[(k, s)] = memory
    return out


def run_experiment(
    spec: RunSpec,
    out: str | os.PathLike[str],
    *,
    execution: Execution | None = None,
    executor: Executor | None = None,
    factory: WorldFactory | None = None,
    figures: bool = True,
) -> RunResult:
    """Run (or resume) the run ``spec`` describes into ``out``; see the module docstring for the
    outputs.

    ``spec`` (:class:`~grasp_cell.experiments.spec.RunSpec`) is checked once and written to
    run.json: a resume with another spec is refused, and a changed object (its sha256, mass or
    scale, :mod:`.provenance`) too. ``execution`` says how the units run (by default here, in this
    process); ``executor`` an executor already entered (a Ray connection kept over several runs)
    instead of the one ``execution`` names; ``factory`` a world other than the spec's (a test's
    stand-in)."""
    from grasp_cell.experiments.provenance import check_objects, object_records  # noqa: PLC0415 (cell imports)

    execution = execution or Execution()
    spec = spec.check(execution)
    experiment = spec.experiment
    if experiment is None:
        raise ConfigError("run_experiment: the spec has no experiment (RunSpec.experiment)")
    for name in (experiment.policy, experiment.baseline_policy):
        make_policy(name)  # an unknown or broken policy fails before any trial runs
    learning = spec.learning
    executor = executor or execution.make_executor()
    factory = factory or spec.world_factory(execution)
    out = Path(out)
    records = object_records(experiment.objects, spec.objects)
    old = _read_json(out / "run.json")
    if old is not None and "objects" in old:
        check_objects(out / "run.json", old["objects"], records)
    out.mkdir(parents=True, exist_ok=True)
    # a run.json written before provenance was recorded resumes
    params = spec.params(records if old is None or "objects" in old else None)
    check_params(out, params)
    csv_path = out / "trials.csv"
    done_rows = read_trials(csv_path)
    units = plan_units(experiment, spec.seeds, spec.baseline)
    by_unit: dict[tuple[int, str, int], list[dict[str, Any]]] = defaultdict(list)
    for r in done_rows:
        by_unit[(r["seed_index"], r["kind"], r["session"])].append(r)
    starts = spec.start_by_seed()
    jobs = [UnitJob(u, experiment, spec.run_seed, learning, tuple(by_unit.get(u.key, ())),
                    starts.get(u.seed_index) if u.kind == KIND_LEARN else None, spec.frozen and u.kind == KIND_LEARN)
            for u in units]
    total = sum(u.iterations for u in units) * len(experiment.objects)
    sink = CsvSink(csv_path)
    # the policy in the label: a comparison runs the same experiment once per policy
    bar = progress_bar(total, f"{experiment.name} [{experiment.policy}]", initial=len(done_rows),
                       enabled=execution.progress)
    ran = 0

    # trials.csv in the plan's order whatever order the executor hands the rows in (the bytes of
    # one worker's run); the bar counts rows as they arrive, so it moves with the work
    ordered = PlanOrder(jobs, sink.write)

    def take(row: dict[str, Any]) -> None:
        nonlocal ran
        ordered.put(row)
        ran += 1
        bar.update(1)

    try:
        def expected() -> bool:
            return ran < total - len(done_rows)

        states = executor.run(jobs, factory, take, expected)
    finally:
        bar.close()
        sink.close()
    summary = _finish(out, experiment, spec.seeds, learning, states, figures)
    return RunResult(out=out, summary=summary, trials=ran, states=states)


def _finish(out: Path, experiment: ExperimentConfig, seeds: int, learning: LearningConfig,
            states: dict[tuple[int, str, int], dict[str, Any] | None], figures: bool) -> dict[str, Any]:
    """Write the memories, summary.json, Table 2 and the figures of a finished run."""
    rows = read_trials(out / "trials.csv")
    memories = _memories(states, experiment.policy, learning)
    for (k, s), mem in memories.items():
        mem.save(out / "memories" / f"seed{k}-session{s}.json")
    last = len(experiment.iterations) - 1
    finals = [memories[(k, last)] for k in range(seeds) if (k, last) in memories]
    if (0, last) in memories:
        memories[(0, last)].save(out / "memory.json")
    summary = summarize(rows, experiment, seeds, finals, learning)
    _write_json(out / "summary.json", summary)
    if finals:
        write_table2(finals, out)
    if figures:
        plot_figures(summary, experiment, out)
    return summary
