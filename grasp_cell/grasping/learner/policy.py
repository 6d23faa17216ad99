"""Section 3.7 as a grasp policy: :class:`PaperLearner` (registry names ``learner`` and, without
learning, ``heuristic``)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from grasp_cell.config import LearningConfig
from grasp_cell.grasping.learner import memory as learning
from grasp_cell.grasping.learner import selection
from grasp_cell.trial import GraspPolicy, GraspProposal, Learned, Observation, TrialRecord, outcome_values

__all__ = ["PaperLearner"]


class PaperLearner(GraspPolicy):
    """Section 3.7: stored grasps tried first, then s5 candidates that match an example and lie in
    the learned ranges, then the plain s5 (:func:`grasp_cell.grasping.learner.selection.select_grasp`).

    ``learn=False`` is the heuristic path alone (the experiments' baseline): it never stores a
    grasp. The memory is the policy's state, saved and loaded atomically (``memory.json``).
    """

    def __init__(self, config: LearningConfig = LearningConfig(), learn: bool = True) -> None:
        self.config = config
        self.learn = learn
        self.name = "learner" if learn else "heuristic"
        self.memory = learning.Memory(config=config)

    def propose(self, obs: Observation, rng: np.random.Generator) -> GraspProposal:
        kit, sil = obs.kit, obs.silhouette
        if self.learn:
            return selection.select_grasp(self.memory, sil, kit.locate, kit.quality, kit.propose_s5,
                                         rng, kit.feasible)
        return selection.heuristic_grasp(sil, kit.locate, kit.quality, kit.propose_s5, rng,
                                        max_tries=self.config.max_heuristic_tries,
                                        feasible=kit.feasible)

    def update(self, obs: Observation | None, proposal: GraspProposal, record: TrialRecord
               ) -> Learned:
        """Record the trial in the memory (section 3.7.2); nothing without learning."""
        if not self.learn:
            return {}
        a1, a2, d9, f1, f2 = outcome_values(proposal, record)
        q = None if a1 is None or a2 is None or d9 is None else (a1, a2, d9)
        upd = self.memory.record(grade=float(record.grade), quality=q,
                                 f1=f1, f2=f2, matched_id=proposal.matched_id,
                                 match_box=None if proposal.match_box is None else float(proposal.match_box))
        return {"stored_example": upd.stored, "removed_example": upd.removed,
                "n_examples": len(self.memory.examples)}

    def state(self) -> dict[str, Any] | None:
        return self.memory.to_dict() if self.learn else None

    def n_examples(self) -> int:
        return len(self.memory.examples) if self.learn else 0

    def set_state(self, state: dict[str, Any], source: str = "state") -> None:
        self.memory = learning.Memory.from_dict(state, source)

    def memory_of(self, state: dict[str, Any], source: str = "state") -> learning.Memory | None:
        return learning.Memory.from_dict(state, source) if self.learn else None

    def load(self, path: str | Path) -> None:
        """Read a memory file (:meth:`grasp_cell.grasping.learner.memory.Memory.load`: validated field by field)."""
        self.memory = learning.Memory.load(path)
