"""Objects of the cell, by name or file: the one entry point (:func:`get_object`) over the named
catalogue (box, cylinder, the paper's objects: :mod:`~grasp_cell.cell.objects.catalogue`) and meshes from
files (STL / OBJ / PLY: :mod:`~grasp_cell.cell.objects.meshes`), each checked against the compiled
cell's gripper and work area (:mod:`~grasp_cell.cell.objects.fit`). Solids: :mod:`~grasp_cell.cell.objects.solids`.

Every object is a set of convex pieces (MuJoCo collides each mesh geom as its convex hull) in the
*object frame*: the object in its resting pose on the table, z = 0 at its lowest vertex, x-y
origin at its centre of mass. The centre of mass is the volume-weighted mean of the pieces'
centres, i.e. uniform density over the pieces: exactly what MuJoCo computes for geoms of one
density, so the frame's origin is the simulated body's centre of mass.

The procedural objects are unions of convex primitives (no decomposition); see docs/objects.md
for their sizes, masses and how each rests.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path

from grasp_cell.cell.objects import meshes
from grasp_cell.cell.objects.catalogue import OBJECT_SETS, REGISTRY, object_names, registry_object
from grasp_cell.cell.objects.fit import GripperLimits, cell_limits, check_fits, check_mass, grasp_width, narrowest_grasp
from grasp_cell.cell.objects.meshes import MESH_EXTENSIONS, cache_dir, mesh_sha256
from grasp_cell.cell.objects.solids import ObjectSpec, check_mass_scale, freeze
from grasp_cell.config import ObjectsConfig
from grasp_cell.errors import ConfigError

__all__ = [
    "ObjectSpec",
    "OBJECT_SETS",
    "MESH_EXTENSIONS",
    "GripperLimits",
    "cell_limits",
    "object_names",
    "get_object",
    "load_mesh",
    "check_fits",
    "check_mass",
    "grasp_width",
    "narrowest_grasp",
    "summary",
    "cache_dir",
    "mesh_sha256",
]


def _scaled(spec: ObjectSpec, scale: float) -> ObjectSpec:
    # scaling about the origin keeps the frame: z = 0 stays lowest, the centre of mass stays at x-y 0
    return replace(spec, pieces=freeze([(v * scale, f) for v, f in spec.pieces]),
                   description=f"{spec.description} (scaled x{scale:g})")


def load_mesh(path: str | os.PathLike[str] | Sequence[str | os.PathLike[str]], *, mass: float | None = None,
              scale: float | None = None, config: ObjectsConfig | None = None) -> ObjectSpec:
    """An object from an STL, OBJ or PLY file, or several (the parts of one body)
    (:func:`grasp_cell.cell.objects.meshes.load_mesh`), checked to fit the default cell's gripper and work
    area (:func:`~grasp_cell.cell.objects.fit.check_fits`)."""
    config = config or ObjectsConfig()
    spec = meshes.load_mesh(path, mass=mass, scale=scale, config=config)
    first = path if isinstance(path, (str, os.PathLike)) else list(path)[0]
    check_fits(spec, config, str(Path(first)))
    return spec


def get_object(name_or_path: str | os.PathLike[str] | Sequence[str], *, mass: float | None = None,
               scale: float | None = None, config: ObjectsConfig | None = None) -> ObjectSpec:
    """A registry object by name, a mesh file by path, or several mesh files (a tuple: the parts
    of one body) (see :func:`load_mesh`).

    ``mass`` [kg] overrides the object's mass; ``scale`` multiplies its size. Raises ConfigError
    for a bad mass/scale, an unknown name or a mass the pads cannot lift, MeshError for a bad or
    unfitting mesh.
    """
    config = config or ObjectsConfig()
    check_mass_scale(mass, scale)
    if isinstance(name_or_path, (tuple, list)):
        spec = load_mesh(list(name_or_path), mass=mass, scale=scale, config=config)
        check_mass(spec)
        return spec
    key = str(name_or_path)
    if key in REGISTRY:
        spec = registry_object(key)
        if scale is not None and float(scale) != 1.0:
            spec = _scaled(spec, float(scale))
            check_fits(spec, config, key)
        spec = spec if mass is None else replace(spec, mass=float(mass))
    elif Path(key).suffix.lower() in MESH_EXTENSIONS or os.sep in key:
        spec = load_mesh(key, mass=mass, scale=scale, config=config)
    else:  # a bare word is a name, even where a file or folder of that name happens to exist
        raise ConfigError(REGISTRY.unknown(key))
    check_mass(spec)
    return spec


def summary(spec: ObjectSpec, config: ObjectsConfig | None = None) -> dict:
    """A JSON-ready row: name, mass_kg, size_mm (x, y, z), grasp_width_mm, pieces, description."""
    config = config or ObjectsConfig()
    width, _ = grasp_width(spec, cell_limits(config).finger_width_m)
    return {
        "name": spec.name,
        "mass_kg": round(spec.mass, 4),
        "size_mm": [round(float(e) * 1e3, 1) for e in spec.extents],
        "grasp_width_mm": round(width * 1e3, 1),
        "pieces": len(spec.pieces),
        "description": spec.description,
    }

