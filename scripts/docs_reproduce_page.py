"""The documentation's "Reproducing the paper" and "Benchmarks" pages from a real run: every
table, figure and number on them comes from a ``grasp-cell reproduce`` folder (its report.md,
reproduce.json and figures) and, for the ETA table, from the run's timestamped progress log
(``scripts/eta_table.py``).

    python scripts/docs_reproduce_page.py report/ --log eta.log --note "idle" [--seeds10 report10/]

Writes ``docs/reproducing.md``, ``docs/benchmarks.md`` and the figures under ``docs/reproduce/``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import re
import subprocess
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from eta_table import eta_rows
from PIL import Image

from grasp_cell.report.claims import margins_markdown

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
#: the figures of a run, and the report section each goes under (None: already in report.md)
FIGURES = {
    "study/figure3.png": None,
    "experiment1/grades.png": None, "experiment1/success_examples.png": None,
    "experiment2/grades.png": None, "experiment2/success_examples.png": None,
    "comparison/experiment1/comparison.png": "## Comparison, Experiment 1",
    "comparison/experiment2/comparison.png": "## Comparison, Experiment 2",
    "comparison/experiment2/ablation/comparison.png": "## Ablation, Experiment 2",
    "generalize/generalize.png": "## Generalisation to new objects (section 4.2)",
    "vision/vision.png": None,
}
LINK = re.compile(r"(!?)\[([^\]]*)\]\(([^)]+)\)")


def machine() -> str:
    """This machine in words: CPU model and count, virtualisation, OS, Python."""
    model, hyper = platform.processor() or "CPU", ""
    try:
        info = subprocess.run(["lscpu"], capture_output=True, text=True, check=False).stdout
        model = re.search(r"Model name:\s*(.+)", info).group(1).strip()
        if re.search(r"Hypervisor vendor:\s*(\S+)", info):
            hyper = " virtual machine"
    except (OSError, AttributeError):
        pass
    os_name = platform.system()
    release = Path("/etc/os-release")
    if release.exists():
        m = re.search(r'PRETTY_NAME="([^"]+)"', release.read_text(encoding="utf-8"))
        os_name = m.group(1) if m else os_name
    return f"{os.cpu_count()}-core {model}{hyper} ({os_name}, Python {platform.python_version()})"


def _report_body(run: Path) -> str:
    """report.md with image paths into docs/reproduce/ and links to the run's data files as text."""
    text = (run / "report.md").read_text(encoding="utf-8")
    text = text.split("\n", 1)[1]  # the page has its own title

    def fix(m: re.Match[str]) -> str:
        bang, label, target = m.groups()
        if target.startswith(("http://", "https://", "#")):
            return m.group(0)
        if bang and target in FIGURES:
            return f"![{label}](reproduce/{target})"
        return label  # a data file of the run, not part of the site

    text = LINK.sub(fix, text)
    for fig, heading in FIGURES.items():
        if heading and heading in text and (run / fig).exists():
            text = text.replace(heading + "\n", f"{heading}\n\n![{fig}](reproduce/{fig})\n", 1)
    # report.md's headings start at ##: keep them, below this page's title
    return text.strip() + "\n"


#: where a part's trials are, beside the experiments' own count in reproduce.json
TRIAL_FILES = {"comparison": "comparison/experiment*/*/trials.csv", "generalize": "generalize/test/*/trials.csv"}


def trials_in(run: Path, pattern: str) -> int:
    """Data rows of the trials.csv files matching ``pattern`` under ``run``."""
    return sum(max(0, len(f.read_text(encoding="utf-8").splitlines()) - 1) for f in run.glob(pattern))


def agreement_section() -> list[str]:
    """The page's section on how a claim is judged: the margins by kind (from the code's table,
    :data:`grasp_cell.report.claims.MARGINS`) and what each verdict means."""
    return [
        "## Agreement with the paper: margins and verdicts", "",
        "The paper reports one run of a real system, so no claim can be held to its single value, and "
        "\"the paper's value lies outside our 95 % CI\" turns every small difference into a difference as "
        "seeds grow. Each claim therefore has a practical-equivalence margin set by its kind, fixed in "
        "the code (`grasp_cell.report.claims.MARGINS`, one table) before our numbers were put beside "
        "the paper's, and never tuned to a result. `claims.md` gives each claim a verdict as an "
        "equivalence test (two one-sided tests, TOST, at 2.5 % each) would: **agrees** when our 95 % CI "
        "over seeds lies inside the paper's value ± the margin (a target such as \"gain ≥ 20\": above the "
        "target minus the margin), **differs** when the CI lies entirely outside it, **inconclusive** "
        "otherwise. More seeds narrow the CI and turn *inconclusive* into one of the other two; they "
        "never make a difference smaller than the margin a *differs*. From one seed there is no "
        "interval and no verdict.", "",
        margins_markdown(), "",
        "Section 4.2's \"the system successfully tolerated instability of the vision subsystem\" is "
        "measured by the reproduce part `vision`: Experiment 2 again at the run's own sizes and seeds "
        "(the same placements) under the `paper` realism profile ([Realism](realism.md)), beside the "
        "clean run; its rows are the gains under `paper` and `paper` minus clean, paired by seed.", "",
    ]


