"""Off-screen rendering of the cell's cameras with one OpenGL context per thread, shared by cells.

A ``mujoco.Renderer`` per camera and per compiled cell cost ~80 MB each cell (measured with
OSMesa: a GL context 21 MB, MuJoCo's render context ~10 MB, a 10 000-geom scene 10 MB, twice);
an experiment on 15 objects held 1.1 GB in one worker. Here a thread's cells share one GL context
(:func:`shared_context`, sized once, freed at exit); each cell keeps only its model's render
context (:class:`CellRenderer`: meshes and the off-screen buffer, without the shadow map when no
light casts a shadow) and a scene sized to the model; a thread keeps at most :data:`MAX_CONTEXTS`
render contexts (least recently used out, made again when needed), so a worker's memory stays
bounded on large object sets without rebuilding its cells. Every camera renders into the same
off-screen buffer through its own viewport, as the per-camera renderers did: the images are the
same bytes (tests/test_rendering.py).

The pipeline is ``mujoco.Renderer``'s (update_scene, mjr_render, mjr_readPixels, flip); a GL
context cannot move between threads (EGL), so a cell renders from the thread that first rendered
it.
"""

from __future__ import annotations

import atexit
import threading
import weakref
from collections import OrderedDict
from typing import Any

import mujoco
import numpy as np
from mujoco.rendering.classic import gl_context

from grasp_cell.errors import GraspCellError

__all__ = ["MAX_CONTEXTS", "CellRenderer", "shared_context"]

_LOCAL = threading.local()
#: every live shared context (all threads), freed at interpreter exit after the cells' contexts
_CONTEXTS: list[Any] = []
_RENDERERS: weakref.WeakSet[CellRenderer] = weakref.WeakSet()
_FONT = mujoco.mjtFontScale.mjFONTSCALE_50.value  # nothing is written on the images
#: render contexts (~6.5 MB each with OSMesa: the 768 x 576 off-screen buffer, the model's
#: meshes) a thread keeps; beyond that the least recently rendered cell's is freed and made again
#: (~4 ms) at its next render. 8 keeps a 50-object worker under 600 MB (measured: 16 gave 619 MB).
MAX_CONTEXTS = 8


def _no_gl() -> GraspCellError:
    # mujoco picks its GL backend when first imported: imported before grasp_cell with
    # MUJOCO_GL unset it has none here (no display).
    return GraspCellError(
        "cannot create an off-screen renderer: mujoco found no OpenGL backend (it reads "
        "MUJOCO_GL when first imported: import grasp_cell.cell before mujoco, or set MUJOCO_GL=egl or osmesa)")


def shared_context(width: int, height: int) -> Any:
    """This thread's GL context (created on first use, ``width`` x ``height``; MuJoCo draws into
    its own off-screen buffer, so the size of the context's surface does not matter)."""
    ctx = getattr(_LOCAL, "context", None)
    if ctx is None:
        cls = getattr(gl_context, "GLContext", None)
        if cls is None:
            raise _no_gl()
        try:
            ctx = cls(width, height)
        except Exception as exc:  # backends raise their own error types (EGL, OSMesa)
            raise _no_gl() from exc
        _LOCAL.context = ctx
        _CONTEXTS.append(ctx)
    return ctx


