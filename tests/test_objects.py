"""Tests of grasp_cell.cell.objects.lookup: registry objects, convex pieces, resting poses, mesh loading, cache."""

from __future__ import annotations

import json
from pathlib import Path

import mujoco
import numpy as np
import pytest
import trimesh

from grasp_cell.cell.objects import catalogue, meshes
from grasp_cell.cell.objects import lookup as objects
from grasp_cell.cli import main as cli_main
from grasp_cell.config import ObjectsConfig
from grasp_cell.errors import ConfigError, GraspCellError, MeshError

# Researchers' meshes (trimesh's models, MIT; tests/fixtures/meshes/README.md): in the repository,
# so that a clone runs these tests.
MESHES = Path(__file__).resolve().parent / "fixtures" / "meshes"

# The masses documented in docs/objects.md [kg].
DOCUMENTED_MASS = {
    "box": 0.30, "cylinder": 0.20, "o1": 0.45, "o2": 0.30, "o3": 0.55, "o4": 0.35, "o5": 0.20,
    "stone1": 0.83, "stone2": 0.45, "stone3": 0.22, "cup": 0.23, "soda_can": 0.030,
    "tennis_ball": 0.057, "plug": 0.045, "doll": 0.12, "hammer": 0.30, "dinosaur": 0.10,
}

# The fixture meshes: (file, scale to metres, extents [mm] sorted when it rests square to its axes
# (tests/fixtures/meshes/README.md), or the expected error text).
MESH_CASES = [
    ("featuretype.STL", 0.0254, (34.9, 63.5, 127.0), None),
    ("angle_block.STL", 0.0254, (25.4, 34.0, 34.3), None),
    ("idler_riser.STL", 0.0254, (15.9, 67.5, 75.0), None),
    ("fuze.obj", 1.0, (72.4, 73.4, 215.4), None),
    ("teapot.stl", 0.001, None, None),  # rests tilted: only the rotation invariants are checked
    ("bunny.ply", 0.5, None, None),
    ("bunny.ply", 1.0, None, "too wide for the gripper"),
    ("soup.stl", 0.05, None, "triangle soup"),
]


@pytest.fixture()
def cfg(tmp_path: Path) -> ObjectsConfig:
    return ObjectsConfig(cache_dir=tmp_path / "cache")


def _settle(spec: objects.ObjectSpec, tilt_deg: float = 3.0, seconds: float = 2.0) -> tuple[float, float, float]:
    """Drop the object, slightly tilted, onto a plane: (x-y drift [m], final tilt [deg], COM offset [m])."""
    s = mujoco.MjSpec()
    s.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    s.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    s.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_PLANE, size=[1, 1, 0.1])
    quat = np.zeros(4)
    mujoco.mju_axisAngle2Quat(quat, np.array([1.0, 1.0, 0.0]) / np.sqrt(2), np.deg2rad(tilt_deg))
    body = s.worldbody.add_body(name="obj", pos=[0, 0, 0.003], quat=quat)
    body.add_freejoint(name="obj_free")
    density = spec.mass / spec.volume
    for i, (v, f) in enumerate(spec.pieces):
        s.add_mesh(name=f"piece{i}", uservert=v.ravel().tolist(), userface=f.ravel().tolist())
        body.add_geom(type=mujoco.mjtGeom.mjGEOM_MESH, meshname=f"piece{i}", density=density)
    m = s.compile()
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    start = d.body("obj").xpos[:2].copy()
    for _ in range(int(seconds / m.opt.timestep)):
        mujoco.mj_step(m, d)
    mujoco.mj_forward(m, d)
    drift = float(np.linalg.norm(d.body("obj").xpos[:2] - start))
    tilt = float(np.degrees(np.arccos(np.clip(d.body("obj").xmat[8], -1.0, 1.0))))
    assert m.body("obj").mass[0] == pytest.approx(spec.mass, rel=1e-6)
    return drift, tilt, float(np.linalg.norm(m.body("obj").ipos[:2]))


