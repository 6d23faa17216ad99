"""``grasp-cell objects import``: URDF folders, MJCF bodies and bare meshes become an object-set
TOML (mass, scale, sha256, source) that loads; --fit-only drops what the cell cannot grasp or
lift with the reason; a malformed file is one line and the rest are still imported."""

from __future__ import annotations

import json
import shutil
import tomllib
from pathlib import Path

import numpy as np
import pytest
import trimesh

from grasp_cell.cell.objects import importers
from grasp_cell.cell.objects.meshes import load_mesh
from grasp_cell.cell.objects.sets import load_object_set
from grasp_cell.cli import main
from grasp_cell.errors import ConfigError


def box_obj(path: Path, size: tuple[float, float, float], offset: tuple[float, float, float] = (0, 0, 0)) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    trimesh.creation.box(extents=size, transform=trimesh.transformations.translation_matrix(offset)).export(path)
    return path


URDF = """<robot name="{name}">
  <link name="body">
    <inertial><mass value="{mass}"/></inertial>
    <visual><geometry><mesh filename="{mesh}" scale="{s} {s} {s}"/></geometry></visual>
    <collision><geometry><mesh filename="{mesh}" scale="{s} {s} {s}"/></geometry></collision>
  </link>
</robot>
"""


def urdf_folder(root: Path) -> Path:
    """Four URDF objects in mm (scale 0.001): two that fit, one too wide for the jaws, one too heavy."""
    for name, size, mass in (("a", (60, 40, 30), 0.2), ("b", (50, 40, 40), 0.1),
                             ("wide", (120, 110, 30), 0.1), ("heavy", (50, 40, 30), 5.0)):
        box_obj(root / name / f"{name}.obj", size)
        (root / name / f"{name}.urdf").write_text(URDF.format(name=name, mass=mass, mesh=f"{name}.obj", s=0.001))
    return root


def test_urdf_folder_imports_with_mass_scale_sha256_and_source(tmp_path):
    root = urdf_folder(tmp_path / "data")
    for unfit in ("wide", "heavy"):
        shutil.rmtree(root / unfit)
    out = tmp_path / "sets" / "imported.toml"
    assert main(["objects", "import", str(root), "--out", str(out), "--name-prefix", "u_", "--no-progress"]) == 0
    data = tomllib.loads(out.read_text())
    by = {e["name"]: e for e in data["objects"]}
    assert set(by) == {"u_a", "u_b"}
    assert by["u_a"]["mass"] == 0.2 and by["u_a"]["scale"] == 0.001
    assert by["u_a"]["mesh"] == "../data/a/a.obj" and by["u_a"]["source"] == "../data/a/a.urdf"
    assert len(by["u_a"]["sha256"]) == 64
    # the meshes that the URDFs use are not imported again as bare meshes
    assert not any(n.startswith("u_a_") for n in by)