class CellRenderer:
    """The render context of one compiled model in its thread's shared GL context.

    :meth:`render` gives the RGB image of a fixed camera at a size within the model's off-screen
    buffer (``<visual><global offwidth offheight>``). :meth:`close` frees the model's GL objects
    (idempotent); the shared context stays for the thread's other cells.
    """

    def __init__(self, model: mujoco.MjModel) -> None:
        self.model = model
        vis = model.vis.global_
        self._ctx = shared_context(int(vis.offwidth), int(vis.offheight))
        self._con: mujoco.MjrContext | None = None
        self._closed = False
        self._live = _live()  # the creating thread's (GL objects belong to its context)
        # room for every model geom and site, the decor of tendons, cameras and lights
        maxgeom = 2 * (model.ngeom + model.nsite + model.ncam + model.nlight) + 16 * model.ntendon + 100
        self._scene = mujoco.MjvScene(model, maxgeom=maxgeom)
        self._option = mujoco.MjvOption()
        self._camera = mujoco.MjvCamera()
        self._camera.type = mujoco.mjtCamera.mjCAMERA_FIXED
        _RENDERERS.add(self)

    def _context(self) -> mujoco.MjrContext:
        """The model's render context, made (again) if it was never made or was evicted."""
        live = self._live
        if self._con is None:
            self._con = self._make()
        live[id(self)] = self
        live.move_to_end(id(self))
        while len(live) > max(1, MAX_CONTEXTS):
            _, old = live.popitem(last=False)
            old._free()
        return self._con

    def _make(self) -> mujoco.MjrContext:
        self._ctx.make_current()
        model = self.model
        shadowsize = int(model.vis.quality.shadowsize)
        if model.nlight == 0 or not np.any(model.light_castshadow):
            # no light casts a shadow: the shadow map (1024^2 depth, ~4 MB) would never be drawn
            model.vis.quality.shadowsize = 0
        try:
            con = mujoco.MjrContext(model, _FONT)
        except mujoco.FatalError as exc:
            raise _no_gl() from exc
        finally:
            model.vis.quality.shadowsize = shadowsize
        con.readDepthMap = mujoco.mjtDepthMap.mjDEPTH_ZEROFAR
        return con

    def _free(self) -> None:
        if self._con is not None:
            self._ctx.make_current()
            self._con.free()
            self._con = None
        self._live.pop(id(self), None)

    def render(self, data: mujoco.MjData, camera: int, width: int, height: int) -> np.ndarray:
        """RGB uint8 (height, width, 3) image of fixed camera ``camera`` (id), row 0 at the top.
        ``data`` must hold the kinematics and camera poses of the state to show."""
        if self._closed:
            raise GraspCellError("CellRenderer.render: the renderer was closed")
        vis = self.model.vis.global_
        if width > vis.offwidth or height > vis.offheight:
            raise GraspCellError(f"camera image {width}x{height} is larger than the model's off-screen buffer "
                                 f"{vis.offwidth}x{vis.offheight} (<visual><global offwidth offheight>)")
        self._camera.fixedcamid = camera
        mujoco.mjv_updateScene(self.model, data, self._option, None, self._camera,
                               mujoco.mjtCatBit.mjCAT_ALL.value, self._scene)
        if self._scene.ngeom >= self._scene.maxgeom:
            raise GraspCellError(f"the scene has more than {self._scene.maxgeom} geoms to draw")
        con = self._context()
        self._ctx.make_current()
        buf = np.empty((height, width, 3), np.uint8)
        rect = mujoco.MjrRect(0, 0, width, height)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN.value, con)  # this model's buffer
        mujoco.mjr_render(rect, self._scene, con)
        mujoco.mjr_readPixels(buf, None, rect, con)
        return np.flipud(buf).copy()  # GL's row 0 is the bottom

    def close(self) -> None:
        """Free this model's render context (the shared GL context stays); idempotent."""
        self._free()
        self._closed = True


def _live() -> OrderedDict[int, CellRenderer]:
    """This thread's cells that hold a render context, least recently rendered first."""
    live = getattr(_LOCAL, "live", None)
    if live is None:
        live = _LOCAL.live = OrderedDict()
    return live


@atexit.register
def _free_all() -> None:
    # an unclosed OSMesa context prints a ctypes error at interpreter exit: free them in order
    for r in list(_RENDERERS):
        try:
            r.close()
        except Exception:  # exiting: a context already gone is fine
            pass
    while _CONTEXTS:
        try:
            _CONTEXTS.pop().free()
        except Exception:
            pass
