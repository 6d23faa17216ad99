"""Physics profiles: named changes of the solver settings the scene's MJCF sets.

``default`` is the scene as written (2 ms, implicitfast, Newton, 100 iterations, no noslip): what
every grade of this project was calibrated and recorded with. A profile that trades accuracy for
speed is named here only once ``scripts/bench_physics.py`` measured >= 99 % outcome agreement
with ``default`` and a p95 grade difference <= 2 points, and is only ever used when asked for
(:attr:`~grasp_cell.config.WorkcellConfig.physics`), never silently. None of the settings
measured so far qualified (README, "Physics accuracy against speed"); any
:class:`PhysicsProfile` can still be given for experiments of one's own.

A :class:`PhysicsProfile` changes the compiled model's options (and the object's contact margin)
in place after compilation; every duration of the trial is in seconds, so a larger time step
takes fewer steps for the same motions.
"""

from __future__ import annotations

import math

import mujoco

from grasp_cell.config import PHYSICS_PROFILES, PhysicsProfile
from grasp_cell.errors import ConfigError

__all__ = ["PHYSICS_PROFILES", "PhysicsProfile", "apply_profile", "get_profile"]

_INTEGRATORS = {"euler": mujoco.mjtIntegrator.mjINT_EULER, "rk4": mujoco.mjtIntegrator.mjINT_RK4,
                "implicit": mujoco.mjtIntegrator.mjINT_IMPLICIT,
                "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST}
_SOLVERS = {"pgs": mujoco.mjtSolver.mjSOL_PGS, "cg": mujoco.mjtSolver.mjSOL_CG,
            "newton": mujoco.mjtSolver.mjSOL_NEWTON}


def get_profile(profile: str | PhysicsProfile) -> PhysicsProfile:
    """The profile named ``profile`` (or ``profile`` itself); ConfigError naming the choices."""
    if isinstance(profile, PhysicsProfile):
        return profile
    return PHYSICS_PROFILES[profile]


def apply_profile(model: mujoco.MjModel, profile: str | PhysicsProfile,
                  object_geoms: list[int] | None = None) -> None:
    """Put ``profile``'s settings on ``model`` (in place); ``object_geoms`` get its margin."""
    p = get_profile(profile)
    opt = model.opt
    if p.timestep is not None:
        if not (math.isfinite(p.timestep) and 0 < p.timestep <= 0.02):
            raise ConfigError(f"physics profile {p.name!r}: timestep {p.timestep} must be in (0, 0.02] s")
        opt.timestep = p.timestep
    if p.integrator is not None:
        if p.integrator not in _INTEGRATORS:
            raise ConfigError(f"physics profile {p.name!r}: integrator {p.integrator!r}: "
                              f"one of {', '.join(_INTEGRATORS)}")
        opt.integrator = _INTEGRATORS[p.integrator]
    if p.solver is not None:
        if p.solver not in _SOLVERS:
            raise ConfigError(f"physics profile {p.name!r}: solver {p.solver!r}: one of {', '.join(_SOLVERS)}")
        opt.solver = _SOLVERS[p.solver]
    for key in ("iterations", "ls_iterations", "noslip_iterations"):
        value = getattr(p, key)
        if value is not None:
            if int(value) != value or value < (0 if key == "noslip_iterations" else 1):
                raise ConfigError(f"physics profile {p.name!r}: {key} {value} must be a whole number >= 1")
            setattr(opt, key, int(value))
    if p.tolerance is not None:
        if not (math.isfinite(p.tolerance) and p.tolerance >= 0):
            raise ConfigError(f"physics profile {p.name!r}: tolerance {p.tolerance} must be >= 0")
        opt.tolerance = p.tolerance
    if p.object_margin is not None:
        if not (math.isfinite(p.object_margin) and p.object_margin >= 0):
            raise ConfigError(f"physics profile {p.name!r}: object_margin {p.object_margin} must be >= 0 m")
        for g in object_geoms or ():
            model.geom_margin[g] = p.object_margin
