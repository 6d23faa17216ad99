"""Running an experiment: sessions x iterations x objects, each trial observe / propose / act.

The engine is generic over a :class:`~grasp_cell.trial.World` (the MuJoCo cell, or the section 2
mechanical model) and over grasp policies (:mod:`grasp_cell.grasping.policies`, by name). A run
is split into independent *units* (one seed's session, or one seed's baseline); each unit starts
from a fresh policy, and every trial draws from its own generators, derived from (run seed, seed
index, unit, iteration, object) with :class:`numpy.random.SeedSequence`. So the results depend
neither on the number of workers nor on the order units run in, and a run resumes from
``trials.csv`` by replaying its rows into the policy (:meth:`GraspPolicy.update` with no
observation).

Outputs in the run folder: ``run.json`` (the parameters, checked on resume), ``trials.csv``
(:mod:`.results`), ``summary.json``, ``memory.json`` (seed 0, last session) and ``memories/``,
``table2.csv``/``.md``, ``grades.png`` and ``success_examples.png`` (:mod:`.summary`).
"""

from __future__ import annotations

import atexit
import hashlib
import json
import multiprocessing
import os
import queue as queue_mod
import tempfile
from collections import defaultdict
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from grasp_cell._io import write_atomic
from grasp_cell.config import ExperimentConfig, LearningConfig
from grasp_cell.errors import ConfigError
from grasp_cell.experiments.results import CsvSink, read_trials
from grasp_cell.experiments.summary import KIND_BASELINE, KIND_LEARN, plot_figures, summarize, write_table2
from grasp_cell.grasping.policies import GraspPolicy, PaperLearner, make_policy, outcome_values
from grasp_cell.learning import MEMORY_FORMAT, Memory
from grasp_cell.progress import progress_bar
from grasp_cell.trial import GraspProposal, TrialRecord, World, run_trial

if TYPE_CHECKING:  # executors imports this module
    from grasp_cell.experiments.executors import Executor

__all__ = ["RunResult", "Unit", "UnitJob", "WorldFactory", "close_world", "object_order", "plan_units",
           "replay", "replay_policy", "run_experiment", "run_jobs_locally", "run_unit", "state_examples", "trial_seed",
           "FrozenPolicy"]

_KIND_CODE = {KIND_LEARN: 0, KIND_BASELINE: 1}
_ORDER_KEY = 1_000_000  # spawn-key slot of the per-iteration object order (never an object index)

#: A picklable zero-argument callable that builds a world in a worker process.
WorldFactory = Callable[[], World]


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


@dataclass(frozen=True)
class UnitJob:
    """Everything a worker needs to run (or finish) one unit."""

    unit: Unit
    experiment: ExperimentConfig
    run_seed: int
    learning: LearningConfig
    done: tuple[dict[str, Any], ...]  # this unit's rows already in trials.csv
    #: the policy's state to start from (what its save() wrote, as text; None: a fresh policy)
    start_state: str | None = None
    #: the policy does not learn (its memory frozen at start_state): generalisation tests
    frozen: bool = False

    @property
    def policy_name(self) -> str:
        """The policy this unit runs: the experiment's learner or its baseline."""
        return self.experiment.policy if self.unit.kind == KIND_LEARN else self.experiment.baseline_policy


def _row_trial(row: dict[str, Any]) -> tuple[GraspProposal, TrialRecord]:
    """A logged trial as the proposal and record its policy was told about."""
    proposal = GraspProposal(path=row["path"], f1=row["f1"], f2=row["f2_rad"],
                             matched_id=row["matched_example"], match_box=row["match_box"],
                             source_id=row["source_example"])
    record = TrialRecord(object=row["object"], seed=row["trial_seed"], grade=row["grade"],
                         reason=row["reason"], path=row["path"], f1=row["f1"], f2=row["f2_rad"],
                         a1=row["a1_rad"], a2=row["a2_rad"], d9=row["d9"])
    return proposal, record


