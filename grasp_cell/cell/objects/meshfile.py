"""Validation of mesh files (STL ascii/binary, OBJ, PLY) before trimesh reads them.

trimesh is lenient: it skips what it cannot parse, reads ``nan`` as a number and then merges or
drops the bad vertices, so a broken file can come out as a plausible solid. Every check here
raises :class:`~grasp_cell.errors.MeshError` with one line naming the file and what is wrong
(line number or element index where there is one). :func:`check_mesh_file` runs on the raw
bytes; :func:`check_arrays` on what trimesh parsed, before any repair.
"""

from __future__ import annotations

import re
import struct

import numpy as np

from grasp_cell.errors import MeshError

__all__ = ["check_mesh_file", "check_arrays"]

_STL_HEADER = 80
_STL_RECORD = 50  # normal, 3 vertices (12 float32) and a uint16 attribute


def check_mesh_file(data: bytes, ext: str, source: str) -> None:
    """Raise MeshError unless ``data`` is a well-formed file of type ``ext`` (".stl", ...)."""
    if not data.strip():
        raise MeshError(f"{source}: empty file")
    if ext == ".stl":
        if _is_binary_stl(data):
            _check_binary_stl(data, source)
        else:
            _check_ascii_stl(_text(data, source, "STL"), source)
    elif ext == ".obj":
        _check_obj(_text(data, source, "OBJ"), source)
    elif ext == ".ply":
        _check_ply(data, source)


def check_arrays(vertices: np.ndarray, faces: np.ndarray, source: str) -> None:
    """Raise MeshError for non-finite vertices or faces that index no vertex (parsed arrays)."""
    v = np.asarray(vertices, dtype=np.float64)
    bad: np.ndarray | list[int] = np.flatnonzero(~np.isfinite(v).all(axis=1)) if v.ndim == 2 and len(v) else []
    if len(bad):
        raise MeshError(f"{source}: vertex {int(bad[0])} is not finite "
                        f"({' '.join(f'{x:g}' for x in v[bad[0]])}); {len(bad)} such vertices")
    f = np.asarray(faces)
    if f.size and (f.min() < 0 or f.max() >= len(v)):
        raise MeshError(f"{source}: a face refers to vertex {int(f.max() if f.max() >= len(v) else f.min())} "
                        f"but the file has {len(v)} vertices")


def _text(data: bytes, source: str, kind: str) -> str:
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise MeshError(f"{source}: not a text {kind} file (byte {exc.start} is not UTF-8)") from None


# ---- STL --------------------------------------------------------------------------------------


def _is_binary_stl(data: bytes) -> bool:
    """Binary when the size matches the header's count, or the file does not start with 'solid'
    (binary headers may start with 'solid' too, so the size decides first)."""
    if len(data) >= _STL_HEADER + 4:
        (count,) = struct.unpack_from("<I", data, _STL_HEADER)
        if len(data) == _STL_HEADER + 4 + _STL_RECORD * count:
            return True
    return not data.lstrip()[:5].lower() == b"solid"


def _check_binary_stl(data: bytes, source: str) -> None:
    if len(data) < _STL_HEADER + 4:
        raise MeshError(f"{source}: truncated binary STL: {len(data)} bytes, shorter than the "
                        f"{_STL_HEADER + 4}-byte header")
    (count,) = struct.unpack_from("<I", data, _STL_HEADER)
    if count == 0:
        raise MeshError(f"{source}: binary STL with 0 triangles")
    body = len(data) - _STL_HEADER - 4
    if body < _STL_RECORD * count:
        raise MeshError(f"{source}: truncated binary STL: the header announces {count} triangles, "
                        f"the file holds {body // _STL_RECORD} complete ones ({len(data)} bytes)")
    if body > _STL_RECORD * count:
        raise MeshError(f"{source}: binary STL with {body - _STL_RECORD * count} bytes after the "
                        f"{count} triangles its header announces")
    records = np.frombuffer(data, dtype=np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")]),
                            count=count, offset=_STL_HEADER + 4)
    bad = np.flatnonzero(~np.isfinite(records["v"]).all(axis=(1, 2)))
    if len(bad):
        raise MeshError(f"{source}: triangle {int(bad[0])} has a vertex that is not finite "
                        f"({len(bad)} such triangles)")


