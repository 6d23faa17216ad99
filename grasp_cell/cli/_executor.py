"""The options that say how a run runs (``--workers``, ``--executor``, ``--address``,
``--max-cells``, ``--no-progress``) and the warp engine's (``--engine``, ``--worlds``,
``--device``, ``--renderer``), turned into an :class:`~grasp_cell.experiments.spec.Execution`
and a :class:`~grasp_cell.config.BatchConfig`."""

from __future__ import annotations

import argparse

from grasp_cell.cli._args import positive
from grasp_cell.config import RENDERERS, BatchConfig
from grasp_cell.experiments import EXECUTORS
from grasp_cell.experiments.spec import ENGINES, Execution, available_cores


def add_workers_argument(parser: argparse.ArgumentParser) -> None:
    """``--workers N``: by default every core this process may run on."""
    parser.add_argument("--workers", metavar="N", type=positive, default=None,
                        help=f"worker processes over sessions and seeds (default: the cores this process "
                        f"may use, {available_cores()} here; results do not depend on it)")


def add_executor_arguments(parser: argparse.ArgumentParser) -> None:
    """``--executor local|ray`` and ``--address``; ``--workers`` stays the command's own."""
    parser.add_argument("--executor", choices=EXECUTORS, default="local",
                        help="local: --workers processes on this machine (default); ray: Ray tasks, "
                        "on a local Ray instance of --workers CPUs or the cluster at --address "
                        "(needs pip install -e \".[ray]\")")
    parser.add_argument("--address", metavar="ADDR", default=None,
                        help="with --executor ray: join this Ray cluster ('auto', or the head "
                        "node's host:port) instead of starting a local instance")


def add_engine_arguments(parser: argparse.ArgumentParser) -> None:
    """``--engine`` and the warp engine's ``--worlds``, ``--device``, ``--renderer`` (refused
    without ``--engine warp``: :data:`~grasp_cell.experiments.spec.EXCLUSIONS`)."""
    parser.add_argument("--engine", choices=ENGINES, default="mujoco",
                        help="mujoco: MuJoCo's C library, one world per call (default); warp: "
                        "MuJoCo Warp, --worlds units in lock-step per call (pip install -e \".[warp]\")")
    parser.add_argument("--worlds", metavar="N", type=positive, default=None,
                        help="with --engine warp: worlds per call = units run side by side "
                        f"(default {BatchConfig.worlds})")
    parser.add_argument("--device", default=None, metavar="cpu|cuda",
                        help="with --engine warp: Warp's device (default cpu: single-threaded, for "
                        "development; cuda for speed)")
    parser.add_argument("--renderer", choices=RENDERERS, default=None,
                        help="with --engine warp: images from Warp's batch ray tracer (default) or "
                        "MuJoCo's OpenGL renderer")


def batch_from_args(args: argparse.Namespace) -> BatchConfig | None:
    """The warp engine's settings; None where no warp option was given and the engine is MuJoCo."""
    worlds, device, renderer = (getattr(args, k, None) for k in ("worlds", "device", "renderer"))
    if getattr(args, "engine", "mujoco") != "warp" and (worlds, device, renderer) == (None, None, None):
        return None
    d = BatchConfig()
    return BatchConfig(worlds=d.worlds if worlds is None else worlds, device=d.device if device is None else device,
                       renderer=d.renderer if renderer is None else renderer)


def execution_from_args(args: argparse.Namespace) -> Execution:
    """How the parsed command runs; ``--workers`` defaults to every core (1 on the warp engine,
    which batches its units in one process)."""
    workers = getattr(args, "workers", None)
    if workers is None:
        workers = 1 if getattr(args, "engine", "mujoco") == "warp" else available_cores()
    return Execution(executor=getattr(args, "executor", "local"), workers=workers,
                     address=getattr(args, "address", None), max_cells=getattr(args, "max_cells", None),
                     progress=not getattr(args, "no_progress", False))
