"""Object sets as data: a registry set name, or a TOML file of registry names and meshes.

A set file lists the objects an experiment presents, each a registry name or a mesh with its
mass and scale (paths relative to the file)::

    # my_parts.toml
    [[objects]]
    name = "o1"                       # a registry object (grasp-cell objects)

    [[objects]]
    mesh = "meshes/bracket.stl"       # STL, OBJ or PLY
    mass = 0.25                       # kg
    scale = 0.001                     # the file is in millimetres
    name = "bracket"                  # optional; default: the file's stem
    sha256 = "9f2c..."                # optional: the mesh's bytes, checked when the set is read
    source = "urdf/bracket.urdf"      # optional: where the object was imported from

``mesh`` may be a list of files: the parts of one body (an MJCF body's collision meshes).
``grasp-cell objects import`` writes such files from URDF / MJCF / mesh folders
(:mod:`grasp_cell.cell.objects.importers`). The sets that ship with the package (:data:`SHIPPED_SETS`:
``random-train``, ``random-test``) are such files under ``objects/``; see ``objects/README.md``.

Every entry is loaded (and a mesh decomposed, cached) when the set is read, so a bad entry is a
one-line error naming it before any trial runs.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from grasp_cell._io import read_toml
from grasp_cell.cell.objects import lookup as objects
from grasp_cell.config import OBJECTS_DIR
from grasp_cell.errors import ConfigError, GraspCellError
from grasp_cell.registry import Registry

__all__ = ["SHIPPED_SETS", "ObjectRef", "load_object_set", "refs_for_names", "set_names"]

_KEYS = {"name", "mesh", "mass", "scale", "sha256", "source"}

#: object sets shipped as TOML files with the package (their meshes beside them, offline)
SHIPPED_SETS: Registry[Path] = Registry("object set", {
    "random-train": OBJECTS_DIR / "random-train.toml",
    "random-test": OBJECTS_DIR / "random-test.toml",
})


def set_names() -> tuple[str, ...]:
    """Every set a name gives: the registry's and the shipped ones."""
    return (*objects.OBJECT_SETS, *SHIPPED_SETS)


@dataclass(frozen=True)
class ObjectRef:
    """One object of a set: ``name`` as it appears in trial logs, ``source`` a registry name or a
    mesh path, with the mass [kg] and scale it is loaded with (None: the object's own)."""

    name: str
    source: str | tuple[str, ...]  # a tuple: the mesh files of one body
    mass: float | None = None
    scale: float | None = None
    sha256: str | None = None  # of the mesh bytes, as the set file gives it (checked when read)
    origin: str | None = None  # the file it was imported from (the set file's ``source``)


def load_ref(name: str, refs: Mapping[str, ObjectRef]) -> objects.ObjectSpec:
    """The object ``name`` of a world: its set entry in ``refs`` (source, mass, scale; named as
    the entry) or, not there, the registry object or mesh path ``name`` itself."""
    ref = refs.get(name)
    if ref is None:
        return objects.get_object(name)
    return replace(objects.get_object(ref.source, mass=ref.mass, scale=ref.scale), name=ref.name)


def refs_for_names(names: tuple[str, ...] | list[str]) -> tuple[ObjectRef, ...]:
    """Registry objects (or mesh paths) by name, with their own mass and scale."""
    return tuple(ObjectRef(n, n) for n in names)


def _number(entry: dict[str, Any], key: str, where: str) -> float | None:
    value = entry.get(key)
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
        raise ConfigError(f"{where}: {key} = {value!r} must be a positive finite number")
    return float(value)


