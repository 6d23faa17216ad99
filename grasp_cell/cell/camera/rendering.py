"""Off-screen rendering of the cell's cameras with one OpenGL context per thread, shared by cells.

A ``mujoco.Renderer`` per camera and per compiled cell cost ~80 MB each cell (measured with
OSMesa: a GL context 21 MB, MuJoCo's render context ~10 MB, a 10 000-geom scene 10 MB, twice);
an experiment on 15 objects held 1.1 GB in one worker. Here a thread's cells share one GL context
(:func:`shared_context`, sized once, freed at exit) and, where they can, one MuJoCo render
context too: cells compiled from the same scene differ only in the object's meshes, so a thread
keeps one render context per scene (the off-screen buffer, fonts, builtin shapes, materials) and
uploads a cell's meshes into it (``mjr_uploadMesh``, 0.1-1.3 ms) when that cell renders after
another. Making a render context costs ~5 ms, and an experiment presents its objects in turn,
so a context per cell had to be made again at nearly every trial once the cells outnumbered
those kept. A cell whose model has what a render context holds per model (textures, height
fields, skins, planes) or a light casting a shadow (the shadow map depends on the model's
extent) keeps a render context of its own; a thread keeps at most :data:`MAX_CONTEXTS` of those
(least recently used out, made again when needed). Each cell keeps a scene sized to its model.
Every camera renders into the same off-screen buffer through its own viewport, as the per-camera
renderers did: the images are the same bytes (tests/test_rendering.py).

The pipeline is ``mujoco.Renderer``'s (update_scene, mjr_render, mjr_readPixels, flip), reading
RGBA (OpenGL's fast path; the alpha byte is dropped: the RGB bytes are the same); a GL context
cannot move between threads (EGL), so a cell renders from the thread that first rendered it.
"""

from __future__ import annotations

import atexit
import itertools
import threading
import weakref
from collections import OrderedDict
from typing import Any

import cv2
import mujoco
import numpy as np
from mujoco.rendering.classic import gl_context

from grasp_cell.errors import GraspCellError

__all__ = ["MAX_CONTEXTS", "CellRenderer", "shared_context"]

_LOCAL = threading.local()
#: every live shared context (all threads), freed at interpreter exit after the cells' contexts
_CONTEXTS: list[Any] = []
_RENDERERS: weakref.WeakSet[CellRenderer] = weakref.WeakSet()
#: every thread's scene render contexts (:class:`_SceneContext`), freed at exit before the GL contexts
_SCENE_CONTEXTS: list[_SceneContext] = []
_FONT = mujoco.mjtFontScale.mjFONTSCALE_50.value  # nothing is written on the images
_GL_RGBA = 0x1908  # mjr_readPixels reads the context's readPixelFormat; RGBA is Mesa's fast path
#: render contexts of their own (~6.5 MB each with OSMesa: the 768 x 576 off-screen buffer, the
#: model's meshes) that a thread keeps for cells that cannot share their scene's (textures,
#: shadows: a realism profile's); beyond that the least recently rendered cell's is freed and made
#: again (~5 ms) at its next render.
MAX_CONTEXTS = 8
_TOKENS = itertools.count()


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


def _casts_shadow(model: mujoco.MjModel) -> bool:
    """Whether a light of ``model`` casts a shadow now (a realism profile turns them on per trial)."""
    return bool(model.nlight and np.any(model.light_castshadow))


def _make_context(ctx: Any, model: mujoco.MjModel) -> mujoco.MjrContext:
    """A MuJoCo render context of ``model`` in GL context ``ctx`` (no shadow map where no light
    casts a shadow), reading RGBA."""
    ctx.make_current()
    shadowsize = int(model.vis.quality.shadowsize)
    if not _casts_shadow(model):
        # no light casts a shadow: the shadow map (1024^2 depth, ~4 MB) would never be drawn
        model.vis.quality.shadowsize = 0
    try:
        con = mujoco.MjrContext(model, _FONT)
    except mujoco.FatalError as exc:
        raise _no_gl() from exc
    finally:
        model.vis.quality.shadowsize = shadowsize
    con.readDepthMap = mujoco.mjtDepthMap.mjDEPTH_ZEROFAR
    con.readPixelFormat = _GL_RGBA
    return con


def _free_context(ctx: Any, con: mujoco.MjrContext | None) -> None:
    """Free ``con``'s GL objects (in their GL context ``ctx``), if there is one."""
    if con is not None:
        ctx.make_current()
        con.free()


def scene_key(model: mujoco.MjModel) -> tuple | None:
    """What a MuJoCo render context holds of ``model`` besides its meshes, as a key: models with
    the same key can share one render context, each uploading its meshes before it renders. None
    where the context would hold more of the model (textures, height fields, skins, plane grids)."""
    if model.ntex or model.nhfield or model.nskin or np.any(model.geom_type == mujoco.mjtGeom.mjGEOM_PLANE):
        return None
    q, g = model.vis.quality, model.vis.global_
    return (model.nmat, model.mat_texid.tobytes(), model.mat_texuniform.tobytes(), model.mat_texrepeat.tobytes(),
            int(q.numslices), int(q.numstacks), int(q.numquads), int(q.offsamples),
            int(g.offwidth), int(g.offheight), float(g.linewidth))


