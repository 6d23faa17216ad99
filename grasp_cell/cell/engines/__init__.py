"""Engines other than MuJoCo's C library: the batch engine (MuJoCo Warp, many worlds per call),
a second driver of the trial's one script (:mod:`grasp_cell.cell.control`).
"""
