"""Section 3.7's selection loop: which grasp to try on a new object, given the memory of stored
grasps (:class:`grasp_cell.grasping.learner.memory.Memory`): a stored grasp that matches, else an s5 candidate
that matches and lies in the learned ranges, else plain s5. Written against small protocols
(locate, quality, propose, feasible) so that any world's grasp kit can drive it.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any, Protocol

import numpy as np

from grasp_cell.grasping.learner.memory import (
    PATH_FALLBACK,
    PATH_HEURISTIC,
    PATH_MATCHED_HEURISTIC,
    PATH_NONE,
    PATH_STORED,
    Memory,
    Points,
    Quality,
)
from grasp_cell.trial import GraspProposal

# ---- protocols the selection loop is written against --------------------------------------------


class GraspLocator(Protocol):
    """Places the two grasp points from location parameters, or None where it cannot.

    The points are opaque to this module: image points (x, y) or boundary indices, whatever
    the backend's :class:`QualityFunction` takes.
    """

    def __call__(self, silhouette: Any, f1: float, f2: float, /) -> Points | None: ...


class QualityFunction(Protocol):
    """The quality parameters (a1, a2, d9) of two points, or None where they are undefined."""

    def __call__(self, silhouette: Any, p1: Any, p2: Any, /) -> Quality | None: ...


class HeuristicProposer(Protocol):
    """Draws location parameters (f1, f2) of a heuristic (s5) candidate; None for a failed draw."""

    def __call__(self, silhouette: Any, rng: np.random.Generator, /
                 ) -> tuple[float, float] | None: ...


class FeasibilityCheck(Protocol):
    """True when the located grasp may be performed (e.g. the Appendix B safety checks)."""

    def __call__(self, silhouette: Any, p1: Any, p2: Any, /) -> bool: ...


# ---- the selection loop -------------------------------------------------------------------------


def _heuristic_candidate(
    silhouette: Any, locate: GraspLocator, quality: QualityFunction,
    propose: HeuristicProposer, rng: np.random.Generator, feasible: FeasibilityCheck | None,
) -> tuple[float, float, Points | None, Quality | None]:
    """One s5 draw located on the object; points None when it cannot be located or performed."""
    drawn = propose(silhouette, rng)
    if drawn is None:
        return math.nan, math.nan, None, None
    f1, f2 = drawn
    pts = _locate(silhouette, locate, feasible, f1, f2)
    q = quality(silhouette, *pts) if pts is not None else None
    return float(f1), float(f2), pts, q


def _locate(silhouette: Any, locate: GraspLocator, feasible: FeasibilityCheck | None,
            f1: float, f2: float) -> Points | None:
    pts = locate(silhouette, f1, f2)
    if pts is not None and feasible is not None and not feasible(silhouette, *pts):
        return None
    return pts


def heuristic_grasp(
    silhouette: Any, locate: GraspLocator, quality: QualityFunction,
    propose: HeuristicProposer, rng: np.random.Generator, *, path: str = PATH_HEURISTIC,
    max_tries: int = 20, drawn: int = 0, feasible: FeasibilityCheck | None = None,
) -> GraspProposal:
    """The plain heuristic: the first of up to ``max_tries`` s5 candidates that can be located
    (and, given ``feasible``, performed)."""
    for i in range(max_tries):
        f1, f2, pts, q = _heuristic_candidate(silhouette, locate, quality, propose, rng,
                                              feasible)
        if pts is not None:
            return GraspProposal(path=path, f1=f1, f2=f2, p1=pts[0], p2=pts[1], quality=q,
                               candidates=drawn + i + 1)
    return GraspProposal(path=PATH_NONE, candidates=drawn + max_tries)


def select_grasp(
    memory: Memory, silhouette: Any, locate: GraspLocator, quality: QualityFunction,
    propose: HeuristicProposer, rng: np.random.Generator,
    feasible: FeasibilityCheck | None = None,
) -> GraspProposal:
    """The selection loop of section 3.7.

    1. Each stored grasp in list order: locate its (f1, f2) on this object, compute (a1, a2, d9),
       match against all examples; the first match is used (path "stored").
    2. Otherwise up to K = ``max_heuristic_tries`` s5 candidates, each of which must match an
       example and lie in the acceptable ranges (path "matched-heuristic").
    3. After K consecutive failures, a located s5 candidate is used without the stored
       knowledge (path "heuristic-fallback"). With an empty memory: path "heuristic".

    Given ``feasible`` (the safety checks), a grasp that fails it counts as not located: stored
    grasps are skipped and heuristic candidates redrawn, as the real system would not perform
    an unsafe grasp.
    """
    cfg = memory.config
    if not memory.examples:
        return heuristic_grasp(silhouette, locate, quality, propose, rng,
                               max_tries=cfg.max_heuristic_tries, feasible=feasible)
    for e in memory.examples:
        pts = _locate(silhouette, locate, feasible, e.f1, e.f2)
        if pts is None:
            continue
        q = quality(silhouette, *pts)
        if q is None:
            continue
        m = memory.match(q)
        if m is not None:
            return GraspProposal(path=PATH_STORED, f1=e.f1, f2=e.f2, p1=pts[0], p2=pts[1],
                               quality=q, matched_id=m.example_id, match_box=m.box,
                               expected_grade=m.expected_grade, source_id=e.id)
    ranges = memory.ranges()
    last: GraspProposal | None = None
    for i in range(cfg.max_heuristic_tries):
        f1, f2, pts, q = _heuristic_candidate(silhouette, locate, quality, propose, rng,
                                              feasible)
        if pts is None:
            continue
        if q is not None and ranges.contains(q):
            m = memory.match(q)
            if m is not None:
                return GraspProposal(path=PATH_MATCHED_HEURISTIC, f1=f1, f2=f2, p1=pts[0],
                                   p2=pts[1], quality=q, matched_id=m.example_id,
                                   match_box=m.box, expected_grade=m.expected_grade,
                                   candidates=i + 1)
        last = GraspProposal(path=PATH_FALLBACK, f1=f1, f2=f2, p1=pts[0], p2=pts[1], quality=q,
                           candidates=i + 1)
    if last is not None:
        # The most recent located candidate: one more draw would only add another s5 sample.
        return replace(last, candidates=cfg.max_heuristic_tries)
    return heuristic_grasp(silhouette, locate, quality, propose, rng, path=PATH_FALLBACK,
                           max_tries=cfg.max_heuristic_tries, drawn=cfg.max_heuristic_tries,
                           feasible=feasible)

