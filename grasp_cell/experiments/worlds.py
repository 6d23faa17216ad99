"""The worlds an experiment can run on, by name: picklable factories for worker processes."""

from __future__ import annotations

import functools
from collections.abc import Callable, Sequence
from typing import Any

from grasp_cell.cell.control import CellWorld
from grasp_cell.cell.object_sets import ObjectRef
from grasp_cell.cell.realism import RealismProfile, active
from grasp_cell.config import WorkcellConfig
from grasp_cell.errors import ConfigError
from grasp_cell.experiments.registry import WORLDS
from grasp_cell.experiments.units import WorldFactory
from grasp_cell.registry import Registry
from grasp_cell.study.world import MechanicalWorld

__all__ = ["WORLDS", "world_factory"]


def _cell(objects: Sequence[ObjectRef], max_cells: int | None, cell_config: WorkcellConfig | None,
          realism: RealismProfile | None = None) -> WorldFactory:
    kw: dict[str, Any] = {"objects": tuple(objects)} if objects else {}
    if realism is not None:
        kw["realism"] = realism
    if max_cells is not None:
        kw["max_cells"] = max_cells
    if cell_config is not None:
        kw["cell_config"] = cell_config
    return functools.partial(CellWorld, **kw) if kw else CellWorld


def _mechanical(objects: Sequence[ObjectRef], max_cells: int | None, cell_config: WorkcellConfig | None
                ) -> WorldFactory:
    if max_cells is not None or cell_config is not None:
        raise ConfigError("--max-cells and gripper parameters: the mechanical model has no cells; use --backend cell")
    return MechanicalWorld


#: the factory builder of each world of :data:`~grasp_cell.experiments.registry.WORLDS`
_BUILDERS: Registry[Callable[..., WorldFactory]] = Registry(WORLDS.what, {"cell": _cell, "mechanical": _mechanical})


def world_factory(name: str, objects: Sequence[ObjectRef] = (), *, max_cells: int | None = None,
                  cell_config: WorkcellConfig | None = None,
                  realism: RealismProfile | None = None, batch: Any = None) -> WorldFactory:
    """The zero-argument factory of world ``name``: ``"cell"`` (the MuJoCo workcell; ``objects``
    tells it how to load the names of an object set, ``max_cells`` bounds the compiled cells a
    worker keeps, ``cell_config`` its physics, ``realism`` its cameras and lights) or
    ``"mechanical"`` (the section 2 model).
    ``batch`` (a :class:`~grasp_cell.cell.batch.BatchConfig`): the cell on MuJoCo Warp, that many
    worlds per call (:class:`~grasp_cell.cell.batch.BatchWorld`)."""
    realism = active(realism)
    if batch is not None:
        if name != "cell":
            raise ConfigError("--engine warp runs the cell: use --backend cell")
        if max_cells is not None:
            raise ConfigError("--max-cells: the warp engine keeps one batch per object")
        if realism is not None:
            raise ConfigError("--realism: the warp engine renders the clean cell only; use --engine mujoco")
        from grasp_cell.cell.batch import BatchWorld  # noqa: PLC0415 (the [warp] extra)

        kw: dict[str, Any] = {"objects": tuple(objects), "batch": batch}
        if cell_config is not None:
            kw["cell_config"] = cell_config
        return functools.partial(BatchWorld, **kw)
    if realism is not None:
        if name == "mechanical":
            raise ConfigError("--realism: the mechanical model has no cameras; use --backend cell")
        return _BUILDERS[name](objects, max_cells, cell_config, realism)
    return _BUILDERS[name](objects, max_cells, cell_config)
