"""Objects from mesh files (STL / OBJ / PLY): read and checked, decomposed into convex pieces
with CoACD (cached on disk) when not convex, put on their resting face."""

from __future__ import annotations

import hashlib
import io
import json
import os
import zipfile
from collections.abc import Sequence
from dataclasses import asdict
from pathlib import Path
from typing import Any, cast

import numpy as np
import trimesh

from grasp_cell._io import write_atomic
from grasp_cell.cell.objects.catalogue import WHITE
from grasp_cell.cell.objects.meshfile import check_arrays, check_mesh_file
from grasp_cell.cell.objects.solids import (
    ObjectSpec,
    Piece,
    centre_of_mass,
    check_mass_scale,
    freeze,
    hull,
    piece_volume,
    resting_rotation,
    to_object_frame,
)
from grasp_cell.config import ObjectsConfig
from grasp_cell.errors import MeshError

MESH_EXTENSIONS = (".stl", ".obj", ".ply")
#: bump when the decomposition output format or pipeline changes (part of the cache key)
_CACHE_VERSION = 1
#: a mesh with fewer edges shared by exactly two faces than this fraction is a triangle soup
_MIN_SHARED_EDGE_FRACTION = 0.5


# ------------------------------------------------------------------------------------------------
# meshes from files


def cache_dir(config: ObjectsConfig | None = None) -> Path:
    """The decomposition cache: config.cache_dir, else $GRASP_CELL_CACHE, else ~/.cache/grasp_cell."""
    config = config or ObjectsConfig()
    if config.cache_dir is not None:
        return Path(config.cache_dir)
    env = os.environ.get("GRASP_CELL_CACHE")
    return Path(env) if env else Path.home() / ".cache" / "grasp_cell"


def _cache_key(data: bytes, scale: float, params: dict) -> str:
    h = hashlib.sha256()
    h.update(data)
    h.update(json.dumps({"scale": repr(float(scale)), "params": params, "version": _CACHE_VERSION},
                        sort_keys=True).encode())
    return h.hexdigest()


def _read_cache(path: Path) -> list[Piece] | None:
    try:
        with np.load(path) as z:
            n = int(z["n"])
            return [(z[f"v{i}"].astype(np.float64), z[f"f{i}"].astype(np.int32)) for i in range(n)]
    except (OSError, KeyError, ValueError, EOFError, zipfile.BadZipFile):
        return None  # missing or corrupt: recompute (and overwrite)


def _write_cache(path: Path, pieces: Sequence[Piece]) -> None:
    arrays: dict[str, Any] = {"n": np.array(len(pieces))}
    for i, (v, f) in enumerate(pieces):
        arrays[f"v{i}"], arrays[f"f{i}"] = v, f
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    # readers never see a half-written file, concurrent writers race harmlessly
    write_atomic(path, buf.getvalue())


def _coacd() -> Any:
    """CoACD, imported when a mesh is first decomposed, and after MuJoCo: CoACD's C++ runtime,
    loaded before the libraries that come after it, breaks their ``std::regex`` (Ray's GCS client
    then aborts the process: "Invalid range in brace expression")."""
    import coacd  # noqa: PLC0415
    import mujoco  # noqa: F401, PLC0415

    return coacd


def _decompose(mesh: trimesh.Trimesh, config: ObjectsConfig) -> list[Piece]:
    coacd = _coacd()
    coacd.set_log_level("error")
    d = asdict(config.decomposition)
    d.pop("convex_volume_ratio")
    parts = coacd.run_coacd(coacd.Mesh(np.asarray(mesh.vertices), np.asarray(mesh.faces)),
                            preprocess_mode="off", **d)
    pieces = []
    for v, _ in parts:
        try:
            piece = hull(v)
        except Exception:  # qhull refuses a flat sliver; it carries no volume anyway
            continue
        if piece_volume(*piece) > 0.0:
            pieces.append(piece)
    if not pieces:
        raise ValueError("CoACD returned no solid piece")
    return pieces


def _decomposed(mesh: trimesh.Trimesh, data: bytes, scale: float, config: ObjectsConfig) -> tuple[list[Piece], bool]:
    """Convex pieces of a watertight, non-convex mesh, from the cache when possible; (pieces, hit)."""
    params = asdict(config.decomposition)
    path = cache_dir(config) / "pieces" / f"{_cache_key(data, scale, params)}.npz"
    cached = _read_cache(path)
    if cached is not None:
        return cached, True
    pieces = _decompose(mesh, config)
    _write_cache(path, pieces)
    return pieces, False


