"""Shared test set-up: import grasp_cell first so that its OpenGL backend choice (MUJOCO_GL) is
made before any test module imports mujoco or dm_control."""

import grasp_cell  # noqa: F401
