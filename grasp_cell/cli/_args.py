"""What the command groups share: argparse value types, output-path checks and a parser class,
each turning bad input into a one-line error."""

from __future__ import annotations

import argparse
import os
import tempfile
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import NoReturn

from grasp_cell.errors import ConfigError


def integer_at_least(low: int, why: str = "") -> Callable[[str], int]:
    """An argparse ``type``: an integer >= ``low``; ``why`` is added to the error message."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
        if value < low:
            raise argparse.ArgumentTypeError(f"must be >= {low}{why}, got {value}")
        return value

    parse.__name__ = f"integer >= {low}"  # argparse names the type in its messages
    return parse


#: counts: sessions, seeds, workers, objects, grasps
positive = integer_at_least(1)
#: counts that may be zero (baseline iterations)
non_negative = integer_at_least(0)
#: ``--seed``: numpy's Generator accepts non-negative seeds only
seed_arg = integer_at_least(0, " (numpy seeds are non-negative)")


# ---- output paths: checked before any work starts ------------------------------------------------


def _existing_ancestor(path: Path) -> Path:
    """The nearest folder of ``path`` that exists (``path`` itself excluded)."""
    parent = path.absolute().parent
    while not parent.exists():
        parent = parent.parent
    return parent


def _check_writable_folder(folder: Path, option: str, path: Path) -> None:
    """``folder`` exists: raise ConfigError unless it is a directory we can create files in."""
    if not folder.is_dir():
        raise ConfigError(f"{option} {path}: {folder} is a file, not a folder")
    try:
        # a real probe: os.access says yes to root on read-only mounts and /proc
        with tempfile.TemporaryFile(dir=folder):
            pass
    except OSError as exc:
        raise ConfigError(f"{option} {path}: cannot create files in {folder} ({exc.strerror or exc})") from None


def check_output_dir(path: str | os.PathLike[str], option: str = "--out") -> Path:
    """Check that ``path`` is, or can be created as, a writable folder; create nothing.

    The command creates it (``mkdir(parents=True)``) when it writes, so a run that fails on its
    inputs leaves no empty folder behind. Raises ConfigError naming ``option``.
    """
    if not str(path).strip():  # Path("") is the current folder: never write there by accident
        raise ConfigError(f"{option} '': give a folder name (. for the current folder)")
    p = Path(path)
    if p.exists():
        if not p.is_dir():
            raise ConfigError(f"{option} {p}: exists and is not a directory")
        _check_writable_folder(p, option, p)
    else:
        _check_writable_folder(_existing_ancestor(p), option, p)
    return p


def check_output_file(path: str | os.PathLike[str], option: str,
                      suffixes: Sequence[str] | None = None) -> Path:
    """Check that ``path`` can be written as a new or replaced file; create nothing.

    ``suffixes`` (lower case, with the dot) are the file types the command writes. Its folder is
    created when the file is written (:func:`make_parent`). Raises ConfigError naming ``option``.
    """
    if not str(path).strip():
        raise ConfigError(f"{option} '': give a file name")
    p = Path(path)
    if suffixes is not None and p.suffix.lower() not in suffixes:
        raise ConfigError(f"{option} {p}: give a file name ending in {' or '.join(suffixes)}")
    if p.is_dir():
        raise ConfigError(f"{option} {p}: is a folder; give a file name")
    if p.exists() and not os.access(p, os.W_OK):
        raise ConfigError(f"{option} {p}: the file exists and is not writable")
    folder = p.absolute().parent
    _check_writable_folder(folder if folder.exists() else _existing_ancestor(p), option, p)
    return p


def make_parent(path: str | os.PathLike[str], option: str) -> Path:
    """Create the folders above ``path`` (after :func:`check_output_file`); ConfigError if not."""
    p = Path(path)
    try:
        p.absolute().parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ConfigError(f"{option} {p}: cannot create its folder ({exc.strerror or exc})") from None
    return p


# ---- the realism profile -------------------------------------------------------------------------


def add_realism_argument(parser: argparse.ArgumentParser) -> None:
    """``--realism NAME|FILE.toml``: the cameras' and lights' realism profile (default clean)."""
    parser.add_argument("--realism", metavar="NAME|FILE.toml", default=None,
                        help="camera and lighting realism: clean (default, the noiseless cell), paper "
                        "(an early-1990s 8-bit CCD), harsh, or a TOML profile; see grasp-cell realism --list")


def realism_from_args(args: argparse.Namespace):  # -> RealismProfile | None (lazy import: fast --help)
    """The profile ``--realism`` names, or None where it changes nothing (clean)."""
    from grasp_cell.cell.camera.realism import active, load_profile  # noqa: PLC0415

    return active(load_profile(getattr(args, "realism", None)))


# ---- argparse errors as one line -----------------------------------------------------------------


class OneLineParser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line on stderr, with a pointer to ``--help``.

    Sub-parsers inherit the class (``add_subparsers`` uses ``type(self)``), so every command's
    errors look the same: ``grasp-cell trial: error: ... (see grasp-cell trial --help)``.
    """

    def error(self, message: str) -> NoReturn:
        """Print ``PROG: error: MESSAGE (see PROG --help)`` and exit with status 2."""
        message = " ".join(message.split())  # argparse messages can hold newlines
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def parse_iterations(text: str) -> tuple[int, ...]:
    """``"20,20,25"`` -> (20, 20, 25); each a positive integer."""
    try:
        values = tuple(int(v) for v in text.split(","))
    except ValueError:
        raise ConfigError(f"--iterations {text!r}: expected comma-separated integers, "
                          "e.g. 20,20,25") from None
    if not values or min(values) < 1:
        raise ConfigError(f"--iterations {text!r}: every session needs >= 1 iteration")
    return values
