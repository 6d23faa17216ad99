"""The paper's section 2: random generalized cones, the Appendix A mechanical model graded on
them (:class:`~grasp_cell.study.world.MechanicalWorld`), Tables 1, 4, 5 and Table 3, and the
embedded knowledge section 5.4's designed policy derives from the study. Benchmarks that go
beyond the paper live in :mod:`grasp_cell.benchmarks`."""
