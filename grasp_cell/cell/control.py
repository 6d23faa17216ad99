"""The control subsystem: one grasping trial end to end (paper, section 3; issue 5).

A :class:`Trial` owns one :class:`~grasp_cell.cell.workcell.Workcell` for one object (compiled once,
reset before every trial) and runs the paper's eight steps:

1. place the object by hand near the centre (a seeded pose, :meth:`Workcell.reset`);
2. take the top image and run vision (:func:`grasp_cell.vision.analyse`);
3. choose the two grasp points (a strategy s1..s5, explicit (f1, f2), explicit image points, or a
   chooser callable given by the learning subsystem);
4. run the Appendix B safety checks with the cell's own gripper dimensions;
5. map the points through the calibration to (x, y, theta);
6. approach above, descend to the fixed grasping height, close, lift;
7. carry the object to the side camera and grade it by its minimal height
   (:mod:`grasp_cell.cell.grading`);
8. put the object back where it was taken and retreat out of the top camera's view.

Every step's outcome goes into a frozen :class:`TrialRecord`. A failed step (no object seen, no
grasp located, unsafe grasp, unreachable pose, nothing in the gripper) ends the trial with grade
0 and a one-line ``reason``; :meth:`Trial.run` never raises for a failed trial. Errors the user
can cause (a bad object path, a bad strategy name) are raised earlier, when the :class:`Trial`
is built or the selection is checked.

:class:`CellBackend` adapts trials to :class:`grasp_cell.experiments.runner.TrialBackend`, so the
learning subsystem drives the cell exactly like the mechanical model.

Moves that carry the object run slower than empty moves (the arm's own
``ActionConfig.carry_speed_scale``).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Union

import numpy as np

from grasp_cell.cell import calibration, grading, objects
from grasp_cell.grasping import features, safety, strategies
from grasp_cell import vision
from grasp_cell.cell.action import Arm, GripperState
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
from grasp_cell.cell.workcell import Workcell

import mujoco  # noqa: E402

__all__ = [
    "GraspParams",
    "GraspPoints",
    "Selection",
    "TrialRecord",
    "Trial",
    "CellBackend",
    "CellS5",
    "cell_strategy",
    "check_selection",
]


# ---- grasp selections ---------------------------------------------------------------------------


@dataclass(frozen=True)
class GraspParams:
    """Explicit location parameters: f1 [m] along the main axis from the centre of mass, f2 [rad]
    from the internal normal at p1 (Figure 8; :func:`grasp_cell.grasping.strategies.locate`)."""

    f1: float
    f2: float


@dataclass(frozen=True)
class GraspPoints:
    """Two explicit top-image points (x, y) [px]; each is snapped to the nearest boundary pixel."""

    p1: tuple[float, float]
    p2: tuple[float, float]


#: How a trial chooses its grasp: a strategy name ("s1".."s5"), explicit parameters, explicit
#: points, or a chooser ``choose(silhouette) -> choice`` whose result has attributes ``p1``,
#: ``p2`` (boundary indices, or None when nothing was located), ``f1`` [px], ``f2`` [rad] and
#: ``path`` (e.g. :class:`grasp_cell.learning.GraspChoice`).
Selection = Union[str, GraspParams, GraspPoints, Callable[[vision.Silhouette], Any]]


def check_selection(selection: Selection | None) -> None:
    """Raise ConfigError for a selection no trial could use (bad strategy name, bad numbers)."""
    if selection is None or callable(selection):
        return
    if isinstance(selection, str):
        strategies.get_strategy(selection)  # raises ConfigError naming the valid ones
    elif isinstance(selection, GraspParams):
        if not (math.isfinite(selection.f1) and math.isfinite(selection.f2)):
            raise ConfigError(f"--f1/--f2 must be finite numbers, got {selection.f1!r}, {selection.f2!r}")
    elif isinstance(selection, GraspPoints):
        if not all(math.isfinite(float(v)) for v in (*selection.p1, *selection.p2)):
            values = ",".join(f"{float(v):g}" for v in (*selection.p1, *selection.p2))
            raise ConfigError(f"--points {values}: must be four finite pixel coordinates")
    else:
        raise ConfigError(f"grasp selection {selection!r}: expected a strategy name, GraspParams, "
                          "GraspPoints or a chooser callable")


# ---- the record ---------------------------------------------------------------------------------


@dataclass(frozen=True)
class TrialRecord:
    """Everything one trial did. SI units (m, rad); ``to_json`` gives the CLI's mm / deg keys.

    ``f1`` is in the strategies' unit, pixels of the top image along the main axis; ``f1_m`` the
    same on the table plane through the calibration's scale. ``sag_true`` is MuJoCo's truth
    (optimal minus the true lowest point over the side frames), for checking the grading only.
    ``reason`` is None when the trial ran to the end (even if the object then fell: grade 0,
    ``grading_reason`` says why); otherwise it names the step that failed.
    """

    object: str
    seed: int | None
    grade: float = 0.0
    reason: str | None = None
    path: str = ""  # how the grasp was chosen: strategy name, "f1f2", "points", or the chooser's path
    p1_px: tuple[float, float] | None = None
    p2_px: tuple[float, float] | None = None
    f1: float | None = None  # px
    f2: float | None = None  # rad
    f1_m: float | None = None
    a1: float | None = None  # rad
    a2: float | None = None  # rad
    d9: float | None = None  # fraction of h1
    safe: bool | None = None
    safety_reason: str = ""
    x: float | None = None  # m
    y: float | None = None  # m
    theta: float | None = None  # rad
    gripper: str | None = None  # gripper state after closing
    held: bool = False  # the grading saw the object held at the side camera
    min_height: float | None = None  # m, from the side images
    optimal_height: float | None = None  # m
    sag_true: float | None = None  # m, MuJoCo truth
    grading_reason: str = ""
    put_back: bool | None = None  # the object was put down again (None: not attempted)
    moves: dict[str, tuple[bool, float]] = field(default_factory=dict)  # step: (reached, error [m])
    sim_s: float = 0.0  # simulated time of the trial after placing [s]
    renders: int = 0
    timings: dict[str, float] = field(default_factory=dict)  # wall [s] per step, in order
    wall_s: float = 0.0
    images: dict[str, Any] = field(default_factory=dict, compare=False, repr=False)

    def to_json(self, wall: bool = True) -> dict[str, Any]:
        """The CLI's JSON object (issue 5 keys first); ``wall=False`` drops the wall times."""
        def r(v: float | None, k: float = 1.0, nd: int = 4) -> float | None:
            return None if v is None or not math.isfinite(v) else round(float(v) * k, nd)

        def pt(p: tuple[float, float] | None) -> list[float] | None:
            return None if p is None else [round(float(p[0]), 2), round(float(p[1]), 2)]

        out: dict[str, Any] = {
            "object": self.object, "seed": self.seed,
            "p1_px": pt(self.p1_px), "p2_px": pt(self.p2_px),
            "f1_mm": r(self.f1_m, 1e3, 3), "f2_deg": r(self.f2, 180 / math.pi, 3),
            "a1_deg": r(self.a1, 180 / math.pi, 3), "a2_deg": r(self.a2, 180 / math.pi, 3),
            "d9": r(self.d9, 1.0, 5), "safe": self.safe, "grade": round(float(self.grade), 3),
            "min_height_mm": r(self.min_height, 1e3, 3),
            "optimal_height_mm": r(self.optimal_height, 1e3, 3),
            "sag_true_mm": r(self.sag_true, 1e3, 3), "reason": self.reason,
            "path": self.path, "f1_px": r(self.f1, 1.0, 3), "safety_reason": self.safety_reason,
            "x_m": r(self.x, 1.0, 6), "y_m": r(self.y, 1.0, 6), "theta_deg": r(self.theta, 180 / math.pi, 3),
            "gripper": self.gripper, "held": self.held, "grading_reason": self.grading_reason,
            "put_back": self.put_back, "sim_s": round(self.sim_s, 4), "renders": self.renders,
            "moves": {k: {"reached": ok, "error_mm": round(err * 1e3, 3)} for k, (ok, err) in self.moves.items()},
        }
        if wall:
            out["wall_s"] = round(self.wall_s, 4)
            out["timings_s"] = {k: round(v, 5) for k, v in self.timings.items()}
        return out


