"""The objects' room: solids and the named catalogue, mesh files (reading, checking, convex
decomposition, the cache), the fit against the gripper, object sets and dataset importers.

:mod:`~grasp_cell.cell.objects.lookup` is the one entry point (:func:`~grasp_cell.cell.objects.lookup.get_object`).
"""
