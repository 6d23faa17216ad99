"""``grasp-cell leaderboard``: benchmark cards of one protocol ranked, with CIs and
Holm-corrected tests against the best (:mod:`grasp_cell.report.leaderboard`)."""

from __future__ import annotations

import argparse
from pathlib import Path

from grasp_cell.cli._args import check_output_file


def cmd_leaderboard(args: argparse.Namespace) -> int:
    """Rank the cards and print the table."""
    from grasp_cell.report.leaderboard import leaderboard, leaderboard_markdown  # noqa: PLC0415

    if args.out is not None:
        check_output_file(args.out, "--out", (".md",))
    board = leaderboard(args.cards, args.out)
    print(leaderboard_markdown(board))
    if args.out is not None:
        print(f"wrote {args.out} and {Path(args.out).with_suffix('.png')}")
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``leaderboard``."""
    q = subparsers.add_parser(
        "leaderboard", help="rank benchmark cards of one protocol, with CIs and Holm-corrected tests against the best",
        description="Reads card.json files (or every card.json below a folder), refuses cards of another "
        "protocol or with a broken schema, and prints the ranked table; --out writes it with its figure.")
    q.add_argument("cards", nargs="+", metavar="CARD|DIR", help="card.json files or folders holding them")
    q.add_argument("--out", metavar="BOARD.md", default=None,
                   help="write the table here and the figure beside it (.png)")
    q.set_defaults(func=cmd_leaderboard)