def test_fit_only_lists_the_rejected_with_reasons(tmp_path, capsys):
    root = urdf_folder(tmp_path / "data")
    out = tmp_path / "fit.toml"
    assert main(["objects", "import", str(root), "--out", str(out), "--fit-only", "--no-progress"]) == 0
    err = capsys.readouterr().err.splitlines()
    rejected = [ln for ln in err if ln.startswith("rejected: ")]
    assert len(rejected) == 2
    assert any(ln.startswith("rejected: wide: too wide for the gripper: no grasping line across it fits; "
                             "the narrowest spans 110 mm > 80 mm") for ln in rejected), rejected
    assert any(ln.startswith("rejected: heavy: ") and "mass 5 kg is more than the gripper can lift" in ln
               for ln in rejected), rejected
    refs = load_object_set(out)
    assert [r.name for r in refs] == ["a", "b"]
    assert refs[0].mass == 0.2 and refs[0].scale == 0.001 and refs[0].origin == "data/a/a.urdf"
    # the set previewed like a registry set
    assert main(["objects", str(out), "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert [(r["name"], r["mass_kg"], r["size_mm"]) for r in rows] == [("a", 0.2, [60.0, 40.0, 30.0]),
                                                                      ("b", 0.1, [50.0, 40.0, 40.0])]


def test_mjcf_body_with_two_mesh_geoms_is_one_object(tmp_path):
    root = tmp_path / "scan"
    box_obj(root / "meshes" / "p0.obj", (0.05, 0.04, 0.03), (-0.025, 0, 0))
    box_obj(root / "meshes" / "p1.obj", (0.05, 0.03, 0.02), (0.025, 0, -0.005))
    box_obj(root / "meshes" / "visual.obj", (0.1, 0.04, 0.03))
    (root / "model.xml").write_text("""<mujoco model="scan">
  <compiler meshdir="meshes"/>
  <asset><mesh name="v" file="visual.obj"/><mesh name="p0" file="p0.obj"/><mesh name="p1" file="p1.obj"/></asset>
  <default><default class="collision"><geom type="mesh" group="3"/></default></default>
  <worldbody>
    <body name="model">
      <geom mesh="v" type="mesh" contype="0" conaffinity="0" group="2"/>
      <geom mesh="p0" class="collision" mass="0.1"/>
      <geom mesh="p1" class="collision" mass="0.05"/>
    </body>
  </worldbody>
</mujoco>
""")
    objs = importers.read_mjcf(root / "model.xml")
    assert len(objs) == 1
    o = objs[0]
    assert o.name == "scan"  # model.xml: named after its folder
    assert [m.name for m in o.meshes] == ["p0.obj", "p1.obj"]  # colliding geoms only
    assert o.mass == pytest.approx(0.15)
    out = tmp_path / "scan.toml"
    assert main(["objects", "import", str(root), "--out", str(out), "--no-progress"]) == 0
    (entry,) = tomllib.loads(out.read_text())["objects"]
    assert entry["mesh"] == ["scan/meshes/p0.obj", "scan/meshes/p1.obj"]
    (ref,) = load_object_set(out)
    spec = load_mesh(ref.source, mass=ref.mass)
    assert len(spec.pieces) == 2
    assert spec.extents * 1e3 == pytest.approx([100, 40, 30], abs=0.5)


def test_bare_meshes_take_density_and_a_malformed_file_is_one_line(tmp_path, capsys):
    root = tmp_path / "parts"
    box_obj(root / "brick.stl", (0.06, 0.04, 0.03))
    trimesh.creation.box(extents=(0.05, 0.05, 0.02)).export(root / "tile.ply")
    (root / "broken.obj").write_text("v 0 0 0\nv 1 0 0\nf 1 2 9\n")
    out = tmp_path / "parts.toml"
    assert main(["objects", "import", str(root), "--out", str(out), "--density", "1000", "--no-progress"]) == 0
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.startswith("malformed: ")]
    assert len(err) == 1 and "broken.obj" in err[0]
    by = {e["name"]: e for e in tomllib.loads(out.read_text())["objects"]}
    assert set(by) == {"brick", "tile"}
    assert by["brick"]["mass"] == pytest.approx(1000 * 0.06 * 0.04 * 0.03)
    assert by["tile"]["mass"] == pytest.approx(1000 * 0.05 * 0.05 * 0.02)


def test_a_changed_mesh_fails_its_sha256(tmp_path):
    root = urdf_folder(tmp_path / "data")
    out = tmp_path / "s.toml"
    assert main(["objects", "import", str(root / "a"), "--out", str(out), "--no-progress"]) == 0
    box_obj(root / "a" / "a.obj", (61, 40, 30))
    with pytest.raises(ConfigError, match=r"objects\[0\] \(a\): sha256 .* is not the set's .*changed since"):
        load_object_set(out)


def test_bad_urdf_fields_are_one_line_errors(tmp_path):
    box_obj(tmp_path / "m.obj", (0.05, 0.04, 0.03))
    bad = tmp_path / "bad.urdf"
    bad.write_text(URDF.format(name="x", mass=0.1, mesh="m.obj", s="1 2"))
    with pytest.raises(ConfigError, match="bad.urdf: link 'body': scale '1 2 1 2'|bad.urdf: link 'body': scale"):
        importers.read_urdf(bad)
    bad.write_text(URDF.format(name="x", mass=0.1, mesh="missing.obj", s=1))
    with pytest.raises(ConfigError, match="mesh file 'missing.obj' not found"):
        importers.read_urdf(bad)
    bad.write_text("<robot><link")
    with pytest.raises(ConfigError, match="not a readable URDF"):
        importers.read_urdf(bad)