class _TrialEnd(Exception):
    """A step failed: the trial ends with grade 0 and this reason (never leaves :meth:`Trial.run`)."""


@dataclass
class _Log:
    """Mutable per-trial scratch: the record's fields and the wall clock of each step."""

    fields: dict[str, Any] = field(default_factory=dict)
    timings: dict[str, float] = field(default_factory=dict)
    renders: int = 0
    t: float = field(default_factory=time.perf_counter)

    def lap(self, step: str) -> None:
        now = time.perf_counter()
        self.timings[step] = self.timings.get(step, 0.0) + now - self.t
        self.t = now


@dataclass(frozen=True)
class _Choice:
    i1: int
    i2: int
    f1: float | None
    f2: float | None
    path: str


# ---- the cell's heuristic ----------------------------------------------------------------------


class CellS5(strategies.S5):
    """s5 as a person places grasps on a real object: f1 ~ N(0, sigma_length * (h1 + h2)).

    The study's s5 (StrategyConfig.s5_f1_sigma_h1, calibrated on the section 2 cones for Table 1)
    scales f1's spread by h1, the shorter side; on the cell's elongated, lopsided objects (hammer,
    dinosaur, doll: h2 up to ~2.5 h1) that keeps every grasp in the middle third of the short side.
    Here the spread is a fraction of the whole length; f2 is the study's s5 unchanged.
    """

    def __init__(self, config: StrategyConfig, sigma_length: float) -> None:
        super().__init__(config)
        self.sigma_length = float(sigma_length)

    def f1_sigma(self, sil: vision.Silhouette) -> float:
        """f1's standard deviation [px]: sigma_length * (h1 + h2), the whole length."""
        return self.sigma_length * (sil.h1 + sil.h2)


