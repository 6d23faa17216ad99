"""Units of work of an experiment: what one worker runs, and the seeds of every trial.

A run is split into independent *units* (:class:`Unit`: one seed's session, or one seed's
baseline); each unit starts from a fresh policy, and every trial draws from its own generators,
derived from (run seed, seed index, unit, iteration, object) with
:class:`numpy.random.SeedSequence` (:func:`trial_seed`, :func:`object_order`). So the results
depend neither on the executor, the number of workers nor the order units run in. A
:class:`UnitJob` carries everything a worker needs; :func:`run_unit` replays the unit's rows
already in ``trials.csv`` into the policy and runs the rest. A worker process keeps one world
(:func:`process_world`) for the units it runs.
"""

from __future__ import annotations

import atexit
import json
from collections.abc import Callable, Hashable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from grasp_cell.config import ExperimentConfig, LearningConfig
from grasp_cell.errors import ConfigError
from grasp_cell.experiments.summary import KIND_BASELINE, KIND_LEARN
from grasp_cell.grasping.learner.memory import Memory
from grasp_cell.grasping.policies import GraspPolicy, PaperLearner, make_policy, outcome_values
from grasp_cell.trial import REPLAY_OBSERVATIONS, GraspProposal, Learned, TrialRecord, World, run_trial

__all__ = ["InPlanOrder", "PlanOrder", "Unit", "UnitJob", "WorldFactory", "close_world", "longest_first", "map_here",
           "object_order", "plan_units", "process_world", "release_process_world", "replay", "replay_policy",
           "run_unit", "trial_seed"]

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
    def trials_left(self) -> int:
        """The trials this job still runs: the unit's iterations x objects, less those done."""
        return self.unit.iterations * len(self.experiment.objects) - len(self.done)

    @property
    def policy_name(self) -> str:
        """The policy this unit runs: the experiment's learner or its baseline."""
        return self.experiment.policy if self.unit.kind == KIND_LEARN else self.experiment.baseline_policy


def longest_first(jobs: Sequence[UnitJob]) -> list[UnitJob]:
    """``jobs`` in the order to hand them to workers: most trials left first, ties in the plan's
    order (a stable sort). A pool that takes a long unit last runs it alone at the end; taken
    first, the short ones fill in beside it. The order units run in changes no result (each
    trial's seeds are its coordinates'), and the rows are still written in the plan's order
    (:class:`PlanOrder`)."""
    return sorted(jobs, key=lambda j: -j.trials_left)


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
    from what they saw (``replay = "observations"``, e.g. recognition); others get None."""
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
         record: TrialRecord, learned: Learned) -> dict[str, Any]:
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


def _start_policy(job: UnitJob) -> GraspPolicy:
    """The unit's fresh policy, from ``job.start_state`` (a state's JSON text, as its save()
    writes it: it travels in the job, since Ray workers may not see the driver's disk), frozen
    where the job says so."""
    policy = make_policy(job.policy_name, learning_config=job.learning)
    if job.start_state is not None:
        try:
            state = json.loads(job.start_state)
        except ValueError as exc:
            raise ConfigError(f"{job.policy_name}: the start state is not JSON ({exc})") from None
        if not isinstance(state, dict):
            raise ConfigError(f"{job.policy_name}: the start state is not a JSON object")
        policy.set_state(state, f"start state of seed {job.unit.seed_index}")
    return policy.frozen() if job.frozen else policy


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
               if policy.replay == REPLAY_OBSERVATIONS else None)
    policy = replay_policy(policy, done, observe)
    for it, pos, oi, seed in schedule[len(done):]:
        # placement and the policy's draws come from two streams of the trial's seed
        result = run_trial(world, job.experiment.objects[oi], policy, np.random.default_rng(seed),
                           policy_rng=np.random.default_rng((seed, 1)))
        sink(_row(job, it, pos, oi, seed, result.proposal, result.record, result.learned))
    return policy.state()


# ---- rows in the plan's order, items in this process ---------------------------------------------


class InPlanOrder:
    """Rows to ``take`` in the plan's order, whatever order its parts finish in: ``parts`` are
    (key, rows expected) in plan order, ``part_of(row)`` a row's key. The first unfinished part's
    rows go at once, a later part's when every part planned before it is done (all its rows
    arrived). So a run's CSV has the bytes of one worker's run on every executor; rows held at an
    interrupt are lost, and the resume reruns them."""

    def __init__(self, parts: Sequence[tuple[Hashable, int]], part_of: Callable[[dict[str, Any]], Hashable],
                 take: Callable[[dict[str, Any]], None]) -> None:
        self.take, self.part_of = take, part_of
        self.order = [k for k, _ in parts]
        self.left = dict(parts)
        self.held: dict[Hashable, list[dict[str, Any]]] = {k: [] for k in self.order}
        self.head = 0

    def put(self, row: dict[str, Any]) -> None:
        """Hold ``row`` (of its part), then release what the plan's order allows."""
        key = self.part_of(row)
        self.held[key].append(row)
        self.left[key] -= 1
        self.flush()

    def flush(self) -> None:
        """Release the head part's rows, and move on past every finished part."""
        while self.head < len(self.order):
            key = self.order[self.head]
            for row in self.held[key]:
                self.take(row)
            self.held[key].clear()
            if self.left[key] > 0:
                return
            self.head += 1


class PlanOrder(InPlanOrder):
    """:class:`InPlanOrder` over experiment units: a unit's rows are its trials still to run, a
    row's unit its (seed index, kind, session)."""

    def __init__(self, jobs: Sequence[UnitJob], take: Callable[[dict[str, Any]], None]) -> None:
        super().__init__([(j.unit.key, j.trials_left) for j in jobs],
                         lambda row: (row["seed_index"], row["kind"], row["session"]), take)


def map_here(fn: Callable[[Any], list[dict[str, Any]]], items: Sequence[Any],
             take: Callable[[dict[str, Any]], None], cleanup: Callable[[], None] | None = None) -> None:
    """:meth:`Executor.map` in this process: ``fn`` over ``items`` in order, every row to
    ``take``, then ``cleanup`` (also after an error)."""
    try:
        for item in items:
            for row in fn(item):
                take(row)
    finally:
        if cleanup is not None:
            cleanup()


# ---- the world of a worker process --------------------------------------------------------------

#: the world this process keeps for the units it runs: {"key": ..., "world": ...}
_PROCESS_WORLD: dict[str, Any] = {}


def close_world(world: World | None) -> None:
    """Close a world (:meth:`~grasp_cell.trial.World.close`: the cell's renderers); None: nothing."""
    if world is not None:
        world.close()


def process_world(key: Any, factory: Callable[[], Any]) -> Any:
    """This process's world for ``key`` (a run's token, a configuration), built by ``factory``
    on first use. A world of another key is closed first (one set of renderers and compiled
    cells per worker process); the last one is closed when the process exits."""
    if _PROCESS_WORLD and _PROCESS_WORLD["key"] == key:
        return _PROCESS_WORLD["world"]
    if _PROCESS_WORLD:
        close_world(_PROCESS_WORLD.pop("world"))
    else:  # first world of this process: close its renderers when it exits
        atexit.register(lambda: close_world(_PROCESS_WORLD.get("world")))
    _PROCESS_WORLD["key"], _PROCESS_WORLD["world"] = key, factory()
    return _PROCESS_WORLD["world"]


def release_process_world() -> None:
    """Close this process's world now (a run in the driver's own process is over)."""
    if _PROCESS_WORLD:
        close_world(_PROCESS_WORLD.pop("world"))
        _PROCESS_WORLD.clear()
