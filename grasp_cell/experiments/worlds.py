"""The worlds an experiment can run on, by name: picklable factories for worker processes.

The factories assume a checked run (:meth:`grasp_cell.experiments.spec.RunSpec.check`): which
settings combine with which world or engine is decided there, once.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Sequence
from typing import Any

from grasp_cell.cell.camera.realism import RealismProfile, active
from grasp_cell.cell.control import CellWorld
from grasp_cell.cell.objects.sets import ObjectRef
from grasp_cell.config import BatchConfig, WorkcellConfig
from grasp_cell.experiments.registry import WORLDS
from grasp_cell.experiments.units import WorldFactory
from grasp_cell.registry import Registry
from grasp_cell.study.world import MechanicalWorld

__all__ = ["WORLDS", "world_factory"]


def _cell(objects: Sequence[ObjectRef], max_cells: int | None, cell_config: WorkcellConfig | None,
          realism: RealismProfile | None, batch: BatchConfig | None) -> WorldFactory:
    kw: dict[str, Any] = {"objects": tuple(objects)} if objects else {}
    if cell_config is not None:
        kw["cell_config"] = cell_config
    if batch is not None:
        from grasp_cell.cell.engines.batch import BatchWorld  # noqa: PLC0415 (the [warp] extra)

        return functools.partial(BatchWorld, **{"objects": tuple(objects), **kw, "batch": batch})
    if realism is not None:
        kw["realism"] = realism
    if max_cells is not None:
        kw["max_cells"] = max_cells
    return functools.partial(CellWorld, **kw) if kw else CellWorld


def _mechanical(objects: Sequence[ObjectRef], max_cells: int | None, cell_config: WorkcellConfig | None,
                realism: RealismProfile | None, batch: BatchConfig | None) -> WorldFactory:
    return MechanicalWorld


#: the factory builder of each world of :data:`~grasp_cell.experiments.registry.WORLDS`
_BUILDERS: Registry[Callable[..., WorldFactory]] = Registry(WORLDS.what, {"cell": _cell, "mechanical": _mechanical})


def world_factory(name: str, objects: Sequence[ObjectRef] = (), *, max_cells: int | None = None,
                  cell_config: WorkcellConfig | None = None,
                  realism: RealismProfile | None = None, batch: BatchConfig | None = None) -> WorldFactory:
    """The zero-argument factory of world ``name``: ``"cell"`` (the MuJoCo workcell; ``objects``
    tells it how to load the names of an object set, ``max_cells`` bounds the compiled cells a
    worker keeps, ``cell_config`` its physics, ``realism`` its cameras and lights; ``batch``: on
    MuJoCo Warp, that many worlds per call, :class:`~grasp_cell.cell.engines.batch.BatchWorld`) or
    ``"mechanical"`` (the section 2 model)."""
    return _BUILDERS[name](objects, max_cells, cell_config, active(realism), batch)
