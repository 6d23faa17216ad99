"""The named object sets of the cell's built-in objects (:mod:`grasp_cell.cell.objects.catalogue`): names
only, so that the experiment registry (and ``--help``) reads them without importing the cell (which
picks the OpenGL backend) or any mesh code."""

from __future__ import annotations

from grasp_cell.registry import Registry

__all__ = ["OBJECT_SETS"]

#: named object sets: the first cell objects and the paper's two experiments (Figures 12, 15)
OBJECT_SETS: Registry[tuple[str, ...]] = Registry("unknown object set", {
    "basic": ("box", "cylinder"),
    "experiment1": ("o1", "o2", "o3", "o4", "o5"),
    "experiment2": ("o1", "o2", "o3", "o4", "o5", "stone1", "stone2", "stone3", "cup", "soda_can",
                    "tennis_ball", "plug", "doll", "hammer", "dinosaur"),
})
