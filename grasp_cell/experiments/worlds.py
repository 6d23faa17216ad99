"""The worlds an experiment can run on, by name: picklable factories for worker processes."""

from __future__ import annotations

import functools
from collections.abc import Sequence

from grasp_cell.cell.control import CellWorld
from grasp_cell.cell.object_sets import ObjectRef
from grasp_cell.errors import ConfigError
from grasp_cell.experiments.registry import WORLDS
from grasp_cell.experiments.runner import WorldFactory
from grasp_cell.study.world import MechanicalWorld

__all__ = ["WORLDS", "world_factory"]


def world_factory(name: str, objects: Sequence[ObjectRef] = ()) -> WorldFactory:
    """The zero-argument factory of world ``name``: ``"cell"`` (the MuJoCo workcell; ``objects``
    tells it how to load the names of an object set) or ``"mechanical"`` (the section 2 model)."""
    if name == "mechanical":
        return MechanicalWorld
    if name == "cell":
        return functools.partial(CellWorld, objects=tuple(objects)) if objects else CellWorld
    raise ConfigError(f"--backend {name!r}: choose one of {', '.join(WORLDS)}")