def cell_strategy(name: str, config: TrialConfig, strategy_config: StrategyConfig) -> strategies.Strategy:
    """The heuristic the cell uses for ``name``: :class:`CellS5` for "s5" when
    ``config.s5_f1_sigma_length`` is set, otherwise the study's strategy."""
    if name == "s5" and config.s5_f1_sigma_length is not None:
        return CellS5(strategy_config, config.s5_f1_sigma_length)
    return strategies.get_strategy(name, strategy_config)


# ---- the trial runner ---------------------------------------------------------------------------


class Trial:
    """Grasping trials on one object in the cell; compiled once, reset before each trial.

    ``obj`` is an :class:`~grasp_cell.cell.objects.ObjectSpec` or a registry name / mesh path (then
    ``mass`` [kg] and ``scale`` apply, as in :func:`grasp_cell.cell.objects.get_object`). Use as a
    context manager (or :meth:`close`) to free the renderers.
    """

    def __init__(
        self,
        obj: objects.ObjectSpec | str | Path,
        *,
        mass: float | None = None,
        scale: float | None = None,
        config: TrialConfig = TrialConfig(),
        cell_config: WorkcellConfig = WorkcellConfig(),
        action_config: ActionConfig = ActionConfig(),
        vision_config: VisionConfig = VisionConfig(),
        strategy_config: StrategyConfig = StrategyConfig(),
        grading_config: GradingConfig = GradingConfig(),
        calib: calibration.TopCalibration | None = None,
    ) -> None:
        if not isinstance(obj, objects.ObjectSpec):
            obj = objects.get_object(obj, mass=mass, scale=scale)
        check_selection(config.strategy)
        if config.side_frames < 1:
            raise ConfigError(f"TrialConfig.side_frames: {config.side_frames} must be >= 1")
        self.obj = obj
        self.config = config
        self.vision_config = vision_config
        self.strategy_config = strategy_config
        self.grading_config = grading_config
        self.cell = Workcell(obj, cell_config)
        # the arm slows down by itself while it holds the object (ActionConfig.carry_speed_scale)
        self.arm = Arm(self.cell, action_config)
        self.calib = calib if calib is not None else calibration.load_or_calibrate(cell_config.scene)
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
        self.side_view = grading.SideView.from_model(self.cell.model, g.present_pose[:3], grading_config)
        self._strategies: dict[str, strategies.Strategy] = {}
        self._side = -1 if strategy_config.p1_side == "-Y" else 1

    def close(self) -> None:
        """Free the cell's renderers."""
        self.cell.close()

    def __enter__(self) -> Trial:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ---- grasp primitives (shared with CellBackend) ---------------------------------------------
    def strategy(self, name: str) -> strategies.Strategy:
        """The named heuristic strategy (cached)."""
        if name not in self._strategies:
            self._strategies[name] = cell_strategy(name, self.config, self.strategy_config)
        return self._strategies[name]

    def locate(self, sil: vision.Silhouette, f1: float, f2: float) -> tuple[int, int] | None:
        """Boundary indices located by (f1 [px], f2 [rad]), or None."""
        if not (math.isfinite(f1) and math.isfinite(f2)):
            return None
        g = strategies.locate(sil, f1, f2, self._side)
        return None if isinstance(g, strategies.Failure) else (g.i1, g.i2)

    @staticmethod
    def quality(sil: vision.Silhouette, i1: int, i2: int) -> tuple[float, float, float] | None:
        """(a1 [rad], a2 [rad], d9) of the grasp on boundary indices i1, i2; None if undefined."""
        f = features.features(sil, i1, i2)
        q = (f["a1"], f["a2"], f["d9"])
        return q if all(math.isfinite(v) for v in q) else None

    def safety_check(self, sil: vision.Silhouette, i1: int, i2: int) -> safety.SafetyResult:
        """Appendix B checks with the cell's gripper dimensions."""
        pts = sil.boundary.astype(float)
        return safety.check(sil.mask, pts[i1], pts[i2], self.m_per_px, self.safety_config)

    def _choose(self, sil: vision.Silhouette, selection: Selection, rng: np.random.Generator) -> _Choice:
        if isinstance(selection, str):
            # The heuristic draws again while its grasp fails Appendix B, as the paper's control
            # subsystem only performs grasps the open gripper can reach without collision.
            strategy, last = self.strategy(selection), ""
            for _ in range(self.config.strategy_draws):
                g = strategy.choose(sil, rng)
                if isinstance(g, strategies.Failure):
                    last = f"no grasp located ({selection}): {g.reason}"
                    continue
                f1 = None if math.isnan(g.f1) else g.f1
                f2 = None if math.isnan(g.f2) else g.f2
                choice = _Choice(g.i1, g.i2, f1, f2, selection)
                if not self.config.apply_safety:
                    return choice
                s = self.safety_check(sil, g.i1, g.i2)
                if s.ok:
                    return choice
                last = f"unsafe grasp: {s.reason}"
            raise _TrialEnd(f"no safe grasp in {self.config.strategy_draws} {selection} draws; last: {last}")
        if isinstance(selection, GraspParams):
            f1_px = selection.f1 / self.m_per_px
            g = strategies.locate(sil, f1_px, selection.f2, self._side)
            if isinstance(g, strategies.Failure):
                raise _TrialEnd(f"no grasp located (f1f2): {g.reason}")
            return _Choice(g.i1, g.i2, f1_px, selection.f2, "f1f2")
        if isinstance(selection, GraspPoints):
            pts = sil.boundary.astype(float)
            i1, i2 = (int(np.argmin(np.hypot(*(pts - np.asarray(p, float)).T)))
                      for p in (selection.p1, selection.p2))
            if i1 == i2:
                raise _TrialEnd("no grasp located (points): both points snap to the same boundary pixel")
            f = features.features(sil, i1, i2)
            f1 = float((pts[i1] - sil.center) @ sil.axis)  # t1: p1 projected on the main axis
            return _Choice(i1, i2, f1, f["a1"] if math.isfinite(f["a1"]) else None, "points")
        c = selection(sil)
        path = str(getattr(c, "path", "chooser"))
        if getattr(c, "p1", None) is None or getattr(c, "p2", None) is None:
            raise _TrialEnd(f"no grasp located ({path})")
        return _Choice(int(c.p1), int(c.p2), getattr(c, "f1", None), getattr(c, "f2", None), path)

    # ---- one trial ------------------------------------------------------------------------------
    def run(
        self,
        rng: np.random.Generator | int,
        selection: Selection | None = None,
        *,
        keep_images: bool = False,
        video: str | Path | None = None,
    ) -> TrialRecord:
        """One trial: steps 1-8 (module docstring). ``rng`` is the trial's generator, or a seed.

        ``selection`` defaults to ``config.strategy``. ``keep_images`` puts the top and side
        images into ``record.images``; ``video`` writes an MP4 of the trial from
        ``config.video_camera``. Never raises for a failed trial: grade 0 and ``reason``.
        """
        seed = int(rng) if isinstance(rng, (int, np.integer)) else None
        gen = np.random.default_rng(seed) if seed is not None else rng
        selection = self.config.strategy if selection is None else selection
        check_selection(selection)
        if video is not None and Path(video).suffix.lower() not in (".mp4", ".mkv", ".mov", ".avi"):
            raise ConfigError(f"--video {video}: give a video file name ending in .mp4 (or .mkv/.mov/.avi)")
        log = _Log()
        t0 = log.t
        recorder = _VideoRecorder(self.cell, self.config) if video is not None else None
        try:
            self._steps(gen, selection, log, keep_images, recorder)
        except _TrialEnd as end:
            log.fields["reason"] = str(end)
            log.fields["grade"] = 0.0
        except GraspCellError as exc:  # a module below refused this trial's data: still a failed trial
            log.fields["reason"] = f"{type(exc).__name__}: {exc}"
            log.fields["grade"] = 0.0
        finally:
            if recorder is not None:
                recorder.stop()
        wall = time.perf_counter() - t0  # the trial itself; the video is encoded afterwards
        if recorder is not None:
            recorder.write(Path(video))  # type: ignore[arg-type]
        images = log.fields.pop("images", {})
        return TrialRecord(object=self.obj.name, seed=seed, renders=log.renders, timings=log.timings,
                           wall_s=wall, images=images, sim_s=float(self.cell.data.time), **log.fields)

    def _steps(self, rng: np.random.Generator, selection: Selection, log: _Log, keep_images: bool,
               recorder: _VideoRecorder | None) -> None:
        cell, arm, g, f = self.cell, self.arm, self.cell.geometry, log.fields
        # 1. place by hand
        cell.reset(rng)
        log.lap("place")
        if recorder is not None:
            recorder.start()
        # 2. top image and vision
        top = cell.render_top()
        log.renders += 1
        log.lap("render_top")
        if keep_images:
            f["images"] = {"top": top}
        try:
            sil = vision.analyse(top, self.vision_config)
        except VisionError as exc:
            log.lap("vision")
            raise _TrialEnd(f"no object seen: {exc}") from None
        log.lap("vision")
        # 3. the two grasp points
        c = self._choose(sil, selection, rng)
        pts = sil.boundary.astype(float)
        p1, p2 = pts[c.i1], pts[c.i2]
        q = self.quality(sil, c.i1, c.i2)
        f.update(path=c.path, p1_px=(float(p1[0]), float(p1[1])), p2_px=(float(p2[0]), float(p2[1])),
                 f1=c.f1, f2=c.f2, f1_m=None if c.f1 is None else c.f1 * self.m_per_px)
        if q is not None:
            f.update(a1=q[0], a2=q[1], d9=q[2])
        log.lap("choose")
        # 4. safety
        s = self.safety_check(sil, c.i1, c.i2)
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
        moves: dict[str, tuple[bool, float]] = {}
        f["moves"] = moves
        log.lap("calibrate")
        # 6. approach, descend, close, lift
        try:
            r = arm.approach(x, y, theta)
        except UnreachableError as exc:
            log.lap("approach")
            raise _TrialEnd(f"unreachable: {exc}") from None
        log.lap("approach")
        moves["approach"] = (r.reached, r.error_mm / 1e3)
        if not r.reached:
            raise _TrialEnd(f"approach did not reach ({r.error_mm:.1f} mm off)")
        r = arm.descend()
        log.lap("descend")
        moves["descend"] = (r.reached, r.error_mm / 1e3)
        if not r.reached:
            self._abort_up()
            raise _TrialEnd(f"descend blocked {r.error_mm:.1f} mm above the grasping height")
        state = arm.close()
        tcp_z_close = float(arm.pose()[2])
        f["gripper"] = state.value
        log.lap("close")
        if state is not GripperState.CLOSED_ON_OBJECT:
            self._abort_up()
            raise _TrialEnd("nothing in the gripper after closing")
        r = arm.lift()
        log.lap("lift")
        moves["lift"] = (r.reached, r.error_mm / 1e3)
        # 7. carry to the side camera and grade
        r = arm.present()
        moves["present"] = (r.reached, r.error_mm / 1e3)
        cell.step(max(0, round(self.config.present_settle_s / cell.model.opt.timestep)))
        tcp_z_present = float(arm.pose()[2])
        log.lap("present")
        optimal = grading.optimal_height(tcp_z_close, tcp_z_present, g.table_z)
        lows: list[float] = []  # MuJoCo's truth at each frame, for checking only (sag_true)
        frames = grading.capture_frames(cell, self.config.side_frames, self.config.side_interval_s,
                                        observe=lambda: lows.append(cell.object_lowest_z()))
        true_low = min(lows)
        log.renders += len(frames)
        log.lap("render_side")
        if keep_images:
            f["images"]["side"] = frames
        near = grading.near_profile(self.calib, sil, p1, p2, self.map_height)
        res = grading.grade_presentation(frames, self.side_view, optimal, near, self.grading_config)
        f.update(grade=float(res.grade), held=res.held, min_height=res.min_height, optimal_height=optimal,
                 sag_true=optimal - true_low, grading_reason=res.reason)
        log.lap("grade")
        # 8. put back and retreat
        if arm.gripper_state() is GripperState.CLOSED_ON_OBJECT:
            try:
                back = arm.put_back(x, y, theta)
                f["put_back"] = all(m.reached for m in back)
                moves["put_back"] = (f["put_back"], max(m.error_mm for m in back) / 1e3)
            except UnreachableError:
                f["put_back"] = False
            log.lap("put_back")
        else:
            arm.open()
            log.lap("put_back")
        r = arm.retreat()
        moves["retreat"] = (r.reached, r.error_mm / 1e3)
        log.lap("retreat")

    def _abort_up(self) -> None:
        """After a failed grasp: open, rise to the approach height and retreat (tidy for videos)."""
        self.arm.open()
        self.arm.lift()
        self.arm.retreat()


