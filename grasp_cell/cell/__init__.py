"""The physical cell: scene composition, action, objects, calibration, grading and control.

Every module here renders or simulates, so the OpenGL backend is chosen (a user's ``MUJOCO_GL``
wins) before any of them imports mujoco.
"""

from grasp_cell import _gl

_gl.select_backend()
