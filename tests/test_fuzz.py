"""Malformed inputs of every kind a user hands the CLI: mesh files (STL ascii and
binary, OBJ, PLY), memory files, images, object-set files and realism profiles, at least 30 of
each, generated here.

Each must give exit status 2, exactly one line on stderr, no traceback, and leave nothing in
the output folder. The cases run in-process (one CLI call each, a few ms); a few also run as a
fresh ``python -m grasp_cell`` to check that nothing reaches the user at interpreter level.
"""

from __future__ import annotations

import dataclasses
import json
import os
import shutil
import struct
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import pytest
import trimesh

from grasp_cell.cli import main
from grasp_cell.grasping.learner.memory import Memory

MIN_CASES = 30
_BOX = trimesh.creation.box((0.04, 0.03, 0.02))  # 12 triangles: cheap to load, never decomposed


def _rng(seed: int) -> np.random.Generator:
    return np.random.default_rng(seed)


def _garbage(seed: int, n: int) -> bytes:
    return _rng(seed).integers(0, 256, n, dtype=np.uint8).tobytes()


# ---- meshes -------------------------------------------------------------------------------------


def _binary_stl() -> dict[str, bytes]:
    good = trimesh.exchange.stl.export_stl(_BOX)
    n = len(good)
    cases = {f"cut{k}.stl": good[:k] for k in (1, 40, 80, 83, 84, 85, 100, 133, 134, 200, 333, 400, n - 50, n - 1)}
    for i, count in enumerate((13, 24, 1000, 2**32 - 1)):
        cases[f"count{i}.stl"] = good[:80] + struct.pack("<I", count) + good[84:]
    cases["zero.stl"] = good[:80] + struct.pack("<I", 0)
    for i, (tri, value) in enumerate([(0, np.nan), (5, np.inf), (11, -np.inf), (3, np.nan), (7, 1e39)]):
        data = bytearray(good)
        at = 84 + 50 * tri + 12 + 4 * (i % 9)  # one coordinate of one of its vertices
        with np.errstate(over="ignore"):  # 1e39 becomes inf in float32: that is the point
            data[at:at + 4] = np.array([value]).astype("<f4").tobytes()
        cases[f"nonfinite{i}.stl"] = bytes(data)
    cases["trailing.stl"] = good + b"\0" * 7
    cases["flat.stl"] = trimesh.exchange.stl.export_stl(
        trimesh.Trimesh(_BOX.vertices * [1, 1, 0], _BOX.faces, process=False))
    for i in range(5):
        cases[f"garbage{i}.stl"] = _garbage(100 + i, 50 + 97 * i)
    cases["empty.stl"] = b""
    return cases


def _ascii_stl() -> dict[str, bytes]:
    good = trimesh.exchange.stl.export_stl_ascii(_BOX)
    lines = good.splitlines()
    cases = {f"cutline{k}.stl": "\n".join(lines[:k]) + "\n" for k in (1, 2, 5, 8, 9, 30, 43, 44, 60, len(lines) - 1)}
    first_vertex = next(i for i, ln in enumerate(lines) if ln.strip().startswith("vertex"))

    def vertex(text: str) -> str:
        out = list(lines)
        out[first_vertex] = "      vertex " + text
        return "\n".join(out) + "\n"

    for i, text in enumerate(("nan 0 0", "0 inf 0", "0 0 -inf", "NaN NaN NaN", "abc 0 0", "0 0",
                              "1e 2 3", "0 0 0 0", "--1 0 0", "0x10 0 0")):
        cases[f"vertex{i}.stl"] = vertex(text)
    for i, (old, new) in enumerate((("outer loop", "outer lop"), ("endloop", "end loop"),
                                    ("facet normal", "facet"), ("endfacet", "endfacets"),
                                    ("vertex", "vertice"))):
        cases[f"keyword{i}.stl"] = good.replace(old, new, 1)
    cases["nofacets.stl"] = "solid empty\nendsolid empty\n"
    cases["nonutf8.stl"] = "solid x\n" + "\n".join(lines[1:5]) + "\n"
    cases["spaces.stl"] = "   \n\t\n"
    cases["truncated_word.stl"] = good[: good.index("endloop") + 3]
    out = {k: v.encode() for k, v in cases.items()}
    out["nonutf8.stl"] = b"solid x\n  facet normal 0 0 1\n \xff\xfe\x80 vertex\n"
    out["binarybody.stl"] = b"solid x\n" + _garbage(7, 300)
    return out


