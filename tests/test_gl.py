"""grasp_cell._gl: the MUJOCO_GL choice, and the test suite's fall-back when OSMesa is missing."""

from __future__ import annotations

import ctypes.util

import pytest

from grasp_cell import _gl
from grasp_cell.errors import ConfigError


def test_osmesa_missing_falls_back_to_egl_with_a_note(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("MUJOCO_GL", "osmesa")
    monkeypatch.setenv("PYOPENGL_PLATFORM", "osmesa")
    monkeypatch.setattr(ctypes.util, "find_library", lambda name: None)  # a machine without libosmesa6
    assert not _gl.osmesa_available()
    note = _gl.fall_back_without_osmesa()
    assert note is not None and "\n" not in note and "libosmesa6" in note and "EGL" in note
    import os

    assert os.environ["MUJOCO_GL"] == os.environ["PYOPENGL_PLATFORM"] == "egl"


def test_nothing_changes_when_osmesa_loads_or_is_not_asked_for(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("MUJOCO_GL", "egl")
    assert _gl.fall_back_without_osmesa() is None
    monkeypatch.setenv("MUJOCO_GL", "osmesa")
    monkeypatch.setattr(_gl, "osmesa_available", lambda: True)
    assert _gl.fall_back_without_osmesa() is None


def test_a_bogus_backend_lists_the_valid_ones(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("MUJOCO_GL", "bogus")
    with pytest.raises(ConfigError, match="use one of egl, osmesa, glfw"):
        _gl.select_backend()
