"""``grasp-cell compare 1|2``: the designed policy (section 5.4) against the paper's learner and the
s5 baseline, or the ablation of its four parts, with the same seeds and trial budget; and
``grasp-cell claims DIR``: the paper's claims beside ours (95 % CI) from a ``reproduce`` folder."""

from __future__ import annotations

import argparse

from grasp_cell.cli._args import (
    add_realism_argument,
    check_output_dir,
    parse_iterations,
    positive,
    realism_from_args,
    seed_arg,
)
from grasp_cell.cli._executor import add_executor_arguments, add_workers_argument, execution_from_args
from grasp_cell.errors import ConfigError
from grasp_cell.experiments.registry import EXPERIMENTS, WORLDS
from grasp_cell.experiments.spec import RunSpec


def cmd_compare(args: argparse.Namespace) -> int:
    """Run (or resume) the comparison and print its table."""
    from grasp_cell.experiments.executors import single_threaded_workers  # noqa: PLC0415 (keep --help fast)
    from grasp_cell.experiments.registry import experiment_config  # noqa: PLC0415
    from grasp_cell.report import comparison  # noqa: PLC0415

    policies = comparison.ABLATION if args.ablation else comparison.COMPARED
    if args.policies:
        policies = tuple(p.strip() for p in args.policies.split(",") if p.strip())
        if len(policies) < 2:
            raise ConfigError(f"--policies {args.policies!r}: name at least two, comma-separated")
        twice = sorted({p for p in policies if policies.count(p) > 1})
        if twice:
            raise ConfigError(f"--policies {args.policies!r}: {', '.join(map(repr, twice))} given twice "
                              "(each policy is compared once)")
    cfg = experiment_config(
        args.number,
        args.backend,
        sessions=args.sessions,
        iterations=None if args.iterations is None else parse_iterations(args.iterations),
    )
    if args.out is None:
        args.out = f"out/compare{args.number}{'-ablation' if args.ablation else ''}-{args.backend}"
    out = str(check_output_dir(args.out))
    execution = execution_from_args(args)
    spec = RunSpec(cfg, world=args.backend, seeds=args.seeds, run_seed=args.seed,
                   realism=realism_from_args(args)).check(execution)
    executor = execution.make_executor()
    with single_threaded_workers(execution.workers), executor:  # one Ray connection for every policy
        res = comparison.compare_policies(spec, out, policies, execution=execution, executor=executor)
    print(comparison.comparison_markdown(res))
    print(f"wrote {out}/comparison.md, .json, .csv, .png")
    return 0


def cmd_claims(args: argparse.Namespace) -> int:
    """Write claims.md for a finished reproduce folder and print it."""
    from grasp_cell.report import claims  # noqa: PLC0415
    from grasp_cell.report.realism_runs import folder_claims, vision_claims  # noqa: PLC0415

    extra = vision_claims(args.dir)  # the folder's vision part, where it ran
    if args.realism_run is not None:
        extra += folder_claims(args.dir, args.realism_run)
    text = claims.write_claims(args.dir, study_seeds=args.study_seeds, extra=extra)
    print(text)
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``compare`` and ``claims``."""
    p = subparsers.add_parser(
        "compare",
        help="section 5.4's designed policy against the learner and s5 "
        "(or its ablation) on an experiment, same seeds and trials",
    )
    p.add_argument("number", choices=list(EXPERIMENTS), help="the experiment (registry key)")
    p.add_argument(
        "--ablation",
        action="store_true",
        help="compare designed with each of its four parts switched off instead",
    )
    p.add_argument(
        "--policies",
        metavar="A,B,...",
        default=None,
        help="the policies, the first compared with each other (default designed,learner,heuristic)",
    )
    p.add_argument(
        "--sessions", metavar="N", type=positive, default=None, help="sessions (default the experiment's)"
    )
    p.add_argument("--iterations", metavar="N[,N...]", default=None, help="iterations per session")
    p.add_argument(
        "--seeds", metavar="N", type=positive, default=10, help="independent repetitions (default 10)"
    )
    p.add_argument("--seed", metavar="S", type=seed_arg, default=0, help="the run's seed (default 0)")
    p.add_argument(
        "--backend",
        choices=WORLDS,
        default="mechanical",
        help="mechanical: the Appendix A model (default, fast); cell: the MuJoCo workcell",
    )
    add_workers_argument(p)
    add_executor_arguments(p)
    p.add_argument("--out", metavar="DIR", default=None, help="output folder; rerun to resume")
    add_realism_argument(p)
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_compare)
    c = subparsers.add_parser(
        "claims", help="the paper's claims with ours (95%% CI) beside them, from a reproduce folder"
    )
    c.add_argument("dir", metavar="DIR", help="a grasp-cell reproduce output folder")
    c.add_argument(
        "--study-seeds",
        metavar="N",
        type=positive,
        default=None,
        help="study seeds for Tables 1, 4, 5 (default: the folder's --seeds)",
    )
    c.add_argument("--realism-run", metavar="DIR", default=None,
                   help="an Experiment 2 folder run with --realism (same seeds): adds section 4.2's "
                   "'tolerated instability of the vision subsystem' rows against DIR/experiment2")
    c.set_defaults(func=cmd_claims)
