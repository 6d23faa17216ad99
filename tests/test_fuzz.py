"""Malformed inputs of every kind a user hands the CLI: mesh files (STL ascii and
binary, OBJ, PLY), memory files, images, object-set files and realism profiles, at least 30 of
each, generated here.

Each must give exit status 2, exactly one line on stderr, no traceback, and leave nothing in
the output folder. The cases run in-process (one CLI call each, a few ms); a few also run as a
fresh ``python -m grasp_cell`` to check that nothing reaches the user at interpreter level.
"""

from __future__ import annotations

import json
import os
import struct
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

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
