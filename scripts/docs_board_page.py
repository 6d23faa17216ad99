"""The documentation's built-in board and sensitivity study from real runs: every number on them
comes from a ``grasp-cell benchmark --board`` folder (its cards) and a ``grasp-cell sensitivity``
folder (its sensitivity.json), and CI checks the pages against the files copied beside them.

    python scripts/docs_board_page.py --board b10/ --sensitivity s5/ --note "idle, 2 workers"

Writes ``docs/board/`` (each policy's card.json, board.png, the learner's card.png) and the
board section of ``docs/policy-benchmark.md``; ``docs/sensitivity/`` (sensitivity.json and .png)
and ``docs/sensitivity.md``.
"""

from __future__ import annotations

import argparse
import datetime as dt
import json
import shutil
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from docs_reproduce_page import machine

from grasp_cell.report.leaderboard import leaderboard, leaderboard_markdown
from grasp_cell.report.sensitivity import read_study, study_markdown

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
BEGIN, END = "<!-- board: begin (scripts/docs_board_page.py) -->", "<!-- board: end -->"


def board_cards(folder: Path) -> list[Path]:
    """The cards of a docs board folder (one ``<policy>.json`` each), in name order."""
    return sorted(folder.glob("*.json"))


def board_section(board_dir: Path, note: str) -> str:
    """The measured board: its table, figure, date, machine and the time of each card."""
    out = DOCS / "board"
    if out.exists():
        shutil.rmtree(out)
    out.mkdir(parents=True)
    cards = sorted(board_dir.glob("*/card.json"))
    for f in cards:
        shutil.copy(f, out / f"{f.parent.name}.json")
    board = leaderboard(board_cards(out), out / "board.md")
    (out / "board.md").unlink()  # the page holds the table; the figure stays
    if (board_dir / "learner" / "card.png").exists():
        shutil.copy(board_dir / "learner" / "card.png", out / "learner-card.png")
    rows = []
    for f in cards:
        walls = json.loads((f.parent / "wall.json").read_text(encoding="utf-8"))
        rows.append(f"| {f.parent.name} | {sum(w['wall_s'] for w in walls):.0f} s | "
                    f"{sum(w['trials_run'] for w in walls)} |")
    card = json.loads(cards[0].read_text(encoding="utf-8"))
    day = dt.date.fromtimestamp(cards[-1].stat().st_mtime).isoformat()
    return "\n".join([
        BEGIN, "", "## The built-in board, measured", "",
        f"`grasp-cell benchmark --board --seeds {card['seeds']} --workers 2 --out b10/`, run on {day} on a "
        f"{machine()} ({note}), at commit `{card['package']['git_commit']}`. The cards are in "
        "`docs/board/` (CI ranks them again and checks this table).", "",
        leaderboard_markdown(board), "", "![the board](board/board.png)", "",
        "Each card's own runs, wall time and trials (the baseline's runs are made once, in s5's card, and "
        "read by every other card; a card alone adds s5's time):", "",
        "| card | wall | trials run |", "|---|---|---|", *rows, "", "The learner's card:", "",
        "![the learner's card](board/learner-card.png)", "", END])


def write_board(board_dir: Path, note: str) -> None:
    page = DOCS / "policy-benchmark.md"
    text = page.read_text(encoding="utf-8")
    section = board_section(board_dir, note)
    if BEGIN in text:
        head, rest = text.split(BEGIN, 1)
        text = head + section + rest.split(END, 1)[1]
    else:
        text = text.rstrip("\n") + "\n\n" + section + "\n"
    page.write_text(text, encoding="utf-8")


def write_sensitivity(study_dir: Path, note: str) -> None:
    out = DOCS / "sensitivity"
    out.mkdir(exist_ok=True)
    shutil.copy(study_dir / "sensitivity.json", out / "sensitivity.json")
    shutil.copy(study_dir / "sensitivity.png", out / "sensitivity.png")
    study, constants = read_study(out / "sensitivity.json")
    day = dt.date.fromtimestamp((study_dir / "sensitivity.json").stat().st_mtime).isoformat()
    body = study_markdown(study, constants).split("\n", 1)[1]  # the page has its own title
    (DOCS / "sensitivity.md").write_text("\n".join([
        "# The claims' sensitivity to the cell's constants", "",
        f"`grasp-cell sensitivity --seeds {study.seeds} --workers 2 --out s5/`, run on {day} on a {machine()} "
        f"({note}); {study.wall_s / 60:.1f} min. The study's file is `docs/sensitivity/sensitivity.json` "
        "(CI writes this page's tables from it again and compares).", "",
        "![claims at each setting](sensitivity/sensitivity.png)", "", body.lstrip("\n"), ""]), encoding="utf-8")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--board", type=Path, default=None, metavar="DIR", help="a finished benchmark --board folder")
    p.add_argument("--sensitivity", type=Path, default=None, metavar="DIR", help="a finished sensitivity folder")
    p.add_argument("--note", default="idle", help="how the machine was loaded")
    args = p.parse_args(argv)
    if args.board is not None:
        write_board(args.board, args.note)
    if args.sensitivity is not None:
        write_sensitivity(args.sensitivity, args.note)
    return 0


if __name__ == "__main__":
    sys.exit(main())
