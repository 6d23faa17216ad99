"""grasp_cell: a MuJoCo workcell for 'Learning to Grasp Using Visual Information'.

Subsystems (paper, section 3): :mod:`grasp_cell.vision`, :mod:`grasp_cell.action`,
:mod:`grasp_cell.control`, :mod:`grasp_cell.grading`, :mod:`grasp_cell.learning`; the cell itself
in :mod:`grasp_cell.workcell`; the section 2 study in :mod:`grasp_cell.study`.
"""

from grasp_cell import _gl  # noqa: F401  (must run before any mujoco import)

__version__ = "0.1.0"
