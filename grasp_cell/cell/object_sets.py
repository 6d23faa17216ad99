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

Every entry is loaded (and a mesh decomposed, cached) when the set is read, so a bad entry is a
one-line error naming it before any trial runs.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from grasp_cell.cell import objects
from grasp_cell.errors import ConfigError, GraspCellError

__all__ = ["ObjectRef", "load_object_set", "refs_for_names"]

_KEYS = {"name", "mesh", "mass", "scale"}


@dataclass(frozen=True)
class ObjectRef:
    """One object of a set: ``name`` as it appears in trial logs, ``source`` a registry name or a
    mesh path, with the mass [kg] and scale it is loaded with (None: the object's own)."""

    name: str
    source: str
    mass: float | None = None
    scale: float | None = None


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
    for key, value in (("name", name), ("mesh", mesh)):
        if value is not None and (not isinstance(value, str) or not value.strip()):
            raise ConfigError(f"{where}: {key} = {value!r} must be a non-empty string")
    if mesh is None and name is None:
        raise ConfigError(f"{where}: give a registry name or a mesh file")
    mass, scale = _number(raw, "mass", where), _number(raw, "scale", where)
    if mesh is not None:
        path = Path(mesh) if Path(mesh).is_absolute() else base / mesh
        if path.is_dir():
            raise ConfigError(f"{where}: mesh = {mesh!r} is a folder ({path}), not a mesh file")
        if not path.is_file():
            raise ConfigError(f"{where}: mesh file {path} not found")
        src, label = str(path), name or path.stem
    else:
        if name not in objects.object_names():
            raise ConfigError(f"{where}: {objects.REGISTRY.unknown(name)}")
        src, label = name, name
    try:
        objects.get_object(src, mass=mass, scale=scale)
    except GraspCellError as exc:
        raise ConfigError(f"{where} ({label}): {exc}") from None
    return ObjectRef(label, src, mass, scale)


def load_object_set(spec: str | Path) -> tuple[ObjectRef, ...]:
    """The objects of a registry set (``experiment2``) or of a TOML set file, each checked."""
    if str(spec) in objects.OBJECT_SETS:
        return refs_for_names(objects.object_names(str(spec)))
    path = Path(spec)
    if path.suffix.lower() != ".toml":
        raise ConfigError(f"--objects {spec}: give an object set ({', '.join(objects.OBJECT_SETS)}) "
                          "or a .toml file")
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read ({exc.strerror or exc})") from None
    except UnicodeDecodeError:
        raise ConfigError(f"{path}: not a text (UTF-8) TOML file") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: not valid TOML ({exc})") from None
    entries = data.get("objects")
    if not isinstance(entries, list) or not entries:
        raise ConfigError(f"{path}: expected one or more [[objects]] tables")
    unknown = sorted(set(data) - {"objects", "name", "description"})
    if unknown:
        raise ConfigError(f"{path}: unknown top-level key(s) {', '.join(unknown)}")
    refs = tuple(_entry(raw, i, path.parent, str(path)) for i, raw in enumerate(entries))
    names = [r.name for r in refs]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise ConfigError(f"{path}: object name(s) {', '.join(dup)} appear twice (set name = \"...\")")
    return refs