def _diameter(points: np.ndarray) -> float:
    d = points[:, None, :] - points[None, :, :]
    return float(np.sqrt((d**2).sum(-1)).max())


def _check_frame_and_pieces(spec: objects.ObjectSpec) -> None:
    assert spec.pieces and len(spec.pieces) <= 16
    lows = []
    for v, f in spec.pieces:
        assert v.dtype == np.float64 and v.ndim == 2 and v.shape[1] == 3
        assert f.dtype == np.int32 and f.ndim == 2 and f.shape[1] == 3
        assert not v.flags.writeable and not f.flags.writeable
        mesh = trimesh.Trimesh(v, f, process=False)
        assert mesh.is_watertight and mesh.volume > 0
        # convex: the piece is its own hull
        assert mesh.convex_hull.volume == pytest.approx(mesh.volume, rel=1e-6)
        lows.append(v[:, 2].min())
    assert min(lows) == pytest.approx(0.0, abs=1e-12)
    vols = np.array([trimesh.Trimesh(v, f, process=False).volume for v, f in spec.pieces])
    coms = np.array([trimesh.Trimesh(v, f, process=False).center_mass for v, f in spec.pieces])
    com = (coms * vols[:, None]).sum(0) / vols.sum()
    np.testing.assert_allclose(com[:2], 0.0, atol=1e-9)


@pytest.mark.parametrize("name", objects.object_names())
def test_registry_object_builds_convex_and_rests(name: str) -> None:
    spec = objects.get_object(name)
    assert spec.name == name
    assert spec.mass == DOCUMENTED_MASS[name]
    assert all(0.0 <= c <= 1.0 for c in spec.rgba) and min(spec.rgba[:3]) >= 0.3 and sum(spec.rgba[:3]) >= 2.0
    _check_frame_and_pieces(spec)
    objects.check_fits(spec, ObjectsConfig(), name)
    drift, tilt, com_offset = _settle(spec)
    assert drift < 0.003 and tilt < 3.0, (drift, tilt)
    assert com_offset < 1e-6  # MuJoCo's centre of mass is the object frame's x-y origin


def test_sets_match_the_paper() -> None:
    assert objects.object_names("experiment1") == ("o1", "o2", "o3", "o4", "o5")
    e2 = objects.object_names("experiment2")
    assert len(e2) == 15 and set(e2) >= set(objects.object_names("experiment1"))
    masses = [objects.get_object(n).mass for n in e2]
    assert max(masses) == pytest.approx(0.83) and min(masses) == pytest.approx(0.030)
    assert objects.get_object("soda_can").mass == min(masses)
    # some cones heavy enough that the grasp location matters
    assert sum(0.3 <= objects.get_object(n).mass <= 0.6 for n in objects.object_names("experiment1")) >= 3
    with pytest.raises(ConfigError, match="unknown object set"):
        objects.object_names("experiment9")


def test_deterministic() -> None:
    # (its speed is scripts/bench_*'s business: no wall time is asserted in a test)
    catalogue.registry_object.cache_clear()
    first = [objects.get_object(n) for n in objects.object_names()]
    catalogue.registry_object.cache_clear()
    second = [objects.get_object(n) for n in objects.object_names()]
    for a, b in zip(first, second, strict=True):
        for (va, fa), (vb, fb) in zip(a.pieces, b.pieces, strict=True):
            np.testing.assert_array_equal(va, vb)
            np.testing.assert_array_equal(fa, fb)


def test_mass_and_scale_overrides() -> None:
    base = objects.get_object("box")
    heavy = objects.get_object("box", mass=0.5, scale=1.5)
    assert heavy.mass == 0.5 and base.mass == 0.3
    np.testing.assert_allclose(heavy.extents, base.extents * 1.5)
    _check_frame_and_pieces(heavy)


