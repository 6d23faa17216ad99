"""The control subsystem: one grasping trial in the cell, as observe / act (paper, section 3).

A :class:`Trial` owns one :class:`~grasp_cell.cell.workcell.Workcell` for one object (compiled
once, reset before every trial). :meth:`Trial.observe` runs the paper's steps 1-2, and
:meth:`Trial.act` steps 4-8 on the grasp a policy proposed (step 3):

1. place the object by hand near the centre (a seeded pose, :meth:`Workcell.reset`);
2. take the top image and run vision (:func:`grasp_cell.vision.analyse`);
3. (the policy) choose the two grasp points;
4. run the Appendix B safety checks with the cell's own gripper dimensions;
5. map the points through the calibration to (x, y, theta);
6. approach above, descend to the fixed grasping height, close, lift;
7. carry the object to the side camera and grade it by its minimal height
   (:mod:`grasp_cell.cell.grading`);
8. put the object back where it was taken and retreat out of the top camera's view: only where
   it is seen (``put_back=True``, the default of a :class:`Trial`, and always while a video is
   recorded). The next trial resets the cell, so skipping it changes no grade, reason or
   feature; :class:`CellWorld` (experiments, studies, the env) skips it by default.

Steps 1-2 and 4-8 are written once, as scripts (:mod:`grasp_cell.cell.workcell`):
:meth:`Trial.observe_script` and :meth:`Trial.act_script` yield physics steps, servo
trajectories and images and read the world's state through a plant. :meth:`Trial.observe` and
:meth:`Trial.act` drive them on the cell's own state (the C driver, :meth:`Workcell.run`); the batch
engine (:mod:`grasp_cell.cell.engines.batch`) drives the same scripts on many worlds at once.

Every step's outcome goes into a frozen :class:`~grasp_cell.trial.TrialRecord`. A failed step
ends the trial with grade 0 and a one-line ``reason``; :meth:`Trial.act` never raises for a
failed trial. Errors the user can cause (a bad object path, a bad policy name) are raised
earlier, when the :class:`Trial` or the policy is built. :class:`CellWorld` is the cell with
many objects, the :class:`~grasp_cell.trial.World` that experiments run on.
"""

from __future__ import annotations

import time
from collections import OrderedDict
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, cast

import numpy as np

from grasp_cell import vision
from grasp_cell.cell import grading
from grasp_cell.cell.action import Arm, GripperState
from grasp_cell.cell.camera import calibration
from grasp_cell.cell.camera.realism import RealismProfile
from grasp_cell.cell.objects import lookup as objects
from grasp_cell.cell.objects.sets import ObjectRef, load_ref
from grasp_cell.cell.video import VideoRecorder, check_video_path
from grasp_cell.cell.workcell import Image, Plant, Script, Steps, Workcell
from grasp_cell.config import (
    ActionConfig,
    GradingConfig,
    SafetyConfig,
    StrategyConfig,
    TrialConfig,
    VisionConfig,
    WorkcellConfig,
)
from grasp_cell.errors import CalibrationError, ConfigError, GraspCellError, UnreachableError, VisionError
from grasp_cell.grasping.kit import GraspKit
from grasp_cell.grasping.simple import StrategyPolicy
from grasp_cell.trial import GraspPolicy, GraspProposal, Observation, TrialRecord, complete_trial

__all__ = ["CellWorld", "Trial", "TrialLog"]


class _TrialEnd(Exception):
    """A step failed: the trial ends with grade 0 and this reason (never leaves a trial's script)."""


