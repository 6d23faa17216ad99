"""``grasp-cell experiment 1|2``: the paper's Experiments 1 and 2 (section 4) with learning.

Runs (or resumes, from ``trials.csv`` in the same ``--out``) the sessions and the heuristic
baseline, writes the run's files (:mod:`grasp_cell.experiments.runner`) and prints each session's last
five iterations against the baseline. ``scripts/experiment1.py`` and ``scripts/experiment2.py``
build the same parser with :func:`add_arguments` and run :func:`run_from_args`.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from grasp_cell.cli._args import (
    add_realism_argument,
    check_output_dir,
    non_negative,
    parse_iterations,
    positive,
    realism_from_args,
    seed_arg,
)
from grasp_cell.cli._executor import (
    add_engine_arguments,
    add_executor_arguments,
    add_workers_argument,
    batch_from_args,
    execution_from_args,
)
from grasp_cell.errors import GraspCellError
from grasp_cell.experiments.registry import EXPERIMENTS, WORLDS
from grasp_cell.experiments.spec import Execution, RunSpec

if TYPE_CHECKING:
    from grasp_cell.experiments.runner import RunResult


def add_arguments(parser: argparse.ArgumentParser, number: str) -> None:
    """The options of Experiment ``number`` (a registry key), with its sizes as defaults."""
    cfg = EXPERIMENTS[number].config
    its = ",".join(map(str, cfg.iterations))
    parser.add_argument("--sessions", metavar="N", type=positive, default=None,
                        help=f"sessions, each from an empty memory (default {len(cfg.iterations)})")
    parser.add_argument("--iterations", default=None, metavar="N[,N...]",
                        help=f"iterations per session, comma-separated; one value is used for "
                        f"every session (default {its})")
    parser.add_argument("--baseline-iterations", metavar="N", type=non_negative, default=None,
                        help=f"heuristic-only baseline iterations, 0 for none "
                        f"(default {cfg.baseline_iterations})")
    parser.add_argument("--seeds", metavar="N", type=positive, default=1,
                        help="independent repetitions; curves show mean and 95%% band (default 1)")
    parser.add_argument("--seed", metavar="S", type=seed_arg, default=0,
                        help="the run's seed (default 0)")
    parser.add_argument("--out", metavar="DIR", default=None,
                        help=f"output folder; rerun with the same one to resume "
                        f"(default out/experiment{number}[-mechanical])")
    add_workers_argument(parser)
    add_executor_arguments(parser)
    parser.add_argument("--max-cells", metavar="N", type=positive, default=None,
                        help="compiled cells (one per object, ~1 MB each and a 6.5 MB render context "
                        "for the 8 most recently used) a worker keeps, least recently used out "
                        "(default: all; cell only)")
    parser.add_argument("--objects", metavar="SET|FILE.toml", default=None,
                        help="run on an object set instead: a registry set (experiment1, experiment2, "
                        "basic) or a TOML file of registry names and meshes with mass and scale (cell only)")
    parser.add_argument("--policy", metavar="NAME|module:Class", default=None,
                        help=f"the learning sessions' policy (default {cfg.policy}; see grasp-cell "
                        "trial --help for the names)")
    parser.add_argument("--baseline-policy", metavar="NAME|module:Class", default=None,
                        help=f"the baseline's policy (default {cfg.baseline_policy})")
    parser.add_argument("--backend", choices=WORLDS, default="cell",
                        help="cell: the MuJoCo workcell (default); mechanical: the Appendix A "
                        "model on the section 2 cones")
    add_engine_arguments(parser)
    add_realism_argument(parser)
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


#: the files of an experiment's folder the summary line names, when written
RUN_FILES = ("trials.csv", "summary.json", "memory.json", "table2.md", "grades.png", "success_examples.png")


def spec_from_args(args: argparse.Namespace) -> RunSpec:
    """The run the parsed ``experiment`` command describes (``args.number``: a registry key)."""
    from grasp_cell.cell.objects.sets import load_object_set  # noqa: PLC0415 (keep --help fast)
    from grasp_cell.experiments import registry  # noqa: PLC0415

    objects = None if args.objects is None else load_object_set(args.objects)
    cfg = registry.experiment_config(
        args.number, args.backend, sessions=args.sessions,
        iterations=None if args.iterations is None else parse_iterations(args.iterations),
        baseline_iterations=args.baseline_iterations,
        objects=None if objects is None else [r.name for r in objects],
        policy=args.policy, baseline_policy=args.baseline_policy)
    return RunSpec(cfg, world=args.backend, seeds=args.seeds, run_seed=args.seed, objects=tuple(objects or ()),
                   realism=realism_from_args(args), engine=args.engine, batch=batch_from_args(args))


def default_out(number: str, spec: RunSpec) -> Path:
    """``out/experiment<N>``, ``-mechanical`` appended on that world."""
    return Path("out") / (f"experiment{number}" + ("-mechanical" if spec.world == "mechanical" else ""))


def run_experiment_command(number: str, spec: RunSpec, execution: Execution | None = None, *,
                           out: str | os.PathLike[str] | None = None,
                           echo: Callable[[str], None] = print) -> RunResult:
    """``grasp-cell experiment N``: run (or resume) the run ``spec`` describes and print its summary.

    The same entry point serves ``scripts/experiment1.py`` and ``scripts/experiment2.py``.
    ``out`` defaults to :func:`default_out`; ``execution`` says where the units run (the warp
    engine runs ``spec.batch.worlds`` units in lock-step instead:
    :mod:`grasp_cell.cell.engines.batch`, :mod:`grasp_cell.experiments.lockstep`).
    """
    # imported here so that --help stays fast
    from grasp_cell.experiments.executors import single_threaded_workers  # noqa: PLC0415
    from grasp_cell.experiments.runner import run_experiment  # noqa: PLC0415
    from grasp_cell.report.markdown import experiment_table, targets_met  # noqa: PLC0415

    execution = execution or Execution()
    spec = spec.check(execution)
    units_executor = spec.make_executor(execution)
    out = default_out(number, spec) if out is None else Path(out)
    t = time.perf_counter()
    # connected (to Ray) before the run's folder is written: a bad --address leaves nothing behind
    with single_threaded_workers(execution.workers), units_executor:
        res = run_experiment(spec, out, execution=execution, executor=units_executor)
    wall = time.perf_counter() - t
    echo(experiment_table(res.summary))
    met = targets_met(res.summary)
    echo("targets: " + ", ".join(f"{k}: {'yes' if v else 'NO'}" for k, v in met.items()))
    # only the files this run has: a policy without a memory writes no memory.json nor table2.md
    written = [f for f in RUN_FILES if (out / f).exists()]
    echo(f"{res.trials} trial(s) run now, {res.summary['trials']} in all, in {wall:.1f} s "
         f"({units_executor.describe()}); wrote {out / written[0]}"
         + "".join(f", {f}" for f in written[1:]))
    return res


def run_from_args(args: argparse.Namespace) -> int:
    """Run the experiment the parsed ``args`` describe (``args.number`` is a registry key)."""
    if args.out is not None:
        check_output_dir(args.out)
    execution = execution_from_args(args)
    spec = spec_from_args(args).check(execution)  # every bad combination before any file is written
    run_experiment_command(args.number, spec, execution, out=args.out)
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``experiment KEY`` for every experiment of the registry to the top-level parser."""
    parser = subparsers.add_parser(
        "experiment", help="the experiments (section 4 and the registry): learning against the heuristic")
    sub = parser.add_subparsers(dest="number", metavar="{" + ",".join(EXPERIMENTS) + "}")
    sub.required = True
    for number, entry in EXPERIMENTS.items():
        p = sub.add_parser(number, help=entry.help, description=f"Experiment {number}: {entry.help}.")
        add_arguments(p, number)
        p.set_defaults(func=run_from_args)


def script_main(number: str, argv: Sequence[str] | None = None, prog: str | None = None) -> int:
    """``scripts/experiment<N>.py``: the same options and run as ``grasp-cell experiment N``;
    a user error prints one line and returns 2."""
    parser = argparse.ArgumentParser(
        prog=prog or f"experiment{number}.py",
        description=f"Experiment {number} (paper, section 4.{number}), headless; the same as "
        f"`grasp-cell experiment {number}`.")
    add_arguments(parser, number)
    args = parser.parse_args(argv)
    args.number = number
    try:
        return run_from_args(args)
    except GraspCellError as exc:
        print(f"{parser.prog}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"{parser.prog}: interrupted (rerun with the same --out to resume)",
              file=sys.stderr)
        return 130
