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

from grasp_cell import __version__
from grasp_cell.errors import GraspCellError

# Command-group modules, in the order their commands appear in --help. A module that is missing
# (not yet written) is skipped so that the others still work.
_GROUPS = ("cell", "objects", "vision", "calibrate", "trial", "study", "experiment", "reproduce",
           "compare")


def build_parser() -> argparse.ArgumentParser:
    """The top-level parser with every available command group registered."""
    parser = argparse.ArgumentParser(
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
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the console script; returns the process exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except GraspCellError as exc:
        print(f"grasp-cell {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"grasp-cell {args.command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # the reader of our output went away (``grasp-cell trial --json | head``): not an error
        # of ours; keep Python from complaining again when it flushes stdout at exit
        sys.stdout = open(os.devnull, "w")  # noqa: SIM115
        return 0
    except OSError as exc:
        # a file we were told to read or write (a path the user gave) cannot be used
        where = f" {exc.filename}" if getattr(exc, "filename", None) else ""
        print(f"grasp-cell {args.command}: error:{where} {exc.strerror or exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