def test_an_obj_of_convex_parts_keeps_them_as_pieces(tmp_path):
    a = trimesh.creation.box(extents=(0.04, 0.04, 0.03))
    b = trimesh.creation.box(extents=(0.04, 0.02, 0.02), transform=trimesh.transformations.translation_matrix((0.04, 0, 0)))
    lines, n = [], 0
    for k, part in enumerate((a, b)):
        lines.append(f"o convex_{k}")
        lines += [f"v {x} {y} {z}" for x, y, z in part.vertices]
        lines += [f"f {i + 1 + n} {j + 1 + n} {m + 1 + n}" for i, j, m in part.faces]
        n += len(part.vertices)
    path = tmp_path / "two.obj"
    path.write_text("\n".join(lines) + "\n")
    spec = load_mesh(path, mass=0.1)
    assert len(spec.pieces) == 2 and "2 convex parts of the file" in spec.description
    assert spec.volume == pytest.approx(a.volume + b.volume, rel=1e-6)
    assert np.isfinite(spec.vertices).all()


def test_objects_that_do_not_fit_are_refused_with_the_count_not_written(tmp_path, capsys):
    root = urdf_folder(tmp_path / "data")
    out = tmp_path / "all.toml"
    assert main(["objects", "import", str(root), "--out", str(out), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "2 of 4 object(s) do not fit the cell" in err[0] and "--fit-only" in err[0], err
    assert not out.exists()
    # what --fit-only writes, objects and experiment load
    assert main(["objects", "import", str(root), "--out", str(out), "--fit-only", "--no-progress"]) == 0
    assert main(["objects", str(out), "--json"]) == 0


@pytest.mark.parametrize("mass", ["0", "-0.5", "nan", "heavy"])
def test_a_malformed_urdf_does_not_fall_back_to_its_bare_mesh(mass, tmp_path, capsys):
    root = tmp_path / "data"
    box_obj(root / "cube.obj", (4, 4, 4))  # 4 m at scale 1; the URDF's scale 0.01 makes it 4 cm
    (root / "cube.urdf").write_text(URDF.format(name="cube", mass=mass, mesh="cube.obj", s=0.01))
    out = tmp_path / "cube.toml"
    assert main(["objects", "import", str(root), "--out", str(out), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[0].startswith("malformed: ") and "cube.urdf" in err[0], err
    assert err[-1].startswith("grasp-cell objects import: error: ") and "no object to write" in err[-1], err
    assert not out.exists()
    found, malformed = importers.discover([root])
    assert found == [] and len(malformed) == 1


def test_an_unparseable_mjcf_does_not_fall_back_to_its_meshes(tmp_path):
    root = tmp_path / "scan"
    box_obj(root / "meshes" / "p0.obj", (50, 40, 30))
    (root / "model.xml").write_text('<mujoco model="scan"><compiler meshdir="meshes"/>'
                                    '<asset><mesh name="p0" file="p0.obj" scale="0.001 0.001 0.001"/></asset>'
                                    '<worldbody><body name="b"><geom mesh="p0" type="mesh" mass="-1"/>'
                                    '</body></worldbody>')  # cut: no </mujoco>
    found, malformed = importers.discover([root])
    assert found == [] and len(malformed) == 1


def test_out_onto_an_existing_file_needs_force(tmp_path, capsys):
    root = urdf_folder(tmp_path / "data")
    out = tmp_path / "mine.toml"
    out.write_text("# my own set\n")
    assert main(["objects", "import", str(root / "a"), "--out", str(out), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "exists" in err[0] and "--force" in err[0] and str(out) in err[0], err
    assert out.read_text() == "# my own set\n"
    assert main(["objects", "import", str(root / "a"), "--out", str(out), "--force", "--no-progress"]) == 0
    assert [r.name for r in load_object_set(out)] == ["a"]


def test_a_dataset_format_is_one_registry_entry(tmp_path, monkeypatch):
    """A format added to FORMATS is read by the same walk, and its meshes are not imported again
    as bare meshes (a JSON list of {name, mesh, mass, scale} here)."""
    def read_json(path: Path) -> list[importers.ImportedObject]:
        items = json.loads(path.read_text())
        return [importers.ImportedObject(o["name"], (path.parent / o["mesh"],), o["mass"], o["scale"], path,
                                         referenced=(path.parent / o["mesh"],)) for o in items]

    monkeypatch.setitem(importers.FORMATS, ".json", importers.DatasetFormat("JSON list", read_json))
    box_obj(tmp_path / "ds" / "brick.obj", (60, 40, 30))  # millimetres
    (tmp_path / "ds" / "list.json").write_text(json.dumps([{"name": "brick", "mesh": "brick.obj", "mass": 0.2,
                                                            "scale": 0.001}]))
    found, malformed = importers.discover([tmp_path / "ds"])
    assert not malformed and [(o.name, o.mass, o.scale) for o in found] == [("brick", 0.2, 0.001)]
