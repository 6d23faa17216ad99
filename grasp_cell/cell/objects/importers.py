"""Object datasets into object sets: ``grasp-cell objects import`` (:func:`import_objects`).

Reads, from files and the folders under them (walked):

* **URDF** (``xml.etree``): one object per file, the link's collision mesh (else its visual
  mesh), the mesh's ``scale``, the mass of ``<inertial><mass value>``;
* **MJCF** (``mujoco.MjSpec``, so default classes apply): one object per top-level body with
  mesh geoms, its colliding mesh geoms (``contype``/``conaffinity`` not both 0; else every mesh
  geom) as the parts of one body, ``meshdir`` and each mesh's ``scale``, the body's explicit
  mass or the sum of its geoms' masses;
* **bare meshes** (STL / OBJ / PLY) that no URDF or MJCF of the same walk uses.

Without a mass in the file the mass is ``--mass``, else ``--density`` x the object's volume,
else :attr:`~grasp_cell.config.ObjectsConfig.default_density_kg_m3` x volume (``--mass`` also
overrides the files' masses). Every object is built (:func:`~grasp_cell.cell.objects.meshes.load_mesh`)
and checked against the cell's limits (:func:`~grasp_cell.cell.objects.fit.check_fits`, the pads'
liftable mass); a file that cannot be read is one line in ``malformed`` and the rest are still
imported. The set file (:func:`set_toml`) gives each object's mesh(es) relative to itself, its
mass, scale, the sha256 of its mesh bytes and the file it came from (``source``), and is written
atomically.
"""

from __future__ import annotations

import json
import math
import os
import re
import xml.etree.ElementTree as ET
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import mujoco

from grasp_cell._io import write_atomic
from grasp_cell.cell.objects.fit import cell_limits, check_fits, check_mass
from grasp_cell.cell.objects.meshes import MESH_EXTENSIONS, load_mesh, mesh_sha256
from grasp_cell.config import ObjectsConfig
from grasp_cell.errors import ConfigError, GraspCellError
from grasp_cell.progress import progress_bar
from grasp_cell.registry import Registry

__all__ = ["FORMATS", "DatasetFormat", "ImportReport", "ImportedObject", "discover", "import_objects", "read_mjcf",
           "read_urdf", "set_toml",
           "write_set"]


@dataclass(frozen=True)
class ImportedObject:
    """One object found in a dataset: its mesh file(s), mass [kg] (None: from the density),
    scale (file units to metres) and the file it was read from."""

    name: str
    meshes: tuple[Path, ...]
    mass: float | None
    scale: float
    source: Path
    #: every mesh file the source names (visual ones too): not imported again as bare meshes
    referenced: tuple[Path, ...] = ()


@dataclass
class ImportReport:
    """What an import found: the objects kept (with their built mass), those that do not fit the
    cell (name, reason), and the files that could not be read (one line each)."""

    objects: list[tuple[ImportedObject, float]] = field(default_factory=list)
    unfit: list[tuple[str, str]] = field(default_factory=list)
    malformed: list[str] = field(default_factory=list)


def _uniform_scale(text: str | None, where: str) -> float:
    if text is None:
        return 1.0
    try:
        values = [float(v) for v in text.split()]
    except ValueError:
        raise ConfigError(f"{where}: scale {text!r} is not numbers") from None
    if len(values) not in (1, 3) or not all(math.isfinite(v) and v > 0 for v in values):
        raise ConfigError(f"{where}: scale {text!r} must be 1 or 3 positive numbers")
    if max(values) - min(values) > 1e-9 * max(values):
        raise ConfigError(f"{where}: non-uniform scale {text!r} is not supported (the object would be sheared)")
    return values[0]


def _mesh_path(filename: str, base: Path, where: str) -> Path:
    # package://pkg/path: resolved relative to the file, the dataset's usual layout
    name = filename.split("://", 1)[1].split("/", 1)[-1] if "://" in filename else filename
    path = Path(name) if Path(name).is_absolute() else base / name
    if not path.is_file():
        candidate = base / Path(name).name
        if candidate.is_file():
            return candidate
        raise ConfigError(f"{where}: mesh file {filename!r} not found (looked for {path})")
    if path.suffix.lower() not in MESH_EXTENSIONS:
        raise ConfigError(f"{where}: mesh {filename!r} is not STL, OBJ or PLY")
    return path


