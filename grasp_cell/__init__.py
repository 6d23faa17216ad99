"""grasp_cell: a MuJoCo workcell for 'Learning to Grasp Using Visual Information'.

Subpackages by subsystem: :mod:`grasp_cell.cell` (the physical cell: scene, action, objects,
calibration, grading, control), :mod:`grasp_cell.vision`, :mod:`grasp_cell.trial` (the seam
between a world and a policy, and the policy contract), :mod:`grasp_cell.grasping` (features,
safety, strategies, the policies; :mod:`grasp_cell.grasping.learner`: section 3.7),
:mod:`grasp_cell.study` (the section 2 model), :mod:`grasp_cell.experiments`,
:mod:`grasp_cell.benchmarks` (beyond the paper), :mod:`grasp_cell.report`, :mod:`grasp_cell.env`
and :mod:`grasp_cell.cli`; their layer order is in docs/architecture.md. Importing the package sets
no environment variable; :mod:`grasp_cell.cell` picks the OpenGL backend before MuJoCo loads.
"""

__version__ = "0.1.0"