def replay_policy(policy: GraspPolicy, rows: Sequence[dict[str, Any]],
                  observe: Callable[[dict[str, Any]], Any] | None = None) -> GraspPolicy:
    """Tell ``policy`` the logged trials (in trial order), checking each row replays.

    ``observe(row)`` gives the trial's observation again (from its seed) for policies that learn
    from what they saw (``replay_needs_observation``, e.g. recognition); others get None."""
    for r in rows:
        learned = policy.update(None if observe is None else observe(r), *_row_trial(r))
        if learned.get("n_examples", 0) != r["n_examples"]:
            raise ConfigError(
                f"trials.csv: row (seed {r['seed_index']}, session {r['session']}, iteration "
                f"{r['iteration']}, {r['object']}) does not replay: n_examples "
                f"{r['n_examples']} != {learned.get('n_examples', 0)} (different learning config?)")
    return policy


def replay(rows: Sequence[dict[str, Any]], learning: LearningConfig) -> Memory:
    """The paper's learner's memory rebuilt from a unit's trials.csv rows."""
    learner = replay_policy(PaperLearner(learning), rows)
    assert isinstance(learner, PaperLearner)
    return learner.memory


def _trial_rows(job: UnitJob) -> Iterator[tuple[int, int, int, int]]:
    """(iteration, position, object index, trial seed) of every trial of the unit, in order."""
    u = job.unit
    for it in range(u.iterations):
        order = object_order(job.experiment, job.run_seed, u.seed_index, u.kind, u.session, it)
        for pos, oi in enumerate(order):
            yield it, pos, oi, trial_seed(job.run_seed, u.seed_index, u.kind, u.session, it, oi)


def _row(job: UnitJob, it: int, pos: int, oi: int, seed: int, proposal: GraspProposal,
         record: TrialRecord, learned: dict[str, Any]) -> dict[str, Any]:
    u = job.unit
    a1, a2, d9, f1, f2 = outcome_values(proposal, record)
    return {
        "seed_index": u.seed_index, "kind": u.kind, "session": u.session, "iteration": it,
        "position": pos, "object": job.experiment.objects[oi], "grade": float(record.grade),
        "path": proposal.path, "matched_example": proposal.matched_id,
        "match_box": None if proposal.match_box is None else float(proposal.match_box),
        "source_example": proposal.source_id, "stored_example": learned.get("stored_example"),
        "removed_example": learned.get("removed_example"), "a1_rad": a1, "a2_rad": a2, "d9": d9,
        "f1": f1, "f2_rad": f2, "n_examples": learned.get("n_examples", 0), "trial_seed": seed,
        "reason": record.reason,
    }


class FrozenPolicy(GraspPolicy):
    """A policy whose memory does not change: it proposes as ``inner`` does and learns nothing;
    ``n_examples`` (what it started with) goes to the trial log."""

    def __init__(self, inner: GraspPolicy, n_examples: int) -> None:
        self.inner, self.n_examples = inner, int(n_examples)
        self.name = f"{inner.name} (frozen)"

    def propose(self, obs: Any, rng: np.random.Generator) -> GraspProposal:
        return self.inner.propose(obs, rng)

    def update(self, obs: Any, proposal: GraspProposal, record: TrialRecord) -> dict[str, Any]:
        return {"n_examples": self.n_examples}

    def state(self) -> dict[str, Any] | None:
        return self.inner.state()


def state_examples(state: dict[str, Any] | None) -> int:
    """Stored examples of a learner's state (the paper's memory, or the designed policy's
    per-object memories); 0 for anything else."""
    if not isinstance(state, dict):
        return 0
    if isinstance(state.get("examples"), list):
        return len(state["examples"])
    return sum(len(o.get("memory", {}).get("examples", [])) for o in state.get("objects", [])
               if isinstance(o, dict))


def _start_policy(job: UnitJob) -> GraspPolicy:
    """The unit's fresh policy, loaded from ``job.start_state`` through its own load()."""
    policy = make_policy(job.policy_name, learning_config=job.learning)
    if job.start_state is not None:
        # a file in the worker's own temp folder: the state travels in the job (Ray workers may
        # not see the driver's disk) and goes in through the policy's load(), as a user's would
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / "state.json"
            path.write_text(job.start_state, encoding="utf-8")
            policy.load(path)
    if job.frozen:
        policy = FrozenPolicy(policy, state_examples(json.loads(job.start_state or "null")))
    return policy