@dataclass
class TrialLog:
    """What one trial writes down while its scripts run: the record's fields, the wall clock of
    each step (``timed=False``: none, for drivers that interleave many trials), the renders."""

    seed: int | None = None
    keep_images: bool = False
    timed: bool = True
    fields: dict[str, Any] = field(default_factory=dict)
    timings: dict[str, float] = field(default_factory=dict)
    renders: int = 0
    t: float = field(default_factory=time.perf_counter)

    def lap(self, step: str) -> None:
        """Charge the wall time since the last lap to ``step``."""
        if not self.timed:
            return
        now = time.perf_counter()
        self.timings[step] = self.timings.get(step, 0.0) + now - self.t
        self.t = now

    def record(self, object_name: str, wall_s: float, sim_s: float) -> TrialRecord:
        """The finished trial's record."""
        images = self.fields.pop("images", {})
        return TrialRecord(object=object_name, seed=self.seed, renders=self.renders, timings=dict(self.timings),
                           wall_s=wall_s, images=images, sim_s=sim_s, **self.fields)


@dataclass
class _Pending:
    """The trial between observe() and act(): its observation, log and video recorder."""

    obs: Observation
    log: TrialLog
    t0: float
    recorder: VideoRecorder | None


class Trial:
    """Grasping trials on one object in the cell; compiled once, reset before each trial.

    ``obj`` is an :class:`~grasp_cell.cell.objects.lookup.ObjectSpec` (:func:`grasp_cell.cell.objects.lookup.get_object`
    gives one with another mass [kg] or scale) or a registry name / mesh path as it is.
    ``realism``: a :class:`~grasp_cell.cell.camera.realism.RealismProfile` (None or ``clean``: today's
    cell); the calibration is then made through that profile's camera.
    Use as a context manager (or :meth:`close`) to free the renderers. ``put_back``: run step 8
    (and the tidy-up after a failed grasp) after grading; a trial that records a video always does.
    """

    def __init__(
        self,
        obj: objects.ObjectSpec | str | Path,
        *,
        config: TrialConfig = TrialConfig(),
        cell_config: WorkcellConfig = WorkcellConfig(),
        action_config: ActionConfig = ActionConfig(),
        vision_config: VisionConfig = VisionConfig(),
        strategy_config: StrategyConfig = StrategyConfig(),
        grading_config: GradingConfig = GradingConfig(),
        calib: calibration.TopCalibration | None = None,
        realism: RealismProfile | None = None,
        put_back: bool = True,
    ) -> None:
        if not isinstance(obj, objects.ObjectSpec):  # a name or a mesh file, with its own mass and scale
            obj = objects.get_object(obj)
        if config.side_frames < 1:
            raise ConfigError(f"TrialConfig.side_frames: {config.side_frames} must be >= 1")
        StrategyPolicy(config.strategy)  # the default policy must exist
        self.obj = obj
        self.config = config
        self.put_back = put_back
        self.vision_config = vision_config
        self.grading_config = grading_config
        self.cell = Workcell(obj, cell_config, realism)
        # the arm slows down by itself while it holds the object (ActionConfig.carry_speed_scale)
        self.arm = Arm(self.cell, action_config)
        # the real system calibrates through its own camera: under a realism profile, its lens
        self.calib = (calib if calib is not None
                      else calibration.load_or_calibrate(cell_config.scene, realism=self.cell.realism))
        g = self.cell.geometry
        # the grasp points are silhouette-edge pixels: map them at the edge's height (parallax)
        self.map_height = (self.calib.silhouette_height(obj.vertices) if config.map_height is None
                           else float(config.map_height))
        centre = np.array([[(self.calib.image_size[0] - 1) / 2, (self.calib.image_size[1] - 1) / 2]])
        step = self.calib.image_to_robot(np.vstack([centre, centre + [1.0, 0.0]]), self.map_height)
        #: image scale at the mapping plane [m/px]
        self.m_per_px = float(np.linalg.norm(step[1] - step[0]))
        # Appendix B with the cell's own gripper: the opening, the fingers' width across the
        # grasping line, and their thickness along it (pad + finger plate).
        self.safety_config = replace(
            SafetyConfig(),
            opening_m=float(g.gripper_opening),
            finger_width_m=float(2 * max(g.pad_half_size[1], g.finger_half_size[1])),
            finger_thickness_m=float(2 * (g.pad_half_size[0] + g.finger_half_size[0])),
            contact_margin_m=config.safety_margin_m,
        )
        #: the grasp primitives a policy may use on this cell's observations
        self.kit = GraspKit(m_per_px=self.m_per_px, safety=self.safety_config, strategies=strategy_config,
                            apply_safety=config.apply_safety, strategy_draws=config.strategy_draws,
                            s5_sigma_length=config.s5_f1_sigma_length)
        self.side_view = grading.SideView.from_model(self.cell.model, g.present_pose[:3], grading_config)
        self._pending: _Pending | None = None
        self._video: Path | None = None

    def close(self) -> None:
        """Free the cell's renderers."""
        self.cell.close()

    def __enter__(self) -> Trial:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ---- the two halves -------------------------------------------------------------------------
    def observe(self, rng: np.random.Generator | int, *, keep_images: bool = False,
                seed: int | None = None) -> Observation:
        """Steps 1-2: place the object (seeded by ``rng``), render the top camera, run vision.

        ``seed`` labels the record when ``rng`` is a generator made from it."""
        if isinstance(rng, (int, np.integer)):
            seed = int(rng)
        gen = np.random.default_rng(seed) if isinstance(rng, (int, np.integer)) else rng
        if self._pending is not None and self._pending.recorder is not None:
            self._pending.recorder.stop()
        log = TrialLog(seed=seed, keep_images=keep_images)
        t0 = log.t
        w = self.cell.plant
        self.cell.run(self.cell.place_script(w, gen))
        log.lap("place")
        recorder = VideoRecorder(self.cell, self.config) if self._video is not None else None
        if recorder is not None:  # the video starts once the object rests
            recorder.start()
        obs = self.cell.run(self.look_script(w, log))
        self._pending = _Pending(obs, log, t0, recorder)
        return obs

    def act(self, obs: Observation, proposal: GraspProposal) -> TrialRecord:
        """Steps 4-8 on ``proposal`` (a grasp on ``obs``, the latest observation). Never raises
        for a failed trial: grade 0 and ``reason``."""
        p = self._pending
        if p is None or p.obs is not obs:
            raise ConfigError("Trial.act: give it the observation of this trial's latest observe()")
        self._pending = None
        try:
            sim_s = self.cell.run(self.act_script(self.cell.plant, obs, proposal, p.log))
        finally:
            if p.recorder is not None:
                p.recorder.stop()
        wall = time.perf_counter() - p.t0  # the trial itself; the video is encoded afterwards
        if p.recorder is not None and self._video is not None:
            p.recorder.write(self._video)
        return p.log.record(self.obj.name, wall, sim_s)

    def run(
        self,
        rng: np.random.Generator | int,
        policy: GraspPolicy | str | None = None,
        *,
        policy_rng: np.random.Generator | None = None,
        keep_images: bool = False,
        video: str | Path | None = None,
    ) -> TrialRecord:
        """One trial: observe, ask ``policy`` (a heuristic's name, default ``config.strategy``),
        act, tell the policy.

        ``rng`` is the trial's generator or a seed; the policy draws from the same stream unless
        ``policy_rng`` is given. ``keep_images`` puts the top and side images into
        ``record.images``; ``video`` writes an MP4 of the trial from ``config.video_camera``.
        """
        if policy is None or isinstance(policy, str):
            policy = StrategyPolicy(policy or self.config.strategy)
        seed = int(rng) if isinstance(rng, (int, np.integer)) else None
        gen = np.random.default_rng(seed) if seed is not None else cast(np.random.Generator, rng)  # not an int
        self._video = None if video is None else check_video_path(video)
        try:
            obs = self.observe(gen, keep_images=keep_images, seed=seed)
            return complete_trial(obs, policy, gen if policy_rng is None else policy_rng, self.act).record
        finally:
            self._video = None

    # ---- the trial's script: steps 1-2 ----------------------------------------------------------
    def observe_script(self, w: Plant, rng: np.random.Generator, log: TrialLog) -> Script[Observation]:
        """Steps 1-2 as one script on world ``w``: place and settle, then :meth:`look_script`."""
        yield from self.cell.place_script(w, rng)
        log.lap("place")
        return (yield from self.look_script(w, log))

    def look_script(self, w: Plant, log: TrialLog) -> Script[Observation]:
        """Step 2 as a script: the top image of world ``w`` and its vision."""
        top = yield Image("top")
        log.renders += 1
        log.lap("render_top")
        if log.keep_images:
            log.fields["images"] = {"top": top}
        sil, failure = None, None
        try:
            sil = vision.analyse(top, self.vision_config)
        except VisionError as exc:
            failure = f"no object seen: {exc}"
        log.lap("vision")
        return Observation(object=self.obj.name, image=top, silhouette=sil, kit=self.kit,
                           calibration=self.calib, failure=failure)

    # ---- the trial's script: steps 4-8 ----------------------------------------------------------
    def act_script(self, w: Plant, obs: Observation, proposal: GraspProposal, log: TrialLog) -> Script[float]:
        """Steps 4-8 on ``proposal`` as one script on world ``w``; returns the simulated time at
        its end [s]. A failed step ends it with grade 0 and ``reason`` in ``log`` (never raises
        for a failed trial)."""
        try:
            if obs.silhouette is None:
                raise _TrialEnd(obs.failure)
            sil = obs.silhouette
            p1, p2, x, y, theta = self.plan_grasp(sil, proposal, log)
            tcp_z_close = yield from self._grasp(w, x, y, theta, log)
            yield from self._present_and_grade(w, sil, p1, p2, tcp_z_close, log)
            if self._seen():
                yield from self._put_back(w, x, y, theta, log)
        except _TrialEnd as end:
            log.fields["reason"] = str(end)
            log.fields["grade"] = 0.0
        except GraspCellError as exc:  # a module below refused this trial's data: still a failed trial
            log.fields["reason"] = f"{type(exc).__name__}: {exc}"
            log.fields["grade"] = 0.0
        return w.time

    def plan_grasp(self, sil: vision.Silhouette, c: GraspProposal, log: TrialLog
                   ) -> tuple[np.ndarray, np.ndarray, float, float, float]:
        """Steps 4-5 (no physics): the grasp points [px], their features and safety into
        ``log``, and the action (x, y [m], theta [rad]); a refused grasp raises _TrialEnd."""
        f = log.fields
        if c.p1 is None or c.p2 is None:  # not located
            raise _TrialEnd(c.failure())
        pts = sil.boundary.astype(float)
        p1, p2 = pts[c.p1], pts[c.p2]
        q = self.kit.quality(sil, c.p1, c.p2)
        f.update(path=c.path, p1_px=(float(p1[0]), float(p1[1])), p2_px=(float(p2[0]), float(p2[1])),
                 f1=c.f1, f2=c.f2, f1_m=None if c.f1 is None else c.f1 * self.m_per_px)
        if q is not None:
            f.update(a1=q[0], a2=q[1], d9=q[2])
        log.lap("choose")
        # 4. safety
        s = self.kit.safety_check(sil, c.p1, c.p2)
        f.update(safe=s.ok, safety_reason=s.reason)
        log.lap("safety")
        if not s.ok and self.config.apply_safety:
            raise _TrialEnd(f"unsafe grasp: {s.reason}")
        # 5. calibration
        try:
            x, y, theta = calibration.grasp_to_action(self.calib, p1, p2, self.map_height)
        except CalibrationError as exc:
            raise _TrialEnd(f"no grasping line: {exc}") from None
        f.update(x=x, y=y, theta=theta)
        f["moves"] = {}
        log.lap("calibrate")
        return p1, p2, x, y, theta

    def _seen(self) -> bool:
        """Whether the motions after grading are wanted: step 8 asked for, or a video recorded."""
        return self.put_back or self._video is not None

    def _grasp(self, w: Plant, x: float, y: float, theta: float, log: TrialLog) -> Script[float]:
        """Step 6: approach, descend, close, lift; returns the tool height at closing [m]."""
        arm, g, f, moves = self.arm, self.cell.geometry, log.fields, log.fields["moves"]
        try:
            r = yield from arm.move_script(w, x, y, g.approach_height, theta)
        except UnreachableError as exc:
            log.lap("approach")
            raise _TrialEnd(f"unreachable: {exc}") from None
        log.lap("approach")
        moves["approach"] = (r.reached, r.error_mm / 1e3)
        if not r.reached:
            raise _TrialEnd(f"approach did not reach ({r.error_mm:.1f} mm off)")
        r = yield from arm.move_script(w, x, y, g.grasp_height, theta)
        log.lap("descend")
        moves["descend"] = (r.reached, r.error_mm / 1e3)
        if not r.reached:
            yield from self._abort_up(w, x, y, theta)
            raise _TrialEnd(f"descend blocked {r.error_mm:.1f} mm above the grasping height")
        state = yield from arm.grip_script(w, close=True)
        tcp_z_close = float(w.pose()[2])
        f["gripper"] = state.value
        log.lap("close")
        if state is not GripperState.CLOSED_ON_OBJECT:
            yield from self._abort_up(w, x, y, theta)
            raise _TrialEnd("nothing in the gripper after closing")
        r = yield from arm.move_script(w, x, y, g.approach_height, theta)
        log.lap("lift")
        moves["lift"] = (r.reached, r.error_mm / 1e3)
        return tcp_z_close

    def _present_and_grade(self, w: Plant, sil: vision.Silhouette, p1: np.ndarray, p2: np.ndarray,
                           tcp_z_close: float, log: TrialLog) -> Script[None]:
        """Step 7: carry to the side camera, take the side frames, grade the minimal height."""
        g, f, dt = self.cell.geometry, log.fields, self.cell.model.opt.timestep
        px, py, pz, pt = (float(v) for v in g.present_pose)
        r = yield from self.arm.move_script(w, px, py, pz, pt)
        f["moves"]["present"] = (r.reached, r.error_mm / 1e3)
        yield Steps(round(self.config.present_settle_s / dt))
        tcp_z_present = float(w.pose()[2])
        log.lap("present")
        optimal = grading.optimal_height(tcp_z_close, tcp_z_present, g.table_z)
        lows: list[float] = []  # MuJoCo's truth at each frame, for checking only (sag_true)
        frames = yield from grading.frames_script(w, self.config.side_frames, self.config.side_interval_s, dt,
                                                  observe=lambda: lows.append(w.object_lowest_z()))
        log.renders += len(frames)
        log.lap("render_side")
        if log.keep_images:
            f["images"]["side"] = frames
        near = grading.near_profile(self.calib, sil, p1, p2, self.map_height)
        res = grading.grade_presentation(frames, self.side_view, optimal, near, self.grading_config)
        f.update(grade=float(res.grade), held=res.held, min_height=res.min_height, optimal_height=optimal,
                 sag_true=optimal - min(lows), grading_reason=res.reason)
        log.lap("grade")

    def _put_back(self, w: Plant, x: float, y: float, theta: float, log: TrialLog) -> Script[None]:
        """Step 8: put the object down where it was taken, open, retreat."""
        arm, g, f, moves = self.arm, self.cell.geometry, log.fields, log.fields["moves"]
        if arm.state_of(w) is GripperState.CLOSED_ON_OBJECT:
            try:
                back = [(yield from arm.move_script(w, x, y, g.approach_height, theta)),
                        (yield from arm.move_script(w, x, y, g.grasp_height, theta))]
                yield from arm.grip_script(w, close=False)
                back.append((yield from arm.move_script(w, x, y, g.approach_height, theta)))
                f["put_back"] = all(m.reached for m in back)
                moves["put_back"] = (f["put_back"], max(m.error_mm for m in back) / 1e3)
            except UnreachableError:
                f["put_back"] = False
        else:
            yield from arm.grip_script(w, close=False)
        log.lap("put_back")
        r = yield from arm.joints_script(w, g.home_arm_qpos)
        moves["retreat"] = (r.reached, r.error_mm / 1e3)
        log.lap("retreat")

    def _abort_up(self, w: Plant, x: float, y: float, theta: float) -> Script[None]:
        """After a failed grasp: open, rise to the approach height and retreat (tidy for videos)."""
        if not self._seen():
            return
        yield from self.arm.grip_script(w, close=False)
        yield from self.arm.move_script(w, x, y, self.cell.geometry.approach_height, theta)
        yield from self.arm.joints_script(w, self.cell.geometry.home_arm_qpos)


