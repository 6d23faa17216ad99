"""The worlds an experiment can run on, by name: picklable factories for worker processes."""

from __future__ import annotations

import functools
from collections.abc import Sequence
from typing import Any

from grasp_cell.cell.control import CellWorld
from grasp_cell.cell.object_sets import ObjectRef
from grasp_cell.cell.realism import RealismProfile, active
from grasp_cell.config import WorkcellConfig
from grasp_cell.errors import ConfigError
from grasp_cell.experiments.registry import WORLDS
from grasp_cell.experiments.runner import WorldFactory
from grasp_cell.study.world import MechanicalWorld

__all__ = ["WORLDS", "world_factory"]


def world_factory(name: str, objects: Sequence[ObjectRef] = (), *, max_cells: int | None = None,
                  cell_config: WorkcellConfig | None = None,
                  realism: RealismProfile | None = None) -> WorldFactory:
    """The zero-argument factory of world ``name``: ``"cell"`` (the MuJoCo workcell; ``objects``
    tells it how to load the names of an object set, ``max_cells`` bounds the compiled cells a
    worker keeps, ``cell_config`` its physics, ``realism`` its cameras and lights) or
    ``"mechanical"`` (the section 2 model)."""
    realism = active(realism)
    if name == "mechanical":
        if realism is not None:
            raise ConfigError("--realism: the mechanical model has no cameras; use --backend cell")
        if max_cells is not None or cell_config is not None:
            raise ConfigError("--max-cells and gripper parameters: the mechanical model has no cells; use --backend cell")
        return MechanicalWorld
    if name == "cell":
        kw: dict[str, Any] = {"objects": tuple(objects)} if objects else {}
        if max_cells is not None:
            kw["max_cells"] = max_cells
        if cell_config is not None:
            kw["cell_config"] = cell_config
        if realism is not None:
            kw["realism"] = realism
        return functools.partial(CellWorld, **kw) if kw else CellWorld
    raise ConfigError(f"--backend {name!r}: choose one of {', '.join(WORLDS)}")
