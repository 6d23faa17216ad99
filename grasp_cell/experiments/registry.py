"""The registry of experiments: each one declarative entry.

An entry names its objects (cell objects, and the section 2 cones that stand in for them on the
mechanical model), its sessions x iterations, its baseline and the policies for learning and
baseline, what the paper says about it and its quick sizes for ``reproduce --quick``. The CLI
(``grasp-cell experiment KEY``), ``reproduce``, the report and ``scripts/`` read this registry:
adding an experiment is adding one entry to :data:`EXPERIMENTS`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

from grasp_cell.config import ExperimentConfig, ExperimentSizes
from grasp_cell.errors import ConfigError
from grasp_cell.registry import Registry
from grasp_cell.sets import OBJECT_SETS

__all__ = ["EXPERIMENTS", "WORLDS", "ExperimentEntry", "experiment_config", "get_entry"]

#: Where an experiment's trials run (:func:`grasp_cell.experiments.worlds.world_factory`).
WORLDS: Registry[str] = Registry("--backend", {
    "cell": "the MuJoCo workcell",
    "mechanical": "the Appendix A model on the section 2 cones",
})


@dataclass(frozen=True)
class ExperimentEntry:
    """One experiment of the registry."""

    key: str  # `grasp-cell experiment KEY`
    config: ExperimentConfig  # on the cell's objects
    model_objects: tuple[str, ...]  # the section 2 cones in place of the objects, same order
    help: str  # one line for --help
    section: str = ""  # the paper's section ("4.1"); "" for experiments beyond the paper
    figures: tuple[int, ...] = ()  # the paper's figures of its curves (grades, success/examples)
    paper: str = ""  # what the paper says, quoted beside our numbers in the report
    table2: bool = False  # the report shows its learned ranges as the paper's Table 2
    reproduce: bool = True  # `grasp-cell reproduce` runs it
    quick: ExperimentSizes = ExperimentSizes()  # sizes for `reproduce --quick`


EXPERIMENTS: Registry[ExperimentEntry] = Registry("experiment", {
    "1": ExperimentEntry(
        key="1",
        config=ExperimentConfig(name="experiment1", objects=("o5", "o3", "o4", "o1", "o2"),  # section 4.1's order
                                iterations=(20, 20, 25), baseline_iterations=10, random_order=False),
        model_objects=("cone04", "cone02", "cone03", "cone00", "cone01"),  # o_k -> cone k-1
        help="five generalized cones o5, o3, o4, o1, o2; 3 sessions (Figures 13, 14)",
        section="4.1", figures=(13, 14),
        paper=("Figures 13/14: \"The average (minimal) grades increased as the system gained "
               "experience\"; the third session needed more trials \"to stabilize on a high level of "
               "performance\". Baseline: 10 heuristic-only iterations (50 trials)."),
        quick=ExperimentSizes(iterations=(6,), baseline=3),
    ),
    "2": ExperimentEntry(
        key="2",
        config=ExperimentConfig(
            name="experiment2",
            objects=OBJECT_SETS["experiment2"],
            iterations=(15,), baseline_iterations=5, random_order=True),
        model_objects=tuple(f"cone{i:02d}" for i in range(15)),
        help="15 objects in random order; 1 session (Figures 17, 18, Table 2)",
        section="4.2", figures=(17, 18), table2=True,
        paper=("Figures 17/18: \"The average (minimal) grade increased as the system gained "
               "experience\"; \"the number of new examples added decreased as the system gained more "
               "experience\"; 52 stored examples after 199 successful trials. The baseline is high "
               "\"because many of the target objects in experiment 2 were light\". Baseline: 5 "
               "heuristic-only iterations (75 trials)."),
        # a cone, the heavy stone, the cup, the light soda can, the ball and the hammer keep the
        # mix of easy and hard objects; 6 iterations are the fewest that show examples level off
        quick=ExperimentSizes(iterations=(6,), baseline=2, objects=(0, 5, 8, 9, 10, 13)),
    ),
})


def get_entry(key: str) -> ExperimentEntry:
    """The registry entry ``key``, or ConfigError listing the keys."""
    return EXPERIMENTS[key]


def _iterations(base: tuple[int, ...], sessions: int | None, iterations: Sequence[int] | None) -> tuple[int, ...]:
    if sessions is not None and sessions < 1:
        raise ConfigError(f"--sessions {sessions}: must be >= 1")
    if iterations is None:
        return base if sessions is None else (base + (base[-1],) * sessions)[:sessions]
    its = tuple(int(v) for v in iterations)
    if not its or min(its) < 1:
        raise ConfigError(f"--iterations {its}: every session needs >= 1 iteration")
    if len(its) == 1:
        return its * (len(base) if sessions is None else sessions)
    text = ",".join(map(str, its))
    if sessions is not None and len(its) != sessions:
        raise ConfigError(f"--iterations {text}: {len(its)} values for --sessions {sessions}")
    if sessions is None and len(its) != len(base):
        raise ConfigError(f"--iterations {text}: {len(its)} values, but the experiment has {len(base)} "
                          f"session(s); give --sessions {len(its)} to change the number of sessions")
    return its


def experiment_config(
    key: str,
    world: str = "cell",
    *,
    sessions: int | None = None,
    iterations: Sequence[int] | None = None,
    baseline_iterations: int | None = None,
    object_indices: Sequence[int] | None = None,
    objects: Sequence[str] | None = None,
    policy: str | None = None,
    baseline_policy: str | None = None,
) -> ExperimentConfig:
    """Experiment ``key`` for ``world`` with its sizes, objects or policies overridden.

    ``iterations`` gives each session's iterations; a single value is used for every session
    (``sessions`` of them, else the experiment's number); several values must match the number
    of sessions. ``sessions`` alone keeps the first sessions (repeating the last one's size).
    ``object_indices`` selects objects by index; ``objects`` replaces them (the names of an
    object set, :func:`grasp_cell.cell.objects.sets.load_object_set`).
    """
    WORLDS[world]  # an unknown world lists the valid ones
    entry = get_entry(key)
    cfg = entry.config
    if world == "mechanical":
        if objects is not None:
            raise ConfigError("--objects: the mechanical model grades its own cones; object sets run on the cell")
        cfg = replace(cfg, name=f"{cfg.name}-mechanics", objects=entry.model_objects)
    elif objects is not None:
        cfg = replace(cfg, objects=tuple(objects))
    base = cfg.baseline_iterations if baseline_iterations is None else int(baseline_iterations)
    if base < 0:
        raise ConfigError(f"--baseline-iterations {base}: must be >= 0")
    names = cfg.objects
    if object_indices is not None:
        bad = [i for i in object_indices if not 0 <= i < len(names)]
        if bad or not object_indices:
            raise ConfigError(f"experiment {key} object indices {list(object_indices)}: "
                              f"each must be in 0..{len(names) - 1}")
        names = tuple(names[i] for i in object_indices)
    return replace(cfg, objects=names, iterations=_iterations(cfg.iterations, sessions, iterations),
                   baseline_iterations=base, policy=policy or cfg.policy,
                   baseline_policy=baseline_policy or cfg.baseline_policy)
