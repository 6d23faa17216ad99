"""Where each object of a run came from: recorded in ``run.json`` and checked on resume.

Every object gets a record: ``name``, ``source`` (``registry``, the section 2 study's cone, or the
mesh file / the file it was imported from), ``sha256`` (of the mesh file bytes; of the registry
object's convex pieces rounded to 1 nm; of the study's cone parameters), ``mass_kg`` and
``scale``. A resumed run whose object changed (a mass edited, a mesh replaced) is refused
(:func:`check_objects`) with one line naming the object and the field: otherwise one
``trials.csv`` would mix the old and the new physics. ``source`` is not compared (a dataset folder
may move).
"""

from __future__ import annotations

import hashlib
import json
import re
from collections.abc import Sequence
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np

from grasp_cell.cell.objects import lookup as objects
from grasp_cell.cell.objects.catalogue import REGISTRY
from grasp_cell.cell.objects.sets import ObjectRef
from grasp_cell.config import StudyConfig
from grasp_cell.errors import ConfigError

__all__ = ["COMPARED_FIELDS", "check_objects", "object_records"]

#: the fields whose change refuses a resume
COMPARED_FIELDS = ("sha256", "mass_kg", "scale")
_CONE = re.compile(r"cone\d\d")


def _pieces_sha256(spec: objects.ObjectSpec) -> str:
    h = hashlib.sha256()
    for v, f in spec.pieces:
        # rounded to 1 nm: the geometry, not the last bits of one machine's hull computation
        h.update(np.round(np.asarray(v, np.float64), 9).astype("<f8").tobytes())
        h.update(np.asarray(f, "<i4").tobytes())
    return h.hexdigest()


def _record(name: str, ref: ObjectRef | None) -> dict[str, Any]:
    if ref is None and name in REGISTRY:
        spec = objects.get_object(name)
        return {"name": name, "source": "registry", "sha256": _pieces_sha256(spec), "mass_kg": spec.mass,
                "scale": 1.0}
    if ref is None and _CONE.fullmatch(name):
        cones = json.dumps(asdict(StudyConfig().cones), sort_keys=True) + name
        return {"name": name, "source": "section 2 study cone (StudyConfig.cones)",
                "sha256": hashlib.sha256(cones.encode()).hexdigest(), "mass_kg": None, "scale": None}
    ref = ref or ObjectRef(name, name)
    if isinstance(ref.source, str) and ref.source in REGISTRY:
        spec = objects.get_object(ref.source, mass=ref.mass, scale=ref.scale)
        return {"name": name, "source": "registry" if ref.source == name else f"registry {ref.source}",
                "sha256": _pieces_sha256(spec),
                "mass_kg": spec.mass, "scale": 1.0 if ref.scale is None else ref.scale}
    files = [ref.source] if isinstance(ref.source, str) else list(ref.source)
    mass = ref.mass if ref.mass is not None else objects.get_object(ref.source, scale=ref.scale).mass
    return {"name": name, "source": ref.origin or (files[0] if len(files) == 1 else files),
            "mesh": files[0] if len(files) == 1 else files,
            "sha256": objects.mesh_sha256([Path(f) for f in files]), "mass_kg": float(mass),
            "scale": 1.0 if ref.scale is None else ref.scale}


def object_records(names: Sequence[str], refs: Sequence[ObjectRef] = ()) -> list[dict[str, Any]]:
    """One record per object name of a run (``refs``: how an object set loads its names)."""
    by = {r.name: r for r in refs}
    return json.loads(json.dumps([_record(n, by.get(n)) for n in dict.fromkeys(names)]))


def check_objects(run_file: Path, old: Sequence[dict[str, Any]], new: Sequence[dict[str, Any]]) -> None:
    """Raise ConfigError, naming the first changed object and field, unless ``old`` (run.json's
    records) and ``new`` agree on every object's :data:`COMPARED_FIELDS`."""
    before = {r.get("name"): r for r in old}
    for rec in new:
        prev = before.get(rec["name"])
        if prev is None:
            continue  # a changed object list is the experiment's difference (check_params)
        for key in COMPARED_FIELDS:
            if prev.get(key) != rec.get(key):
                raise ConfigError(
                    f"{run_file}: object {rec['name']!r} changed since the run began: {key} "
                    f"{prev.get(key)!r} -> {rec.get(key)!r}; resuming would mix old and new physics in "
                    "trials.csv (restore the object or use another --out)")
