"""Shared test set-up.

- Import grasp_cell.cell first so that its OpenGL backend choice (MUJOCO_GL) is made before any test
  module imports mujoco or dm_control.
- Keep the tests' caches (calibration, convex decompositions) out of the user's cache: a run of
  the tests never rewrites ~/.cache/grasp_cell. CI sets GRASP_CELL_CACHE itself.
"""

import os
from pathlib import Path

os.environ.setdefault("GRASP_CELL_CACHE", str(Path(__file__).resolve().parents[1] / ".cache" / "grasp_cell-tests"))

import grasp_cell.cell  # noqa: E402,F401  (picks MUJOCO_GL before any test imports mujoco)