def _entry(raw: Any, index: int, base: Path, source: str) -> ObjectRef:
    where = f"{source}: objects[{index}]"
    if not isinstance(raw, dict):
        raise ConfigError(f"{where}: expected a table with name or mesh, got {raw!r}")
    unknown = sorted(set(raw) - _KEYS)
    if unknown:
        raise ConfigError(f"{where}: unknown key(s) {', '.join(unknown)} (use {', '.join(sorted(_KEYS))})")
    name, mesh = raw.get("name"), raw.get("mesh")
    sha, origin = raw.get("sha256"), raw.get("source")
    meshes: list[Any] = mesh if isinstance(mesh, list) and mesh else [mesh]
    for key, value in (("name", name), *(("mesh", m) for m in meshes), ("source", origin)):
        if value is not None and (not isinstance(value, str) or not value.strip()):
            raise ConfigError(f"{where}: {key} = {value!r} must be a non-empty string (mesh: or a list of them)")
    if sha is not None and (not isinstance(sha, str) or len(sha) != 64
                            or any(c not in "0123456789abcdef" for c in sha)):
        raise ConfigError(f"{where}: sha256 = {sha!r} must be 64 lower-case hex digits")
    if mesh is None and name is None:
        raise ConfigError(f"{where}: give a registry name or a mesh file")
    if mesh is None and (sha is not None or origin is not None):
        raise ConfigError(f"{where}: sha256 and source belong to a mesh entry")
    mass, scale = _number(raw, "mass", where), _number(raw, "scale", where)
    src: str | tuple[str, ...]
    if mesh is not None:
        paths = [Path(m) if Path(m).is_absolute() else base / m for m in meshes]
        for m, path in zip(meshes, paths):
            if path.is_dir():
                raise ConfigError(f"{where}: mesh = {m!r} is a folder ({path}), not a mesh file")
            if not path.is_file():
                raise ConfigError(f"{where}: mesh file {path} not found")
        label = name or paths[0].stem
        if sha is not None:
            got = objects.mesh_sha256(paths)
            if got != sha:
                raise ConfigError(f"{where} ({label}): sha256 {got[:12]}... of the mesh file(s) is not the set's "
                                  f"{sha[:12]}... (the mesh changed since the set was written)")
        src = str(paths[0]) if len(paths) == 1 else tuple(str(p) for p in paths)
    else:
        if name not in objects.object_names():
            raise ConfigError(f"{where}: {objects.REGISTRY.unknown(name)}")
        src, label = name, name
    try:
        objects.get_object(src, mass=mass, scale=scale)
    except GraspCellError as exc:
        raise ConfigError(f"{where} ({label}): {exc}") from None
    return ObjectRef(label, src, mass, scale, sha, origin)


def load_object_set(spec: str | os.PathLike[str], limit: int | None = None,
                    option: str = "--objects") -> tuple[ObjectRef, ...]:
    """The objects of a registry set (``experiment2``), a shipped set (``random-test``) or a TOML
    set file, each checked; ``limit``: the first ones only (the others are not read). ``option``:
    how the caller's user gave ``spec`` (a flag, or an argument of a Python API), named in errors."""
    if str(spec) in objects.OBJECT_SETS:
        return refs_for_names(objects.object_names(str(spec)))[:limit]
    path = SHIPPED_SETS.get(str(spec), Path(spec))
    if path.suffix.lower() != ".toml":
        given = f"{option}{str(spec)!r}" if option.endswith("=") else f"{option} {spec}"  # an argument, or a flag
        raise ConfigError(f"{given}: give an object set ({', '.join(set_names())}) "
                          "or a .toml file")
    data = read_toml(path)
    entries = data.get("objects")
    if not isinstance(entries, list) or not entries:
        raise ConfigError(f"{path}: expected one or more [[objects]] tables")
    unknown = sorted(set(data) - {"objects", "name", "description"})
    if unknown:
        raise ConfigError(f"{path}: unknown top-level key(s) {', '.join(unknown)}")
    refs = tuple(_entry(raw, i, path.parent, str(path)) for i, raw in enumerate(entries[:limit]))
    names = [r.name for r in refs]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise ConfigError(f"{path}: object name(s) {', '.join(dup)} appear twice (set name = \"...\")")
    return refs
