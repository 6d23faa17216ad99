"""The paper's learner, s5 and a generic k-NN contextual bandit on Experiment 2's objects.

The bandit (:class:`grasp_cell.benchmarks.bandit.KnnBandit`) knows nothing of the paper and is trained
through the Gymnasium environment; all three arms get the same trial budget, object orders and
trial seeds. Writes comparison.png (learning curves, 95% bands), comparison.md and
comparison.json; the same as ``grasp-cell bandit``. Needs ``pip install -e ".[env]"``.

    python scripts/bandit_baseline.py [--iterations 15] [--seeds 5] [--workers 2] [--out out/bandit]
"""

from __future__ import annotations

import argparse
import sys

from grasp_cell.cli.bandit import add_arguments, run_from_args
from grasp_cell.errors import GraspCellError


def main() -> int:
    """Parse the arguments and run the comparison; a user error is one line, exit status 2."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_arguments(parser)
    try:
        return run_from_args(parser.parse_args())
    except GraspCellError as exc:
        print(f"bandit_baseline: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
