"""``grasp-cell bandit``: the paper's learner, s5 and a generic k-NN bandit on the same trials.

See :mod:`grasp_cell.benchmarks.bandit_baseline` for the three arms and the files; needs the ``env`` extra.
"""

from __future__ import annotations

import argparse
import time

from grasp_cell.cli._args import add_realism_argument, check_output_dir, positive, realism_from_args, seed_arg
from grasp_cell.cli._executor import add_executor_arguments, execution_from_args


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``grasp-cell bandit`` (also ``scripts/bandit_baseline.py``)."""
    parser.add_argument("--experiment", metavar="KEY", default="2",
                        help="the experiment whose objects and first session are used (default 2)")
    parser.add_argument("--iterations", metavar="N", type=positive, default=None,
                        help="iterations of the session (default: the experiment's, 15 for Experiment 2)")
    parser.add_argument("--objects", metavar="SET|FILE.toml", default=None,
                        help="an object set instead of the experiment's objects")
    parser.add_argument("--object-indices", metavar="I[,I...]", default=None,
                        help="a subset of the experiment's objects by index, comma-separated")
    parser.add_argument("--seeds", metavar="N", type=positive, default=5,
                        help="independent repetitions of each arm (default 5)")
    parser.add_argument("--seed", metavar="S", type=seed_arg, default=0, help="the run's seed (default 0)")
    parser.add_argument("--workers", metavar="N", type=positive, default=1,
                        help="worker processes for the paper's learner and s5 (default 1)")
    add_executor_arguments(parser)
    add_realism_argument(parser)
    parser.add_argument("--out", metavar="DIR", default="out/bandit",
                        help="output folder; rerun with the same one to resume (default out/bandit)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bars")


def run_from_args(args: argparse.Namespace) -> int:
    """Run (or resume) the comparison the parsed ``args`` describe and print its table."""
    from grasp_cell.benchmarks.bandit_baseline import compare_learners, comparison_config, comparison_table  # noqa: PLC0415
    from grasp_cell.cell.objects.sets import load_object_set  # noqa: PLC0415 (keep --help fast)
    from grasp_cell.errors import ConfigError  # noqa: PLC0415
    from grasp_cell.experiments.executors import single_threaded_workers  # noqa: PLC0415
    from grasp_cell.experiments.spec import RunSpec  # noqa: PLC0415

    check_output_dir(args.out)
    objects = None if args.objects is None else load_object_set(args.objects)
    indices = None
    if args.object_indices is not None:
        try:
            indices = [int(v) for v in args.object_indices.split(",")]
        except ValueError:
            raise ConfigError(f"--object-indices {args.object_indices!r}: give integers like 0,5,8") from None
    cfg = comparison_config(args.experiment, args.iterations, object_indices=indices, objects=objects)
    spec = RunSpec(cfg, seeds=args.seeds, run_seed=args.seed, baseline=False, objects=tuple(objects or ()),
                   realism=realism_from_args(args))
    execution = execution_from_args(args)
    spec = spec.check(execution)  # every bad combination before any file is written
    t = time.perf_counter()
    with single_threaded_workers(execution.workers):
        res = compare_learners(spec, args.out, execution)
    print(comparison_table(res.summary), end="")
    print(f"in {time.perf_counter() - t:.1f} s; wrote {res.out / 'comparison.md'}, comparison.json, "
          "comparison.png and the arms' trials.csv")
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``bandit`` to the top-level parser."""
    p = subparsers.add_parser(
        "bandit", help="the paper's learner vs. s5 vs. a generic k-NN bandit through the Gymnasium env",
        description="Train a generic contextual bandit through the Gymnasium environment on an "
        "experiment's objects, beside the paper's learner and s5, with the same trial budget and "
        "seeds; writes comparison.png/.md/.json. Needs pip install -e \".[env]\".")
    add_arguments(p)
    p.set_defaults(func=run_from_args)
