"""Experiment 1 of the paper (section 4.1), headless: the five generalized cones o5, o3, o4,
o1, o2 in three sessions (Figures 13, 14).

A thin wrapper over `grasp-cell experiment 1` for researchers who script their runs; the same
options, outputs (trials.csv, summary.json, memory.json, table2.*, grades.png,
success_examples.png) and resume rule (rerun with the same --out)::

    python scripts/experiment1.py --seeds 5 --workers 2 --out out/experiment1
    python scripts/experiment1.py --backend mechanical --iterations 3   # no MuJoCo, seconds

From Python: ``run_experiment_command("1", RunSpec(experiment_config("1"), seeds=5), Execution(workers=2))`` (grasp_cell.cli.experiment, grasp_cell.experiments.spec).
"""

from __future__ import annotations

import sys

from grasp_cell.cli.experiment import script_main

if __name__ == "__main__":  # spawned worker processes re-import this file without running it
    sys.exit(script_main("1"))