def run_unit(job: UnitJob, world: World, sink: Callable[[dict[str, Any]], None]) -> dict[str, Any] | None:
    """Replay the unit's finished rows into a fresh policy, run the rest (each row goes to
    ``sink`` as it ends) and return the policy's final state."""
    u = job.unit
    done = sorted(job.done, key=lambda r: (r["iteration"], r["position"]))
    schedule = list(_trial_rows(job))
    if [(r["iteration"], r["position"]) for r in done] != [t[:2] for t in schedule[:len(done)]]:
        # Rows are written in trial order, so a gap means the file was edited or mixed up.
        raise ConfigError(f"trials.csv: seed {u.seed_index} {u.kind} session {u.session}: the "
                          "finished trials are not the first ones of the unit; cannot resume")
    policy = _start_policy(job)
    observe = ((lambda r: world.observe(r["object"], np.random.default_rng(r["trial_seed"])))
               if getattr(policy, "replay_needs_observation", False) else None)
    policy = replay_policy(policy, done, observe)
    for it, pos, oi, seed in schedule[len(done):]:
        # placement and the policy's draws come from two streams of the trial's seed
        result = run_trial(world, job.experiment.objects[oi], policy, np.random.default_rng(seed),
                           policy_rng=np.random.default_rng((seed, 1)))
        sink(_row(job, it, pos, oi, seed, result.proposal, result.record, result.learned))
    return policy.state()


# ---- worker processes ---------------------------------------------------------------------------

_WORKER: dict[str, Any] = {}


def close_world(world: Any) -> None:
    """Close a world that holds resources (the cell's renderers); others have no close()."""
    close = getattr(world, "close", None)
    if callable(close):
        close()


def _worker_init(factory: WorldFactory, rows: Any) -> None:
    _WORKER["factory"], _WORKER["queue"], _WORKER["world"] = factory, rows, None
    # the worker's world lives as long as the process: close its renderers when it exits
    atexit.register(lambda: close_world(_WORKER["world"]))


def _worker_run(job: UnitJob) -> tuple[tuple[int, str, int], dict[str, Any] | None]:
    if _WORKER["world"] is None:  # one world (one set of renderers) per worker process
        _WORKER["world"] = _WORKER["factory"]()
    state = run_unit(job, _WORKER["world"], _WORKER["queue"].put)
    return job.unit.key, state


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


# ---- the run ------------------------------------------------------------------------------------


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


def check_params(out: Path, params: dict[str, Any], file_name: str = "run.json",
                 holds: str = "a run with other parameters") -> None:
    """Write ``file_name`` (run.json), or check that the run in ``out`` has the same parameters;
    ``holds`` names what a mismatch is in the error (e.g. "another sweep")."""
    params = json.loads(json.dumps(params))  # tuples -> lists, as read back
    run_file = out / file_name
    if run_file.exists():
        old = json.loads(run_file.read_text(encoding="utf-8"))
        if old != params:
            diff = sorted(k for k in params if old.get(k) != params[k])
            raise ConfigError(f"{run_file}: {out} holds {holds} ({', '.join(diff)}); use another --out")
    else:
        _write_json(run_file, params)


def run_jobs_locally(jobs: list[UnitJob], factory: WorldFactory, workers: int,
                     take: Callable[[dict[str, Any]], None], expected: Callable[[], bool]
                     ) -> dict[tuple[int, str, int], dict[str, Any] | None]:
    """Every job's final policy state; rows go to ``take`` as trials end, in any order."""
    states: dict[tuple[int, str, int], dict[str, Any] | None] = {}
    if workers == 1:
        world = factory()
        try:
            for job in jobs:
                states[job.unit.key] = run_unit(job, world, take)
        finally:
            close_world(world)
        return states
    ctx = multiprocessing.get_context("spawn")  # a forked renderer hangs (shared notes)
    rows_q = ctx.Queue()
    # Longest units first so the last worker is not left with a long tail.
    ordered = sorted(jobs, key=lambda j: -(j.unit.iterations - len(j.done)))
    pool = ProcessPoolExecutor(max_workers=min(workers, len(jobs)), mp_context=ctx,
                               initializer=_worker_init, initargs=(factory, rows_q))
    try:
        pending = {pool.submit(_worker_run, j) for j in ordered}
        while pending:
            _drain(rows_q, take, timeout=0.2)
            finished, pending = wait(pending, timeout=0, return_when=FIRST_COMPLETED)
            for fut in finished:
                key, state = fut.result()
                states[key] = state
        # Rows put just before a worker returned may still be in the pipe.
        while expected():
            if not _drain(rows_q, take, timeout=5.0):
                break
    finally:
        # On an error or Ctrl-C do not wait for the queued units: resume redoes them.
        pool.shutdown(wait=True, cancel_futures=True)
    return states