class _SceneContext:
    """A thread's render context shared by the cells of one scene: it holds the meshes of the
    cell that rendered last (``owner``) and room for ``capacity`` meshes."""

    def __init__(self, ctx: Any) -> None:
        self.ctx = ctx
        self.con: mujoco.MjrContext | None = None
        self.capacity = 0
        self.owner: int | None = None  # the token of the CellRenderer whose meshes are uploaded
        _SCENE_CONTEXTS.append(self)

    def use(self, renderer: CellRenderer) -> mujoco.MjrContext:
        """The context, holding ``renderer``'s meshes."""
        model = renderer.model
        if self.con is None or model.nmesh > self.capacity:
            self.free()  # too few mesh slots: made again from the larger model
            self.con = _make_context(self.ctx, model)
            self.capacity, self.owner = model.nmesh, renderer.token
        elif self.owner != renderer.token:
            self.ctx.make_current()
            for i in range(model.nmesh):
                mujoco.mjr_uploadMesh(model, self.con, i)
            self.owner = renderer.token
        return self.con

    def free(self) -> None:
        _free_context(self.ctx, self.con)
        self.con, self.capacity, self.owner = None, 0, None


class CellRenderer:
    """The rendering of one compiled model in its thread's shared GL context.

    :meth:`render` gives the RGB image of a fixed camera at a size within the model's off-screen
    buffer (``<visual><global offwidth offheight>``). :meth:`close` frees what the model holds in
    GL (idempotent); the shared contexts stay for the thread's other cells.
    """

    def __init__(self, model: mujoco.MjModel) -> None:
        self.model = model
        vis = model.vis.global_
        self._ctx = shared_context(int(vis.offwidth), int(vis.offheight))
        self._con: mujoco.MjrContext | None = None  # a render context of its own (not shared)
        self._closed = False
        self.token = next(_TOKENS)
        self._key = scene_key(model)
        self._live = _live()  # the creating thread's (GL objects belong to its context)
        # room for every model geom and site, the decor of tendons, cameras and lights
        maxgeom = 2 * (model.ngeom + model.nsite + model.ncam + model.nlight) + 16 * model.ntendon + 100
        self._scene = mujoco.MjvScene(model, maxgeom=maxgeom)
        self._option = mujoco.MjvOption()
        self._camera = mujoco.MjvCamera()
        self._camera.type = mujoco.mjtCamera.mjCAMERA_FIXED
        self._bufs: dict[tuple[int, int], np.ndarray] = {}  # RGBA read-out per image size
        _RENDERERS.add(self)

    def _context(self) -> mujoco.MjrContext:
        """The render context to draw with: the thread's one for this scene, holding this model's
        meshes, where it can be shared; else one of its own, made (again) if it was never made or
        was evicted."""
        if self._key is not None and not _casts_shadow(self.model):
            if self._con is not None:  # shadows were on before: the context of its own goes
                self._free()
            scenes = _scene_contexts()
            shared = scenes.get(self._key)
            if shared is None:
                shared = scenes[self._key] = _SceneContext(self._ctx)
            return shared.use(self)
        live = self._live
        if self._con is None:
            self._con = _make_context(self._ctx, self.model)
        live[id(self)] = self
        live.move_to_end(id(self))
        while len(live) > max(1, MAX_CONTEXTS):
            _, old = live.popitem(last=False)
            old._free()
        return self._con

    def _free(self) -> None:
        _free_context(self._ctx, self._con)
        self._con = None
        self._live.pop(id(self), None)

    def render(self, data: mujoco.MjData, camera: int, width: int, height: int, grey: bool = False) -> np.ndarray:
        """RGB uint8 (height, width, 3) image of fixed camera ``camera`` (id), row 0 at the top;
        ``grey``: its 8-bit grey (height, width), OpenCV's RGB-to-grey of those bytes. ``data``
        must hold the kinematics and camera poses of the state to show."""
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
        rgba = self._bufs.get((height, width))
        if rgba is None:
            rgba = self._bufs[(height, width)] = np.empty((height, width, 4), np.uint8)
        rect = mujoco.MjrRect(0, 0, width, height)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN.value, con)  # the context's buffer
        mujoco.mjr_render(rect, self._scene, con)
        mujoco.mjr_readPixels(rgba, None, rect, con)
        # GL's row 0 is the bottom; flipping the 4-byte pixels first is the fast order (~0.3 ms)
        if grey:
            return cv2.flip(cv2.cvtColor(rgba, cv2.COLOR_RGBA2GRAY), 0)
        return cv2.cvtColor(cv2.flip(rgba, 0), cv2.COLOR_RGBA2RGB)

    def close(self) -> None:
        """Free this model's render context (the shared contexts stay); idempotent."""
        self._free()
        for shared in _scene_contexts().values():
            if shared.owner == self.token:
                shared.owner = None
        self._closed = True


def _scene_contexts() -> dict[tuple, _SceneContext]:
    """This thread's shared render contexts, by :func:`scene_key`."""
    scenes = getattr(_LOCAL, "scenes", None)
    if scenes is None:
        scenes = _LOCAL.scenes = {}
    return scenes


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
    while _SCENE_CONTEXTS:
        try:
            _SCENE_CONTEXTS.pop().free()
        except Exception:
            pass
    while _CONTEXTS:
        try:
            _CONTEXTS.pop().free()
        except Exception:
            pass
