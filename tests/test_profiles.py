"""Tests of grasp_cell.cell.profiles: physics profiles change only what they name, by name."""

from __future__ import annotations

import pytest

import grasp_cell.cell  # noqa: F401  (picks MUJOCO_GL)

# isort: split
import mujoco

from grasp_cell.cell.objects.lookup import get_object
from grasp_cell.cell.profiles import PHYSICS_PROFILES, PhysicsProfile, apply_profile, get_profile
from grasp_cell.cell.workcell import Workcell, compile_cell
from grasp_cell.config import WorkcellConfig
from grasp_cell.errors import ConfigError

OPTS = ("timestep", "integrator", "solver", "iterations", "ls_iterations", "tolerance", "noslip_iterations")


def _opts(model: mujoco.MjModel) -> dict:
    return {k: getattr(model.opt, k) for k in OPTS}


def test_default_is_the_mjcf_as_written() -> None:
    assert "default" in PHYSICS_PROFILES and get_profile("default").describe() == "MJCF as written"
    written = compile_cell(get_object("o2"), WorkcellConfig())
    cell = Workcell(get_object("o2"))
    try:
        assert _opts(cell.model) == _opts(written)
        assert (cell.model.geom_margin == written.geom_margin).all()
    finally:
        cell.close()


def test_a_profile_sets_what_it_names_and_nothing_else() -> None:
    p = PhysicsProfile("t", timestep=0.004, integrator="euler", solver="cg", iterations=7, ls_iterations=5,
                       tolerance=1e-6, noslip_iterations=3, object_margin=0.001)
    cell = Workcell(get_object("o2"), WorkcellConfig(physics=p))
    written = compile_cell(get_object("o2"), WorkcellConfig())
    try:
        m = cell.model
        assert m.opt.timestep == 0.004 and m.opt.integrator == mujoco.mjtIntegrator.mjINT_EULER
        assert m.opt.solver == mujoco.mjtSolver.mjSOL_CG and (m.opt.iterations, m.opt.ls_iterations) == (7, 5)
        assert m.opt.tolerance == 1e-6 and m.opt.noslip_iterations == 3
        objects = sorted(cell.names.object_geoms)
        assert all(m.geom_margin[g] == 0.001 for g in objects)
        others = [g for g in range(m.ngeom) if g not in cell.names.object_geoms]
        assert all(m.geom_margin[g] == written.geom_margin[g] for g in others)
        assert m.opt.impratio == written.opt.impratio and m.opt.cone == written.opt.cone
    finally:
        cell.close()
    assert "timestep=0.004" in p.describe() and "object_margin=0.001" in p.describe()


@pytest.mark.parametrize("profile, match", [
    ("nope", "physics profile 'nope': choose one of default"),
    (PhysicsProfile("x", timestep=0.0), "timestep 0.0"),
    (PhysicsProfile("x", integrator="verlet"), "integrator 'verlet'"),
    (PhysicsProfile("x", solver="magic"), "solver 'magic'"),
    (PhysicsProfile("x", iterations=0), "iterations 0"),
    (PhysicsProfile("x", tolerance=-1.0), "tolerance -1.0"),
    (PhysicsProfile("x", object_margin=-0.001), "object_margin -0.001"),
])
def test_bad_profiles_are_one_line_errors(profile, match) -> None:
    model = compile_cell(get_object("o2"), WorkcellConfig())
    with pytest.raises(ConfigError, match=match):
        apply_profile(model, profile)
