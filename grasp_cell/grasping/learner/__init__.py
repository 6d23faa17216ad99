"""Section 3.7 in one place: learning from experience.

- :mod:`.memory`: the rules (stored grasps, nearest-neighbour boxes, acceptable ranges, removal)
  and the memory of stored grasps, with its validated file;
- :mod:`.selection`: the selection loop (a stored grasp that matches, else a matched s5
  candidate inside the ranges, else the plain s5);
- :mod:`.policy`: :class:`PaperLearner`, the two as a grasp policy (registry names ``learner``
  and ``heuristic``).
"""

from grasp_cell.grasping.learner.memory import (
    MEMORY_FORMAT,
    Memory,
    MemoryUpdate,
    Ranges,
    StoredGrasp,
)
from grasp_cell.grasping.learner.policy import PaperLearner
from grasp_cell.grasping.learner.selection import heuristic_grasp, select_grasp

__all__ = ["MEMORY_FORMAT", "Memory", "MemoryUpdate", "PaperLearner", "Ranges", "StoredGrasp",
           "heuristic_grasp", "select_grasp"]
