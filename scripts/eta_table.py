"""The ETA of a ``grasp-cell reproduce`` against the time that was really left, from its progress
log with a timestamp in front of every line (seconds since the epoch, then the line):

    start=$(date +%s.%N); grasp-cell reproduce --out report/ 2> >(while IFS= read -r l; do
        echo "$(date +%s.%N) $l"; done > eta.log); echo "END $(date +%s.%N)" >> eta.log
    python scripts/eta_table.py eta.log

Prints a Markdown table: at the first line that reports at least 10, 25, 50, 75 and 90 % done, the
printed ETA, the time actually left until the run ended, and their ratio.
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

LINE = re.compile(r"^(\d+\.\d+) .*?reproduce: (?:parts? [^:]*: )?(\d+)% (?:done )?by cost.*?ETA (.+?)\s*(?:\||\]|$)")
TARGETS = (10, 25, 50, 75, 90)


def seconds(text: str) -> float:
    """``42 s``, ``3 min 05 s``, ``1 h 02 min`` as seconds (nan for ``?``)."""
    total, found = 0.0, False
    for value, unit in re.findall(r"(\d+) (h|min|s)\b", text):
        total += int(value) * {"h": 3600, "min": 60, "s": 1}[unit]
        found = True
    return total if found else float("nan")


def eta_rows(log: str) -> list[tuple[int, int, float, float, float]]:
    """(target %, printed %, elapsed [s], printed ETA [s], actually left [s]) per target."""
    lines = log.splitlines()
    start = float(next(line.split()[1] for line in lines if line.startswith("START ")))
    end = float(next(line.split()[1] for line in lines if line.startswith("END ")))
    points = []
    for line in lines:
        m = LINE.match(line)
        if m:
            points.append((float(m.group(1)), int(m.group(2)), seconds(m.group(3))))
    rows = []
    for target in TARGETS:
        hit = next((p for p in points if p[1] >= target and p[2] == p[2]), None)
        if hit is not None:
            t, pct, eta = hit
            rows.append((target, pct, t - start, eta, end - t))
    return rows


def main() -> None:
    """Command line: see the module docstring."""
    rows = eta_rows(Path(sys.argv[1]).read_text(encoding="utf-8"))
    print("| done (printed) | elapsed | printed ETA | actually left | ETA / left |")
    print("|---|---|---|---|---|")
    for target, pct, elapsed, eta, left in rows:
        print(f"| {pct} % | {elapsed:.0f} s | {eta:.0f} s | {left:.0f} s | {eta / left:.2f} |")


if __name__ == "__main__":
    main()