def _shared_edge_fraction(mesh: trimesh.Trimesh) -> float:
    _, counts = np.unique(mesh.edges_sorted, axis=0, return_counts=True)
    return float((counts == 2).mean()) if len(counts) else 0.0


def _obj_convex_parts(data: bytes, scale: float, ratio: float) -> list[Piece] | None:
    """The convex parts of an OBJ made of several objects (``o``/``g`` groups), each convex
    (volume >= ``ratio`` of its hull): the pieces as the file's author cut them, with no
    decomposition. None for one group, or when a group is open or not convex."""
    verts: list[list[float]] = []
    groups: list[list[list[int]]] = [[]]
    for raw in data.decode("utf-8", "replace").splitlines():
        words = raw.split("#", 1)[0].split()
        if not words:
            continue
        if words[0] == "v" and len(words) >= 4:
            verts.append([float(x) for x in words[1:4]])
        elif words[0] in ("o", "g"):
            if groups[-1]:
                groups.append([])
        elif words[0] == "f" and len(words) >= 4:
            idx = [int(w.split("/")[0]) for w in words[1:]]
            idx = [i - 1 if i > 0 else len(verts) + i for i in idx]
            groups[-1].extend([idx[0], idx[k], idx[k + 1]] for k in range(1, len(idx) - 1))
    groups = [g for g in groups if g]
    if len(groups) < 2:
        return None
    v_all = np.asarray(verts, float) * scale
    pieces = []
    for g in groups:
        faces = np.asarray(g, np.int64)
        used, inverse = np.unique(faces, return_inverse=True)
        part = trimesh.Trimesh(v_all[used], inverse.reshape(-1, 3), process=True)
        if not part.is_watertight or len(part.vertices) < 4:
            return None
        try:
            piece = hull(part.vertices)
        except Exception:  # qhull refuses a flat part: not a solid piece
            return None
        if abs(part.volume) < ratio * piece_volume(*piece):
            return None
        pieces.append(piece)
    return pieces


def _file_pieces(p: Path, scale: float, config: ObjectsConfig) -> tuple[list[Piece], str, bytes]:
    """One mesh file's convex pieces in the file's frame (scaled), how they were made, its bytes."""
    ext = p.suffix.lower()
    if p.is_dir():
        raise MeshError(f"{p}: a folder, not a mesh file (give an .stl, .obj or .ply file)")
    if ext not in MESH_EXTENSIONS:
        raise MeshError(f"{p}: unsupported mesh extension {p.suffix!r} (expected one of {', '.join(MESH_EXTENSIONS)})")
    try:
        data = p.read_bytes()
    except OSError as exc:
        raise MeshError(f"{p}: cannot read file ({exc.strerror or exc})") from None
    # trimesh skips or repairs what it cannot parse (a nan vertex is merged away): check the file
    # itself, then what trimesh parsed before any repair
    check_mesh_file(data, ext, str(p))
    try:
        raw = trimesh.load(io.BytesIO(data), file_type=ext[1:], force="mesh", process=False)
    except Exception as exc:  # trimesh raises many types for malformed files
        why = str(exc).splitlines()[0] if str(exc) else ""
        raise MeshError(f"{p}: not a readable {ext[1:].upper()} mesh ({type(exc).__name__}: {why})") from None
    if not isinstance(raw, trimesh.Trimesh) or len(raw.faces) == 0:
        raise MeshError(f"{p}: contains no triangles")
    check_arrays(raw.vertices, raw.faces, str(p))
    # parsed again as before the checks existed, so that the same files give the same pieces
    mesh = cast(trimesh.Trimesh, trimesh.load(io.BytesIO(data), file_type=ext[1:], force="mesh", process=True))
    mesh.apply_scale(scale)
    mesh.update_faces(mesh.nondegenerate_faces())
    mesh.remove_unreferenced_vertices()
    extents = mesh.extents if len(mesh.vertices) else np.zeros(3)
    if len(mesh.faces) < 4 or float(np.min(extents)) < 1e-4:
        raise MeshError(f"{p}: degenerate mesh (flat or fewer than 4 faces), not a solid")
    shared = _shared_edge_fraction(mesh)
    if shared < _MIN_SHARED_EDGE_FRACTION:
        raise MeshError(f"{p}: triangle soup ({shared:.0%} of edges shared by two faces), not a solid; "
                        "export it as a closed mesh")
    ratio = config.decomposition.convex_volume_ratio
    parts = _obj_convex_parts(data, scale, ratio) if ext == ".obj" else None
    if parts is not None:
        return parts, f"{len(parts)} convex parts of the file", data
    if mesh.is_watertight:
        if mesh.volume < 0:
            mesh.invert()
        convex = mesh.convex_hull
        if mesh.volume >= ratio * convex.volume:
            return [hull(mesh.vertices)], "convex: 1 piece", data
        try:
            pieces, hit = _decomposed(mesh, data, scale, config)
        except ValueError as exc:
            raise MeshError(f"{p}: convex decomposition failed ({exc})") from None
        return pieces, f"CoACD: {len(pieces)} pieces{' (cached)' if hit else ''}", data
    open_edges = int(len(mesh.edges_sorted) - 2 * np.count_nonzero(
        np.unique(mesh.edges_sorted, axis=0, return_counts=True)[1] == 2))
    # an open surface has no inside, so no volume, centre of mass or decomposition: its
    # convex hull is the one solid it defines unambiguously
    return [hull(mesh.vertices)], f"open mesh ({open_edges} unpaired edges): replaced by its convex hull, 1 piece", data


