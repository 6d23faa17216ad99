"""Many cells per call: the trial's script on MuJoCo Warp, N worlds stepped together.

The ``warp`` engine (the ``[warp]`` extra: ``mujoco-warp``, ``warp-lang``). A :class:`BatchCell`
holds one compiled cell (one object, :func:`~grasp_cell.cell.workcell.compile_cell`, the same model
the C path steps) as ``nworld`` MuJoCo Warp worlds. Each world runs its own trial: its own
placement, its own grasp, and its own timeline, exactly the C path's sequence of set-points and
checks (:class:`~grasp_cell.cell.control.Trial`): place and settle, top image, approach, descend,
close, lift, present, settle, side frames, grade. A world's script is a generator that asks for
``n`` physics steps or an image; the driver steps every world that wants steps by the smallest
request, hands the new state back, and renders a camera once every running world waits for an
image (a batch render). Worlds that wait (for an image, or done) are stepped too, since a batch
steps all worlds, but their state is put back before they go on: each world's physics is its own,
as if it ran alone (the host keeps every world's state and uploads it before each batch of steps).

Images: ``renderer="warp"`` takes the top and side images from MuJoCo Warp's batch ray tracer
(``mujoco_warp.render``), ``renderer="mujoco"`` renders each world's state with MuJoCo's classic
OpenGL renderer (the C path's images of the Warp state). Both become the same 8-bit grey top
image and RGB side frames vision and grading read. :class:`BatchWorld` is the
:class:`~grasp_cell.trial.World` over many objects with ``observe_many`` / ``act_many``; the
lock-step executor (:mod:`grasp_cell.experiments.lockstep`) runs experiment units on it.

Left out of a batch trial: putting the object back and retreating (the next trial resets the
world): ``put_back`` stays None. Warp's CPU device runs single-threaded (development); CUDA is for
speed. MuJoCo Warp computes in float32: results agree with the C path within tolerances
(``scripts/warp_agreement.py``), not bit for bit.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Generator, Sequence
from dataclasses import dataclass, field
from typing import Any

import cv2
import mujoco
import numpy as np

from grasp_cell import vision
from grasp_cell.cell import grading
from grasp_cell.cell.action import GripperState, MoveResult, wrap_angle
from grasp_cell.cell.camera.calibration import TopCalibration
from grasp_cell.cell.control import Trial, _Log, _TrialEnd
from grasp_cell.cell.objects.sets import ObjectRef, load_ref
from grasp_cell.config import RENDERERS, BatchConfig, StrategyConfig, TrialConfig, WorkcellConfig
from grasp_cell.errors import ConfigError, GraspCellError, UnreachableError, VisionError
from grasp_cell.trial import GraspProposal, Observation, TrialRecord

__all__ = ["RENDERERS", "WARP_MISSING", "BatchCell", "BatchConfig", "BatchTrial", "BatchWorld",
           "Image", "Steps", "import_warp"]

WARP_MISSING = 'the warp engine needs MuJoCo Warp: pip install -e ".[warp]"'


def import_warp() -> tuple[Any, Any]:
    """``(warp, mujoco_warp)``, or a one-line ConfigError saying what to install."""
    try:
        import mujoco_warp as mjw
        import warp as wp
    except ImportError as exc:
        raise ConfigError(f"{WARP_MISSING} ({exc})") from None
    wp.config.quiet = True  # no banner; and no line per kernel module loaded (hundreds, first use)
    wp.config.log_level = max(wp.config.log_level, wp.LOG_WARNING)
    return wp, mjw


@dataclass(frozen=True)
class Steps:
    """A world script's request: step me ``n`` physics steps with my current controls."""

    n: int


@dataclass(frozen=True)
class Image:
    """A world script's request: an RGB image of ``camera`` in my current state (sent back)."""

    camera: str


Script = Generator[Any, Any, Any]  # yields Steps / Image, receives images, returns its result


class _State:
    """Host copy of every world's state (the snapshot a world resumes from), float32 as Warp's."""

    FIELDS = ("qpos", "qvel", "ctrl", "act", "qacc_warmstart", "time")

    def __init__(self, d: Any) -> None:
        self.arrays = {f: getattr(d, f).numpy().copy() for f in self.FIELDS}

    def upload(self, d: Any) -> None:
        for f, a in self.arrays.items():
            getattr(d, f).assign(a)

    def download(self, d: Any, rows: np.ndarray) -> None:
        for f, a in self.arrays.items():
            a[rows] = getattr(d, f).numpy()[rows]