def _obj() -> dict[str, bytes]:
    good = trimesh.exchange.obj.export_obj(_BOX)
    lines = good.splitlines()
    vi = next(i for i, ln in enumerate(lines) if ln.startswith("v "))
    fi = next(i for i, ln in enumerate(lines) if ln.startswith("f "))

    def at(i: int, text: str) -> str:
        out = list(lines)
        out[i] = text
        return "\n".join(out) + "\n"

    cases = {}
    for k, text in enumerate(("v nan 0 0", "v 0 inf 0", "v 0 0 -inf", "v 1e999 0 0", "v a b c", "v 0 0",
                              "v 0,1 0 0", "v", "v 0 0 0 0 0")):
        cases[f"vertex{k}.obj"] = at(vi, text)
    for k, text in enumerate(("f 1 2 99", "f 0 1 2", "f -99 1 2", "f 1 2", "f a b c", "f 1/x 2 3", "f")):
        cases[f"face{k}.obj"] = at(fi, text)
    for k, text in enumerate(("hello world", "vx 0 0 0", "<html>", "{json: 1}", "PK\x03\x04")):
        cases[f"statement{k}.obj"] = at(vi, text)
    cases["nofaces.obj"] = "\n".join(ln for ln in lines if not ln.startswith("f ")) + "\n"
    cases["cut_in_vertices.obj"] = "\n".join(lines[: vi + 3]) + "\n"
    cases["faces_first.obj"] = "f 1 2 3\n" + good
    cases["empty.obj"] = ""
    cases["comments.obj"] = "# only a comment\n"
    cases["flat.obj"] = trimesh.exchange.obj.export_obj(trimesh.Trimesh(_BOX.vertices * [1, 0, 1], _BOX.faces, process=False))
    out = {k: v.encode() for k, v in cases.items()}
    for k in range(4):
        out[f"garbage{k}.obj"] = _garbage(200 + k, 64 + 50 * k)
    out["latin1.obj"] = "v 0 0 0 # caf\xe9\n".encode("latin-1") + good.encode()
    return out


def _ply() -> dict[str, bytes]:
    text = trimesh.exchange.ply.export_ply(_BOX, encoding="ascii").decode()
    binary = trimesh.exchange.ply.export_ply(_BOX, encoding="binary")
    header, body = text.split("end_header\n")
    rows = body.splitlines()
    cases: dict[str, bytes] = {}
    for k in (0, 3, 8, 12, len(rows) - 1):
        cases[f"ascii_cut{k}.ply"] = (header + "end_header\n" + "\n".join(rows[:k]) + "\n").encode()

    def row(i: int, new: str) -> bytes:
        r = list(rows)
        r[i] = new
        return (header + "end_header\n" + "\n".join(r) + "\n").encode()

    for k, new in enumerate(("nan 0 0", "0 inf 0", "a b c", "0 0", "0 0 0 0")):
        cases[f"ascii_vertex{k}.ply"] = row(0, new)
    cases["ascii_face_index.ply"] = row(8, "3 0 1 99")
    cases["ascii_face_count.ply"] = row(8, "5 0 1 2")
    cases["ascii_extra_rows.ply"] = (text + "1 2 3\n").encode()
    for k, (old, new) in enumerate((("element vertex 8", "element vertex 9"), ("element face 12", "element face 13"),
                                    ("format ascii 1.0", "format text 1.0"), ("end_header", "end_head"),
                                    ("property float x", "property float"), ("element face 12", "element face 0"),
                                    ("property float z", "property float w"), ("ply\n", "pyl\n"))):
        cases[f"header{k}.ply"] = text.replace(old, new, 1).encode()
    end = binary.index(b"end_header\n") + len(b"end_header\n")
    for k in (1, 20, 95, 96, 120, len(binary) - end - 1):
        cases[f"binary_cut{k}.ply"] = binary[: end + k]
    for k, value in enumerate((np.nan, np.inf, -np.inf)):
        data = bytearray(binary)
        data[end + 4 * (k + 1): end + 4 * (k + 2)] = np.array([value], np.float32).tobytes()
        cases[f"binary_nonfinite{k}.ply"] = bytes(data)
    cases["binary_trailing.ply"] = binary + b"garbage!"
    cases["binary_header.ply"] = binary[:end]
    cases["empty.ply"] = b""
    cases["garbage.ply"] = b"ply\n" + _garbage(300, 200)
    return cases


MESHES: dict[str, Callable[[], dict[str, bytes]]] = {
    "stl_binary": _binary_stl, "stl_ascii": _ascii_stl, "obj": _obj, "ply": _ply,
}


# ---- memory files -------------------------------------------------------------------------------


def _memory_dict() -> dict:
    m = Memory()
    for i in range(4):
        m.record(grade=97.0, quality=(0.02 * i, -0.03 * i, 0.1 * i), f1=0.01 * i, f2=0.1 * i)
    return json.loads(json.dumps(m.to_dict()))


