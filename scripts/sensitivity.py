"""The claims the learning and the grading decide at every point of a finished sweep: claim x
point with 95 % CIs, margins and verdicts, the point nearest the paper per claim, and a figure.

    grasp-cell sweep --experiment 2 --set gripper.pad_friction=0.7,1.0,1.5 --seeds 5 --out out/friction
    python scripts/sensitivity.py out/friction [--experiment 2] [--out DIR]

Writes sensitivity.md/.json/.png into the sweep's folder (or --out) and prints the Markdown.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from grasp_cell.errors import ConfigError
from grasp_cell.report.sensitivity import write_sensitivity


def main(argv: list[str] | None = None) -> int:
    """Write the sensitivity files and print the Markdown."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("sweep", type=Path, help="a finished grasp-cell sweep --out folder")
    p.add_argument("--experiment", default="2", choices=("1", "2"), help="the swept experiment (default 2)")
    p.add_argument("--out", type=Path, default=None, metavar="DIR", help="where to write (default: the sweep's folder)")
    args = p.parse_args(argv)
    try:
        write_sensitivity(args.sweep, args.out, args.experiment)
    except ConfigError as exc:
        print(f"sensitivity.py: error: {exc}", file=sys.stderr)
        return 2
    print(((args.out or args.sweep) / "sensitivity.md").read_text(encoding="utf-8"), end="")
    return 0


if __name__ == "__main__":
    sys.exit(main())