class BatchCell:
    """``nworld`` MuJoCo Warp worlds of one trial's compiled cell, and the driver of their scripts.

    ``trial`` is a :class:`~grasp_cell.cell.control.Trial` (its model, names, geometry, arm
    kinematics, calibration and grading); its own MjData serves as scratch for host kinematics
    and for the ``mujoco`` renderer.
    """

    def __init__(self, trial: Trial, config: BatchConfig = BatchConfig()) -> None:
        config.check()
        self.wp, self.mjw = import_warp()
        self.trial, self.config, self.nworld = trial, config, config.worlds
        cell = trial.cell
        self.model = cell.model
        self.device = self.wp.get_device(config.device)
        with self.wp.ScopedDevice(self.device):
            self.wm = self.mjw.put_model(self.model)
            if config.solver_tolerance is not None:
                self.wm.opt.tolerance.assign(np.full(self.wm.opt.tolerance.shape, config.solver_tolerance,
                                                     dtype=np.float32))
            self.wd = self.mjw.make_data(self.model, nworld=self.nworld, nconmax=config.nconmax,
                                         njmax=config.njmax)
            self.mjw.reset_data_keyframe(self.wm, self.wd, cell.names.home_key)
        self.state = _State(self.wd)
        self._rc: dict[str, Any] = {}
        self._last_contacts: tuple[np.ndarray, np.ndarray] | None = None
        self.site_xpos = np.zeros((self.nworld, 3))
        self.site_xmat = np.zeros((self.nworld, 9))
        self.steps = 0  #: batch steps taken (each steps every world)
        self.renders = 0  #: batch renders (each renders one camera of every world)
        self.wall_step = 0.0  #: wall time [s] in mjw.step
        self.wall_render = 0.0  #: wall time [s] rendering and converting images

    # ---- host views of one world -----------------------------------------------------------
    def load(self, i: int) -> mujoco.MjData:
        """The trial's scratch MjData holding world ``i``'s state, with its kinematics."""
        m, d, s = self.model, self.trial.cell.data, self.state.arrays
        d.qpos[:] = s["qpos"][i]
        d.qvel[:] = s["qvel"][i]
        d.ctrl[:] = s["ctrl"][i]
        d.time = float(s["time"][i])
        mujoco.mj_kinematics(m, d)
        return d

    # ---- the driver --------------------------------------------------------------------------
    def run(self, scripts: Sequence[Script | None]) -> list[Any]:
        """Run one script per world (None: the world idles) to the end; their return values."""
        if len(scripts) > self.nworld:
            raise ConfigError(f"{len(scripts)} scripts for {self.nworld} worlds")
        n = self.nworld
        gens: list[Script | None] = list(scripts) + [None] * (n - len(scripts))
        results: list[Any] = [None] * n
        left = np.zeros(n, dtype=np.int64)  # steps a world still wants; 0 with a pending image or done
        wants: dict[int, str] = {}  # world -> camera it waits for
        sends: dict[int, Any] = {}

        def advance(i: int, value: Any) -> None:
            gen = gens[i]
            assert gen is not None
            try:
                req = gen.send(value)
                while isinstance(req, Steps) and req.n <= 0:
                    req = gen.send(None)
            except StopIteration as stop:
                results[i], gens[i] = stop.value, None
                return
            if isinstance(req, Steps):
                left[i] = req.n
            elif isinstance(req, Image):
                wants[i] = req.camera
            else:
                raise TypeError(f"a world script yielded {req!r}")

        for i in range(n):
            if gens[i] is not None:
                advance(i, None)
        wp, mjw = self.wp, self.mjw
        with wp.ScopedDevice(self.device):
            while True:
                active = np.flatnonzero(left > 0)
                if len(active):
                    k = int(left[active].min())
                    self.state.upload(self.wd)
                    t = time.perf_counter()
                    for _ in range(k):
                        mjw.step(self.wm, self.wd)
                    wp.synchronize()
                    self.wall_step += time.perf_counter() - t
                    self.steps += k
                    self.state.download(self.wd, active)
                    self._check_capacity()
                    # the last step's tool-site kinematics (what the C path reads after mj_step)
                    site = self.trial.cell.names.tcp_site
                    self.site_xpos = self.wd.site_xpos.numpy()[:, site].astype(float)
                    self.site_xmat = self.wd.site_xmat.numpy()[:, site].astype(float).reshape(n, 9)
                    self._last_contacts = None
                    left[active] -= k
                    for i in active[left[active] == 0]:
                        advance(int(i), None)
                elif wants:
                    camera = next(iter(wants.values()))
                    waiting = [i for i, c in wants.items() if c == camera]
                    images = self.render_worlds(camera, waiting)
                    for i in waiting:
                        del wants[i]
                        sends[i] = images[i]
                    for i in waiting:
                        advance(i, sends.pop(i))
                else:
                    break
        return results[: len(scripts)]

    def _check_capacity(self) -> None:
        """Warp's contact and constraint arrays are fixed: a full one drops constraints silently
        (a line on stdout), so the trial's physics would be wrong: refuse it (checked at the end
        of every batch of steps)."""
        nefc = int(self.wd.nefc.numpy().max())
        nacon = int(self.wd.nacon.numpy()[0])
        if nefc >= self.config.njmax or nacon >= self.config.nconmax * self.nworld:
            raise ConfigError(
                f"object {self.trial.obj.name!r}: MuJoCo Warp's arrays are full ({nefc} constraint rows in a "
                f"world for njmax {self.config.njmax}, {nacon} contacts for {self.config.nconmax} x "
                f"{self.nworld} worlds): raise BatchConfig.njmax / nconmax")

    def contacts(self, i: int) -> list[tuple[int, int]]:
        """World ``i``'s contacts (geom pairs) of its last step (as MuJoCo's ``d.contact``)."""
        if self._last_contacts is None:
            nacon = int(self.wd.nacon.numpy()[0])
            geom = self.wd.contact.geom.numpy()[:nacon]
            world = self.wd.contact.worldid.numpy()[:nacon]
            self._last_contacts = (geom.copy(), world.copy())
        geom, world = self._last_contacts
        return [(int(a), int(b)) for a, b in geom[world == i]]

    # ---- images ----------------------------------------------------------------------------
    def render_worlds(self, camera: str, worlds: Sequence[int]) -> dict[int, np.ndarray]:
        """RGB uint8 (H, W, 3) images of ``camera`` for ``worlds`` in their current states."""
        t = time.perf_counter()
        self.renders += 1
        if self.config.renderer == "mujoco":
            cell = self.trial.cell
            out = {}
            for i in worlds:
                self.load(i)
                out[i] = cell.render(camera)
            self.wall_render += time.perf_counter() - t
            return out
        wp, mjw = self.wp, self.mjw
        rc = self._rc.get(camera)
        width, height = (int(v) for v in self.model.cam_resolution[self.model.camera(camera).id])
        if rc is None:
            rc = mjw.create_render_context(self.model, nworld=self.nworld, cam_res=[(width, height)],
                                           render_rgb=True, render_depth=False, render_seg=False,
                                           cam_active=[camera], use_shadows=False, use_textures=False)
            self._rc[camera] = rc
        self.state.upload(self.wd)
        # kinematics and camera poses of the current qpos (mj_kinematics + mj_camlight in the C path)
        mjw.kinematics(self.wm, self.wd)
        mjw.camlight(self.wm, self.wd)
        mjw.refit_bvh(self.wm, self.wd, rc)
        mjw.render(self.wm, self.wd, rc)
        wp.synchronize()
        packed = rc.rgb_data.numpy()
        adr = int(rc.rgb_adr.numpy()[0])
        out = {}
        for i in worlds:
            abgr = packed[i, adr: adr + width * height].view(np.uint8).reshape(height, width, 4)
            out[i] = np.ascontiguousarray(abgr[:, :, 2::-1])  # little-endian ABGR words: bytes R, G, B, A
        self.wall_render += time.perf_counter() - t
        return out