def read_urdf(path: Path) -> ImportedObject:
    """The object of a URDF file: its link's collision mesh (else visual), scale and mass."""
    try:
        root = ET.parse(path).getroot()
    except (ET.ParseError, OSError) as exc:
        raise ConfigError(f"{path}: not a readable URDF ({exc})") from None
    if root.tag != "robot":
        raise ConfigError(f"{path}: not a URDF (root element <{root.tag}>, expected <robot>)")
    links = [ln for ln in root.findall("link") if ln.find("collision/geometry/mesh") is not None
             or ln.find("visual/geometry/mesh") is not None]
    if not links:
        raise ConfigError(f"{path}: no link with a mesh")
    if len(links) > 1:
        raise ConfigError(f"{path}: {len(links)} links with meshes; only single-body objects are imported")
    link = links[0]
    kind = "collision" if link.find("collision/geometry/mesh") is not None else "visual"
    meshes = link.findall(f"{kind}/geometry/mesh")
    where = f"{path}: link {link.get('name', '?')!r}"
    scales = {_uniform_scale(m.get("scale"), where) for m in meshes}
    if len(scales) > 1:
        raise ConfigError(f"{where}: its meshes have different scales")
    for el in link.findall(kind):
        origin = el.find("origin")
        moved = origin is not None and any(float(v) != 0.0 for k in ("xyz", "rpy")
                                           for v in (origin.get(k) or "0 0 0").split())
        if moved and len(meshes) > 1:
            raise ConfigError(f"{where}: several {kind} meshes with their own origins are not supported")
    files = tuple(_mesh_path(m.get("filename", ""), path.parent, where) for m in meshes)
    mass_el = link.find("inertial/mass")
    mass = None
    if mass_el is not None:
        try:
            mass = float(mass_el.get("value", ""))
        except ValueError:
            raise ConfigError(f"{where}: <inertial><mass value={mass_el.get('value')!r}> is not a number") from None
        if not math.isfinite(mass) or mass <= 0:
            raise ConfigError(f"{where}: mass {mass!r} must be positive")
    named = []
    for m in root.iter("mesh"):
        try:
            named.append(_mesh_path(m.get("filename", ""), path.parent, where))
        except ConfigError:
            pass  # a visual mesh that is missing is not this object's business
    return ImportedObject(path.stem, files, mass, scales.pop(), path, tuple(named))


def read_mjcf(path: Path) -> list[ImportedObject]:
    """One object per top-level body with mesh geoms of an MJCF file."""
    try:
        spec = mujoco.MjSpec.from_file(str(path))
    except Exception as exc:  # MuJoCo's parser raises ValueError with a multi-line message
        why = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise ConfigError(f"{path}: not a readable MJCF ({why})") from None
    meshdir = path.parent / (spec.meshdir or "")
    by_name = {m.name: m for m in spec.meshes}
    named = tuple(meshdir / m.file for m in spec.meshes if m.file)
    found = []
    for body in spec.worldbody.bodies:
        geoms = [g for g in body.geoms if g.type == mujoco.mjtGeom.mjGEOM_MESH]
        where = f"{path}: body {body.name!r}"
        if not geoms:
            continue
        colliding = [g for g in geoms if g.contype or g.conaffinity]
        geoms = colliding or geoms
        moved = [g for g in geoms if any(abs(v) > 1e-12 for v in g.pos) or abs(abs(g.quat[0]) - 1.0) > 1e-12]
        if moved and len(geoms) > 1:
            raise ConfigError(f"{where}: mesh geoms placed with their own pos/quat are not supported")
        files, scales = [], set()
        for g in geoms:
            mesh = by_name.get(g.meshname)
            if mesh is None or not mesh.file:
                raise ConfigError(f"{where}: geom mesh {g.meshname!r} has no file")
            files.append(_mesh_path(mesh.file, meshdir, where))
            scales.add(_uniform_scale(" ".join(str(float(v)) for v in mesh.scale), where))
        if len(scales) > 1:
            raise ConfigError(f"{where}: its meshes have different scales")
        mass: float | None
        if body.explicitinertial and body.mass > 0:
            mass = float(body.mass)
        else:
            masses = [float(g.mass) for g in geoms if math.isfinite(g.mass) and g.mass > 0]
            mass = sum(masses) if len(masses) == len(geoms) else None
        generic = path.stem in ("model", "object", "scene")  # e.g. Google Scanned Objects: DIR/model.xml
        stem = path.parent.name if generic else path.stem
        name = stem if len(spec.worldbody.bodies) == 1 else f"{stem}_{body.name}"
        found.append(ImportedObject(name, tuple(files), mass, scales.pop(), path, named))
    if not found:
        raise ConfigError(f"{path}: no body with a mesh geom")
    return found


