"""``grasp-cell sensitivity``: the claims the learning and the grading decide, over the cell's
constants one at a time (:mod:`grasp_cell.report.sensitivity`)."""

from __future__ import annotations

import argparse
from pathlib import Path

from grasp_cell.cli._args import check_output_dir, positive, seed_arg
from grasp_cell.cli._executor import add_executor_arguments, add_workers_argument, execution_from_args
from grasp_cell.errors import ConfigError


def cmd_sensitivity(args: argparse.Namespace) -> int:
    """Run (or resume) the study and print its report."""
    from grasp_cell.experiments.executors import single_threaded_workers  # noqa: PLC0415 (keep --help fast)
    from grasp_cell.report.sensitivity import CONSTANTS, quick_experiments, run_sensitivity  # noqa: PLC0415

    check_output_dir(args.out)
    keys = [k.strip() for k in args.experiments.split(",") if k.strip()]
    bad = [k for k in keys if k not in ("1", "2")]
    if bad or not keys:
        raise ConfigError(f"--experiments {args.experiments!r}: give 1, 2 or 1,2")
    by_name = {c.name: c for c in CONSTANTS}
    names = list(by_name) if args.constants is None else [n.strip() for n in args.constants.split(",") if n.strip()]
    unknown = [n for n in names if n not in by_name]
    if unknown or not names:
        raise ConfigError(f"--constants {args.constants!r}: choose from {', '.join(by_name)}")
    execution = execution_from_args(args)
    executor = execution.make_executor()
    experiments = quick_experiments(keys) if args.quick else keys
    with single_threaded_workers(execution.workers), executor:
        res = run_sensitivity(args.out, seeds=args.seeds, run_seed=args.seed, experiments=experiments,
                              constants=tuple(by_name[n] for n in names), execution=execution, executor=executor)
    print((Path(args.out) / "sensitivity.md").read_text(encoding="utf-8"), end="")
    print(f"wrote {args.out}/sensitivity.md, sensitivity.json, sensitivity.png ({res.wall_s:.0f} s)")
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``sensitivity``."""
    p = subparsers.add_parser(
        "sensitivity", help="the claims over the cell's constants (pad friction, torsion, softness, grip force, "
        "object mass), one at a time",
        description="Runs Experiments 1 and 2 at today's cell and, through sweep, at two values around "
        "today's of each constant the paper's gripper leaves open (one at a time), at the same seeds; "
        "writes claim x setting with 95 % CIs, margins and verdicts, which setting moves each claim toward "
        "the paper, and a figure (sensitivity.md/.json/.png). Rerun with the same --out to resume.")
    p.add_argument("--seeds", metavar="N", type=positive, default=5, help="seeds per setting (default 5, at least 2)")
    p.add_argument("--seed", metavar="S", type=seed_arg, default=0, help="the run's seed (default 0)")
    p.add_argument("--experiments", default="1,2", metavar="K[,K]", help="which experiments (default 1,2)")
    p.add_argument("--constants", default=None, metavar="NAME[,NAME...]",
                   help="a part of the constants (default all: gripper.pad_friction, gripper.pad_torsion, "
                   "gripper.pad_solref, gripper.force, object.mass_scale)")
    p.add_argument("--quick", action="store_true",
                   help="a smoke test's sizes: 3 objects, sessions of 3 iterations, 2 baseline iterations")
    add_workers_argument(p)
    add_executor_arguments(p)
    p.add_argument("--out", metavar="DIR", required=True, help="output folder (resumable)")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    p.set_defaults(func=cmd_sensitivity)