class _WorldView:
    """What one world's script reads and sets: its state rows in the host snapshot."""

    def __init__(self, batch: BatchCell, i: int) -> None:
        self.batch, self.i = batch, i
        self.s = batch.state.arrays
        cell = batch.trial.cell
        self.names, self.geometry, self.model = cell.names, cell.geometry, cell.model

    @property
    def ctrl(self) -> np.ndarray:
        return self.s["ctrl"][self.i]

    @property
    def qpos(self) -> np.ndarray:
        return self.s["qpos"][self.i]

    @property
    def qvel(self) -> np.ndarray:
        return self.s["qvel"][self.i]

    @property
    def time(self) -> float:
        return float(self.s["time"][self.i])

    def site_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """The tool site's position and rotation of the last step (Warp's kinematics of it)."""
        return self.batch.site_xpos[self.i], self.batch.site_xmat[self.i]

    def pose(self) -> np.ndarray:
        """Tool pose (x, y, z, theta) of the current qpos (host kinematics, as Arm.pose)."""
        d = self.batch.load(self.i)
        s = self.names.tcp_site
        xmat = d.site_xmat[s]
        return np.array([*d.site_xpos[s], math.atan2(xmat[3], xmat[0])])

    def gripper_state(self) -> GripperState:
        """As :meth:`Arm.gripper_state`, from Warp's contacts of the last step."""
        n = self.names
        if self.ctrl[n.grip_actuator] <= self.model.actuator_ctrlrange[n.grip_actuator, 0]:
            return GripperState.OPEN
        for g1, g2 in self.batch.contacts(self.i):
            if (g1 in n.gripper_geoms and g2 in n.object_geoms) or (g2 in n.gripper_geoms and g1 in n.object_geoms):
                return GripperState.CLOSED_ON_OBJECT
        return GripperState.CLOSED_EMPTY

    def object_lowest_z(self) -> float:
        """The object's lowest vertex [m] in the current state (host kinematics)."""
        self.batch.load(self.i)
        return self.batch.trial.cell.object_lowest_z()