def _is_mjcf(path: Path) -> bool:
    try:
        for _, el in ET.iterparse(path, events=("start",)):
            return el.tag == "mujoco"
    except (ET.ParseError, OSError):
        return False
    return False


_MESH_ATTRIBUTE = re.compile(r"""\b(?:filename|file)\s*=\s*["']([^"']+)["']""")


def _named_meshes(path: Path) -> set[Path]:
    """Every mesh file a URDF or MJCF that could not be read names (best effort, from its text:
    the file may not parse), resolved next to it as the readers would."""
    try:
        text = path.read_text(encoding="utf-8", errors="replace")
    except OSError:
        return set()
    out = set()
    for name in _MESH_ATTRIBUTE.findall(text):
        name = name.split("://", 1)[1].split("/", 1)[-1] if "://" in name else name
        if Path(name).suffix.lower() in MESH_EXTENSIONS:
            for candidate in (path.parent / name, path.parent / Path(name).name):
                out.add(candidate.resolve())
            if "meshdir" in text:  # MJCF: <compiler meshdir="...">
                for d in re.findall(r"""meshdir\s*=\s*["']([^"']*)["']""", text):
                    out.add((path.parent / d / name).resolve())
    return out


@dataclass(frozen=True)
class DatasetFormat:
    """A file format ``objects import`` reads: ``read`` gives the file's objects (a one-line
    :class:`~grasp_cell.errors.GraspCellError` when it cannot), ``accepts`` whether a file of its
    suffix is one (an ``.xml`` that is not MJCF is skipped)."""

    name: str
    read: Callable[[Path], list[ImportedObject]]
    accepts: Callable[[Path], bool] = lambda path: True


#: the dataset formats by suffix (bare STL/OBJ/PLY meshes are imported on their own after them)
FORMATS: Registry[DatasetFormat] = Registry("dataset format", {
    ".urdf": DatasetFormat("URDF", lambda path: [read_urdf(path)]),
    ".xml": DatasetFormat("MJCF", read_mjcf, _is_mjcf),
})


def discover(paths: Sequence[str | os.PathLike[str]]) -> tuple[list[ImportedObject], list[str]]:
    """Every object under ``paths`` (files, folders walked in name order) and one line per file
    that could not be read. Meshes that a URDF or MJCF uses are not imported again on their own."""
    files: list[Path] = []
    malformed: list[str] = []
    for given in paths:
        p = Path(given)
        if p.is_dir():
            files += sorted(f for f in p.rglob("*") if f.is_file())
        elif p.is_file():
            files.append(p)
        else:
            malformed.append(f"{p}: no such file or folder")
    found: list[ImportedObject] = []
    refused: set[Path] = set()
    for f in files:
        fmt = FORMATS.get(f.suffix.lower())
        try:
            if fmt is not None and fmt.accepts(f):
                found += fmt.read(f)
        except GraspCellError as exc:
            malformed.append(str(exc))
            # its meshes without its scale and mass would be another object (a 0.01-scale cube
            # imported at scale 1 weighs 10^6 times more): they are not imported on their own
            refused |= _named_meshes(f)
    used = {m.resolve() for o in found for m in (*o.meshes, *o.referenced)} | refused
    for f in files:
        if f.suffix.lower() in MESH_EXTENSIONS and f.resolve() not in used:
            found.append(ImportedObject(f.stem, (f,), None, 1.0, f))
    return found, malformed


