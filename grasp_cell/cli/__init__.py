"""The ``grasp-cell`` command line.

Each command group lives in its own module of this package and exposes
``register(subparsers)``, adding its sub-commands with ``set_defaults(func=...)``. ``func(args)``
returns the exit status. Errors of the project (:class:`~grasp_cell.errors.GraspCellError`) are
printed as one line and exit with status 2.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
from collections.abc import Sequence

from grasp_cell import __version__, _gl
from grasp_cell.cli._args import OneLineParser
from grasp_cell.errors import GraspCellError

# Command-group modules, in the order their commands appear in --help. A module that is missing
# (not yet written) is skipped so that the others still work.
_GROUPS = ("cell", "objects", "vision", "calibrate", "trial", "study", "experiment", "reproduce", "bandit",
           "compare", "sweep", "sensitivity", "realism", "generalize", "benchmark", "leaderboard")


def build_parser() -> argparse.ArgumentParser:
    """The top-level parser with every available command group registered."""
    parser = OneLineParser(
        prog="grasp-cell",
        description="MuJoCo workcell for 'Learning to Grasp Using Visual Information'.",
    )
    parser.add_argument("--version", action="version", version=f"grasp-cell {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for name in _GROUPS:
        try:
            module = importlib.import_module(f"grasp_cell.cli.{name}")
        except ModuleNotFoundError as exc:
            if exc.name == f"grasp_cell.cli.{name}":
                continue
            raise
        module.register(sub)
    _name_commands(parser)
    return parser


def _name_commands(parser: argparse.ArgumentParser) -> None:
    """Give every (sub-)command's namespace its full name (``grasp-cell study compare``) as
    ``args.prog``: the innermost sub-parser's default wins, so errors name the leaf command."""
    parser.set_defaults(prog=parser.prog)
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for child in action.choices.values():
                _name_commands(child)


def _command_words(argv: Sequence[str] | None) -> str:
    """``grasp-cell`` and the command typed, before the parser exists (for its own errors)."""
    words = list(sys.argv[1:] if argv is None else argv)
    return " ".join(["grasp-cell", *words[:1]]) if words and not words[0].startswith("-") else "grasp-cell"


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the console script; returns the process exit status."""
    try:
        # building the parser imports grasp_cell.cell, which picks MUJOCO_GL: a bad value is
        # the user's error, reported before argparse or any command runs
        _gl.select_backend()
        parser = build_parser()
    except GraspCellError as exc:
        print(f"{_command_words(argv)}: error: {exc}", file=sys.stderr)
        return 2
    args = parser.parse_args(argv)
    name = args.prog
    try:
        return int(args.func(args) or 0)
    except GraspCellError as exc:
        print(f"{name}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"{name}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # the reader of our output went away (``grasp-cell trial --json | head``): not an error
        # of ours; keep Python from complaining again when it flushes stdout at exit
        sys.stdout = open(os.devnull, "w")  # noqa: SIM115
        return 0
    except OSError as exc:
        # a file we were told to read or write (a path the user gave) cannot be used
        where = f" {exc.filename}" if getattr(exc, "filename", None) else ""
        print(f"{name}: error:{where} {exc.strerror or exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
