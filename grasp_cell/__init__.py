"""grasp_cell: a MuJoCo workcell for 'Learning to Grasp Using Visual Information'.

Subpackages by subsystem: :mod:`grasp_cell.cell` (the physical cell: scene, action, objects,
calibration, grading, control), :mod:`grasp_cell.vision`, :mod:`grasp_cell.grasping` (features,
safety, strategies, policies), :mod:`grasp_cell.learning`, :mod:`grasp_cell.study` (the section 2
model), :mod:`grasp_cell.experiments` and :mod:`grasp_cell.report`. Importing the package sets
no environment variable; :mod:`grasp_cell.cell` picks the OpenGL backend before MuJoCo loads.
"""

__version__ = "0.1.0"