def _memories() -> dict[str, bytes]:
    def mutated(change: Callable[[dict], object]) -> bytes:
        d = _memory_dict()
        change(d)
        return json.dumps(d).encode()

    cases: dict[str, bytes] = {}
    fields = ("f1", "f2", "a1", "a2", "d9", "average", "neighbourhood")
    for k, field in enumerate(fields):
        cases[f"nan_{field}.json"] = mutated(lambda d, f=field: d["examples"][1].__setitem__(f, float("nan")))
        cases[f"str_{field}.json"] = mutated(lambda d, f=field: d["examples"][0].__setitem__(f, "1.0"))
        cases[f"missing_{field}.json"] = mutated(lambda d, f=field: d["examples"][2].pop(f))
    for k, (key, value) in enumerate((("id", -1), ("id", 2.5), ("id", None), ("matched", 0), ("matched", True))):
        cases[f"example_{key}{k}.json"] = mutated(lambda d, kk=key, v=value: d["examples"][0].__setitem__(kk, v))
    cases["dup_id.json"] = mutated(lambda d: d["examples"][1].__setitem__("id", d["examples"][0]["id"]))
    cases["next_id.json"] = mutated(lambda d: d.__setitem__("next_id", 0))
    cases["n_good.json"] = mutated(lambda d: d.__setitem__("n_good", d["n_trials"] + 1))
    cases["n_trials.json"] = mutated(lambda d: d.__setitem__("n_trials", -3))
    cases["examples_dict.json"] = mutated(lambda d: d.__setitem__("examples", {"0": 1}))
    cases["example_list.json"] = mutated(lambda d: d["examples"].__setitem__(0, [1, 2]))
    cases["config_nan.json"] = mutated(lambda d: d["config"].__setitem__("store_grade", float("inf")))
    cases["config_boxes.json"] = mutated(lambda d: d["config"].__setitem__("box_sizes", "3,6,9"))
    cases["config_unknown.json"] = mutated(lambda d: d["config"].__setitem__("speed", 1))
    cases["config_missing.json"] = mutated(lambda d: d.pop("config"))
    cases["version.json"] = mutated(lambda d: d.__setitem__("version", 2))
    cases["format.json"] = mutated(lambda d: d.__setitem__("format", "other"))
    good = json.dumps(_memory_dict()).encode()
    for k in (0, 1, 50, len(good) // 2, len(good) - 1):
        cases[f"cut{k}.json"] = good[:k]
    cases["list.json"] = b"[1, 2, 3]"
    cases["binary.json"] = _garbage(400, 500)
    cases["utf16.json"] = json.dumps(_memory_dict()).encode("utf-16")
    cases["nested.json"] = b"[" * 200_000
    return cases


# ---- images -------------------------------------------------------------------------------------


def _images() -> dict[str, bytes]:
    scene = np.zeros((120, 160), np.uint8)
    cv2.circle(scene, (80, 60), 25, 230, -1)
    png = cv2.imencode(".png", scene)[1].tobytes()
    jpg = cv2.imencode(".jpg", scene)[1].tobytes()
    cases: dict[str, bytes] = {}
    for k in (1, 8, 16, 33, 60, len(png) // 2, len(png) - 12, len(png) - 1):
        cases[f"png_cut{k}.png"] = png[:k]
    for k in (2, 100, len(jpg) // 3, len(jpg) // 2, len(jpg) - 10):
        cases[f"jpg_cut{k}.jpg"] = jpg[:k]
    data = bytearray(png)
    data[40:60] = b"\0" * 20  # a corrupt compressed stream (CRC fails)
    cases["png_corrupt.png"] = bytes(data)
    for k in range(4):
        cases[f"garbage{k}.png"] = _garbage(500 + k, 100 + 300 * k)
    cases["empty.png"] = b""
    cases["text.png"] = b"this is not an image\n"
    for k, (h, w, value) in enumerate(((576, 768, 10), (576, 768, 0), (50, 50, 59), (1, 1, 0))):
        cases[f"no_object{k}.png"] = cv2.imencode(".png", np.full((h, w), value, np.uint8))[1].tobytes()
    for k, (h, w) in enumerate(((40, 40), (576, 768), (1, 1))):
        cases[f"white{k}.png"] = cv2.imencode(".png", np.full((h, w), 255, np.uint8))[1].tobytes()
    border = np.zeros((100, 100), np.uint8)
    border[:, :30] = 200  # touches the left edge
    cases["border.png"] = cv2.imencode(".png", border)[1].tobytes()
    noise = (_rng(7).random((80, 80)) > 0.5).astype(np.uint8) * 255
    cases["noise.png"] = cv2.imencode(".png", noise)[1].tobytes()
    cases["bmp_cut.bmp"] = cv2.imencode(".bmp", scene)[1].tobytes()[:500]
    return cases


# ---- object sets --------------------------------------------------------------------------------


def _object_sets() -> dict[str, bytes]:
    entries = [
        'name = "nope"', 'name = ""', "name = 3", 'name = ["cup"]', 'mesh = "missing.stl"',
        'mesh = ""', "mesh = 1", 'mesh = "box.stl"\nmass = 0.1', 'name = "cup"\nmass = -1',
        'name = "cup"\nmass = 0', 'name = "cup"\nmass = nan', 'name = "cup"\nmass = inf',
        'name = "cup"\nmass = "heavy"', 'name = "cup"\nmass = 1e9', 'name = "cup"\nmass = true',
        'name = "cup"\nscale = 0', 'name = "cup"\nscale = -2', 'name = "cup"\nscale = 5',
        'name = "cup"\nscale = 0.01', 'name = "cup"\nscale = nan', 'name = "cup"\ncolour = "red"',
        'name = "cup"\nmas = 0.2', "mass = 0.2",
    ]
    cases = {f"entry{k}.toml": f"[[objects]]\n{e}\n".encode() for k, e in enumerate(entries)}
    cases["twice.toml"] = b'[[objects]]\nname = "cup"\n[[objects]]\nname = "cup"\n'
    cases["not_a_list.toml"] = b"objects = 3\n"
    cases["empty_list.toml"] = b"objects = []\n"
    cases["empty.toml"] = b""
    cases["no_objects.toml"] = b'title = "my set"\n'
    cases["bad_toml.toml"] = b'[[objects]\nname = "cup"\n'
    cases["binary.toml"] = _garbage(600, 300)
    cases["utf16.toml"] = '[[objects]]\nname = "cup"\n'.encode("utf-16")
    cases["entry_str.toml"] = b'objects = ["cup"]\n'
    cases["cut.toml"] = b'[[objects]]\nname = "cu'
    return cases


def _realism_profiles() -> dict[str, bytes]:
    """Realism profiles: unknown keys, wrong types, NaN, negative noise, bad ranges."""
    bodies = [
        "[sensor]\nread_noise_e = -1", "[sensor]\nfull_well_e = -40000", "[sensor]\nfull_well_e = nan",
        "[sensor]\nread_noise_e = inf", '[sensor]\nread_noise_e = "50"', "[sensor]\nread_noise_e = true",
        "[sensor]\nbits = 9", "[sensor]\nbits = 0", "[sensor]\nbits = 7.5", "[sensor]\nvignetting = 1",
        "[sensor]\nvignetting = -0.1", "[sensor]\nblur_px = [2, 1]", "[sensor]\nblur_px = 1",
        "[sensor]\nblur_px = [0, nan]", "[sensor]\nblur_px = [0, 1, 2]", "[sensor]\nexposure_sigma = -0.1",
        "[sensor]\nshot_noise = 1", "[sensors]\nread_noise_e = 1", "[lighting]\nshadows = 1",
        "[lighting]\nambient = [0.5, 2]", "[lighting]\nintensity_sigma = nan",
        "[lighting]\ndirection_sigma_rad = -1", "[appearance]\nobject_grey = [0.9, 0.1]",
        "[appearance]\ntable_grey = [-0.1, 0.1]", '[appearance]\nobject_grey = "dark"',
        "[geometry]\ndistortion = 0.5", "[geometry]\ndistortion = nan", "[geometry]\nbump_m = -0.01",
        "[geometry]\nbump_rad = 2", "sensor = 3", "seed = -1", "seed = 1.5", 'name = ""',
        "calibration_error_mm = -1", "colour = true",
    ]
    cases = {f"profile{k}.toml": (b + "\n").encode() for k, b in enumerate(bodies)}
    cases["bad_toml.toml"] = b"[sensor\nread_noise_e = 1\n"
    cases["binary.toml"] = _garbage(700, 300)
    cases["utf16.toml"] = "[sensor]\nbits = 8\n".encode("utf-16")
    cases["cut.toml"] = b"[sensor]\nread_noise_e = 1"[:-3]
    return cases


# ---- the checks ---------------------------------------------------------------------------------


def _check_one_line_exit_2(argv: list[str], out: Path, capfd: pytest.CaptureFixture[str]) -> str:
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse
        code = exc.code
    captured = capfd.readouterr()  # file-descriptor level: C libraries' warnings count too
    lines = captured.err.splitlines()
    assert code == 2, f"{argv}: exit {code}, stdout {captured.out[:200]!r}"
    assert len(lines) == 1 and "Traceback" not in captured.err, f"{argv}: {captured.err!r}"
    assert list(out.iterdir()) == [], f"{argv}: left {list(out.iterdir())}"
    return lines[0]


def _write(folder: Path, cases: dict[str, bytes]) -> list[Path]:
    folder.mkdir()
    paths = []
    for name, data in cases.items():
        (folder / name).write_bytes(data)
        paths.append(folder / name)
    return paths


# what each kind of file is handed to: (cases, argv for one file and an output folder, command)
FEEDS: dict[str, tuple[Callable[[], dict[str, bytes]], Callable[[Path, Path], list[str]], str]] = {
    **{f"mesh-{kind}": (make, lambda f, o: ["render", "--object", str(f), "--out", str(o / "x.png")], "render")
       for kind, make in MESHES.items()},
    "memory": (_memories, lambda f, o: ["study", "compare", "--memory", str(f), "--out", str(o / "t3")],
               "study compare"),
    "image": (_images, lambda f, o: ["vision", str(f), "--overlay", str(o / "x.png")], "vision"),
    "object-set": (_object_sets, lambda f, o: ["experiment", "2", "--objects", str(f), "--out", str(o / "exp")],
                   "experiment 2"),
    "realism": (_realism_profiles, lambda f, o: ["experiment", "2", "--realism", str(f), "--out", str(o / "exp")],
                "experiment 2"),
}


@pytest.mark.parametrize("feed", sorted(FEEDS))
def test_malformed_files(feed: str, tmp_path: Path, capfd: pytest.CaptureFixture[str]) -> None:
    make, argv, command = FEEDS[feed]
    paths = _write(tmp_path / "in", make())
    assert len(paths) >= MIN_CASES
    out = tmp_path / "out"
    out.mkdir()
    for path in paths:
        line = _check_one_line_exit_2(argv(path, out), out, capfd)
        assert line.startswith(f"grasp-cell {command}: error: ") and path.name in line, line


def test_a_few_in_a_fresh_interpreter(tmp_path: Path) -> None:
    # in-process runs cannot see what the interpreter prints at exit (an unclosed renderer, ...)
    meshes = _write(tmp_path / "m", {"nan.stl": _ascii_stl()["vertex0.stl"]})
    memories = _write(tmp_path / "j", {"bin.json": _memories()["binary.json"]})
    images = _write(tmp_path / "i", {"cut.jpg": _images()["jpg_cut2.jpg"]})
    out = tmp_path / "out"
    out.mkdir()
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[1])}
    for argv in (["render", "--object", str(meshes[0]), "--out", str(out / "x.png")],
                 ["study", "compare", "--memory", str(memories[0]), "--out", str(out / "t")],
                 ["vision", str(images[0]), "--overlay", str(out / "x.png")]):
        run = subprocess.run([sys.executable, "-m", "grasp_cell", *argv], capture_output=True, text=True,
                             timeout=120, env=env)
        assert run.returncode == 2 and run.stderr.count("\n") == 1 and "Traceback" not in run.stderr, run.stderr
        assert list(out.iterdir()) == []


# ---- what a researcher's bad input got through, and more on the same surfaces -------------------
# Each case writes its inputs under a folder and returns the argv (CLI) or a call (Python). FOUND:
# the cases a review found accepted (or a traceback); MORE: further cases on the same surfaces.

_URDF = """<robot name="{name}"><link name="body"><inertial><mass value="{mass}"/></inertial>
<collision><geometry><mesh filename="{mesh}" scale="{scale}"/></geometry></collision></link>{extra}</robot>
"""


def _profile(folder: Path, body: str) -> Path:
    path = folder / "profile.toml"
    path.write_text(body + "\n")
    return path


def _check(folder: Path, body: str) -> list[str]:
    return ["realism", "--check", str(_profile(folder, body))]


def _urdf_dataset(folder: Path, mass: str = "0.1", scale: str = "0.01 0.01 0.01", extra: str = "",
                  size: tuple[float, float, float] = (4, 4, 4)) -> Path:
    """A cube of ``size`` mesh units and a URDF that scales it (at 0.01 m a unit: a 4 cm cube)."""
    root = folder / "data"
    root.mkdir()
    trimesh.creation.box(extents=size).export(root / "cube.obj")
    (root / "cube.urdf").write_text(_URDF.format(name="cube", mass=mass, mesh="cube.obj", scale=scale, extra=extra))
    return root


def _import(folder: Path, out: Path, *extra: str, **dataset: Any) -> list[str]:
    return ["objects", "import", str(_urdf_dataset(folder, **dataset)), "--out", str(out / "set.toml"),
            "--no-progress", *extra]


def _set(folder: Path, entry: str) -> Path:
    trimesh.creation.box(extents=(0.05, 0.04, 0.03)).export(folder / "box.obj")
    (folder / "set.toml").write_text(f"[[objects]]\n{entry}\n")
    return folder / "set.toml"


def _import_onto(folder: Path, existing: Path) -> list[str]:
    root = _urdf_dataset(folder)
    existing.write_text("# a set of my own\n")
    return ["objects", "import", str(root), "--out", str(existing), "--no-progress"]


def _same_mesh_as_random_000(folder: Path) -> Path:
    shutil.copy(Path(__file__).resolve().parents[1] / "objects" / "random" / "000" / "000.obj", folder / "zero.obj")
    (folder / "train.toml").write_text('[[objects]]\nname = "mine"\nmesh = "zero.obj"\nmass = 0.1\nscale = 0.015\n')
    return folder / "train.toml"


def _gen(out: Path, *args: str) -> list[str]:
    return ["generalize", *args, "--out", str(out / "g"), "--no-progress"]


def _mech(out: Path, *args: str) -> list[str]:
    return _gen(out, "--backend", "mechanical", "--train-iterations", "1", "--test-iterations", "1", "--seeds", "1",
                *args)


def _exp2(out: Path, *args: str) -> list[str]:
    return ["experiment", "2", "--sessions", "1", "--iterations", "1", "--seeds", "1", "--out", str(out / "e"),
            "--no-progress", *args]


CliCase = Callable[[Path, Path], list[str]]  # (input folder, output folder) -> argv

FOUND_CLI: dict[str, CliCase] = {
    "realism-check-read-noise-1e300": lambda f, o: _check(f, "[sensor]\nread_noise_e = 1e300"),
    "render-read-noise-1e300": lambda f, o: ["render", "--realism", str(_profile(f, "[sensor]\nread_noise_e = 1e300")),
                                             "--out", str(o / "x.png")],
    "blur-400-px": lambda f, o: _check(f, "[sensor]\nblur_px = [400, 400]"),
    "full-well-1e-300": lambda f, o: _check(f, "[sensor]\nfull_well_e = 1e-300"),
    "bump-5-m": lambda f, o: _exp2(o, "--realism", str(_profile(f, "[geometry]\nbump_m = 5"))),
    "import-urdf-mass-0": lambda f, o: _import(f, o, mass="0"),
    "import-urdf-mass-negative": lambda f, o: _import(f, o, mass="-0.5"),
    "import-unfit-without-fit-only": lambda f, o: _import(f, o, scale="1 1 1"),
    "import-out-exists": lambda f, o: _import_onto(f, f / "mine.toml"),
    "generalize-same-sha256": lambda f, o: _gen(o, "--train", str(_same_mesh_as_random_000(f)), "--test", "random-test",
                                                "--test-objects", "1"),
    "generalize-policies-comma": lambda f, o: _mech(o, "--train", "cone00", "--test", "cone15", "--policies", ","),
    "generalize-train-nosuch": lambda f, o: _gen(o, "--train", "nosuch", "--test", "random-test"),
    "worlds-without-warp": lambda f, o: ["experiment", "2", "--worlds", "4", "--out", str(o / "x"), "--no-progress"],
    "device-without-warp": lambda f, o: ["experiment", "2", "--device", "cuda", "--out", str(o / "x"), "--no-progress"],
    "renderer-without-warp": lambda f, o: ["experiment", "2", "--renderer", "mujoco", "--out", str(o / "x"),
                                           "--no-progress"],
}

#: what a found case's error line must say (the key, value and range; the flag the user gave)
FOUND_SAYS = {
    "realism-check-read-noise-1e300": "sensor.read_noise_e = 1e+300: must be within [0, 1000] e- rms",
    "render-read-noise-1e300": "sensor.read_noise_e = 1e+300: must be within [0, 1000] e- rms",
    "blur-400-px": "sensor.blur_px = [400, 400]: must be within [0, 10] px",
    "full-well-1e-300": "sensor.full_well_e = 1e-300: must be within [1000, 1e+06] e-, or 0 (off)",
    "bump-5-m": "geometry.bump_m = 5: must be within [0, 0.05] m",
    "import-urdf-mass-0": "no object to write", "import-urdf-mass-negative": "no object to write",
    "import-unfit-without-fit-only": "1 of 1 object(s) do not fit the cell",
    "import-out-exists": "the file exists; give --force", "generalize-same-sha256": "by content",
    "generalize-policies-comma": "--policies ','", "generalize-train-nosuch": "--train nosuch",
    **dict.fromkeys(("worlds-without-warp", "device-without-warp", "renderer-without-warp"),
                    "--engine mujoco with --worlds / --device / --renderer: they set the warp engine"),
}

MORE_CLI: dict[str, CliCase] = {
    "realism-vignetting-0.95": lambda f, o: _check(f, "[sensor]\nvignetting = 0.95"),
    "realism-distortion-0.18": lambda f, o: _check(f, "[geometry]\ndistortion = 0.18"),
    "realism-exposure-sigma-5": lambda f, o: _check(f, "[sensor]\nexposure_sigma = 5"),
    "realism-intensity-sigma-100": lambda f, o: _check(f, "[lighting]\nintensity_sigma = 100"),
    "realism-direction-sigma-10-rad": lambda f, o: _check(f, "[lighting]\ndirection_sigma_rad = 10"),
    "realism-calibration-error-1e6-mm": lambda f, o: _check(f, "calibration_error_mm = 1e6"),
    "realism-blur-1e308": lambda f, o: _check(f, "[sensor]\nblur_px = [0, 1e308]"),
    "realism-full-well-500": lambda f, o: _check(f, "[sensor]\nfull_well_e = 500"),
    "realism-full-well-1e9": lambda f, o: _check(f, "[sensor]\nfull_well_e = 1e9"),
    "realism-seed-2**64": lambda f, o: _check(f, "seed = 18446744073709551616"),
    "realism-bump-rad-0.6": lambda f, o: _check(f, "[geometry]\nbump_rad = 0.6"),
    "realism-object-tint-5": lambda f, o: _check(f, "[appearance]\nobject_tint = 5"),
    "realism-ambient-one-value": lambda f, o: _check(f, "[lighting]\nambient = [0.2]"),
    "realism-description-number": lambda f, o: _check(f, "description = 5"),
    "import-urdf-scale-0": lambda f, o: _import(f, o, scale="0 0 0"),
    "import-urdf-two-links": lambda f, o: _import(f, o, extra='<link name="b"><visual><geometry><mesh filename='
                                                  '"cube.obj"/></geometry></visual></link>'),
    "import-urdf-non-uniform-scale": lambda f, o: _import(f, o, scale="0.01 0.02 0.01"),
    "import-mjcf-cut": lambda f, o: ["objects", "import", str(_cut_mjcf(f)), "--out", str(o / "set.toml"),
                                     "--no-progress"],
    "import-scale-0": lambda f, o: _import(f, o, "--scale", "0"),
    "import-density-nan": lambda f, o: _import(f, o, "--density", "nan"),
    "import-out-not-toml": lambda f, o: ["objects", "import", str(_urdf_dataset(f)), "--out", str(o / "set.txt"),
                                         "--no-progress"],
    "import-missing-path": lambda f, o: ["objects", "import", str(f / "nothing"), "--out", str(o / "set.toml"),
                                         "--no-progress"],
    "import-out-is-a-folder": lambda f, o: ["objects", "import", str(_urdf_dataset(f)), "--out", str(f),
                                            "--no-progress"],
    "set-mesh-is-a-folder": lambda f, o: _exp2(o, "--objects", str(_set(f, f'mesh = "{f}"\nmass = 0.1'))),
    "set-scale-1e-9": lambda f, o: _exp2(o, "--objects", str(_set(f, 'mesh = "box.obj"\nmass = 0.1\nscale = 1e-9'))),
    "set-mass-1e-9": lambda f, o: _exp2(o, "--objects", str(_set(f, 'mesh = "box.obj"\nmass = 1e-9'))),
    "set-sha256-short": lambda f, o: _exp2(o, "--objects", str(_set(f, 'mesh = "box.obj"\nmass = 0.1\nsha256 = "abc"'))),
    "generalize-policies-nosuch": lambda f, o: _mech(o, "--train", "cone00", "--test", "cone15", "--policies", "nosuch"),
    "generalize-duplicate-train-object": lambda f, o: _mech(o, "--train", "cone00,cone00", "--test", "cone15"),
    "generalize-same-set": lambda f, o: _gen(o, "--train", "random-test", "--test", "random-test"),
    "generalize-mesh-set-on-mechanical": lambda f, o: _mech(o, "--train", "random-train", "--test", "cone15"),
    "generalize-policies-twice": lambda f, o: _mech(o, "--train", "cone00", "--test", "cone15", "--policies",
                                                    "learner,learner"),
    "warp-device-nosuch": lambda f, o: _exp2(o, "--engine", "warp", "--device", "nosuch"),
    "warp-worlds-0": lambda f, o: _exp2(o, "--engine", "warp", "--worlds", "0"),
    "warp-mechanical": lambda f, o: _exp2(o, "--engine", "warp", "--backend", "mechanical"),
    "warp-realism-paper": lambda f, o: _exp2(o, "--engine", "warp", "--realism", "paper"),
}


def _cut_mjcf(folder: Path) -> Path:
    root = folder / "scan"
    root.mkdir()
    trimesh.creation.box(extents=(50, 40, 30)).export(root / "p0.obj")
    (root / "model.xml").write_text('<mujoco><asset><mesh name="p0" file="p0.obj" scale="0.001 0.001 0.001"/>'
                                    '</asset><worldbody><body name="b"><geom mesh="p0" type="mesh"/>')
    return root


@pytest.mark.parametrize("case", [*(f"found:{k}" for k in FOUND_CLI), *(f"more:{k}" for k in MORE_CLI)])
def test_bad_command_input_is_one_line_and_writes_nothing(case: str, tmp_path: Path,
                                                          capfd: pytest.CaptureFixture[str]) -> None:
    kind, name = case.split(":", 1)
    make = (FOUND_CLI if kind == "found" else MORE_CLI)[name]
    given, out = tmp_path / "in", tmp_path / "out"
    given.mkdir()
    out.mkdir()
    argv = make(given, out)
    before = sorted(p for p in given.rglob("*"))
    stamps = {p: p.stat().st_mtime_ns for p in before}
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse
        code = exc.code
    captured = capfd.readouterr()
    lines = captured.err.strip().splitlines()
    assert code == 2 and "Traceback" not in captured.err, f"{argv}: exit {code}: {captured.err[-600:]!r}"
    # one line: the error (an import may list the files it could not read before it)
    assert lines and all(ln.startswith("malformed: ") for ln in lines[:-1]), lines
    assert ": error: " in lines[-1], lines
    if kind == "found":
        assert FOUND_SAYS[name] in lines[-1] and "--objects" not in lines[-1], lines[-1]
    assert list(out.iterdir()) == [], f"{argv}: left {list(out.iterdir())}"
    assert sorted(given.rglob("*")) == before and all(p.stat().st_mtime_ns == t for p, t in stamps.items())


@pytest.fixture(scope="module")
def fuzz_env():
    from grasp_cell.env import make_env  # noqa: PLC0415

    e = make_env(objects=["o2"])
    e.reset(seed=0)
    yield e
    e.close()


def _env(**kwargs: Any) -> Any:
    from grasp_cell.env import make_env  # noqa: PLC0415

    return make_env(**{"objects": ["o2"], **kwargs})


def _make(**kwargs: Any) -> Any:
    import gymnasium  # noqa: PLC0415

    import grasp_cell.env  # noqa: F401, PLC0415

    return gymnasium.make("grasp_cell/GraspCell-v0", objects=["o2"], **kwargs)


def _resume_changed_profile(tmp: Path) -> None:
    from grasp_cell.cell.camera.realism import PROFILES  # noqa: PLC0415
    from grasp_cell.experiments.runner import check_params  # noqa: PLC0415

    paper = PROFILES["paper"]
    check_params(tmp, {"realism": paper.to_dict()})
    changed = dataclasses.replace(paper, name="mine", geometry=dataclasses.replace(paper.geometry, bump_m=0.002))
    check_params(tmp, {"realism": changed.to_dict()})


PyCase = tuple[Callable[[Any, Path], object], str]  # (call(env, tmp), a fragment of the one-line error)

FOUND_PY: dict[str, PyCase] = {
    "normalize-no": (lambda e, t: _env(normalize="no"), "normalize='no'"),
    "channel-axis-2": (lambda e, t: _env(channel_axis=2), "channel_axis=2"),
    "channel-axis-no": (lambda e, t: _env(channel_axis="no"), "channel_axis='no'"),
    "step-strings": (lambda e, t: e.step(["0", "0"]), "real numbers"),
    "step-booleans": (lambda e, t: e.step([True, False]), "real numbers"),
    "step-complex": (lambda e, t: e.step([0.5 + 1j, 0.0]), "real numbers"),
    "image-size-int": (lambda e, t: _env(image_size=5), "image_size=5"),
    "action-grid-negative": (lambda e, t: e.action_grid(-1), "n=-1"),
    "sample-valid-action-none": (lambda e, t: e.sample_valid_action(None), "rng=None"),
    "objects-nosuch": (lambda e, t: _env(objects="nosuch"), "GraspCellEnv objects='nosuch'"),
    "realism-papr": (lambda e, t: _env(realism="papr"), "GraspCellEnv realism='papr'"),
    "warp-realism-paper": (lambda e, t: _env(engine="warp", realism="paper"), "realism='paper': not with"),
    "make-render-human": (lambda e, t: _make(render_mode="human"), "render_mode='human'"),
    "resume-changed-profile": (lambda e, t: _resume_changed_profile(t), "realism geometry.bump_m: 0.001 -> 0.002"),
}

MORE_PY: dict[str, PyCase] = {
    "objects-twice": (lambda e, t: _env(objects=["o2", "o2"]), "o2"),
    "reset-options-not-a-dict": (lambda e, t: e.reset(options="o2"), "options"),
    "warp-batch-not-a-config": (lambda e, t: _env(engine="warp", batch="x"), "batch='x'"),
    "max-cells-0": (lambda e, t: _env(max_cells=0), "max_cells=0"),
    "sample-valid-action-tries-negative": (lambda e, t: e.sample_valid_action(np.random.default_rng(0), tries=-1),
                                           "tries=-1"),
    "action-mask-bool": (lambda e, t: e.action_mask(True), "n=True"),
    "attempts-float": (lambda e, t: _env(attempts=2.0), "attempts=2.0"),
    "step-2d-array": (lambda e, t: e.step(np.zeros((1, 2))), "shape (1, 2)"),
}


@pytest.mark.parametrize("case", [*(f"found:{k}" for k in FOUND_PY), *(f"more:{k}" for k in MORE_PY)])
def test_bad_env_and_python_input_is_one_line_naming_the_value(case: str, fuzz_env: Any, tmp_path: Path) -> None:
    from grasp_cell.errors import ConfigError  # noqa: PLC0415

    kind, name = case.split(":", 1)
    call, fragment = (FOUND_PY if kind == "found" else MORE_PY)[name]
    fuzz_env.reset(seed=0)
    with pytest.raises((ConfigError, ValueError)) as err:
        call(fuzz_env, tmp_path)
    text = str(err.value)
    assert fragment in text and "\n" not in text, text
    if not name.startswith("resume"):  # the env's errors name its arguments, not the CLI's flags
        assert "--" not in text, text


def test_what_is_not_an_error_is_not_one() -> None:
    """The other side of the cases: a renamed copy of a profile resumes; a test undefined on the
    data is undefined, not 0; several profiles after one --realism are several."""
    from grasp_cell.cell.camera.realism import PROFILES  # noqa: PLC0415
    from grasp_cell.experiments.runner import realism_difference  # noqa: PLC0415
    from grasp_cell.report.comparison import stat_text, tests_against  # noqa: PLC0415

    paper = PROFILES["paper"].to_dict()
    renamed = {**paper, "name": "mine", "description": "my copy"}
    assert realism_difference({"realism": paper}, {"realism": renamed}, Path("run.json")) == ({"realism": paper}, [])
    t = tests_against([100.0, 100.0], [0.0, 0.0])
    assert stat_text(t["welch_p"]) == "undefined" and stat_text(t["mannwhitney_p"]) != "undefined"
    from grasp_cell.cli import build_parser  # noqa: PLC0415

    args = build_parser().parse_args(["study", "vision", "--realism", "paper", "harsh", "--out", "x"])
    assert args.realism == ["paper", "harsh"]
