"""Benchmarks beyond the paper, built on the cell, the env and the experiments:

- :mod:`.physics`: the section 2 study graded by physics in the cell (``grasps.csv``);
- :mod:`.physics_tables`: Tables 1, 4, 5 on those grades beside the model's and the paper's;
- :mod:`.quality`: analytic grasp quality (force closure, Ferrari-Canny, soft-finger contacts);
- :mod:`.predictors`: grasp-quality predictors scored against the physics grades;
- :mod:`.bandit` and :mod:`.bandit_baseline`: a generic contextual bandit trained through the
  Gymnasium env, against the paper's learner and s5 (``grasp-cell bandit``).
"""