def seeds10_section(run10: Path) -> list[str]:
    """The claims of a ``reproduce --seeds 10`` run (its claims.md as written) and its wall time."""
    state = json.loads((run10 / "reproduce.json").read_text(encoding="utf-8"))
    last = state["last_run"]
    claims_md = (run10 / "claims.md").read_text(encoding="utf-8").strip()
    return [
        "## The claims at 10 seeds", "",
        f"`grasp-cell reproduce --seeds {state['params']['seeds']} --out report10/` ({last['workers']} workers, "
        f"{last['seconds'] / 60:.1f} min on the same machine, {last['finished'][:10]}): narrower CIs turn "
        "inconclusive verdicts into agreements or differences; the margins stay the same.", "",
        claims_md, "",
    ]


def write_pages(run: Path, log: Path | None, note: str, run10: Path | None = None) -> list[Path]:
    """Both pages and the figures (and the 10-seed claims of ``run10``); returns what was written."""
    state = json.loads((run / "reproduce.json").read_text(encoding="utf-8"))
    last = state["last_run"]
    when = last["finished"][:10]
    where = machine()
    gl = last["versions"].get("MUJOCO_GL") or "egl"
    written = []
    for fig in FIGURES:
        src = run / fig
        if src.exists():
            dest = DOCS / "reproduce" / fig
            dest.parent.mkdir(parents=True, exist_ok=True)
            # 256 colours: the plots have few, and the site stays small
            Image.open(src).convert("RGB").quantize(256).save(dest, optimize=True)
            written.append(dest)
    params = state["params"]
    head = [
        "# Reproducing the paper", "",
        f"A full `grasp-cell reproduce --out report/` (the default: {params['seeds']} seeds, "
        f"{last['workers']} worker, `MUJOCO_GL={gl}`), run on {when} on a {where}; {note}. "
        "Below is its `report.md` as the run wrote it: each table and figure beside the paper's "
        "values, the policy comparison, the generalisation part and every claim of the paper with "
        "a 95 % CI. This page is written by `scripts/docs_reproduce_page.py` from that run's folder.", "",
        "Rerun it with the README's first command; `grasp-cell reproduce --quick` runs every part at "
        "small sizes (CI's smoke test). [Benchmarks](benchmarks.md) gives the run's wall times.", "",
        *agreement_section(),
    ]
    page = DOCS / "reproducing.md"
    tail = "\n".join(seeds10_section(run10)) + "\n" if run10 is not None else ""
    page.write_text("\n".join(head) + "\n" + _report_body(run) + ("\n" + tail if tail else ""), encoding="utf-8")
    written.append(page)

    parts = state["parts"]
    total = sum(p.get("seconds", 0.0) for p in parts.values())
    bench = [
        "# Benchmarks", "",
        f"Measured on {when} on a {where}, {note}. Written by `scripts/docs_reproduce_page.py` from "
        "the run's `reproduce.json` and its timestamped progress log.", "",
        f"## `grasp-cell reproduce` (default: {params['seeds']} seeds, {last['workers']} worker, "
        f"`MUJOCO_GL={gl}`)", "",
        f"Wall time of the invocation: {last['seconds'] / 60:.1f} min ({last['seconds']:.0f} s); the parts:", "",
        "| part | wall time | trials | trials/s |", "|---|---|---|---|",
    ]
    for name, p in parts.items():
        n = p.get("trials") or (trials_in(run, TRIAL_FILES[name]) if name in TRIAL_FILES else None)
        rate = f"{n / p['seconds']:.1f}" if n and p.get("seconds") else "–"
        bench.append(f"| {name} | {p.get('seconds', 0.0):.1f} s | {n if n else '–'} | {rate} |")
    bench += ["", f"Sum of the parts: {total:.0f} s.", ""]
    if log is not None and log.exists():
        rows = eta_rows(log.read_text(encoding="utf-8"))
        bench += ["## The ETA against the time really left", "",
                  "The outer progress line's ETA (`reproduce: N% by cost, ETA ...`) at the first line "
                  "that reports each fraction done, against the time the run then really took "
                  "(`scripts/eta_table.py`):", "",
                  "| done (printed) | elapsed | printed ETA | actually left | ETA / left |", "|---|---|---|---|---|"]
        bench += [f"| {pct} % | {el:.0f} s | {eta:.0f} s | {left:.0f} s | {eta / left:.2f} |"
                  for _, pct, el, eta, left in rows]
        bench.append("")
    bench += ["## Measuring your own", "",
              "`grasp-cell reproduce --quick` prints each part's trials/s in its last progress line. "
              "The scripts under `scripts/` measure the rest and print the machine beside the numbers: "
              "`bench_trial.py` (trials/s and the per-trial breakdown), `bench_cell.py` (physics steps/s, "
              "render times), `bench_vision.py`, `bench_scale.py` (workers, Ray, memory per cell), "
              "`bench_physics.py` (accuracy against speed of physics settings), `bench_env.py`, "
              "`bench_warp.py`, `bench_robosuite.py` (robosuite's Lift beside our graded trial).", ""]
    page = DOCS / "benchmarks.md"
    page.write_text("\n".join(bench), encoding="utf-8")
    written.append(page)
    return written


def main() -> None:
    """Command line: see the module docstring."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("run", type=Path, help="a finished grasp-cell reproduce folder")
    ap.add_argument("--log", type=Path, help="its timestamped progress log (scripts/eta_table.py)")
    ap.add_argument("--note", default="nothing else running", help="the machine's load during the run")
    ap.add_argument("--seeds10", type=Path, help="a finished reproduce --seeds 10 folder: its claims on the page")
    args = ap.parse_args()
    for p in write_pages(args.run, args.log, args.note, args.seeds10):
        print(p.relative_to(ROOT))


if __name__ == "__main__":
    main()