# ---- video --------------------------------------------------------------------------------------


class _VideoRecorder:
    """Records the state every 1/fps of simulated time through MuJoCo's control callback (only
    while a video is asked for), and renders the frames afterwards on a scratch MjData."""

    def __init__(self, cell: Workcell, config: TrialConfig) -> None:
        self.cell, self.config = cell, config
        self.period = 1.0 / config.video_fps
        self.states: list[np.ndarray] = []
        self._next = 0.0
        self._active = False

    def _callback(self, m: mujoco.MjModel, d: mujoco.MjData) -> None:
        if d.time + 1e-9 >= self._next:
            self.states.append(d.qpos.copy())
            self._next = d.time + self.period

    def start(self) -> None:
        self._next = self.cell.data.time
        self.states.append(self.cell.data.qpos.copy())
        mujoco.set_mjcb_control(self._callback)
        self._active = True

    def stop(self) -> None:
        if self._active:
            mujoco.set_mjcb_control(None)
            self._active = False
            self.states.append(self.cell.data.qpos.copy())

    def write(self, path: Path) -> None:
        import imageio.v2 as imageio  # noqa: PLC0415 (only for videos)

        m = self.cell.model
        w, h = self.config.video_size
        data = mujoco.MjData(m)
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            writer = imageio.get_writer(str(path), fps=self.config.video_fps, macro_block_size=8)
        except Exception as exc:  # imageio reports a bad path or a missing ffmpeg as many types
            raise ConfigError(f"--video {path}: cannot write ({exc})") from None
        with writer, mujoco.Renderer(m, h, w) as renderer:
            for qpos in self.states:
                data.qpos[:] = qpos
                mujoco.mj_kinematics(m, data)
                mujoco.mj_camlight(m, data)
                renderer.update_scene(data, camera=self.config.video_camera)
                writer.append_data(renderer.render())


