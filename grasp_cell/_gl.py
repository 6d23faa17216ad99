"""Choose MuJoCo's OpenGL backend before anything imports mujoco.

MuJoCo reads ``MUJOCO_GL`` when it is first imported, and PyOpenGL reads ``PYOPENGL_PLATFORM``;
both must agree or OSMesa breaks. EGL is the default (headless through Mesa or a GPU driver); a
value the user already set wins, e.g. ``MUJOCO_GL=osmesa`` in CI.

Importing :mod:`grasp_cell` changes no environment variable. The subsystems that render (the
package :mod:`grasp_cell.cell`) call :func:`select_backend` before they import mujoco.
"""

from __future__ import annotations

import os

from grasp_cell.errors import ConfigError

DEFAULT_BACKEND = "egl"
#: The values this project runs with headless on Linux (glfw needs a display).
BACKENDS = ("egl", "osmesa", "glfw")


def select_backend() -> str:
    """Set MUJOCO_GL / PYOPENGL_PLATFORM if the user has not; return the backend in force.

    Raises ConfigError (one line, listing the valid values) for a value MuJoCo would refuse.
    """
    value = os.environ.get("MUJOCO_GL", "").strip().lower()
    if value and value not in BACKENDS:
        raise ConfigError(f"MUJOCO_GL={os.environ['MUJOCO_GL']!r}: use one of {', '.join(BACKENDS)} "
                          f"(default {DEFAULT_BACKEND}; osmesa needs Debian's libosmesa6)")
    backend = os.environ.setdefault("MUJOCO_GL", DEFAULT_BACKEND)
    if backend != "glfw":
        os.environ.setdefault("PYOPENGL_PLATFORM", backend)
    return backend
