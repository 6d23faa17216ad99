"""The interface every grasp policy implements (:class:`GraspPolicy`), apart from the registry
of named policies (:mod:`grasp_cell.grasping.policies`) so that policy modules can subclass it
and the registry can import them."""

from __future__ import annotations

from abc import ABC, abstractmethod
from pathlib import Path
from typing import Any

import numpy as np

from grasp_cell.errors import ConfigError
from grasp_cell.trial import GraspProposal, Observation, TrialRecord

__all__ = ["GraspPolicy", "outcome_values"]


def outcome_values(proposal: GraspProposal, record: TrialRecord
                   ) -> tuple[float | None, float | None, float | None, float | None, float | None]:
    """(a1, a2, d9, f1, f2) of a trial: the world's record, else what the policy proposed."""
    q = proposal.quality or (None, None, None)

    def fl(v: Any) -> float | None:
        return None if v is None else float(v)

    return (fl(record.a1 if record.a1 is not None else q[0]),
            fl(record.a2 if record.a2 is not None else q[1]),
            fl(record.d9 if record.d9 is not None else q[2]),
            fl(record.f1 if record.f1 is not None else proposal.f1),
            fl(record.f2 if record.f2 is not None else proposal.f2))


class GraspPolicy(ABC):
    """Proposes grasps; may learn from outcomes. Subclass and implement :meth:`propose`.

    Every random draw comes from the ``rng`` given to :meth:`propose`. :meth:`update` gets the
    observation (None while an experiment replays a resumed run from its trial log), the
    proposal and the world's record, and returns what the trial log should note (for the
    paper's learner: the stored / removed example and the number of examples).
    """

    name: str = ""

    @abstractmethod
    def propose(self, obs: Observation, rng: np.random.Generator) -> GraspProposal:
        """A grasp on ``obs`` (``p1``/``p2`` None and a ``reason`` when there is none)."""

    def update(self, obs: Observation | None, proposal: GraspProposal, record: TrialRecord
               ) -> dict[str, Any]:
        """Learn from one trial; the default learns nothing."""
        return {}

    def state(self) -> dict[str, Any] | None:
        """The learned state as JSON-able data (None: nothing learned)."""
        return None

    def save(self, path: str | Path) -> None:
        """Write the learned state atomically (policies that learn override this)."""
        raise ConfigError(f"policy {self.name!r} has no state to save")

    def load(self, path: str | Path) -> None:
        """Read a learned state written by :meth:`save`."""
        raise ConfigError(f"policy {self.name!r} has no state to load")
