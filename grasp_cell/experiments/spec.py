"""A run as one value: what decides its results (:class:`RunSpec`) and, apart from it, how it runs
(:class:`Execution`), which never changes a result.

Every command builds one :class:`RunSpec` (from its arguments, or a user in Python) and checks it
once (:meth:`RunSpec.check`): the options that do not combine are data (:data:`EXCLUSIONS`), so
every command refuses a combination with the same one-line error. The spec writes the run's
``run.json`` (:meth:`RunSpec.params`), which a resume compares.

``Execution`` (executor, workers, Ray address, the compiled cells a worker keeps, progress bars)
is never recorded: a run's rows are the same bytes on any executor and any number of workers.
"""

from __future__ import annotations

import hashlib
import os
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass, field, replace
from typing import TYPE_CHECKING, Any

from grasp_cell.config import ENGINES, BatchConfig, ExperimentConfig, LearningConfig, WorkcellConfig
from grasp_cell.errors import ConfigError
from grasp_cell.experiments import EXECUTORS
from grasp_cell.experiments.registry import WORLDS

if TYPE_CHECKING:
    from grasp_cell.cell.camera.realism import RealismProfile
    from grasp_cell.cell.objects.sets import ObjectRef
    from grasp_cell.experiments.executors import Executor
    from grasp_cell.experiments.units import WorldFactory

__all__ = ["ENGINES", "EXCLUSIONS", "Exclusion", "Execution", "RunSpec", "available_cores"]