def import_objects(paths: Sequence[str | os.PathLike[str]], *, name_prefix: str = "", mass: float | None = None,
                   density: float | None = None, scale: float = 1.0, config: ObjectsConfig | None = None,
                   progress: bool = False) -> ImportReport:
    """Find, build and check every object under ``paths`` (see the module docstring)."""
    config = config or ObjectsConfig()
    for label, v in (("--mass", mass), ("--density", density), ("--scale", scale)):
        if v is not None and (not math.isfinite(v) or v <= 0):
            raise ConfigError(f"{label} {v}: must be a positive number")
    if mass is not None and density is not None:
        raise ConfigError("--mass and --density: give one")
    found, malformed = discover(paths)
    report = ImportReport(malformed=malformed)
    limits = cell_limits(config)
    names: set[str] = set()
    bar = progress_bar(len(found), "import", enabled=progress, unit="object")
    for obj in found:
        bar.update(1)
        name = base = f"{name_prefix}{obj.name}"
        k = 2
        while name in names:  # two datasets' "model" folders: keep both
            name, k = f"{base}_{k}", k + 1
        obj = ImportedObject(name, obj.meshes, mass if mass is not None else obj.mass, obj.scale * scale, obj.source,
                             obj.referenced)
        try:
            spec = load_mesh(list(obj.meshes), mass=obj.mass, scale=obj.scale, config=config, name=name)
        except GraspCellError as exc:
            report.malformed.append(str(exc))
            continue
        built = spec.mass if obj.mass is not None or density is None else density * spec.volume
        if obj.mass is None and density is not None:
            spec = type(spec)(spec.name, built, spec.pieces, spec.rgba, spec.description)
        names.add(name)
        try:
            check_fits(spec, config, name, limits)
            check_mass(spec, limits)
        except GraspCellError as exc:
            reason = str(exc)
            report.unfit.append((name, reason[len(name) + 2:] if reason.startswith(f"{name}: ") else reason))
        report.objects.append((obj, float(built)))
    bar.close()
    return report


def _q(s: str) -> str:
    return json.dumps(s)  # a TOML basic string: JSON's escapes are TOML's


def set_toml(objects: Sequence[tuple[ImportedObject, float]], out: Path, *, description: str = "") -> str:
    """The object-set TOML of ``objects`` (object, mass [kg]), paths relative to ``out``'s folder."""
    base = out.resolve().parent

    def rel(p: Path) -> str:
        return Path(os.path.relpath(p.resolve(), base)).as_posix()

    lines = [f"# written by grasp-cell objects import: {len(objects)} object(s)"]
    if description:
        lines.append(f"description = {_q(description)}")
    for obj, mass in objects:
        meshes = [rel(m) for m in obj.meshes]
        mesh = _q(meshes[0]) if len(meshes) == 1 else "[" + ", ".join(_q(m) for m in meshes) + "]"
        lines += ["", "[[objects]]", f"name = {_q(obj.name)}", f"mesh = {mesh}", f"mass = {mass!r}",
                  f"scale = {obj.scale!r}", f"sha256 = {_q(mesh_sha256(obj.meshes))}",
                  f"source = {_q(rel(obj.source))}"]
    return "\n".join(lines) + "\n"


def write_set(objects: Sequence[tuple[ImportedObject, float]], out: str | os.PathLike[str], *,
              description: str = "") -> Path:
    """Write :func:`set_toml` to ``out`` atomically."""
    out = Path(out)
    if out.suffix.lower() != ".toml":
        raise ConfigError(f"--out {out}: the object set is a .toml file")
    if not objects:
        raise ConfigError(f"--out {out}: no object to write (nothing readable that fits)")
    return write_atomic(out, set_toml(objects, out, description=description))