def _move(v: _WorldView, x: float, y: float, z: float, theta: float) -> Script:
    """:meth:`Arm.move` as a world script: the same set-points, checks and result."""
    arm = v.batch.trial.arm
    cfg, dt = arm.config, v.model.opt.timestep
    q0 = v.qpos[v.names.arm_qpos].astype(float)
    q_goal = arm.kin.ik(x, y, z, theta, wrist_near=float(q0[3]))
    target = np.array([x, y, z, theta], dtype=float)
    sim0 = v.time
    ctrl = arm.trajectory(q0, q_goal, v.gripper_state() is GripperState.CLOSED_ON_OBJECT)
    sub, sl = max(1, cfg.servo_substeps), arm._ctrl
    for row in ctrl:
        v.ctrl[sl] = row
        yield Steps(sub)
    v.ctrl[sl] = q_goal
    pos_tol, ang_tol, k = cfg.position_tolerance, cfg.angle_tolerance, cfg.check_every
    reached = False
    tx, ty, tz, tt = (float(t) for t in target)
    for _ in range(max(1, math.ceil(cfg.settle_timeout / (k * dt)))):
        (px, py, pz), xmat = v.site_pose()
        e_pos = math.sqrt((px - tx) ** 2 + (py - ty) ** 2 + (pz - tz) ** 2)
        e_ang = abs(wrap_angle(math.atan2(xmat[3], xmat[0]) - tt))
        if e_pos <= pos_tol and e_ang <= ang_tol:
            e_pos, e_ang = arm._errors(v.pose(), target)
            if e_pos <= pos_tol and e_ang <= ang_tol:
                reached = True
                break
        yield Steps(k)
    pose = v.pose()
    e_pos, e_ang = arm._errors(pose, target)
    return MoveResult(reached=reached, pose=tuple(float(p) for p in pose),  # type: ignore[arg-type]
                      error_mm=e_pos * 1e3, error_deg=math.degrees(e_ang), sim_s=v.time - sim0, wall_s=0.0)