def mesh_sha256(paths: str | os.PathLike[str] | Sequence[str | os.PathLike[str]]) -> str:
    """sha256 of a mesh file's bytes; of several files, of their digests in order."""
    files = [paths] if isinstance(paths, (str, os.PathLike)) else list(paths)
    digests = [hashlib.sha256(Path(f).read_bytes()).hexdigest() for f in files]
    if len(digests) == 1:
        return digests[0]
    return hashlib.sha256("\n".join(digests).encode()).hexdigest()


def load_mesh(path: str | os.PathLike[str] | Sequence[str | os.PathLike[str]], *, mass: float | None = None,
              scale: float | None = None, config: ObjectsConfig | None = None,
              name: str | None = None) -> ObjectSpec:
    """An object from an STL, OBJ or PLY file, or from several (the parts of one body, in one
    frame: an MJCF body's collision meshes).

    ``scale`` converts the files' units to metres (default 1). Without ``mass`` the mass is
    ``config.default_density_kg_m3`` times the volume. An OBJ of several objects (``o``/``g``),
    each convex, keeps them as its pieces; other watertight non-convex meshes are decomposed with
    CoACD (cached); open meshes become their convex hull (said in the description); triangle
    soups and degenerate meshes are refused. The resting pose is the stable face of lowest centre
    of mass (see ``resting_rotation``). Not checked against the gripper:
    :func:`grasp_cell.cell.objects.lookup.load_mesh` does that (``objects import`` reports it itself).
    """
    config = config or ObjectsConfig()
    check_mass_scale(mass, scale)
    scale = 1.0 if scale is None else float(scale)
    files = [Path(path)] if isinstance(path, (str, os.PathLike)) else [Path(f) for f in path]
    if not files:
        raise MeshError("no mesh file given")
    p = files[0]
    pieces: list[Piece] = []
    hows = []
    for f in files:
        got, how, _ = _file_pieces(f, scale, config)
        pieces += got
        hows.append(how)
    if len(files) == 1:
        how = hows[0]
    else:
        how = f"{len(files)} files, {len(pieces)} pieces"
    notes = []
    com, volume = centre_of_mass(pieces)
    try:
        rot = resting_rotation(np.concatenate([v for v, _ in pieces]), com, config.min_tip_angle_rad)
    except ValueError as exc:
        raise MeshError(f"{p}: {exc}") from None
    pieces = to_object_frame(pieces, rot)
    if mass is None:
        mass = config.default_density_kg_m3 * volume
        notes.append(f"mass from {config.default_density_kg_m3:g} kg/m^3")
    label = p.name if len(files) == 1 else f"{p.parent.name}/ ({len(files)} meshes)"
    desc = f"mesh {label} x{scale:g} ({how}{'; ' + '; '.join(notes) if notes else ''})"
    return ObjectSpec(name or p.stem, float(mass), freeze(pieces), WHITE, desc)