@pytest.mark.parametrize("bad", [0.0, -1.0, float("nan"), float("inf"), "abc"])
def test_bad_mass_and_scale_are_one_line_errors(bad: object) -> None:
    for field in ("mass", "scale"):
        with pytest.raises(ConfigError, match=f"--{field} must be a finite number > 0") as info:
            objects.get_object("box", **{field: bad})
        assert "\n" not in str(info.value)


def test_bad_paths_are_one_line_errors(tmp_path: Path) -> None:
    cases = {
        tmp_path / "missing.stl": "cannot read file",
        tmp_path / "mesh.dae": "unsupported mesh extension",
        tmp_path / "garbage.obj": "not an OBJ statement",
        tmp_path / "flat.stl": "degenerate mesh",
        tmp_path / "empty.ply": "empty file",
    }
    (tmp_path / "mesh.dae").write_text("<xml/>")
    (tmp_path / "garbage.obj").write_text("this is not a mesh\n")
    (tmp_path / "empty.ply").write_bytes(b"")
    trimesh.Trimesh([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]], [[0, 1, 2], [1, 3, 2]]).export(tmp_path / "flat.stl")
    for path, text in cases.items():
        with pytest.raises(GraspCellError, match=text) as info:
            objects.get_object(str(path))
        msg = str(info.value)
        assert "\n" not in msg and path.name in msg, msg
    with pytest.raises(ConfigError, match="unknown object 'teacup'"):
        objects.get_object("teacup")


