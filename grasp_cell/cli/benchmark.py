"""``grasp-cell benchmark``: one policy by a versioned protocol, into a result card
(:mod:`grasp_cell.report.benchmark`)."""

from __future__ import annotations

import argparse
from typing import Any

from grasp_cell.cli._args import check_output_dir, positive
from grasp_cell.cli._executor import add_executor_arguments, add_workers_argument, execution_from_args
from grasp_cell.errors import ConfigError


def _sizes(text: str | None) -> Any:
    """``--sizes KEY=N,...`` as a :class:`~grasp_cell.report.benchmark.Sizes`; None without it."""
    from dataclasses import fields  # noqa: PLC0415

    from grasp_cell.report.benchmark import Sizes  # noqa: PLC0415

    if text is None:
        return None
    names = [f.name for f in fields(Sizes)]
    given: dict[str, Any] = {}
    for part in (p.strip() for p in text.split(",") if p.strip()):
        key, eq, value = part.partition("=")
        if not eq or key not in names:
            raise ConfigError(f"--sizes {text!r}: give KEY=VALUE pairs, KEY one of {', '.join(names)}")
        if key == "world":
            given[key] = value
        else:
            try:
                given[key] = int(value)
            except ValueError:
                raise ConfigError(f"--sizes {key}={value!r}: must be an integer") from None
    return Sizes(**given)


def cmd_benchmark(args: argparse.Namespace) -> int:
    """Run (or resume) the benchmark and print the card."""
    from grasp_cell.experiments.executors import single_threaded_workers  # noqa: PLC0415 (keep --help fast)
    from grasp_cell.report.benchmark import card_markdown, load_protocol, run_benchmark  # noqa: PLC0415
    from grasp_cell.report.leaderboard import BUILTIN_BOARD, leaderboard_markdown, run_board  # noqa: PLC0415

    check_output_dir(args.out)
    if args.policy is None and not args.board:
        raise ConfigError("benchmark: give --policy NAME, or --board for the built-in board")
    protocol = load_protocol(args.protocol, _sizes(args.sizes))
    execution = execution_from_args(args)
    executor = execution.make_executor()
    if args.board:
        names = BUILTIN_BOARD if args.policy is None else [n.strip() for n in args.policy.split(",") if n.strip()]
        with single_threaded_workers(execution.workers), executor:
            board = run_board(names, args.out, protocol, seeds=args.seeds, execution=execution, executor=executor)
        print(leaderboard_markdown(board))
        print(f"wrote {args.out}/<policy>/card.json ... and {args.out}/board.md, board.png")
        return 0
    with single_threaded_workers(execution.workers), executor:
        card = run_benchmark(args.policy, args.out, protocol, seeds=args.seeds, execution=execution,
                             executor=executor)
    print(card_markdown(card))
    print(f"wrote {args.out}/card.json, card.md, card.png")
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``benchmark``."""
    p = subparsers.add_parser(
        "benchmark", help="score one policy by a versioned protocol (seen, unseen, realism, difficulty, "
        "efficiency) into a result card",
        description="Runs the protocol for --policy against s5 on the same trials: Experiment 2's 15 objects "
        "learned over 15 iterations (seen), a fixed part of random-test frozen and still learning (unseen), "
        "under the clean and paper realism, the unseen objects by difficulty, and simulated/wall time per "
        "trial. Writes card.json (validated against the package's JSON Schema), card.md and card.png; "
        "rerun with the same --out to resume.")
    p.add_argument("--policy", default=None, metavar="NAME|module:Class",
                   help="a registered policy (e.g. learner, designed, knn, s5) or a GraspPolicy class by import "
                   "path; with --board, a comma-separated list")
    p.add_argument("--board", action="store_true",
                   help="a board: one card per policy in OUT/<policy>/ (the built-in board without --policy: "
                   "s1-s5, heuristic, learner, designed and its four ablations, knn), the baseline's runs made "
                   "once in OUT/s5/, ranked into OUT/board.md and board.png")
    p.add_argument("--protocol", default="v1", metavar="NAME", help="the protocol (default v1, the only one)")
    p.add_argument("--seeds", metavar="N", type=positive, default=None,
                   help="independent repetitions (default: the protocol's, 10)")
    p.add_argument("--sizes", metavar="KEY=N[,...]", default=None,
                   help="smaller sizes for a trial of a setup (seen_objects, seen_iterations, last_iterations, "
                   "unseen_objects, unseen_iterations, efficiency_trials, world=mechanical); recorded in the "
                   "card, which is then not comparable to the full protocol's")
    add_workers_argument(p)
    add_executor_arguments(p)
    p.add_argument("--out", metavar="DIR", required=True, help="output folder (one policy's card, or the board)")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    p.set_defaults(func=cmd_benchmark)