_STL_NUMBER = r"\s+(\S+)\s+(\S+)\s+(\S+)\s*$"
#: the ASCII STL lines that are fixed words
_STL_LINES = {"outer": "outer loop", "endloop": "endloop", "endfacet": "endfacet"}


def _numbers(line: str, lineno: int, what: str, source: str) -> None:
    parts = line.split()[-3:]
    try:
        values = [float(p) for p in parts]
    except ValueError:
        raise MeshError(f"{source}: line {lineno}: {what} {' '.join(parts)!r} is not three numbers") from None
    if not all(np.isfinite(values)):
        raise MeshError(f"{source}: line {lineno}: {what} {' '.join(parts)} is not finite")


def _check_ascii_stl(text: str, source: str) -> None:
    """The grammar: solid, then facets (facet normal, outer loop, 3 vertices, endloop,
    endfacet), then endsolid. A file that stops before endsolid is truncated."""
    lines = [(i + 1, ln.strip()) for i, ln in enumerate(text.splitlines()) if ln.strip()]
    if not lines or not lines[0][1].lower().startswith("solid"):
        raise MeshError(f"{source}: not an STL file (neither binary nor starting with 'solid')")
    expect = ("facet", "outer", "vertex", "vertex", "vertex", "endloop", "endfacet")
    facets, k = 0, 0
    for lineno, line in lines[1:]:
        word = line.split()[0].lower()
        if k == 0 and word == "endsolid":
            if facets == 0:
                raise MeshError(f"{source}: ASCII STL with no facets")
            return
        if word != expect[k]:
            raise MeshError(f"{source}: line {lineno}: expected '{expect[k]}', found {line[:40]!r}")
        if word == "facet":
            if not re.match(r"facet\s+normal" + _STL_NUMBER, line, re.IGNORECASE):
                raise MeshError(f"{source}: line {lineno}: expected 'facet normal NX NY NZ', found {line[:40]!r}")
        elif word in ("outer", "endloop", "endfacet") and " ".join(line.lower().split()) != _STL_LINES[word]:
            raise MeshError(f"{source}: line {lineno}: expected '{_STL_LINES[word]}', found {line[:40]!r}")
        elif word == "vertex":
            if len(line.split()) != 4:
                raise MeshError(f"{source}: line {lineno}: expected 'vertex X Y Z', found {line[:40]!r}")
            _numbers(line, lineno, "vertex", source)
        k = (k + 1) % len(expect)
        facets += k == 0
    where = f"inside facet {facets + 1}" if k else f"after {facets} complete facets"
    raise MeshError(f"{source}: truncated ASCII STL: the file ends {where} without 'endsolid'")


# ---- OBJ --------------------------------------------------------------------------------------

#: statements of the OBJ format that carry no geometry we use (skipped, not refused)
_OBJ_OTHER = {"vt", "vn", "vp", "g", "o", "s", "l", "p", "usemtl", "mtllib", "cstype", "deg", "bmat",
              "step", "curv", "curv2", "surf", "parm", "trim", "hole", "scrv", "sp", "end", "con",
              "mg", "bevel", "c_interp", "d_interp", "lod", "shadow_obj", "trace_obj", "ctech", "stech"}


