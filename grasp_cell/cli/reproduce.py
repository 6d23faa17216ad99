"""``grasp-cell reproduce``: every table and figure of the paper into one folder with report.md.

See :mod:`grasp_cell.report.reproduce` for the parts, the files and how a rerun resumes.
"""

from __future__ import annotations

import argparse

from grasp_cell.cli._args import add_realism_argument, check_output_dir, positive, realism_from_args, seed_arg
from grasp_cell.cli._executor import add_executor_arguments, add_workers_argument, execution_from_args
from grasp_cell.experiments.registry import WORLDS
from grasp_cell.experiments.spec import RunSpec


def cmd_reproduce(args: argparse.Namespace) -> int:
    """Run (or resume) the whole reproduction and print where the report is."""
    from grasp_cell.report.reproduce import FULL_SEEDS, reproduce  # noqa: PLC0415 (keep --help fast)

    check_output_dir(args.out)
    execution = execution_from_args(args)
    seeds = args.seeds if args.seeds is not None else (1 if args.quick else FULL_SEEDS)
    spec = RunSpec(world=args.backend, seeds=seeds, run_seed=args.seed, realism=realism_from_args(args))
    res = reproduce(args.out, quick=args.quick, spec=spec.check(execution), execution=execution)
    ran = [name for name, p in res.parts.items() if p.get("ran")]
    kept = [name for name, p in res.parts.items() if not p.get("ran")]
    print(f"wrote {res.report} in {res.seconds:.1f} s (computed: {', '.join(ran) or 'nothing'}"
          + (f"; reused: {', '.join(kept)})" if kept else ")"))
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``reproduce`` to the top-level parser."""
    p = subparsers.add_parser(
        "reproduce", help="Tables 1-5, Experiments 1 and 2 with figures, and report.md",
        description="Reproduce the paper's tables and figures into one folder with a report.md "
        "beside the paper's values. Rerun with the same --out to resume.")
    p.add_argument("--out", metavar="DIR", default="report", help="output folder (default report/)")
    p.add_argument("--quick", action="store_true",
                   help="a small version (10 cones, short experiments, one seed) for CI")
    add_workers_argument(p)
    add_executor_arguments(p)
    p.add_argument("--seed", metavar="S", type=seed_arg, default=0, help="the run's seed (default 0)")
    p.add_argument("--seeds", metavar="N", type=positive, default=None,
                   help="independent repetitions of each experiment (default 5; 1 with --quick)")
    p.add_argument("--backend", choices=WORLDS, default="cell",
                   help="trial backend of the experiments (default cell: the MuJoCo workcell)")
    add_realism_argument(p)
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    p.set_defaults(func=cmd_reproduce)
