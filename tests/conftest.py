"""Shared test set-up.

- A machine without libOSMesa runs the README's ``MUJOCO_GL=osmesa python -m pytest`` on EGL,
  with a one-line note at the start of the run, instead of failing every rendering test.
- Import grasp_cell.cell first so that its OpenGL backend choice (MUJOCO_GL) is made before any test
  module imports mujoco or dm_control.
- Keep the tests' caches (calibration, convex decompositions) out of the user's cache: a run of
  the tests never rewrites ~/.cache/grasp_cell. CI sets GRASP_CELL_CACHE itself.
"""

import os
from pathlib import Path

os.environ.setdefault("GRASP_CELL_CACHE", str(Path(__file__).resolve().parents[1] / ".cache" / "grasp_cell-tests"))

from grasp_cell import _gl

_GL_NOTE = _gl.fall_back_without_osmesa()

import grasp_cell.cell  # noqa: E402,F401  (picks MUJOCO_GL before any test imports mujoco)


def pytest_sessionstart(session) -> None:  # noqa: ANN001
    """Say once, even under -q, that the suite renders with EGL because OSMesa is missing."""
    if _GL_NOTE:
        reporter = session.config.pluginmanager.get_plugin("terminalreporter")
        if reporter is not None:
            reporter.write_line(f"note: {_GL_NOTE}")


# the property tests' settings: reproducible (derandomized), fast, no example database; what
# hypothesis still writes (a failing case's patch) goes beside the tests' caches, not into the tree
os.environ.setdefault("HYPOTHESIS_STORAGE_DIRECTORY", str(Path(__file__).resolve().parents[1] / ".cache" / "hypothesis"))

try:
    from hypothesis import HealthCheck, settings
except ImportError:  # hypothesis comes with the [test] extra; without it the property tests skip
    pass
else:
    settings.register_profile("grasp_cell", derandomize=True, database=None, deadline=None, max_examples=25,
                              suppress_health_check=[HealthCheck.too_slow])
    settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "grasp_cell"))
