"""run.json records where each object came from (source, mesh sha256, mass, scale); a resumed run
whose object set changed is refused with one line naming the object and the field."""

from __future__ import annotations

import json

import pytest
import trimesh
from _runs import run as run_kw

from grasp_cell.cell.objects.sets import load_object_set
from grasp_cell.errors import ConfigError
from grasp_cell.experiments.provenance import object_records
from grasp_cell.experiments.registry import experiment_config


class _Stop(Exception):
    pass


def _no_world():
    raise _Stop  # run.json is written before any world is built: no trial needs to run


def start(cfg, out, refs):
    with pytest.raises(_Stop):
        run_kw(cfg, _no_world, out, progress=False, figures=False, objects=refs)


def test_run_json_records_objects_and_a_changed_set_is_refused(tmp_path):
    trimesh.creation.box(extents=(0.05, 0.04, 0.03)).export(tmp_path / "brick.stl")
    set_file = tmp_path / "s.toml"
    entry = '[[objects]]\nname = "o1"\n\n[[objects]]\nmesh = "brick.stl"\nmass = {mass}\nscale = 1.0\nsource = "lab/brick.urdf"\n'
    set_file.write_text(entry.format(mass=0.2))
    refs = load_object_set(set_file)
    cfg = experiment_config("2", objects=[r.name for r in refs], iterations=(1,), baseline_iterations=0)
    start(cfg, tmp_path / "run", refs)
    rec = {r["name"]: r for r in json.loads((tmp_path / "run" / "run.json").read_text())["objects"]}
    assert rec["o1"]["source"] == "registry" and rec["o1"]["mass_kg"] == 0.45 and len(rec["o1"]["sha256"]) == 64
    assert rec["brick"] == {"name": "brick", "source": "lab/brick.urdf", "mesh": str(tmp_path / "brick.stl"),
                            "sha256": rec["brick"]["sha256"], "mass_kg": 0.2, "scale": 1.0}
    start(cfg, tmp_path / "run", refs)  # unchanged: resumes
    set_file.write_text(entry.format(mass=0.25))
    with pytest.raises(ConfigError, match=r"run.json: object 'brick' changed since the run began: mass_kg 0.2 -> 0.25;"):
        start(cfg, tmp_path / "run", load_object_set(set_file))
    set_file.write_text(entry.format(mass=0.2))
    trimesh.creation.box(extents=(0.05, 0.04, 0.031)).export(tmp_path / "brick.stl")  # the mesh replaced
    with pytest.raises(ConfigError, match=r"object 'brick' changed since the run began: sha256 '"):
        start(cfg, tmp_path / "run", load_object_set(set_file))


def test_records_of_registry_and_cones_are_stable():
    a, b = object_records(["o1", "cone03"]), object_records(["o1", "cone03"])
    assert a == b and a[1]["source"].startswith("section 2 study cone") and a[1]["mass_kg"] is None
    assert object_records(["o2"])[0]["sha256"] != a[0]["sha256"]
