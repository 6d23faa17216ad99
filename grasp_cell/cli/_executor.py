"""The options that choose where experiments run (``experiment``, ``reproduce``, ``sweep``)."""

from __future__ import annotations

import argparse

from grasp_cell.experiments import EXECUTORS


def add_executor_arguments(parser: argparse.ArgumentParser) -> None:
    """``--executor local|ray`` and ``--address``; ``--workers`` stays the command's own."""
    parser.add_argument("--executor", choices=EXECUTORS, default="local",
                        help="local: --workers processes on this machine (default); ray: Ray tasks, "
                        "on a local Ray instance of --workers CPUs or the cluster at --address "
                        "(needs pip install -e \".[ray]\")")
    parser.add_argument("--address", metavar="ADDR", default=None,
                        help="with --executor ray: join this Ray cluster ('auto', or the head "
                        "node's host:port) instead of starting a local instance")
