"""Choose MuJoCo's OpenGL backend before anything imports mujoco.

MuJoCo reads ``MUJOCO_GL`` at import time, and PyOpenGL reads ``PYOPENGL_PLATFORM``; both must
agree or OSMesa breaks. EGL is the default (works headless through Mesa or a GPU driver); a value
the user already set wins, e.g. ``MUJOCO_GL=osmesa`` in CI.
"""

import os

DEFAULT_BACKEND = "egl"


def select_backend() -> str:
    """Set MUJOCO_GL / PYOPENGL_PLATFORM if the user has not, and return the backend in force."""
    backend = os.environ.setdefault("MUJOCO_GL", DEFAULT_BACKEND)
    os.environ.setdefault("PYOPENGL_PLATFORM", backend)
    return backend


BACKEND = select_backend()
