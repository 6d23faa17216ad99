"""Object sets as data: a TOML file of registry names and meshes runs the paper's learning with no
Python; a bad entry is a one-line error naming it, before any trial runs."""

from __future__ import annotations

import csv
from pathlib import Path

import pytest

from grasp_cell.cell.objects.sets import ObjectRef, load_object_set
from grasp_cell.cli import main
from grasp_cell.errors import ConfigError

MESHES = Path(__file__).resolve().parent / "fixtures" / "meshes"  # trimesh's models (MIT), README beside them


def write_set(folder: Path, body: str) -> Path:
    path = folder / "my_set.toml"
    path.write_text(body)
    return path


def test_registry_sets_are_object_sets():
    refs = load_object_set("experiment1")
    assert [r.name for r in refs] == ["o1", "o2", "o3", "o4", "o5"]
    assert refs[0] == ObjectRef("o1", "o1")


def test_a_set_file_runs_a_tiny_experiment_2(tmp_path, capsys):
    path = write_set(tmp_path, f'''
[[objects]]
name = "cup"

[[objects]]
mesh = "{MESHES / 'angle_block.STL'}"
scale = 0.0254
mass = 0.12

[[objects]]
mesh = "{MESHES / 'idler_riser.STL'}"
scale = 0.0254
mass = 0.08
name = "riser"
''')
    refs = load_object_set(path)
    assert [r.name for r in refs] == ["cup", "angle_block", "riser"] and refs[2].mass == 0.08
    out = tmp_path / "run"
    assert main(["experiment", "2", "--objects", str(path), "--iterations", "1", "--baseline-iterations", "1",
                 "--out", str(out), "--no-progress"]) == 0
    with open(out / "trials.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 2 * 3 and {r["object"] for r in rows} == {"cup", "angle_block", "riser"}
    assert (out / "memory.json").exists() and (out / "summary.json").exists()


@pytest.mark.parametrize(("body", "message"), [
    ('[[objects]]\nname = "nope"\n', "objects[0]: unknown object 'nope'"),
    ('[[objects]]\nname = "hamer"\n', "did you mean 'hammer'?"),
    ('[[objects]]\nmesh = "."\nmass = 0.1\n', "objects[0]: mesh = '.' is a folder"),
    ('[[objects]]\nname = "cup"\n[[objects]]\nmesh = "missing.stl"\nmass = 0.1\n', "objects[1]: mesh file"),
    ('[[objects]]\nname = "cup"\nmass = -1\n', "objects[0]: mass = -1 must be a positive"),
    ('[[objects]]\nname = "cup"\nmass = "heavy"\n', "objects[0]: mass = 'heavy'"),
    ('[[objects]]\nname = "cup"\nmass = 1e9\n', "objects[0] (cup): object 'cup': mass 1e+09 kg is more than the gripper can lift"),
    ('[[objects]]\nname = "cup"\ncolour = "red"\n', "objects[0]: unknown key(s) colour"),
    ('[[objects]]\nname = "cup"\n[[objects]]\nname = "cup"\n', "appear twice"),
    ('objects = 3\n', "expected one or more [[objects]]"),
    ('[[objects]\nname = "cup"\n', "not valid TOML"),
    ('[[objects]]\nname = "cup"\nscale = 5\n', "objects[0] (cup)"),
])
def test_bad_entries_are_one_line_errors_before_any_trial(tmp_path, capsys, body, message):
    path = write_set(tmp_path, body)
    with pytest.raises(ConfigError) as err:
        load_object_set(path)
    assert message in str(err.value) and str(path) in str(err.value) and "\n" not in str(err.value)
    out = tmp_path / "run"
    assert main(["experiment", "2", "--objects", str(path), "--iterations", "1", "--out", str(out),
                 "--no-progress"]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and message in lines[0]
    assert not out.exists()


def test_object_sets_are_for_the_cell(tmp_path, capsys):
    assert main(["experiment", "2", "--backend", "mechanical", "--objects", "experiment1", "--out",
                 str(tmp_path / "x"), "--no-progress"]) == 2
    assert "the mechanical model grades its own cones" in capsys.readouterr().err


def test_shipped_sets_load_offline_with_their_licence():
    """random-train / random-test: every mesh and URDF they name is in the package, with the
    sha256 the set gives, the licence beside them, and the held-out split of Quillen et al."""
    import hashlib  # noqa: PLC0415
    import tomllib  # noqa: PLC0415

    from grasp_cell.cell.objects.sets import SHIPPED_SETS  # noqa: PLC0415

    ids = {}
    for name, path in SHIPPED_SETS.items():
        data = tomllib.loads(path.read_text())
        for e in data["objects"]:
            mesh = path.parent / e["mesh"]
            assert hashlib.sha256(mesh.read_bytes()).hexdigest() == e["sha256"]
            assert (path.parent / e["source"]).is_file() and e["mass"] == 0.1 and e["scale"] == 0.015
        ids[name] = [int(e["name"].removeprefix("random_")) for e in data["objects"]]
    assert len(ids["random-test"]) == 78 and all(i % 10 == 0 for i in ids["random-test"])
    assert len(ids["random-train"]) == 87 and all(i % 10 for i in ids["random-train"])
    folder = SHIPPED_SETS["random-test"].parent
    assert "zlib" in (folder / "random" / "LICENSE.txt").read_text()
    assert "Quillen" in (folder / "README.md").read_text()
    refs = load_object_set("random-test", limit=2)  # built and checked against the cell
    assert [r.name for r in refs] == ["random_000", "random_010"] and refs[0].origin == "random/000/000.urdf"
