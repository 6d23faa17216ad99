"""Experiment 2 of the paper (section 4.2), headless: 15 objects in random order, one session
(Figures 17, 18, Table 2).

A thin wrapper over `grasp-cell experiment 2` for researchers who script their runs; the same
options, outputs (trials.csv, summary.json, memory.json, table2.*, grades.png,
success_examples.png) and resume rule (rerun with the same --out)::

    python scripts/experiment2.py --seeds 5 --workers 2 --out out/experiment2
    python scripts/experiment2.py --backend mechanical --iterations 3   # no MuJoCo, seconds

From Python: ``run_experiment_command("2", RunSpec(experiment_config("2"), seeds=5), Execution(workers=2))`` (grasp_cell.cli.experiment, grasp_cell.experiments.spec).
"""

from __future__ import annotations

import sys

from grasp_cell.cli.experiment import script_main

if __name__ == "__main__":  # spawned worker processes re-import this file without running it
    sys.exit(script_main("2"))