def _grip(v: _WorldView, close: bool) -> Script:
    """:meth:`Arm.open` / :meth:`Arm.close` as a world script."""
    cfg, n, dt = v.batch.trial.arm.config, v.names, v.model.opt.timestep
    v.ctrl[n.grip_actuator] = v.model.actuator_ctrlrange[n.grip_actuator, 1 if close else 0]
    k = cfg.check_every
    yield Steps(max(1, round(cfg.min_gripper_s / dt)))
    for _ in range(max(1, math.ceil(cfg.gripper_timeout / (k * dt)))):
        if np.max(np.abs(v.qvel[n.finger_dof])) < cfg.gripper_still_speed:
            break
        yield Steps(k)
    return v.gripper_state()


@dataclass
class _Job:
    """One world's trial between observe and act."""

    obs: Observation
    log: _Log
    seed: int | None
    keep_images: bool
    world: int
    t_observe: float = 0.0
    extra: dict[str, Any] = field(default_factory=dict)


class BatchTrial:
    """Batches of trials on one object: a :class:`Trial` (the C path's cell, calibration, kit and
    grading) and a :class:`BatchCell` of its model. ``observe_many`` places and images up to
    ``config.worlds`` objects at once; ``act_many`` grasps and grades them together."""

    def __init__(self, trial: Trial, config: BatchConfig = BatchConfig()) -> None:
        self.trial = trial
        self.batch = BatchCell(trial, config)
        self.obj = trial.obj
        self._pending: dict[int, _Job] = {}  # id(observation) -> its trial, in observation order

    def close(self) -> None:
        """Free the trial's renderers."""
        self.trial.close()

    # ---- observe: steps 1-2 ------------------------------------------------------------------
    def _place(self, v: _WorldView, rng: np.random.Generator) -> Script:
        """Workcell.reset in world ``v``: home keyframe, the object dropped at a seeded pose, settled."""
        cell, m = self.trial.cell, self.batch.model
        d = cell.data
        mujoco.mj_resetDataKeyframe(m, d, cell.names.home_key)
        cfg, n = cell.config, cell.names
        if n.object_qpos is not None:
            jitter = rng.uniform(-cfg.place_jitter, cfg.place_jitter, size=2)
            yaw = rng.uniform(0.0, 2.0 * math.pi)
            x, y = cell.geometry.work_area_center + jitter
            a = n.object_qpos
            d.qpos[a: a + 3] = [x, y, cell.geometry.table_z + cfg.drop_gap]
            d.qpos[a + 3: a + 7] = [math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]
        s, i = self.batch.state.arrays, v.i
        s["qpos"][i], s["qvel"][i], s["ctrl"][i] = d.qpos, 0.0, d.ctrl
        s["act"][i], s["qacc_warmstart"][i], s["time"][i] = 0.0, 0.0, d.time
        if n.object_dof is not None:
            dof = n.object_dof
            chunk = max(1, round(cfg.settle_hold_s / m.opt.timestep))
            for _ in range(max(1, math.ceil(cfg.settle_max_s / (chunk * m.opt.timestep)))):
                yield Steps(chunk)
                q = v.qvel[dof: dof + 6].astype(float)
                if np.linalg.norm(q[:3]) < cfg.settle_speed and np.linalg.norm(q[3:]) < cfg.settle_spin:
                    break
        s["time"][i] = 0.0
        rgb = yield Image("top")
        return cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY)

    def observe_many(self, rngs: Sequence[np.random.Generator], seeds: Sequence[int | None] | None = None,
                     keep_images: bool = False) -> list[Observation]:
        """Steps 1-2 for each generator (one world each): place, settle, top image, vision."""
        k = len(rngs)
        if k > self.batch.nworld:
            raise ConfigError(f"observe_many: {k} trials for {self.batch.nworld} worlds (--worlds)")
        seeds = list(seeds) if seeds is not None else [None] * k
        used = {j.world for j in self._pending.values()}
        while len(used) > self.batch.nworld - k:  # observations never acted on (a replay's) give way
            used.discard(self._pending.pop(next(iter(self._pending))).world)
        free = [i for i in range(self.batch.nworld) if i not in used][:k]
        scripts: list[Script | None] = [None] * self.batch.nworld
        for i, rng in zip(free, rngs, strict=True):
            scripts[i] = self._place(_WorldView(self.batch, i), rng)
        t0 = time.perf_counter()
        tops_all = self.batch.run(scripts)
        t_place = (time.perf_counter() - t0) / max(k, 1)
        out = []
        for n, i in enumerate(free):
            top = tops_all[i]
            log = _Log()
            log.timings["place_and_render_top"] = t_place
            log.renders += 1
            if keep_images:
                log.fields["images"] = {"top": top}
            sil, failure = None, None
            try:
                sil = vision.analyse(top, self.trial.vision_config)
            except VisionError as exc:
                failure = f"no object seen: {exc}"
            log.lap("vision")
            obs = Observation(object=self.obj.name, image=top, silhouette=sil, kit=self.trial.kit,
                              calibration=self.trial.calib, failure=failure)
            self._pending[id(obs)] = _Job(obs, log, seeds[n], keep_images, i, t_place)
            out.append(obs)
        return out

    # ---- act: steps 4-7 ----------------------------------------------------------------------
    def _act(self, job: _Job, proposal: GraspProposal) -> Script:
        t, v, log = self.trial, _WorldView(self.batch, job.world), job.log
        f = log.fields
        try:
            if job.obs.silhouette is None:
                raise _TrialEnd(job.obs.failure)
            sil = job.obs.silhouette
            p1, p2, x, y, theta = t.plan_grasp(sil, proposal, log)
            moves = f["moves"]
            g = v.geometry
            try:
                r = yield from _move(v, x, y, g.approach_height, theta)
            except UnreachableError as exc:
                raise _TrialEnd(f"unreachable: {exc}") from None
            moves["approach"] = (r.reached, r.error_mm / 1e3)
            if not r.reached:
                raise _TrialEnd(f"approach did not reach ({r.error_mm:.1f} mm off)")
            r = yield from _move(v, x, y, g.grasp_height, theta)
            moves["descend"] = (r.reached, r.error_mm / 1e3)
            if not r.reached:
                raise _TrialEnd(f"descend blocked {r.error_mm:.1f} mm above the grasping height")
            state = yield from _grip(v, close=True)
            tcp_z_close = float(v.pose()[2])
            f["gripper"] = state.value
            if state is not GripperState.CLOSED_ON_OBJECT:
                raise _TrialEnd("nothing in the gripper after closing")
            r = yield from _move(v, x, y, g.approach_height, theta)
            moves["lift"] = (r.reached, r.error_mm / 1e3)
            px, py, pz, pt = g.present_pose
            r = yield from _move(v, float(px), float(py), float(pz), float(pt))
            moves["present"] = (r.reached, r.error_mm / 1e3)
            dt = v.model.opt.timestep
            yield Steps(max(0, round(t.config.present_settle_s / dt)))
            tcp_z_present = float(v.pose()[2])
            optimal = grading.optimal_height(tcp_z_close, tcp_z_present, g.table_z)
            frames, lows = [], []
            steps = max(0, round(t.config.side_interval_s / dt))
            for n in range(t.config.side_frames):
                if n and steps:
                    yield Steps(steps)
                frames.append((yield Image("side")))
                lows.append(v.object_lowest_z())
            log.renders += len(frames)
            if job.keep_images:
                f["images"]["side"] = frames
            near = grading.near_profile(t.calib, sil, p1, p2, t.map_height)
            res = grading.grade_presentation(frames, t.side_view, optimal, near, t.grading_config)
            f.update(grade=float(res.grade), held=res.held, min_height=res.min_height, optimal_height=optimal,
                     sag_true=optimal - min(lows), grading_reason=res.reason)
        except _TrialEnd as end:
            f["reason"] = str(end)
            f["grade"] = 0.0
        except GraspCellError as exc:
            f["reason"] = f"{type(exc).__name__}: {exc}"
            f["grade"] = 0.0
        return v.time

    def act_many(self, pairs: Sequence[tuple[Observation, GraspProposal]]) -> list[TrialRecord]:
        """Steps 4-7 of each (observation, proposal) of the last ``observe_many``, together."""
        jobs = []
        for obs, _ in pairs:
            job = self._pending.pop(id(obs), None)
            if job is None or job.obs is not obs:
                raise ConfigError("BatchTrial.act_many: give it observations of its latest observe_many()")
            jobs.append(job)
        scripts: list[Script | None] = [None] * self.batch.nworld
        for job, (_, proposal) in zip(jobs, pairs, strict=True):
            scripts[job.world] = self._act(job, proposal)
        t0 = time.perf_counter()
        times = self.batch.run(scripts)
        wall = (time.perf_counter() - t0) / max(len(jobs), 1)
        records = []
        for job in jobs:
            log = job.log
            log.timings["act"] = wall
            images = log.fields.pop("images", {})
            records.append(TrialRecord(object=self.obj.name, seed=job.seed, renders=log.renders,
                                       timings=dict(log.timings), wall_s=job.t_observe + wall, images=images,
                                       sim_s=float(times[job.world]), **log.fields))
        return records


