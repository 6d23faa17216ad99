"""Choose MuJoCo's OpenGL backend before anything imports mujoco.

MuJoCo reads ``MUJOCO_GL`` when it is first imported, and PyOpenGL reads ``PYOPENGL_PLATFORM``;
both must agree or OSMesa breaks. EGL is the default (headless through Mesa or a GPU driver); a
value the user already set wins, e.g. ``MUJOCO_GL=osmesa`` in CI.

Importing :mod:`grasp_cell` changes no environment variable. The subsystems that render (the
package :mod:`grasp_cell.cell`) call :func:`select_backend` before they import mujoco.

Mesa's CPU rasteriser (llvmpipe, behind both EGL and OSMesa without a GPU) starts a thread per
core and hands every frame to them: for the cell's small frames the hand-over costs more than it
saves, and the waiting threads take the core from MuJoCo's physics and from the other workers.
``LP_NUM_THREADS=0`` (rasterise in the calling thread) is therefore the default too, unless set:
on the README's 2-core AMD VM, one process running 30-trial loops took 0.098-0.100 s per trial
with llvmpipe's threads and 0.072-0.083 s without (runs alternated). A GPU driver ignores it.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import os

from grasp_cell.errors import ConfigError

DEFAULT_BACKEND = "egl"
#: llvmpipe's rasteriser threads (module docstring); a value the user set wins
DEFAULT_LP_THREADS = "0"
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
    os.environ.setdefault("LP_NUM_THREADS", DEFAULT_LP_THREADS)  # read when the first context is made
    if backend != "glfw":
        os.environ.setdefault("PYOPENGL_PLATFORM", backend)
    return backend


def osmesa_available() -> bool:
    """Whether libOSMesa can be loaded with the entry point MuJoCo needs (Debian: libosmesa6).

    Without it ``MUJOCO_GL=osmesa`` fails at the first render ("OSMesaCreateContextExt ... not
    found"). Loading the library (global, as PyOpenGL loads it) imports no OpenGL module.
    """
    name = ctypes.util.find_library("OSMesa")
    if name is None:
        return False
    try:
        lib = ctypes.CDLL(name, mode=ctypes.RTLD_GLOBAL)
    except OSError:
        return False
    return hasattr(lib, "OSMesaCreateContextExt")


def fall_back_without_osmesa() -> str | None:
    """If ``MUJOCO_GL=osmesa`` asks for an OSMesa that cannot be loaded, switch MUJOCO_GL and
    PYOPENGL_PLATFORM to EGL (Mesa's EGL renders on the CPU too) and return a one-line note;
    None when nothing changed. Call it before mujoco is imported (the test suite's conftest)."""
    if os.environ.get("MUJOCO_GL", "").strip().lower() != "osmesa" or osmesa_available():
        return None
    os.environ["MUJOCO_GL"] = os.environ["PYOPENGL_PLATFORM"] = "egl"
    return ("MUJOCO_GL=osmesa, but libOSMesa cannot be loaded (Debian/Ubuntu: apt-get install "
            "libosmesa6); rendering with EGL instead")


#: The process that may hold OpenGL contexts: the first one to claim it. The value is global on
#: purpose: what it guards is a property of the process (a context does not survive a fork: a
#: forked child that renders with the inherited one hangs or corrupts frames), and a forked
#: child inherits the value, which is how it knows it is one.
_RENDER_PID: int | None = None


def claim_render_process() -> bool:
    """Claim this process for rendering; False when it was forked from a process that renders."""
    global _RENDER_PID  # noqa: PLW0603 (one value per process, see above)
    if _RENDER_PID is not None and _RENDER_PID != os.getpid():
        return False
    _RENDER_PID = os.getpid()
    return True
