"""grasp_cell._gl: the MUJOCO_GL choice, and the test suite's fall-back when OSMesa is missing."""

from __future__ import annotations

import ctypes.util
import os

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


def test_llvmpipe_rasterises_in_the_calling_thread_unless_told_otherwise(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("MUJOCO_GL", "egl")
    monkeypatch.delenv("LP_NUM_THREADS", raising=False)
    _gl.select_backend()
    assert os.environ["LP_NUM_THREADS"] == "0"
    monkeypatch.setenv("LP_NUM_THREADS", "4")  # the user's value wins
    _gl.select_backend()
    assert os.environ["LP_NUM_THREADS"] == "4"


# The check run in a fresh interpreter with no MUJOCO_GL / PYOPENGL_PLATFORM: for each public module,
# a forked child (the parent imports nothing of the package) imports it alone; the first import of
# mujoco, dm_control or PyOpenGL must find MUJOCO_GL already chosen (MuJoCo reads it once, when
# first imported: glfw otherwise, which fails headless). The child stops there: the rest is the
# module's business.
_FRESH_IMPORTS = r'''
import importlib, importlib.abc, os, sys
from pathlib import Path
root = Path(sys.argv[1])
names = sorted(
    ".".join(p.relative_to(root.parent).with_suffix("").parts).removesuffix(".__init__")
    for p in root.rglob("*.py")
    if p.name != "__main__.py" and not any(part.startswith("_") and part != "__init__.py"
                                           for part in p.relative_to(root.parent).parts))
# third-party modules that read no GL setting, imported once here and inherited by every child
for heavy in ("numpy", "scipy.stats", "scipy.spatial", "scipy.optimize", "cv2", "trimesh", "matplotlib.pyplot",
              "PIL.Image", "tqdm", "imageio", "coacd"):
    try:
        importlib.import_module(heavy)
    except ImportError:
        pass
assert not {"mujoco", "dm_control", "OpenGL"} & set(sys.modules), "a pre-import imported mujoco"
class Watch(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in ("mujoco", "dm_control", "OpenGL"):
            os._exit(0 if os.environ.get("MUJOCO_GL") else 3)
        return None
bad = []
for name in names:
    pid = os.fork()
    if pid == 0:
        sys.meta_path.insert(0, Watch())
        try:
            importlib.import_module(name)
        except BaseException as exc:
            print(f"{name}: {type(exc).__name__}: {exc}", file=sys.stderr)
            os._exit(4)
        os._exit(0)
    status = os.waitstatus_to_exitcode(os.waitpid(pid, 0)[1])
    if status:
        bad.append(f"{name} ({'imports mujoco before choosing MUJOCO_GL' if status == 3 else status})")
print(len(names), "modules")
print("\n".join(bad))
sys.exit(1 if bad else 0)
'''


def test_every_public_module_chooses_the_gl_backend_before_mujoco() -> None:
    """Regression: ``grasp_cell.study.physics`` imported mujoco first, so ``run_physics`` from Python
    (no MUJOCO_GL set) got glfw and failed headless."""
    import os
    import subprocess
    import sys
    from pathlib import Path

    import grasp_cell

    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM")}
    root = Path(grasp_cell.__file__).resolve().parent
    r = subprocess.run([sys.executable, "-c", _FRESH_IMPORTS, str(root)], env=env, capture_output=True,
                       text=True, check=False, timeout=600)
    assert r.returncode == 0, r.stdout + r.stderr
    assert int(r.stdout.split()[0]) > 40  # every module was tried