def test_unknown_names_and_folders_say_so(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                          capsys: pytest.CaptureFixture[str]) -> None:
    """Regression: ``trial --object nope`` (with a folder 'nope' here) said "unsupported mesh
    extension ''" and a folder as mesh "not found": say what it is, with close names."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "nope").mkdir()
    (tmp_path / "box.stl").mkdir()
    with pytest.raises(ConfigError, match=r"^unknown object 'nope': choose one of .*or give a mesh path"):
        objects.get_object("nope")
    with pytest.raises(ConfigError, match=r"^unknown object 'hamer': choose one of .*; did you mean 'hammer'\?$"):
        objects.get_object("hamer")
    with pytest.raises(ConfigError, match=r"did you mean 'o\d' or 'o\d' or 'o\d'\?$"):
        objects.get_object("o9")
    for folder in (tmp_path / "nope", tmp_path / "box.stl"):
        with pytest.raises(MeshError, match=r"a folder, not a mesh file"):
            objects.get_object(str(folder))
    assert cli_main(["trial", "--object", "nope"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "unknown object 'nope'" in err and "extension" not in err


def test_too_large_for_gripper_or_work_area(tmp_path: Path, cfg: ObjectsConfig) -> None:
    path = tmp_path / "plate.stl"
    trimesh.creation.box((0.2, 0.2, 0.01)).export(path)
    with pytest.raises(MeshError, match="plate.stl: too wide for the gripper"):
        objects.load_mesh(path, config=cfg)
    long_bar = tmp_path / "bar.stl"
    trimesh.creation.box((0.5, 0.03, 0.03)).export(long_bar)
    with pytest.raises(MeshError, match="bar.stl: too large for the work area"):
        objects.load_mesh(long_bar, config=cfg)
    with pytest.raises(MeshError, match="box: too wide for the gripper") as info:
        objects.get_object("box", scale=3.0)
    assert "wrong units" not in str(info.value)
    # a file in millimetres read as metres: ten times too wide hints at the units
    with pytest.raises(MeshError, match=r"plate.stl: too wide.*wrong units\? .*--scale 0.001 for mm"):
        objects.load_mesh(path, scale=1000.0 / 25.4, config=cfg)
    # a metre-sized file read as millimetres, or a bad --scale
    with pytest.raises(MeshError, match=r"plate.stl: too small: 8.0 mm across < 10 mm \(wrong units\?"):
        objects.load_mesh(path, scale=0.04, config=cfg)
    # a bar is graspable across its middle even though it is long
    spec = objects.load_mesh(long_bar, scale=0.5, mass=0.5, config=cfg)
    assert objects.grasp_width(spec, objects.cell_limits(cfg).finger_width_m)[0] == pytest.approx(0.015, abs=1e-4)
    assert spec.extents[2] == pytest.approx(0.015)


def test_convex_mesh_is_one_piece_with_density_mass(tmp_path: Path, cfg: ObjectsConfig) -> None:
    path = tmp_path / "block.obj"
    trimesh.creation.box((0.08, 0.05, 0.03)).export(path)
    spec = objects.get_object(str(path), config=cfg)
    assert len(spec.pieces) == 1 and "convex" in spec.description
    assert spec.mass == pytest.approx(cfg.default_density_kg_m3 * 0.08 * 0.05 * 0.03)
    # rests on its largest face, long side along x
    np.testing.assert_allclose(spec.extents, (0.08, 0.05, 0.03), atol=1e-9)
    assert not (cfg.cache_dir / "pieces").exists()  # nothing to decompose, nothing cached


def test_decomposition_cache_hit_skips_coacd_and_is_identical(tmp_path: Path, cfg: ObjectsConfig,
                                                              monkeypatch: pytest.MonkeyPatch) -> None:
    # a ring 80 mm across: watertight and non-convex, so CoACD decomposes it
    path = tmp_path / "ring.stl"
    trimesh.creation.torus(major_radius=0.03, minor_radius=0.01, major_sections=24, minor_sections=12).export(path)
    runs = []
    coacd = meshes._coacd()
    run_coacd = coacd.run_coacd
    monkeypatch.setattr(coacd, "run_coacd", lambda *a, **k: runs.append(1) or run_coacd(*a, **k))
    cold = objects.load_mesh(path, mass=0.1, config=cfg)
    assert len(runs) == 1
    assert "CoACD" in cold.description and "(cached)" not in cold.description
    assert 2 <= len(cold.pieces) <= 16
    files = list((cfg.cache_dir / "pieces").glob("*.npz"))
    assert len(files) == 1 and not list((cfg.cache_dir / "pieces").glob("*.tmp"))
    warm = objects.load_mesh(path, mass=0.1, config=cfg)
    assert "(cached)" in warm.description
    assert len(runs) == 1, "a cache hit does not run CoACD again"
    for (va, fa), (vb, fb) in zip(cold.pieces, warm.pieces, strict=True):
        np.testing.assert_array_equal(va, vb)
        np.testing.assert_array_equal(fa, fb)
    _check_frame_and_pieces(warm)
    # another scale is another key; a corrupt cache file is recomputed, not trusted
    objects.load_mesh(path, mass=0.1, scale=0.9, config=cfg)
    assert len(list((cfg.cache_dir / "pieces").glob("*.npz"))) == 2
    files[0].write_bytes(b"not an npz")
    again = objects.load_mesh(path, mass=0.1, config=cfg)
    assert "(cached)" not in again.description and len(runs) == 3


@pytest.mark.parametrize(("filename", "scale", "extents_mm", "error"), MESH_CASES)
def test_researchers_meshes(filename: str, scale: float, extents_mm: tuple | None, error: str | None) -> None:
    # The tests' shared cache ($GRASP_CELL_CACHE, set by conftest), not a fresh one: CoACD on these
    # files takes ~20 s cold; the cold path and cache identity are tested on the ring above.
    cfg = ObjectsConfig()
    path = MESHES / filename
    if error is not None:
        with pytest.raises(MeshError, match=error) as info:
            objects.get_object(str(path), scale=scale, config=cfg)
        assert filename in str(info.value) and "\n" not in str(info.value)
        return
    spec = objects.get_object(str(path), mass=0.2, scale=scale, config=cfg)
    assert spec.mass == 0.2 and spec.name == path.stem
    if extents_mm is not None:
        np.testing.assert_allclose(np.sort(spec.extents) * 1e3, extents_mm, atol=1.5)
    source = trimesh.load(path, force="mesh")
    source.apply_scale(scale)
    # the resting pose is a rigid motion: size and hull volume are those of the scaled file
    ours = trimesh.convex.convex_hull(spec.vertices)
    assert ours.volume == pytest.approx(source.convex_hull.volume, rel=0.03)
    assert _diameter(ours.vertices) == pytest.approx(_diameter(source.convex_hull.vertices), rel=0.01)
    _check_frame_and_pieces(spec)
    if not source.is_watertight:
        assert "open mesh" in spec.description and len(spec.pieces) == 1
    drift, tilt, _ = _settle(spec)
    assert drift < 0.005 and tilt < 5.0, (drift, tilt)


def test_cli_lists_objects(capsys: pytest.CaptureFixture[str]) -> None:
    assert cli_main(["objects", "--json", "--set", "experiment2"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert [r["name"] for r in rows] == list(objects.object_names("experiment2"))
    for r in rows:
        assert r["mass_kg"] == DOCUMENTED_MASS[r["name"]] and r["pieces"] >= 1 and len(r["size_mm"]) == 3
    assert cli_main(["objects"]) == 0
    assert "dinosaur" in capsys.readouterr().out
    assert cli_main(["objects", "box", "--mass", "-2"]) == 2
    err = capsys.readouterr().err.strip()
    assert err == "grasp-cell objects: error: --mass must be a finite number > 0 kg, got -2.0"


# ---- malformed mesh files: one line naming the file and what is wrong -----------------------------

_BOX = trimesh.creation.box((0.04, 0.03, 0.02))


def _with_bad_vertex(text: str, prefix: str, value: str = "nan") -> str:
    lines = text.splitlines()
    i = next(k for k, line in enumerate(lines) if line.strip().startswith(prefix))
    words = lines[i].split()
    words[1] = value
    lines[i] = " ".join(words)
    return "\n".join(lines) + "\n"


def _bad_vertex_files(tmp_path: Path) -> dict[Path, str]:
    """One file per format with one vertex that is not a finite number."""
    ascii_stl = trimesh.exchange.stl.export_stl_ascii(_BOX)
    binary = bytearray(trimesh.exchange.stl.export_stl(_BOX))
    np.frombuffer(binary, dtype=np.float32, count=1, offset=84 + 12)[:]  # first vertex of triangle 0
    binary[84 + 12: 84 + 16] = np.float32(np.inf).tobytes()
    ply = trimesh.exchange.ply.export_ply(_BOX, encoding="ascii").decode()
    header, body = ply.split("end_header\n")
    rows = body.splitlines()
    rows[0] = "nan " + " ".join(rows[0].split()[1:])
    files = {
        tmp_path / "nan_ascii.stl": _with_bad_vertex(ascii_stl, "vertex"),
        tmp_path / "inf.obj": _with_bad_vertex(trimesh.exchange.obj.export_obj(_BOX), "v ", "inf"),
        tmp_path / "nan.ply": header + "end_header\n" + "\n".join(rows) + "\n",
    }
    for path, text in files.items():
        path.write_text(text)
    (tmp_path / "inf_binary.stl").write_bytes(bytes(binary))
    binary_ply = bytearray(trimesh.exchange.ply.export_ply(_BOX, encoding="binary"))
    at = binary_ply.index(b"end_header\n") + len(b"end_header\n")
    binary_ply[at: at + 4] = np.float32(np.nan).tobytes()
    (tmp_path / "nan_binary.ply").write_bytes(bytes(binary_ply))
    return {p: "not finite" for p in [*files, tmp_path / "inf_binary.stl", tmp_path / "nan_binary.ply"]}


def test_non_finite_vertices_are_refused_in_every_format(tmp_path: Path) -> None:
    for path, text in _bad_vertex_files(tmp_path).items():
        with pytest.raises(MeshError, match=text) as info:
            objects.load_mesh(path)
        msg = str(info.value)
        assert "\n" not in msg and path.name in msg, msg


def test_a_truncated_stl_says_truncated(tmp_path: Path) -> None:
    binary = trimesh.exchange.stl.export_stl(_BOX)
    (tmp_path / "cut.stl").write_bytes(binary[: 84 + 50 * 6 + 20])  # 6 whole triangles of 12
    with pytest.raises(MeshError, match="cut.stl: truncated binary STL: the header announces 12 "
                                        "triangles, the file holds 6 complete ones"):
        objects.load_mesh(tmp_path / "cut.stl")
    text = trimesh.exchange.stl.export_stl_ascii(_BOX).splitlines()
    (tmp_path / "cut_ascii.stl").write_text("\n".join(text[: 1 + 7 * 6 + 3]) + "\n")
    with pytest.raises(MeshError, match="cut_ascii.stl: truncated ASCII STL: the file ends inside facet 7"):
        objects.load_mesh(tmp_path / "cut_ascii.stl")


def test_well_formed_files_still_load_in_every_format(tmp_path: Path) -> None:
    for name, data in {
        "b.stl": trimesh.exchange.stl.export_stl(_BOX),
        "a.stl": trimesh.exchange.stl.export_stl_ascii(_BOX).encode(),
        "m.obj": trimesh.exchange.obj.export_obj(_BOX).encode(),
        "a.ply": trimesh.exchange.ply.export_ply(_BOX, encoding="ascii"),
        "b.ply": trimesh.exchange.ply.export_ply(_BOX, encoding="binary"),
    }.items():
        (tmp_path / name).write_bytes(data)
        spec = objects.load_mesh(tmp_path / name)
        assert sorted(np.round(spec.extents * 1e3, 3)) == [20.0, 30.0, 40.0]


# ---- grasp-width refusal: only when no grasping line across the object fits -----------------------


def _l_bracket_boxes() -> trimesh.Trimesh:
    """A 140 x 130 mm L-bracket with 30 mm arms, 10 mm thick, as two boxes put together (as a
    user without a boolean engine builds it): the mesh is then its convex hull (an open mesh),
    whose grasps through the centre of mass span 108 mm."""
    a = trimesh.creation.box((0.140, 0.030, 0.010))
    a.apply_translation((0.070, 0.015, 0.005))
    b = trimesh.creation.box((0.030, 0.100, 0.010))
    b.apply_translation((0.015, 0.080, 0.005))
    return trimesh.util.concatenate([a, b])


def _l_bracket_extruded() -> trimesh.Trimesh:
    outline = np.array([[0, 0], [140, 0], [140, 30], [30, 30], [30, 130], [0, 130]], float) / 1e3
    return trimesh.creation.extrude_triangulation(outline, np.array([[0, 1, 2], [0, 2, 3], [0, 3, 4], [0, 4, 5]]), 0.010)


def test_an_l_bracket_is_accepted(tmp_path: Path, cfg: ObjectsConfig) -> None:
    for name, mesh in (("l_boxes.stl", _l_bracket_boxes()), ("l_solid.stl", _l_bracket_extruded())):
        mesh.export(tmp_path / name)
        spec = objects.load_mesh(tmp_path / name, config=cfg)
        limits = objects.cell_limits(cfg)
        width, _ = objects.narrowest_grasp(spec, limits.finger_width_m, cfg.max_contact_slope_rad)
        assert width <= limits.span_m
    # the solid one: the narrowest grasp is across an arm
    assert width == pytest.approx(0.030, abs=1e-3)


def test_objects_no_grasping_line_fits_are_still_refused(tmp_path: Path, cfg: ObjectsConfig) -> None:
    trimesh.creation.cylinder(radius=0.060, height=0.010, sections=64).export(tmp_path / "disc.stl")
    with pytest.raises(MeshError, match=r"disc.stl: too wide for the gripper: no grasping line across it fits; "
                                        r"the narrowest spans 1\d\d mm > 80 mm"):
        objects.load_mesh(tmp_path / "disc.stl", config=cfg)
    # a box is not graspable across its corner
    with pytest.raises(MeshError, match="box: too wide for the gripper"):
        objects.get_object("box", scale=3.0)
