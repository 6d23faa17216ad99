"""Section 5.4's embedded knowledge, derived from the section 2 study: the acceptable ranges of
(a1, a2, d9) the designed policy (:class:`grasp_cell.grasping.designed.DesignedPolicy`) knows
before its first trial."""

from __future__ import annotations

import functools
from typing import cast

import numpy as np

from grasp_cell.config import LearningConfig, StudyConfig
from grasp_cell.errors import ConfigError
from grasp_cell.grasping import features, strategies
from grasp_cell.grasping.learner.memory import Ranges
from grasp_cell.study import tables as study

__all__ = ["embedded_ranges"]


@functools.lru_cache(maxsize=8)
def embedded_ranges(
    study_config: StudyConfig = StudyConfig(),
    learning_config: LearningConfig = LearningConfig(),
    coverage: float = 0.9,
) -> Ranges:
    """Acceptable (a1, a2, d9) ranges from the section 2 study: per parameter, the central
    ``coverage`` quantile range of the study's grasps graded >= ``store_grade`` by Appendix A,
    over all five strategies (so the ranges are not just s5's sampling spread). Cached per
    process: about 2 s for the default study's 10,000 grasps."""
    if not 0.0 < coverage <= 1.0:
        raise ConfigError(f"DesignedConfig.coverage {coverage}: must be in (0, 1]")
    objects = study.prepare_objects(study_config)
    cols = [features.FEATURE_NAMES.index(n) for n in ("a1", "a2", "d9")]
    good = []
    for name in strategies.STRATEGIES:
        s = study.run_strategy(objects, name, study_config)
        q = s.features[:, cols]
        keep = np.isfinite(q).all(axis=1) & (s.grade >= learning_config.store_grade)
        good.append(q[keep])
    q = np.vstack(good)
    if len(q) == 0:
        raise ConfigError("the section 2 study has no grasp graded >= store_grade: no embedded ranges")
    tail = (1.0 - coverage) / 2.0
    lo, hi = np.quantile(q, tail, axis=0), np.quantile(q, 1.0 - tail, axis=0)
    three = tuple[float, float, float]  # (a1, a2, d9)
    return Ranges(cast(three, tuple(float(v) for v in lo)), cast(three, tuple(float(v) for v in hi)))