class BatchWorld:
    """The cell on MuJoCo Warp as a :class:`~grasp_cell.trial.World` over many objects.

    One :class:`BatchTrial` (one Warp model with ``config.worlds`` worlds) per object, built on
    first use. ``observe_many`` / ``act_many`` take trials of any objects and batch those of the
    same object (one call per object); ``observe`` / ``act`` are a batch of one. A zero-argument
    call builds it (picklable factory, as :class:`~grasp_cell.cell.control.CellWorld`).
    """

    def __init__(self, config: TrialConfig = TrialConfig(), strategy_config: StrategyConfig = StrategyConfig(),
                 objects: Sequence[ObjectRef] = (), cell_config: WorkcellConfig = WorkcellConfig(),
                 batch: BatchConfig = BatchConfig()) -> None:
        batch.check()
        import_warp()  # fail here, before any cell is built
        self.config, self.strategy_config = config, strategy_config
        self.cell_config, self.batch_config = cell_config, batch
        self.refs = {r.name: r for r in objects}
        self._trials: dict[str, BatchTrial] = {}
        self._calib: TopCalibration | None = None
        self._owner: dict[int, str] = {}

    @property
    def worlds(self) -> int:
        """Worlds per call."""
        return self.batch_config.worlds

    def trial(self, object_name: str) -> BatchTrial:
        """The (cached) batch of an object."""
        t = self._trials.get(object_name)
        if t is None:
            obj = load_ref(object_name, self.refs)
            c = Trial(obj, config=self.config, strategy_config=self.strategy_config, calib=self._calib,
                      cell_config=self.cell_config)
            self._calib = c.calib
            t = self._trials[object_name] = BatchTrial(c, self.batch_config)
        return t

    def observe_many(self, requests: Sequence[tuple[str, np.random.Generator]],
                     keep_images: bool = False) -> list[Observation]:
        """Steps 1-2 of every (object, generator), batched per object, in the requests' order."""
        out: list[Observation | None] = [None] * len(requests)
        for name, idx in _group(requests, lambda r: r[0]).items():
            bt = self.trial(name)
            for chunk in _chunks(idx, self.worlds):
                obs = bt.observe_many([requests[j][1] for j in chunk], keep_images=keep_images)
                for j, o in zip(chunk, obs, strict=True):
                    out[j] = o
                    self._owner[id(o)] = name
        return out  # type: ignore[return-value]

    def act_many(self, pairs: Sequence[tuple[Observation, GraspProposal]]) -> list[TrialRecord]:
        """Steps 4-7 of every (observation, proposal), batched per object."""
        out: list[TrialRecord | None] = [None] * len(pairs)
        for name, idx in _group(pairs, lambda p: p[0].object).items():
            recs = self.trial(name).act_many([pairs[j] for j in idx])
            for j, r in zip(idx, recs, strict=True):
                out[j] = r
        return out  # type: ignore[return-value]

    def observe(self, object_name: str, rng: np.random.Generator) -> Observation:
        """A batch of one (World protocol)."""
        return self.observe_many([(object_name, rng)])[0]

    def act(self, obs: Observation, proposal: GraspProposal) -> TrialRecord:
        """A batch of one (World protocol)."""
        return self.act_many([(obs, proposal)])[0]

    def close(self) -> None:
        """Free every cell's renderers."""
        for t in self._trials.values():
            t.close()
        self._trials.clear()


def _group(items: Sequence[Any], key: Callable[[Any], str]) -> dict[str, list[int]]:
    out: dict[str, list[int]] = {}
    for j, it in enumerate(items):
        out.setdefault(key(it), []).append(j)
    return out


def _chunks(idx: list[int], n: int) -> list[list[int]]:
    return [idx[a: a + n] for a in range(0, len(idx), n)]
