"""Tests of grasp_cell.cell.camera.rendering: cells sharing one GL context give the bytes that a
``mujoco.Renderer`` per camera and cell gave, and a closed cell leaves the others."""

from __future__ import annotations

import numpy as np
import pytest

import grasp_cell.cell  # noqa: F401  (picks MUJOCO_GL)

# isort: split
import mujoco

from grasp_cell.cell.action import Arm
from grasp_cell.cell.camera import rendering
from grasp_cell.cell.objects.lookup import get_object
from grasp_cell.cell.workcell import Workcell
from grasp_cell.errors import GraspCellError


def _separate(cell: Workcell, camera: str) -> np.ndarray:
    """The image through a renderer of its own (what the cell did before sharing a context)."""
    width, height = cell.model.cam_resolution[cell.names.cameras[camera]]
    mujoco.mj_kinematics(cell.model, cell.data)
    mujoco.mj_camlight(cell.model, cell.data)
    with mujoco.Renderer(cell.model, int(height), int(width)) as r:
        r.update_scene(cell.data, camera=camera)
        return r.render()


@pytest.fixture(scope="module")
def cells():
    out = [Workcell(get_object(name)) for name in ("o2", "cup")]
    for i, c in enumerate(out):
        c.reset(np.random.default_rng(i))
    yield out
    for c in out:
        c.close()


def test_shared_context_gives_the_separate_renderers_images(cells) -> None:
    shared = {(i, cam): c.render(cam) for cam in ("top", "side", "overview") for i, c in enumerate(cells)}
    for (i, cam), img in shared.items():
        assert img.dtype == np.uint8 and img.shape[2] == 3
        assert cam == "side" or img.max() > 30  # not a black frame (the side camera sees the arm later)
        assert np.array_equal(img, _separate(cells[i], cam)), (i, cam)
    # interleaved cameras and cells, the gripper before the side camera: still the same bytes
    c = cells[0]
    assert Arm(c).present().reached
    assert c.render("side").max() > 100
    for cam in ("side", "top"):
        assert np.array_equal(c.render(cam), _separate(c, cam))
        assert np.array_equal(cells[1].render(cam), shared[(1, cam)])


def test_grey_is_opencvs_grey_of_the_rgb_bytes(cells) -> None:
    import cv2
    for c in cells:
        for cam in ("top", "side"):
            assert np.array_equal(c.render(cam, grey=True), cv2.cvtColor(c.render(cam), cv2.COLOR_RGB2GRAY))
        assert np.array_equal(c.render_top(), cv2.cvtColor(_separate(c, "top"), cv2.COLOR_RGB2GRAY))


def test_one_context_per_thread_and_close(cells) -> None:
    extra = Workcell(get_object("o1"))
    try:
        extra.render("top")
        cells[0].render("top")  # its render context exists whatever ran before (random order)
        assert extra._renderer._ctx is cells[0]._renderer._ctx  # one GL context for the thread
    finally:
        extra.close()
    extra.close()  # idempotent
    assert np.array_equal(cells[1].render("side"), _separate(cells[1], "side"))  # the others still render
    r = rendering.CellRenderer(cells[0].model)
    r.close()
    with pytest.raises(GraspCellError, match="closed"):
        r.render(cells[0].data, 0, 64, 48)
    # the model's shadow size is put back after the context is made without a shadow map
    assert cells[0].model.vis.quality.shadowsize == 1024


def test_cells_of_one_scene_share_a_render_context_holding_each_ones_meshes(cells) -> None:
    small, large = sorted(cells, key=lambda c: c.model.nmesh)
    assert small.model.nmesh < large.model.nmesh  # the shared context grows for the larger one
    for _ in range(2):
        for c in (small, large, small):  # each render after the other cell's uploads its meshes
            for cam in ("top", "overview"):
                assert np.array_equal(c.render(cam), _separate(c, cam)), (c.object.name, cam)
    scenes = rendering._scene_contexts()
    assert len(scenes) == 1
    (shared,) = scenes.values()
    assert shared.capacity >= large.model.nmesh and shared.owner == small._renderer.token
    assert small._renderer._con is None and large._renderer._con is None  # none of their own


def test_evicted_render_contexts_are_made_again(cells, monkeypatch) -> None:
    # cells that cannot share their scene's render context (textures, shadows) keep their own
    monkeypatch.setattr(rendering, "MAX_CONTEXTS", 1)
    monkeypatch.setattr(rendering, "scene_key", lambda model: None)
    own = [Workcell(get_object(name)) for name in ("o2", "cup")]
    try:
        for i, c in enumerate(own):
            c.reset(np.random.default_rng(i))
        for _ in range(2):
            for c in own:  # each render evicts the other cell's context
                assert np.array_equal(c.render("top"), _separate(c, "top"))
        assert sum(c._renderer._con is not None for c in own) == 1
    finally:
        for c in own:
            c.close()


def test_a_shadow_casting_light_gets_a_context_of_its_own(cells) -> None:
    c = cells[0]
    c.model.light_castshadow[:] = 1
    try:
        assert np.array_equal(c.render("top"), _separate(c, "top"))
        assert c._renderer._con is not None  # the shadow map depends on the model's extent
    finally:
        c.model.light_castshadow[:] = 0
    assert np.array_equal(c.render("top"), _separate(c, "top"))
    assert c._renderer._con is None


def test_image_larger_than_the_offscreen_buffer_is_refused(cells) -> None:
    cells[0].render("top")  # the render context exists whatever ran before (random order)
    with pytest.raises(GraspCellError, match="off-screen buffer"):
        cells[0]._renderer.render(cells[0].data, 0, 2000, 100)
