"""``grasp-cell sweep``: an experiment over a grid of physical or learning parameters x seeds.

``--set NAME=V1,V2,...`` (repeatable) gives one axis of the grid; ``--list`` prints the names with
units, sane ranges and current values (the physical ones read from the compiled cell). See
:mod:`grasp_cell.experiments.sweep` for the files; rerun with the same ``--out`` to resume.
"""

from __future__ import annotations

import argparse

from grasp_cell.cli._args import (
    add_realism_argument,
    check_output_dir,
    non_negative,
    parse_iterations,
    positive,
    realism_from_args,
    seed_arg,
)
from grasp_cell.cli._executor import add_executor_arguments, add_workers_argument, execution_from_args
from grasp_cell.experiments.registry import EXPERIMENTS, WORLDS


def cmd_list(args: argparse.Namespace) -> int:
    """Print every sweepable parameter with its unit, range and current value."""
    from grasp_cell.experiments.sweep import PARAMETERS, current_values  # noqa: PLC0415

    now = current_values()
    width = max(map(len, PARAMETERS))
    print(f"{'name':<{width}}  {'unit':<10}  {'current':>8}  {'range':<15}  what")
    for name, p in PARAMETERS.items():
        rng = f"[{p.low:g}, {p.high:g}]"
        print(f"{name:<{width}}  {p.unit:<10}  {now[name]:>8g}  {rng:<15}  {p.what}")
    return 0


def cmd_sweep(args: argparse.Namespace) -> int:
    """Run (or resume) the sweep and print its table."""
    from grasp_cell.errors import ConfigError  # noqa: PLC0415 (keep --help fast)
    from grasp_cell.experiments import registry  # noqa: PLC0415
    from grasp_cell.experiments.executors import single_threaded_workers  # noqa: PLC0415
    from grasp_cell.experiments.spec import RunSpec  # noqa: PLC0415
    from grasp_cell.experiments.sweep import grid, parse_set, run_sweep  # noqa: PLC0415

    if args.list:
        return cmd_list(args)
    if args.out is None:
        raise ConfigError("sweep: give --out DIR (or --list)")
    if not args.set:
        raise ConfigError("sweep: give at least one --set NAME=V1[,V2...] (--list shows the names)")
    check_output_dir(args.out)
    sets = [parse_set(s) for s in args.set]
    grid(sets, args.backend)  # names against the backend, before the Ray start
    cfg = registry.experiment_config(
        args.experiment, args.backend, sessions=args.sessions,
        iterations=None if args.iterations is None else parse_iterations(args.iterations),
        baseline_iterations=args.baseline_iterations)
    execution = execution_from_args(args)
    spec = RunSpec(cfg, world=args.backend, seeds=args.seeds, run_seed=args.seed,
                   realism=realism_from_args(args)).check(execution)
    with single_threaded_workers(execution.workers):
        res = run_sweep(spec, sets, args.out, execution=execution)
    print((res.out / "sweep.md").read_text(encoding="utf-8"), end="")
    print(f"{res.trials} trial(s) run now; wrote {res.out / 'sweep.csv'}, sweep.md, sweep.png")
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``sweep`` to the top-level parser."""
    p = subparsers.add_parser(
        "sweep", help="an experiment over a grid of physical or learning parameters x seeds",
        description="Run an experiment at every point of a parameter grid (--set, repeatable) with "
        "--seeds seeds each; writes sweep.csv, sweep.md (mean and 95% CI per point) and sweep.png. "
        "Rerun with the same --out to resume.")
    p.add_argument("--list", action="store_true",
                   help="list the parameters --set accepts, with units, ranges and current values")
    p.add_argument("--experiment", choices=list(EXPERIMENTS), default="2",
                   help="the experiment swept (default 2)")
    p.add_argument("--set", action="append", metavar="NAME=V1[,V2...]", default=[],
                   help="one axis of the grid, e.g. gripper.pad_torsion=0.004,0.007,0.01")
    p.add_argument("--seeds", metavar="N", type=positive, default=1,
                   help="seeds per grid point (default 1)")
    p.add_argument("--seed", metavar="S", type=seed_arg, default=0, help="the run's seed (default 0)")
    p.add_argument("--sessions", metavar="N", type=positive, default=None,
                   help="sessions per run (default: the experiment's)")
    p.add_argument("--iterations", metavar="N[,N...]", default=None,
                   help="iterations per session (default: the experiment's)")
    p.add_argument("--baseline-iterations", metavar="N", type=non_negative, default=None,
                   help="baseline iterations (default: the experiment's; the gains need >= 1)")
    p.add_argument("--backend", choices=WORLDS, default="cell",
                   help="cell (default; gripper.* parameters need it) or mechanical")
    add_workers_argument(p)
    add_executor_arguments(p)
    p.add_argument("--max-cells", metavar="N", type=positive, default=None,
                   help="compiled cells a worker keeps (least recently used out; default: all)")
    p.add_argument("--out", metavar="DIR", default=None, help="output folder (resumable)")
    add_realism_argument(p)
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    p.set_defaults(func=cmd_sweep)
