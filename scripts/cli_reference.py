"""The command-line reference, from the parsers themselves (``grasp_cell.cli.build_parser``):
every command and sub-command with its usage, description and options, as ``--help`` prints them.

    python scripts/cli_reference.py > cli.md     # the Markdown the documentation site includes
"""

from __future__ import annotations

import argparse
import os
from collections.abc import Iterator

#: where docs/cli.md wants the reference
MARKER = "<!-- cli-reference -->"


def commands(parser: argparse.ArgumentParser, words: tuple[str, ...] = ()
             ) -> Iterator[tuple[tuple[str, ...], argparse.ArgumentParser]]:
    """Every (command words, parser) pair below ``parser``, depth first, in the parser's order."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, child in action.choices.items():
                yield (*words, name), child
                yield from commands(child, (*words, name))


def cli_markdown(width: int = 100) -> str:
    """One section per command: its ``--help`` text verbatim in a code block."""
    from grasp_cell.cli import build_parser  # noqa: PLC0415

    old = os.environ.get("COLUMNS")
    os.environ["COLUMNS"] = str(width)  # argparse wraps at $COLUMNS: the same text on every machine
    try:
        root = build_parser()
        parts = ["## grasp-cell", "", "```text", root.format_help().rstrip(), "```", ""]
        for words, p in commands(root):
            parts += [f"## grasp-cell {' '.join(words)}", "", "```text", p.format_help().rstrip(), "```", ""]
    finally:
        if old is None:
            os.environ.pop("COLUMNS", None)
        else:
            os.environ["COLUMNS"] = old
    return "\n".join(parts)


if __name__ == "__main__":
    print(cli_markdown())