class CellWorld:
    """The MuJoCo cell as a :class:`~grasp_cell.trial.World` over many objects.

    One :class:`Trial` (one compiled cell, with its renderers) per object, built on first use and
    kept; at most ``max_cells`` are kept (least recently used first out), so a worker's memory
    stays bounded on large object sets. ``objects`` maps names to mesh files with their mass and
    scale (:mod:`grasp_cell.cell.objects.sets`); other names are registry objects or mesh paths.
    A zero-argument call builds it, so the class itself is a picklable world factory.
    ``put_back`` (default False): run step 8 after each trial (:class:`Trial`); no result depends
    on it, it only costs time where nobody watches.
    """

    def __init__(self, config: TrialConfig = TrialConfig(), strategy_config: StrategyConfig = StrategyConfig(),
                 objects: Sequence[ObjectRef] = (), max_cells: int | None = None,
                 cell_config: WorkcellConfig = WorkcellConfig(),
                 realism: RealismProfile | None = None, put_back: bool = False) -> None:
        if max_cells is not None and max_cells < 1:
            raise ConfigError(f"CellWorld max_cells: {max_cells} must be >= 1")
        self.config = config
        self.strategy_config = strategy_config
        self.refs = {r.name: r for r in objects}
        self.max_cells = max_cells
        self.cell_config = cell_config  # the physics of every cell (MjSpec changes: sweeps)
        self.realism = realism  # the cameras' and lights' realism profile (None: clean)
        self.put_back = put_back
        self._trials: OrderedDict[str, Trial] = OrderedDict()
        self._calib: calibration.TopCalibration | None = None

    def trial(self, object_name: str) -> Trial:
        """The (cached) trial runner of an object."""
        t = self._trials.get(object_name)
        if t is not None:
            self._trials.move_to_end(object_name)
            return t
        obj = load_ref(object_name, self.refs)
        t = Trial(obj, config=self.config, strategy_config=self.strategy_config, calib=self._calib,
                  cell_config=self.cell_config, realism=self.realism, put_back=self.put_back)
        self._calib = t.calib
        self._trials[object_name] = t
        while self.max_cells is not None and len(self._trials) > self.max_cells:
            _, old = self._trials.popitem(last=False)
            old.close()
        return t

    def observe(self, object_name: str, rng: np.random.Generator) -> Observation:
        """Steps 1-2 on the named object (:meth:`Trial.observe`)."""
        return self.trial(object_name).observe(rng)

    def act(self, obs: Observation, proposal: GraspProposal) -> TrialRecord:
        """Steps 4-8 (:meth:`Trial.act`)."""
        t = self._trials.get(obs.object)
        if t is None:
            raise ConfigError(f"CellWorld.act: {obs.object!r} was not observed in this world")
        return t.act(obs, proposal)

    def close(self) -> None:
        """Free every cell's renderers."""
        for t in self._trials.values():
            t.close()
        self._trials.clear()