def _memories(states: dict[tuple[int, str, int], dict[str, Any] | None]) -> dict[tuple[int, int], Memory]:
    """The learning units' memories (for policies whose state is the paper's memory)."""
    return {(k, s): Memory.from_dict(st) for (k, kind, s), st in states.items()
            if kind == KIND_LEARN and isinstance(st, dict) and st.get("format") == MEMORY_FORMAT}


def run_experiment(
    experiment: ExperimentConfig,
    world_factory: WorldFactory,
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
    executor: Executor | None = None,
    objects: Sequence[Any] = (),
    start_states: dict[int, str] | None = None,
    frozen: bool = False,
) -> RunResult:
    """Run (or resume) an experiment into ``out``; see the module docstring for the outputs.

    ``executor`` (:mod:`.executors`) runs the units; None: the local pool of ``workers``.
    ``objects`` (:class:`~grasp_cell.cell.object_sets.ObjectRef`) say how the world loads the
    experiment's names: run.json records every object's source, sha256, mass and scale
    (:mod:`.provenance`) and a resume with a changed object is refused. ``start_states`` (by seed
    index: a policy state file's text) start each seed's learning units from a learned state;
    ``frozen`` keeps it (the policy learns nothing)."""
    from grasp_cell.experiments.provenance import check_objects, object_records  # noqa: PLC0415 (cell imports)

    if seeds < 1 or workers < 1:
        raise ConfigError(f"seeds ({seeds}) and workers ({workers}) must be >= 1")
    for name in (experiment.policy, experiment.baseline_policy):
        make_policy(name)  # an unknown or broken policy fails before any trial runs
    learning = learning or LearningConfig()
    out = Path(out)
    records = object_records(experiment.objects, objects)
    old = _read_json(out / "run.json")
    if old is not None and "objects" in old:
        check_objects(out / "run.json", old["objects"], records)
    out.mkdir(parents=True, exist_ok=True)
    params: dict[str, Any] = {"experiment": asdict(experiment), "seeds": seeds, "run_seed": run_seed,
                              "baseline": baseline, "backend": backend_name, "learning": asdict(learning)}
    if start_states is not None or frozen:
        params["start"] = {"frozen": frozen, "states_sha256": {
            str(k): hashlib.sha256(v.encode()).hexdigest() for k, v in sorted((start_states or {}).items())}}
    if old is None or "objects" in old:  # a run.json written before provenance was recorded resumes
        params["objects"] = records
    check_params(out, params)
    csv_path = out / "trials.csv"
    done_rows = read_trials(csv_path)
    units = plan_units(experiment, seeds, baseline)
    by_unit: dict[tuple[int, str, int], list[dict[str, Any]]] = defaultdict(list)
    for r in done_rows:
        by_unit[(r["seed_index"], r["kind"], r["session"])].append(r)
    starts = start_states or {}
    jobs = [UnitJob(u, experiment, run_seed, learning, tuple(by_unit.get(u.key, ())),
                    starts.get(u.seed_index) if u.kind == KIND_LEARN else None, frozen and u.kind == KIND_LEARN)
            for u in units]
    total = sum(u.iterations for u in units) * len(experiment.objects)
    sink = CsvSink(csv_path)
    bar = progress_bar(total, experiment.name, initial=len(done_rows), enabled=progress)
    ran = 0

    def take(row: dict[str, Any]) -> None:
        nonlocal ran
        sink.write(row)
        ran += 1
        bar.update(1)

    try:
        def expected() -> bool:
            return ran < total - len(done_rows)

        states = (run_jobs_locally(jobs, world_factory, workers, take, expected) if executor is None
                  else executor.run(jobs, world_factory, take, expected))
    finally:
        bar.close()
        sink.close()
    summary = _finish(out, experiment, seeds, learning, states, figures)
    return RunResult(out=out, summary=summary, trials=ran, states=states)


def _finish(out: Path, experiment: ExperimentConfig, seeds: int, learning: LearningConfig,
            states: dict[tuple[int, str, int], dict[str, Any] | None], figures: bool) -> dict[str, Any]:
    """Write the memories, summary.json, Table 2 and the figures of a finished run."""
    rows = read_trials(out / "trials.csv")
    memories = _memories(states)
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
