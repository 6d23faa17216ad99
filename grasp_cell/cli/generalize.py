"""``grasp-cell generalize``: learn on one object set, try the unseen other (section 4.2's claim
that learning generalises to new objects); see :mod:`grasp_cell.report.generalize`."""

from __future__ import annotations

import argparse

from grasp_cell.cli._args import add_realism_argument, check_output_dir, positive, realism_from_args, seed_arg
from grasp_cell.cli._executor import add_executor_arguments, add_workers_argument, execution_from_args
from grasp_cell.experiments.registry import WORLDS
from grasp_cell.experiments.spec import RunSpec


def cmd_generalize(args: argparse.Namespace) -> int:
    """Run (or resume) the train and test runs, print the table."""
    from grasp_cell.experiments.executors import single_threaded_workers  # noqa: PLC0415 (keep --help fast)
    from grasp_cell.report.generalize import GeneralizeProtocol, generalize_markdown, run_generalize  # noqa: PLC0415

    check_output_dir(args.out)
    protocol = GeneralizeProtocol(
        args.train, args.test, train_iterations=args.train_iterations, test_iterations=args.test_iterations,
        policies=tuple(p.strip() for p in args.policies.split(",")),  # an empty name is refused, not dropped
        train_objects=args.train_objects, test_objects=args.test_objects)
    execution = execution_from_args(args)
    spec = RunSpec(world=args.backend, seeds=args.seeds, run_seed=args.seed,
                   realism=realism_from_args(args)).check(execution)
    executor = execution.make_executor()
    with single_threaded_workers(execution.workers), executor:
        result = run_generalize(protocol, args.out, spec, execution=execution, executor=executor)
    print(generalize_markdown(result))
    print(f"{result['trials_run_now']} trial(s) run now; wrote {args.out}/generalize.md, .json, .csv, .png")
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``generalize``."""
    p = subparsers.add_parser(
        "generalize", help="learn on a train object set, then try the unseen test set (frozen / learning) against s5",
        description="Each policy learns on --train with Experiment 2's protocol, then is tried on the unseen "
        "--test set with its memory frozen and, separately, still learning; s5 on the same test trials is "
        "the baseline. Writes generalize.md/.json/.csv/.png; rerun with the same --out to resume. On the "
        "mechanical backend the sets are experiment2 (its 15 cones), held-out-cones or cone names.")
    p.add_argument("--train", required=True, metavar="SET|FILE.toml",
                   help="the train set (a registry set such as experiment2, a shipped set such as random-train, "
                        "or a TOML file)")
    p.add_argument("--test", required=True, metavar="SET|FILE.toml", help="the test set (e.g. random-test)")
    p.add_argument("--train-iterations", metavar="N", type=positive, default=15,
                   help="iterations over the train set (default 15, Experiment 2's)")
    p.add_argument("--test-iterations", metavar="M", type=positive, default=5,
                   help="iterations over the test set (default 5)")
    p.add_argument("--train-objects", metavar="K", type=positive, default=None,
                   help="only the train set's first K objects (default: all)")
    p.add_argument("--test-objects", metavar="K", type=positive, default=None,
                   help="only the test set's first K objects (default: all)")
    p.add_argument("--policies", default="learner,designed,s5", metavar="P[,P...]",
                   help="the policies (default learner,designed,s5; s5 always runs as the baseline)")
    p.add_argument("--seeds", metavar="N", type=positive, default=10, help="independent repetitions (default 10)")
    p.add_argument("--seed", metavar="S", type=seed_arg, default=0, help="the run's seed (default 0)")
    p.add_argument("--backend", choices=WORLDS, default="cell",
                   help="cell: the MuJoCo workcell (default); mechanical: the Appendix A model on the section 2 cones")
    add_workers_argument(p)
    add_executor_arguments(p)
    add_realism_argument(p)
    p.add_argument("--max-cells", metavar="N", type=positive, default=None,
                   help="compiled cells a worker keeps (large object sets: bounded memory; cell only)")
    p.add_argument("--out", metavar="DIR", default="out/generalize", help="output folder (default out/generalize)")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    p.set_defaults(func=cmd_generalize)
