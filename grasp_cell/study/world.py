"""The section 2 model as a :class:`~grasp_cell.trial.World`: trials graded by Appendix A.

Objects are the study's synthetic cones, named ``cone00`` .. ``cone19``
(:func:`grasp_cell.study.tables.prepare_objects`). Each observation places the cone "by hand":
its image is turned about the cone's centre of mass by a random angle and shifted to near the
image centre (the trial generator draws both; ``random_pose=False`` keeps the study's fixed
image). Acting runs the Appendix B safety checks (an unsafe grasp grades 0, as in the study) and
grades the grasp with the mechanical model. Grasp points are boundary indices; f1 [px] and
f2 [rad] as in :mod:`grasp_cell.grasping.strategies`.
"""

from __future__ import annotations

from typing import Any

import cv2
import numpy as np

from grasp_cell import vision
from grasp_cell.config import StudyConfig, TrialConfig
from grasp_cell.errors import ConfigError, VisionError
from grasp_cell.grasping import safety
from grasp_cell.grasping.kit import GraspKit
from grasp_cell.study import mechanics
from grasp_cell.study import tables as study_tables
from grasp_cell.trial import GraspProposal, Observation, TrialRecord

__all__ = ["MechanicalWorld"]


class MechanicalWorld:
    """Grasps on the section 2 cones, graded by the Appendix A mechanical model."""

    #: Standard deviation of the hand placement's offset from the image centre [px].
    placement_sigma_px = 6.0

    def __init__(self, study: StudyConfig | None = None, random_pose: bool = True) -> None:
        self.config = study if study is not None else StudyConfig()
        self._objects = {f"cone{i:02d}": o for i, o in enumerate(study_tables.prepare_objects(self.config))}
        self.random_pose = random_pose
        self.kit = GraspKit(m_per_px=self.config.cones.m_per_px, safety=self.config.safety,
                            strategies=self.config.strategies, apply_safety=self.config.apply_safety,
                            strategy_draws=TrialConfig().strategy_draws)
        self._props: dict[int, Any] = {}  # id(observation) -> mass properties of its placement

    @property
    def object_names(self) -> tuple[str, ...]:
        """The objects this world can run trials on."""
        return tuple(self._objects)

    def _placed(self, obj: Any, rng: np.random.Generator) -> tuple[np.ndarray, Any, Any]:
        """(image, silhouette, mass properties) of the cone placed at a random pose; the study's
        fixed image where no drawn pose fits the image (after 20 draws)."""
        h, w = obj.cone.image.shape
        com = obj.cone.com_xy()
        outline = obj.cone.outline()
        bg = self.config.cones.background_grey
        margin = self.config.cones.margin_px
        for _ in range(20):
            theta = float(rng.uniform(-180.0, 180.0))
            offset = rng.normal(0.0, self.placement_sigma_px, 2)
            m = cv2.getRotationMatrix2D((float(com[0]), float(com[1])), theta, 1.0)
            moved = outline @ m[:, :2].T + m[:, 2]
            lo, hi = moved.min(axis=0), moved.max(axis=0)
            m[:, 2] += np.array([w - 1, h - 1]) / 2.0 - (lo + hi) / 2.0 + offset
            moved = outline @ m[:, :2].T + m[:, 2]
            if moved.min() < margin or np.any(moved.max(axis=0) > np.array([w, h]) - 1 - margin):
                continue
            image = cv2.warpAffine(obj.cone.image, m, (w, h), flags=cv2.INTER_LINEAR, borderValue=bg)
            try:
                sil = vision.analyse(image)
            except VisionError:
                continue
            props = mechanics.mass_properties(sil.mask, sil.center, sil.axis,
                                              self.config.cones.m_per_px, self.config.mechanics)
            return image, sil, props
        return obj.cone.image, obj.sil, obj.props

    def observe(self, object_name: str, rng: np.random.Generator) -> Observation:
        """Place the named cone (a random pose from ``rng``) and analyse its image."""
        obj = self._objects.get(object_name)
        if obj is None:
            raise ConfigError(f"object {object_name!r}: the mechanical model has {', '.join(self._objects)}")
        if self.random_pose:
            image, sil, props = self._placed(obj, rng)
        else:
            image, sil, props = obj.cone.image, obj.sil, obj.props
        obs = Observation(object=object_name, image=image, silhouette=sil, kit=self.kit)
        self._props = {id(obs): props}  # only the latest observation can be acted on
        return obs

    def act(self, obs: Observation, proposal: GraspProposal) -> TrialRecord:
        """Grade the proposed grasp with the mechanical model (safety first, if applied)."""
        props = self._props.pop(id(obs), None)
        if props is None:
            raise ConfigError("MechanicalWorld.act: give it the observation of the latest observe()")
        sil = obs.silhouette
        q = proposal.quality
        if proposal.located and q is None:
            assert sil is not None and proposal.p1 is not None and proposal.p2 is not None  # located: both set
            q = self.kit.quality(sil, proposal.p1, proposal.p2)
        base: dict[str, Any] = dict(object=obs.object, seed=None, path=proposal.path, f1=proposal.f1, f2=proposal.f2)
        if not proposal.located or q is None:
            return TrialRecord(**base, reason="no grasp located")
        assert sil is not None  # a located grasp lies on the silhouette's boundary
        a1, a2, d9 = q
        pts = sil.boundary.astype(float)
        p1, p2 = pts[proposal.p1], pts[proposal.p2]
        base.update(a1=a1, a2=a2, d9=d9, p1_px=(float(p1[0]), float(p1[1])), p2_px=(float(p2[0]), float(p2[1])))
        m_per_px = self.config.cones.m_per_px
        if self.config.apply_safety:
            code = int(safety.check_batch(sil.mask, p1, p2, m_per_px, self.config.safety)[0])
            if code != safety.OK:
                return TrialRecord(**base, safe=False, reason=safety.REASONS[code])
        g = float(mechanics.grade_grasps(props, p1, p2, np.array([a1]), np.array([a2]), m_per_px,
                                         self.config.mechanics)[0])
        return TrialRecord(**base, grade=g)

    def close(self) -> None:
        """Nothing to free: the model holds no renderer."""