def _check_obj(text: str, source: str) -> None:
    n_faces = 0
    defined = {"v": 0, "vt": 0, "vn": 0}  # how many of each were read so far
    for lineno, raw in enumerate(text.splitlines(), start=1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        word, *rest = line.split()
        if word == "v":
            # x y z, optionally w or r g b
            if len(rest) not in (3, 4, 6, 7):
                raise MeshError(f"{source}: line {lineno}: a vertex needs 3 coordinates, found {line[:40]!r}")
            try:
                values = [float(x) for x in rest]
            except ValueError:
                raise MeshError(f"{source}: line {lineno}: vertex {line[2:42]!r} is not numbers") from None
            if not all(np.isfinite(values)):
                raise MeshError(f"{source}: line {lineno}: vertex {' '.join(rest[:3])} is not finite")
            defined["v"] += 1
        elif word == "f":
            if len(rest) < 3:
                raise MeshError(f"{source}: line {lineno}: a face needs 3 vertices, found {line[:40]!r}")
            for ref in rest:
                parts = ref.split("/")  # v, v/vt, v//vn or v/vt/vn
                if len(parts) > 3 or not parts[0]:
                    raise MeshError(f"{source}: line {lineno}: face vertex {ref!r} is not v[/vt[/vn]]")
                for kind, part in zip(("v", "vt", "vn"), parts):
                    if not part and kind == "vt":
                        continue
                    try:
                        index = int(part)
                    except ValueError:
                        raise MeshError(f"{source}: line {lineno}: face vertex {ref!r} is not v[/vt[/vn]] "
                                        "indices") from None
                    # 1-based; negative counts back from the last one read
                    if index == 0 or abs(index) > defined[kind]:
                        raise MeshError(f"{source}: line {lineno}: face refers to {kind} {index}, "
                                        f"but only {defined[kind]} are defined before it")
            n_faces += 1
        elif word in ("vt", "vn"):
            defined[word] += 1
        elif word not in _OBJ_OTHER:
            raise MeshError(f"{source}: line {lineno}: not an OBJ statement: {line[:40]!r}")
    if n_faces == 0:
        raise MeshError(f"{source}: OBJ file with no faces ({defined['v']} vertices)")


# ---- PLY --------------------------------------------------------------------------------------

_PLY_SIZES = {"char": 1, "uchar": 1, "int8": 1, "uint8": 1, "short": 2, "ushort": 2, "int16": 2,
              "uint16": 2, "int": 4, "uint": 4, "int32": 4, "uint32": 4, "float": 4, "float32": 4,
              "double": 8, "float64": 8}


def _check_ply(data: bytes, source: str) -> None:
    """The header (format, elements, properties) and the body's size against it."""
    end = data.find(b"end_header")
    if not data.startswith(b"ply") or end < 0:
        raise MeshError(f"{source}: not a PLY file (no 'ply' ... 'end_header' header)")
    try:
        header = data[:end].decode("ascii").splitlines()
    except UnicodeDecodeError:
        raise MeshError(f"{source}: PLY header is not ASCII text") from None
    body = data[end + len(b"end_header"):]
    body = body[2:] if body.startswith(b"\r\n") else body[1:]
    fmt = None
    elements: list[tuple[str, int, list[list[str]]]] = []
    for lineno, line in enumerate(header[1:], start=2):
        words = line.split()
        if not words or words[0] in ("comment", "obj_info"):
            continue
        if words[0] == "format" and len(words) == 3:
            fmt = words[1]
        elif words[0] == "element" and len(words) == 3 and words[2].isdigit():
            elements.append((words[1], int(words[2]), []))
        elif (words[0] == "property" and elements
              and ((len(words) == 3 and words[1] in _PLY_SIZES)
                   or (len(words) == 5 and words[1] == "list" and words[2] in _PLY_SIZES
                       and words[3] in _PLY_SIZES))):
            elements[-1][2].append(words[1:])
        else:
            raise MeshError(f"{source}: PLY header line {lineno}: cannot read {line[:40]!r}")
    if fmt not in ("ascii", "binary_little_endian", "binary_big_endian"):
        raise MeshError(f"{source}: PLY header has no valid 'format' line")
    counts = {name: n for name, n, _ in elements}
    props = {name: [p[-1] for p in ps] for name, _, ps in elements}
    if not {"x", "y", "z"} <= set(props.get("vertex", ())):
        raise MeshError(f"{source}: PLY file has no 'vertex' element with x, y, z properties")
    if counts.get("face", 0) == 0:
        raise MeshError(f"{source}: PLY file with no faces")
    if fmt == "ascii":
        _check_ply_ascii(body, elements, source)
    else:
        _check_ply_binary(body, elements, "<" if fmt.endswith("little_endian") else ">", source)


def _check_ply_ascii(body: bytes, elements: list, source: str) -> None:
    try:
        rows = [r.split() for r in body.decode("ascii").splitlines() if r.strip()]
    except UnicodeDecodeError:
        raise MeshError(f"{source}: ASCII PLY body holds non-text bytes") from None
    row = 0
    for name, count, ps in elements:
        for i in range(count):
            if row >= len(rows):
                raise MeshError(f"{source}: truncated PLY: {name} {i} of {count} is missing")
            words = rows[row]
            try:
                values = [float(w) for w in words]
            except ValueError:
                raise MeshError(f"{source}: PLY {name} {i}: {' '.join(words)[:40]!r} is not numbers") from None
            need = 0  # values this element's properties take: 1 each, a list 1 + its length
            for p in ps:
                if p[0] == "list" and need < len(values):
                    if values[need] < 0 or values[need] != int(values[need]):
                        raise MeshError(f"{source}: PLY {name} {i}: list length {words[need]!r} is not a count")
                    need += int(values[need])
                need += 1
            if len(words) != need:
                raise MeshError(f"{source}: PLY {name} {i}: {len(words)} values, expected {need}")
            if name == "vertex" and not np.isfinite(values).all():
                raise MeshError(f"{source}: PLY vertex {i} is not finite ({' '.join(words)})")
            row += 1
    if row < len(rows):
        raise MeshError(f"{source}: PLY body has {len(rows) - row} lines more than its header announces")


def _check_ply_binary(body: bytes, elements: list, order: str, source: str) -> None:
    pos = 0
    codes = {1: "b", 2: "h", 4: "i", 8: "q"}
    for name, count, ps in elements:
        fixed = all(p[0] != "list" for p in ps)
        if fixed:
            stride = sum(_PLY_SIZES[p[0]] for p in ps)
            if len(body) < pos + stride * count:
                raise MeshError(f"{source}: truncated PLY: the header announces {count} {name} "
                                f"elements, the file holds {(len(body) - pos) // max(stride, 1)}")
            if name == "vertex":
                dtype = np.dtype([(p[1], order + _np_code(p[0])) for p in ps])
                v = np.frombuffer(body, dtype=dtype, count=count, offset=pos)
                xyz = np.stack([v["x"], v["y"], v["z"]], axis=1).astype(np.float64)
                bad = np.flatnonzero(~np.isfinite(xyz).all(axis=1))
                if len(bad):
                    raise MeshError(f"{source}: PLY vertex {int(bad[0])} is not finite ({len(bad)} such vertices)")
            pos += stride * count
            continue
        for i in range(count):
            for p in ps:
                if p[0] != "list":
                    pos += _PLY_SIZES[p[0]]
                    continue
                size = _PLY_SIZES[p[1]]
                if len(body) < pos + size:
                    raise MeshError(f"{source}: truncated PLY: {name} {i} of {count} is missing")
                signed = p[1] in ("char", "int8", "short", "int16", "int", "int32")
                code = codes[size] if signed else codes[size].upper()
                (n,) = struct.unpack_from(order + code, body, pos)
                pos += size + n * _PLY_SIZES[p[2]]
            if pos > len(body):
                raise MeshError(f"{source}: truncated PLY: {name} {i} of {count} is cut short")
    if pos < len(body) and body[pos:].strip():
        raise MeshError(f"{source}: PLY body has {len(body) - pos} bytes more than its header announces")


def _np_code(kind: str) -> str:
    size = _PLY_SIZES[kind]
    if kind in ("float", "float32", "double", "float64"):
        return f"f{size}"
    return f"{'u' if kind.startswith('u') else 'i'}{size}"
