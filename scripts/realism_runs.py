"""Experiments under realism profiles side by side: gains with 95 % CIs, the learned
curves (figure), the slope over the first five iterations and section 4.2's claims row.

    python scripts/realism_runs.py --exp2 clean=out/e2-clean paper=out/e2-paper \
        [--exp1 clean=out/e1-clean paper=out/e1-paper] --out out/realism

Each folder is a ``grasp-cell experiment N [--realism NAME] --out DIR`` run, the profiles run
with the same --seeds and --seed; the first profile named is the reference (clean).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from grasp_cell.errors import ConfigError
from grasp_cell.report.realism_runs import write_comparison


def _runs(items: list[str] | None) -> dict[str, Path]:
    out = {}
    for item in items or []:
        name, sep, folder = item.partition("=")
        if not sep or not (Path(folder) / "trials.csv").is_file():
            raise ConfigError(f"{item!r}: expected PROFILE=FOLDER with a trials.csv")
        out[name] = Path(folder)
    return out


def main(argv: list[str] | None = None) -> int:
    """Write realism_runs.md/.json/.png and print the Markdown."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--exp1", nargs="+", metavar="PROFILE=DIR")
    p.add_argument("--exp2", nargs="+", metavar="PROFILE=DIR")
    p.add_argument("--out", required=True, metavar="DIR")
    args = p.parse_args(argv)
    try:
        exps = {k: v for k, v in (("1", _runs(args.exp1)), ("2", _runs(args.exp2))) if v}
        if not exps:
            raise ConfigError("give --exp1 and/or --exp2")
        write_comparison(args.out, exps)
    except ConfigError as exc:
        print(f"realism_runs.py: error: {exc}", file=sys.stderr)
        return 2
    print((Path(args.out) / "realism_runs.md").read_text(encoding="utf-8"), end="")
    return 0


if __name__ == "__main__":
    sys.exit(main())