# ---- the experiments' backend -------------------------------------------------------------------


class CellBackend:
    """:class:`grasp_cell.experiments.runner.TrialBackend` on the MuJoCo cell.

    One :class:`Trial` (one compiled cell) per object name, built on first use and kept. Grasp
    points are boundary indices of the top silhouette; f1 [px], f2 [rad] as in
    :mod:`grasp_cell.grasping.strategies`. A zero-argument call builds it, so the class itself is a
    picklable backend factory.
    """

    def __init__(self, config: TrialConfig = TrialConfig(), strategy_config: StrategyConfig = StrategyConfig()
                 ) -> None:
        self.config = config
        self.strategy_config = strategy_config
        self._trials: dict[str, Trial] = {}
        self._calib: calibration.TopCalibration | None = None
        self._s5 = cell_strategy("s5", config, strategy_config)
        self._current: Trial | None = None

    def trial(self, object_name: str) -> Trial:
        """The (cached) trial runner of a registry object or mesh path."""
        t = self._trials.get(object_name)
        if t is None:
            t = Trial(object_name, config=self.config, strategy_config=self.strategy_config, calib=self._calib)
            self._calib = t.calib
            self._trials[object_name] = t
        return t

    def _any(self) -> Trial:
        if self._current is None:
            raise ConfigError("CellBackend: no trial has been started (locate/quality need its silhouette)")
        return self._current

    def locate(self, sil: vision.Silhouette, f1: float, f2: float) -> tuple[int, int] | None:
        """Boundary indices located by (f1 [px], f2 [rad]), or None."""
        return self._any().locate(sil, f1, f2)

    def quality(self, sil: vision.Silhouette, i1: int, i2: int) -> tuple[float, float, float] | None:
        """(a1, a2, d9) of the grasp on boundary indices i1, i2."""
        return Trial.quality(sil, i1, i2)

    def propose(self, sil: vision.Silhouette, rng: np.random.Generator) -> tuple[float, float] | None:
        """One s5 draw's (f1, f2), or None when it could not be located."""
        g = self._s5.draw(sil, rng)
        return None if isinstance(g, strategies.Failure) else (g.f1, g.f2)

    def feasible(self, sil: vision.Silhouette, i1: int, i2: int) -> bool:
        """The Appendix B safety checks with the cell's gripper."""
        return self._any().safety_check(sil, i1, i2).ok

    def run_trial(self, object_name: str, choose: Callable[[vision.Silhouette], Any],
                  rng: np.random.Generator) -> Any:
        """One cell trial with the learner's chooser -> :class:`grasp_cell.experiments.runner.TrialRecord`."""
        from grasp_cell.experiments.runner import TrialRecord as ExperimentRecord  # noqa: PLC0415

        t = self.trial(object_name)
        self._current = t
        rec = t.run(rng, choose)
        return ExperimentRecord(grade=rec.grade, a1=rec.a1, a2=rec.a2, d9=rec.d9, f1=rec.f1, f2=rec.f2,
                                reason=rec.reason, extra=rec.to_json(wall=False))

    def close(self) -> None:
        """Free every cell's renderers."""
        for t in self._trials.values():
            t.close()
        self._trials.clear()
