"""Choosing grasps, shared by both worlds. Below the trial seam: the primitives (:mod:`.features`,
:mod:`.safety`, :mod:`.strategies`) and a world's :class:`~grasp_cell.grasping.kit.GraspKit`.
Above it: the policies (:mod:`.simple`, :mod:`.learner`, :mod:`.designed`) and their registry
(:mod:`.policies`). docs/architecture.md gives the layer order."""