def available_cores() -> int:
    """The CPUs this process may run on (its affinity mask, not the machine's count)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


@dataclass(frozen=True)
class Execution:
    """How a run runs; nothing here changes a result.

    ``executor``: :data:`~grasp_cell.experiments.EXECUTORS` (``local``, ``ray``; ``lockstep`` is
    the warp engine's, chosen by :meth:`RunSpec.make_executor`); ``workers``: processes (local) or
    CPUs of a local Ray instance; ``address``: a Ray cluster to join;
    ``max_cells``: compiled cells a worker keeps (bounded memory on large object sets, cell only);
    ``progress``: progress bars on stderr."""

    executor: str = "local"
    workers: int = 1
    address: str | None = None
    max_cells: int | None = None
    progress: bool = True

    def make_executor(self) -> Executor:
        """The executor these settings name (a Ray connection is made when it is entered)."""
        from grasp_cell.experiments.executors import make_executor  # noqa: PLC0415 (executors import units)

        return make_executor(self.executor, workers=self.workers, address=self.address)


@dataclass(frozen=True)
class RunSpec:
    """Everything that decides a run's results.

    ``experiment``: the protocol (objects, sessions x iterations, baseline, policies; None for a
    command that makes its own experiments from the rest, such as ``generalize``);
    ``world``: :data:`~grasp_cell.experiments.registry.WORLDS` (``cell`` or ``mechanical``);
    ``objects``: how the cell loads the experiment's names (an object set's
    :class:`~grasp_cell.cell.objects.sets.ObjectRef` s; their provenance goes into run.json);
    ``realism``: the cameras' and lights' profile (None or ``clean``: the noiseless cell);
    ``cell``: the cell's physics (None: the MJCF's), named by ``variant`` in run.json;
    ``engine``: :data:`ENGINES`, with ``batch`` its worlds per call, device and renderer (warp only);
    ``seeds`` independent repetitions of the run seed ``run_seed``; ``learning`` the section 3.7
    parameters; ``baseline``: run the experiment's baseline units; ``start_states`` (seed index,
    a policy state as JSON text) start each seed's learning units from a learned state, which
    ``frozen`` keeps (generalisation tests)."""

    experiment: ExperimentConfig | None = None
    world: str = "cell"
    seeds: int = 1
    run_seed: int = 0
    learning: LearningConfig = field(default_factory=LearningConfig)
    baseline: bool = True
    objects: tuple[ObjectRef, ...] = ()
    realism: RealismProfile | None = None
    cell: WorkcellConfig | None = None
    variant: str = ""
    engine: str = "mujoco"
    batch: BatchConfig | None = None
    start_states: tuple[tuple[int, str], ...] | None = None
    frozen: bool = False

    def replace(self, **changes: Any) -> RunSpec:
        """A copy with ``changes`` (:func:`dataclasses.replace`)."""
        return replace(self, **changes)

    @property
    def backend(self) -> str:
        """The world as run.json names it: ``cell``, ``mechanical``, ``cell+warp``, a variant's
        physics in brackets (a sweep's grid point)."""
        return self.world + ("+warp" if self.engine == "warp" else "") + (f"[{self.variant}]" if self.variant else "")

    def check(self, execution: Execution | None = None) -> RunSpec:
        """Raise one :class:`~grasp_cell.errors.ConfigError` for a bad value or a combination of
        :data:`EXCLUSIONS`; return the spec with clean realism as None."""
        WORLDS[self.world]
        ENGINES[self.engine]
        execution = execution or Execution()
        EXECUTORS[execution.executor]
        if self.seeds < 1 or execution.workers < 1:
            raise ConfigError(f"--seeds {self.seeds} and --workers {execution.workers}: each must be >= 1")
        if self.run_seed < 0:
            raise ConfigError(f"--seed {self.run_seed}: numpy seeds are non-negative")
        if execution.max_cells is not None and execution.max_cells < 1:
            raise ConfigError(f"--max-cells {execution.max_cells}: must be >= 1")
        spec = self
        if self.realism is not None:
            from grasp_cell.cell.camera.realism import active  # noqa: PLC0415 (the cell's imports)

            spec = replace(self, realism=active(self.realism))
        for rule in EXCLUSIONS:
            if rule.applies(spec, execution):
                raise ConfigError(f"{rule.first} with {rule.second}: {rule.why}")
        if spec.batch is not None:
            spec.batch.check()
        return spec

    def params(self, objects: list[dict[str, Any]] | None = None) -> dict[str, Any]:
        """The run.json a run of this spec writes (``objects``: the objects' provenance records,
        :func:`~grasp_cell.experiments.provenance.object_records`)."""
        if self.experiment is None:
            raise ConfigError("a run needs an experiment (RunSpec.experiment)")
        params: dict[str, Any] = {"experiment": asdict(self.experiment), "seeds": self.seeds,
                                  "run_seed": self.run_seed, "baseline": self.baseline,
                                  "backend": self.backend, "learning": asdict(self.learning)}
        if self.start_states is not None or self.frozen:
            params["start"] = {"frozen": self.frozen, "states_sha256": {
                str(k): hashlib.sha256(v.encode()).hexdigest() for k, v in sorted(self.start_states or ())}}
        if objects is not None:
            params["objects"] = objects
        if self.realism is not None:
            params["realism"] = self.realism.to_dict()
        if self.engine == "warp" and self.batch is not None:
            params["batch"] = {"device": self.batch.device, "renderer": self.batch.renderer}
        return params

    def world_factory(self, execution: Execution | None = None) -> WorldFactory:
        """The picklable factory of this spec's world (a worker process calls it once)."""
        from grasp_cell.experiments.worlds import world_factory  # noqa: PLC0415 (the cell's imports)

        max_cells = None if execution is None else execution.max_cells
        return world_factory(self.world, self.objects, max_cells=max_cells, cell_config=self.cell,
                             realism=self.realism,
                             batch=(self.batch or BatchConfig()) if self.engine == "warp" else None)

    def make_executor(self, execution: Execution | None = None) -> Executor:
        """Where this run's units run: the lock-step executor on the warp engine (``batch.worlds``
        units side by side), else the one ``execution`` names."""
        execution = execution or Execution()
        if self.engine == "warp":
            from grasp_cell.experiments.executors import make_executor  # noqa: PLC0415

            return make_executor("lockstep", workers=(self.batch or BatchConfig()).worlds)
        return execution.make_executor()

    def start_by_seed(self) -> Mapping[int, str]:
        """``start_states`` as a mapping by seed index."""
        return dict(self.start_states or ())


@dataclass(frozen=True)
class Exclusion:
    """Two settings that do not combine: ``first`` and ``second`` as the CLI writes them,
    ``why`` the reason, ``applies`` whether a spec and its execution hold both."""

    first: str
    second: str
    why: str
    applies: Callable[[RunSpec, Execution], bool]


def _warp(s: RunSpec) -> bool:
    return s.engine == "warp"


def _mechanical(s: RunSpec) -> bool:
    return s.world == "mechanical"


#: Every combination of settings that is refused, in the order they are checked. A command that
#: cannot take a setting at all (a flag it lacks) never builds a spec with it.
EXCLUSIONS: tuple[Exclusion, ...] = (
    Exclusion("--engine warp", "--backend mechanical", "the warp engine runs the cell; use --backend cell",
              lambda s, e: _warp(s) and _mechanical(s)),
    Exclusion("--engine warp", "--realism", "the warp engine renders the clean cell only; use --engine mujoco",
              lambda s, e: _warp(s) and s.realism is not None),
    Exclusion("--engine warp", "--max-cells", "the warp engine keeps one batch per object",
              lambda s, e: _warp(s) and e.max_cells is not None),
    Exclusion("--engine warp", "--workers / --executor ray",
              "the warp engine batches the units in one process; use --worlds",
              lambda s, e: _warp(s) and (e.workers != 1 or e.executor not in ("local", "lockstep"))),
    Exclusion("--executor lockstep", "--engine mujoco", "lock-step units need a batch world; add --engine warp",
              lambda s, e: e.executor == "lockstep" and not _warp(s)),
    Exclusion("--engine mujoco", "--worlds / --device / --renderer", "they set the warp engine; add --engine warp",
              lambda s, e: not _warp(s) and s.batch is not None),
    Exclusion("--backend mechanical", "--realism", "the mechanical model has no cameras; use --backend cell",
              lambda s, e: _mechanical(s) and s.realism is not None),
    Exclusion("--backend mechanical", "--max-cells", "the mechanical model has no cells; use --backend cell",
              lambda s, e: _mechanical(s) and e.max_cells is not None),
    Exclusion("--backend mechanical", "the cell's physics (gripper, friction, solver)",
              "the mechanical model has no cell; use --backend cell",
              lambda s, e: _mechanical(s) and s.cell is not None),
    Exclusion("--executor local", "--address", "a cluster address is for --executor ray",
              lambda s, e: e.executor == "local" and e.address is not None),
)
