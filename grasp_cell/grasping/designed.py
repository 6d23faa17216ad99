"""Section 5.4's designed grasping system as a policy, with its four parts switchable.

The paper ends with a design it never built:

* **embedded knowledge** - acceptable ranges of (a1, a2, d9) known before the first trial,
  given to the policy (derived from the section 2 study by
  :func:`grasp_cell.study.knowledge.embedded_ranges`): the central
  ``coverage`` of the quality parameters of the study's "very good" grasps (Appendix A grade
  >= ``LearningConfig.store_grade``) over every strategy s1..s5 on the study's cones;
* **structured search** - the canonical grasp first (the grasping line through the centre of
  mass perpendicular to the main axis), then lines through the centre of mass at increasing
  angles from it, then lines parallel to it at increasing distance (:func:`search_lines`); each
  candidate must be located, safe (Appendix B) and inside the ranges;
* **stored grasps** - section 3.7's memory (:class:`grasp_cell.grasping.learner.memory.Memory`): grasps graded
  >= 95 are stored and tried first; their quality parameters extend the embedded ranges; a
  grasp that failed (grade < ``success_grade``) on an object is not tried on it again;
* **object recognition** - a rotation-invariant boundary signature (:func:`descriptor`, the
  Fourier magnitudes of the centroid distance r(angle) in metres) matched against the objects
  seen before; each recognised object has its own memory, so a grasp that failed on one object
  does not remove a good one of another.

``DesignedPolicy(knowledge=False, ...)`` switches a part off for the ablation; the registry names
``designed-no-knowledge``, ``designed-no-search``, ``designed-no-memory`` and
``designed-no-recognition`` (:func:`designed_parts`) do the same from the CLI. Without search the
candidates are s5 draws; without knowledge the ranges are section 3.7.3's; without memory nothing
is stored or remembered as failed; without recognition all objects share one memory.

The policy's :meth:`~DesignedPolicy.propose` changes nothing; :meth:`~DesignedPolicy.update`
recognises the observed object again (the same state gives the same answer) and learns. It needs
the observation to learn (``replay = "observations"``): a resumed experiment observes the logged
trials again from their seeds (:func:`grasp_cell.experiments.units.replay_policy`).
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import asdict, dataclass, field
from typing import Any, cast

import numpy as np

from grasp_cell import vision
from grasp_cell.config import DesignedConfig, LearningConfig
from grasp_cell.errors import ConfigError, MemoryFileError
from grasp_cell.grasping import features, strategies
from grasp_cell.grasping.learner import memory as learning
from grasp_cell.grasping.learner import selection
from grasp_cell.grasping.learner.memory import Ranges
from grasp_cell.trial import (
    REPLAY_OBSERVATIONS,
    GraspPolicy,
    GraspProposal,
    Learned,
    Observation,
    TrialRecord,
    outcome_values,
)

__all__ = [
    "DESIGNED_FORMAT",
    "PARTS",
    "DesignedConfig",
    "DesignedPolicy",
    "ObjectModel",
    "descriptor",
    "descriptor_distance",
    "designed_parts",
    "search_lines",
]

DESIGNED_FORMAT = "grasp_cell.designed"
#: The four parts of section 5.4, in the paper's order.
PARTS = ("knowledge", "search", "memory", "recognition")

#: Paths of the proposals (the trial log's ``path`` column).
PATH_CANONICAL, PATH_ANGLE, PATH_OFFSET = "canonical", "search-angle", "search-offset"
PATH_STORED, PATH_S5, PATH_FALLBACK = "stored", "s5-search", "fallback"


# ---- embedded knowledge ---------------------------------------------------------------------------


def _union(a: Ranges, qs: list[tuple[float, float, float]]) -> Ranges:
    """``a`` extended to hold every quality point of ``qs`` (stored grasps extend the knowledge)."""
    if not qs:
        return a
    q = np.asarray(qs, float)
    return Ranges(
        tuple(np.minimum(a.low, q.min(axis=0)).tolist()), tuple(np.maximum(a.high, q.max(axis=0)).tolist())
    )


# ---- recognition ----------------------------------------------------------------------------------


def descriptor(sil: vision.Silhouette, m_per_px: float, bins: int = 72, harmonics: int = 8) -> np.ndarray:
    """Rotation-invariant boundary signature: the magnitudes of the first ``harmonics`` Fourier
    coefficients of r(angle) [m], the outer distance from the centre of mass to the boundary in
    ``bins`` angular bins. Metres, so a small and a large object of one shape differ; a
    rotation in the image is a cyclic shift of r, which the magnitudes do not see."""
    d = sil.boundary.astype(float) - np.asarray(sil.center, float)
    ang = np.arctan2(d[:, 1], d[:, 0])
    r = np.hypot(d[:, 0], d[:, 1]) * m_per_px
    idx = np.minimum(((ang + math.pi) / (2 * math.pi) * bins).astype(int), bins - 1)
    sig = np.zeros(bins)
    np.maximum.at(sig, idx, r)
    empty = sig == 0.0
    if empty.any():  # a bin no boundary pixel fell in: interpolate around the circle
        x = np.flatnonzero(~empty)
        sig[empty] = np.interp(np.flatnonzero(empty), x, sig[x], period=bins)
    return np.abs(np.fft.rfft(sig))[:harmonics] / bins


def descriptor_distance(a: np.ndarray, b: np.ndarray) -> float:
    """Distance of two signatures relative to their mean radius (the DC term): unitless."""
    scale = max(float(a[0]), float(b[0]), 1e-12)
    return float(np.linalg.norm(np.asarray(a) - np.asarray(b)) / scale)


@dataclass
class ObjectModel:
    """A recognised object: its mean signature, its own memory and its failed grasps."""

    signature: np.ndarray
    memory: learning.Memory
    seen: int = 1
    failed: list[tuple[float, float, float]] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        return {
            "signature": [float(v) for v in self.signature],
            "seen": self.seen,
            "failed": [list(q) for q in self.failed],
            "memory": self.memory.to_dict(),
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any], source: str) -> ObjectModel:
        return cls(
            signature=np.asarray(data["signature"], float),
            memory=learning.Memory.from_dict(data["memory"], source),
            seen=int(data["seen"]),
            failed=[cast(tuple[float, float, float], tuple(float(v) for v in q)) for q in data["failed"]],
        )


# ---- structured search ----------------------------------------------------------------------------


def _angles(cfg: DesignedConfig) -> list[float]:
    n = int(math.floor(cfg.max_angle / cfg.angle_step + 1e-9)) if cfg.angle_step > 0 else 0
    return [0.0] + [s * k * cfg.angle_step for k in range(1, n + 1) for s in (1, -1)]


def search_lines(sil: vision.Silhouette, cfg: DesignedConfig) -> Iterator[tuple[str, np.ndarray, np.ndarray]]:
    """(path, origin, direction) of the grasping lines in search order: the canonical line
    (through the centre of mass, perpendicular to the main axis), the lines through the centre at
    increasing angles from it, then the canonical line's parallels at increasing distance along
    the main axis, alternating sides, while their origin lies on the object."""
    c, axis = np.asarray(sil.center, float), np.asarray(sil.axis, float)
    perp = strategies.perpendicular(axis)
    for a in _angles(cfg):
        yield (PATH_CANONICAL if a == 0.0 else PATH_ANGLE), c, strategies.rotate(perp, a)
    step = cfg.offset_step * (sil.h1 + sil.h2)
    if step <= 0:
        return
    h, w = sil.mask.shape
    for k in range(1, int((sil.h1 + sil.h2) / step) + 1):
        inside = False
        for s in (1, -1):
            o = c + s * k * step * axis
            col, row = int(round(o[0])), int(round(o[1]))
            if 0 <= row < h and 0 <= col < w and sil.mask[row, col]:
                inside = True
                yield PATH_OFFSET, o, perp
        if not inside:
            return


def line_grasp(
    sil: vision.Silhouette, origin: np.ndarray, direction: np.ndarray, side: int
) -> tuple[int, int] | None:
    """Boundary indices (p1, p2) where the line meets the boundary both ways from ``origin``;
    p1 is the end on the ``side`` of the main axis (the side (f1, f2) locate p1 on)."""
    ia, ib = vision.ray_to_boundary(sil, origin, direction), vision.ray_to_boundary(sil, origin, -direction)
    if ia is None or ib is None or ia == ib:
        return None
    perp = strategies.perpendicular(np.asarray(sil.axis, float))
    ya = float((sil.boundary[ia] - sil.center) @ perp)
    return (ia, ib) if side * ya >= 0 else (ib, ia)


# ---- the policy -----------------------------------------------------------------------------------


class DesignedPolicy(GraspPolicy):
    """Section 5.4's grasping system; each of :data:`PARTS` can be switched off."""

    replay = REPLAY_OBSERVATIONS

    def __init__(
        self,
        config: LearningConfig = LearningConfig(),
        *,
        knowledge: bool = True,
        search: bool = True,
        memory: bool = True,
        recognition: bool = True,
        design: DesignedConfig = DesignedConfig(),
        embedded: Ranges | None = None,
    ) -> None:
        self.config, self.design = config, design
        self.parts = {
            "knowledge": bool(knowledge),
            "search": bool(search),
            "memory": bool(memory),
            "recognition": bool(recognition),
        }
        off = [p for p in PARTS if not self.parts[p]]
        self.name = "designed" + "".join(f"-no-{p}" for p in off)
        if knowledge and embedded is None:
            raise ConfigError("DesignedPolicy(knowledge=True) needs its embedded ranges "
                              "(grasp_cell.study.knowledge.embedded_ranges)")
        self.embedded = embedded if knowledge else None
        self.objects: list[ObjectModel] = []

    # -- knowledge --

    def _examples(self) -> list[learning.StoredGrasp]:
        return [e for o in self.objects for e in o.memory.examples]

    def ranges(self) -> Ranges:
        """The acceptable ranges now: the embedded ones extended by every stored grasp, or
        (knowledge off) section 3.7.3's ranges of the stored grasps."""
        ex = self._examples()
        if self.embedded is not None:
            return _union(self.embedded, [e.quality for e in ex])
        n_good = sum(o.memory.n_good for o in self.objects)
        return learning.acceptable_ranges(ex, n_good, self.config)

    # -- recognition --

    def recognise(self, obs: Observation) -> tuple[int | None, np.ndarray]:
        """(index of the matching object model or None for a new object, the signature)."""
        assert obs.silhouette is not None  # policies are asked only for an observation with a silhouette
        sig = descriptor(
            obs.silhouette, obs.kit.m_per_px, self.design.signature_bins, self.design.signature_harmonics
        )
        if not self.parts["recognition"]:
            return (0 if self.objects else None), sig
        best, best_d = None, math.inf
        for k, o in enumerate(self.objects):
            d = descriptor_distance(sig, o.signature)
            if d < best_d:
                best, best_d = k, d
        return (best if best_d <= self.design.match_distance else None), sig

    # -- proposing --

    def _predicted_poor(self, model: ObjectModel | None, q: tuple[float, float, float]) -> bool:
        if model is None:
            return False
        return any(learning.in_box(q, f, self.design.failure_box) for f in model.failed)

    def _candidate(self, obs: Observation, pts: tuple[int, int] | None) -> tuple[float, float, float] | None:
        """The quality of a located, safe grasp (None: not located, normals undefined, unsafe)."""
        if pts is None:
            return None
        sil, kit = obs.silhouette, obs.kit
        assert sil is not None  # policies are asked only for an observation with a silhouette
        q = kit.quality(sil, *pts)
        return q if q is not None and kit.feasible(sil, *pts) else None

    def _stored(self, obs: Observation, model: ObjectModel) -> GraspProposal | None:
        """The first stored grasp of this object that locates, is safe and did not fail here."""
        mem = model.memory
        assert obs.silhouette is not None  # policies are asked only for an observation with a silhouette
        for e in mem.examples:
            pts = obs.kit.locate(obs.silhouette, e.f1, e.f2)
            q = self._candidate(obs, pts)
            if q is None or self._predicted_poor(model, q):
                continue
            assert pts is not None  # a quality is computed only for located points
            m = mem.match(q)
            mid, box, exp = (
                (m.example_id, m.box, m.expected_grade)
                if m
                else (e.id, max(self.config.box_sizes), e.average)
            )
            return GraspProposal(
                path=PATH_STORED,
                f1=e.f1,
                f2=e.f2,
                p1=pts[0],
                p2=pts[1],
                quality=q,
                matched_id=mid,
                match_box=box,
                expected_grade=exp,
                source_id=e.id,
            )
        return None

    def _candidates(
        self, obs: Observation, rng: np.random.Generator
    ) -> Iterator[tuple[str, tuple[int, int] | None, float, float]]:
        """(path, points, f1 [px], f2 [rad]) in search order, or s5 draws without the search."""
        sil, kit = obs.silhouette, obs.kit
        assert sil is not None  # policies are asked only for an observation with a silhouette
        if self.parts["search"]:
            for path, origin, direction in search_lines(sil, self.design):
                pts = line_grasp(sil, origin, direction, kit.side)
                if pts is None:
                    yield path, None, math.nan, math.nan
                    continue
                f1 = float((sil.boundary[pts[0]] - sil.center) @ sil.axis)
                a1 = features.features(sil, *pts)["a1"]
                yield path, pts, f1, float(a1)
            return
        for _ in range(self.config.max_heuristic_tries):
            drawn = kit.propose_s5(sil, rng)
            if drawn is None:
                yield PATH_S5, None, math.nan, math.nan
                continue
            yield PATH_S5, kit.locate(sil, *drawn), float(drawn[0]), float(drawn[1])

    def propose(self, obs: Observation, rng: np.random.Generator) -> GraspProposal:
        """Stored grasps of the recognised object, then the search within the ranges, then the
        first safe candidate that did not fail here, then the plain s5."""
        k, _ = self.recognise(obs)
        model = self.objects[k] if k is not None else None
        if self.parts["memory"] and model is not None:
            stored = self._stored(obs, model)
            if stored is not None:
                return stored
        ranges = self.ranges()
        first: GraspProposal | None = None
        n = 0
        for n, (path, pts, f1, f2) in enumerate(self._candidates(obs, rng), start=1):
            q = self._candidate(obs, pts)
            if q is None or self._predicted_poor(model, q):
                continue
            assert pts is not None  # a quality is computed only for located points
            prop = GraspProposal(path=path, f1=f1, f2=f2, p1=pts[0], p2=pts[1], quality=q, candidates=n)
            if ranges.contains(q):
                return prop
            first = first or GraspProposal(
                path=PATH_FALLBACK, f1=f1, f2=f2, p1=pts[0], p2=pts[1], quality=q, candidates=n
            )
        if first is not None:
            return first
        kit = obs.kit
        assert obs.silhouette is not None  # policies are asked only for an observation with a silhouette
        return selection.heuristic_grasp(
            obs.silhouette,
            kit.locate,
            kit.quality,
            kit.propose_s5,
            rng,
            path=PATH_FALLBACK,
            max_tries=self.config.max_heuristic_tries,
            drawn=n,
            feasible=kit.feasible,
        )

    # -- learning --

    def update(self, obs: Observation | None, proposal: GraspProposal, record: TrialRecord) -> Learned:
        """Attach the outcome to the recognised object (a new model for a new object)."""
        if obs is None or obs.silhouette is None:
            if obs is None:
                raise ConfigError(
                    f"policy {self.name!r} learns from observations: replay it with "
                    "observe= (grasp_cell.experiments.units.replay_policy)"
                )
            return {"n_examples": len(self._examples())}
        k, sig = self.recognise(obs)
        if k is None:
            self.objects.append(
                ObjectModel(signature=sig, memory=learning.Memory(config=self.config), seen=0)
            )
            k = len(self.objects) - 1
        model = self.objects[k]
        model.signature = (model.signature * model.seen + sig) / (model.seen + 1)
        model.seen += 1
        upd = learning.MemoryUpdate()
        if self.parts["memory"]:
            a1, a2, d9, f1, f2 = outcome_values(proposal, record)
            q = None if a1 is None or a2 is None or d9 is None else (a1, a2, d9)
            upd = model.memory.record(
                grade=float(record.grade),
                quality=q,
                f1=f1,
                f2=f2,
                matched_id=proposal.matched_id if proposal.path == PATH_STORED else None,
                match_box=proposal.match_box,
            )
            if q is not None and record.grade < self.config.success_grade:
                model.failed.append(q)
        return {
            "stored_example": upd.stored,
            "removed_example": upd.removed,
            "n_examples": len(self._examples()),
        }

    # -- state --

    def n_examples(self) -> int:
        return len(self._examples())

    def state(self) -> dict[str, Any] | None:
        return {
            "format": DESIGNED_FORMAT,
            "version": 1,
            "policy": self.name,
            "design": asdict(self.design),
            "ranges": asdict(self.ranges()),
            "objects": [o.to_dict() for o in self.objects],
        }

    def set_state(self, state: dict[str, Any], source: str = "state") -> None:
        if state.get("format") != DESIGNED_FORMAT:
            raise MemoryFileError(f"{source}: not a designed policy state file (format field)")
        try:
            self.objects = [ObjectModel.from_dict(o, source) for o in state["objects"]]
        except (KeyError, TypeError, ValueError) as exc:
            raise MemoryFileError(f"{source}: missing or invalid field ({exc!s})") from None


def designed_parts(variant: str) -> dict[str, bool]:
    """The parts a registry name switches on: ``designed`` every part, ``designed-no-PART[-no-PART]``
    all but those (PART one of :data:`PARTS`)."""
    rest = variant.removeprefix("designed")
    off = [p for p in rest.split("-no-") if p] if rest.startswith("-no-") or not rest else None
    if off is None or any(p not in PARTS for p in off):
        raise ConfigError(f"policy {variant!r}: designed[-no-PART...], PART one of {', '.join(PARTS)}")
    return {p: p not in off for p in PARTS}
