"""Many cells per call: the trial's one script (:mod:`grasp_cell.cell.control`) driven on N
worlds at once, the lock-step driver of the batch engine.

The ``warp`` engine (the ``[warp]`` extra: ``mujoco-warp``, ``warp-lang``). A :class:`BatchCell`
holds one compiled cell (one object, :func:`~grasp_cell.cell.workcell.compile_cell`, the same model
the C path steps) as ``nworld`` MuJoCo Warp worlds. Each world runs its own trial: its own
placement, its own grasp and its own timeline, through the very scripts the C path runs
(:meth:`Trial.observe_script <grasp_cell.cell.control.Trial.observe_script>`,
:meth:`Trial.act_script <grasp_cell.cell.control.Trial.act_script>`). :func:`drive` serves them:
it steps every world that wants steps by the smallest request, hands the new state back, and
renders a camera once every running world waits for an image (a batch render). Worlds that wait
(for an image, or done) are stepped too where the engine steps all worlds, but their state is put
back before they go on: each world's physics is its own, as if it ran alone (the host keeps every
world's state and uploads it before each batch of steps).

:class:`MujocoWorlds` is the same driver over N plain MuJoCo worlds (no Warp): it issues exactly
the C path's steps and frames, and so gives its records; the tests hold the two drivers to that.

Images: ``renderer="warp"`` takes the top and side images from MuJoCo Warp's batch ray tracer
(``mujoco_warp.render``), ``renderer="mujoco"`` renders each world's state with MuJoCo's classic
OpenGL renderer (the C path's images of the Warp state). Both become the same 8-bit grey top
image and RGB side frames vision and grading read. :class:`BatchWorld` is the
:class:`~grasp_cell.trial.World` over many objects with ``observe_many`` / ``act_many``; the
lock-step executor (:mod:`grasp_cell.experiments.lockstep`) runs experiment units on it.

Left out of a batch trial: putting the object back and retreating (the next trial resets the
world): its :class:`~grasp_cell.cell.control.Trial` is built with ``put_back=False``. Warp's CPU
device runs single-threaded (development); CUDA is for speed. MuJoCo Warp computes in float32:
results agree with the C path within tolerances (``scripts/warp_agreement.py``), not bit for bit.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import cv2
import mujoco
import numpy as np

from grasp_cell.cell.camera.calibration import TopCalibration
from grasp_cell.cell.control import Trial, TrialLog
from grasp_cell.cell.objects.sets import ObjectRef, load_ref
from grasp_cell.cell.workcell import CellPlant, Follow, Image, Plant, Script, Steps
from grasp_cell.config import RENDERERS, BatchConfig, StrategyConfig, TrialConfig, WorkcellConfig
from grasp_cell.errors import ConfigError
from grasp_cell.trial import GraspProposal, Observation, TrialRecord

__all__ = ["RENDERERS", "WARP_MISSING", "BatchCell", "BatchConfig", "BatchTrial", "BatchWorld", "Image",
           "MujocoWorlds", "Steps", "Worlds", "drive", "import_warp"]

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


class Worlds(Protocol):
    """N worlds of one compiled cell, as :func:`drive` steps and images them."""

    nworld: int

    def plant(self, i: int) -> Plant:
        """World ``i``'s state as its script reads and sets it."""

    def step(self, active: np.ndarray, k: int) -> None:
        """``k`` physics steps of the worlds ``active``; every other world's state unchanged."""

    def images(self, camera: str, worlds: Sequence[int]) -> dict[int, np.ndarray]:
        """``camera``'s image of each of ``worlds`` in its current state, as the trial reads it."""


def _expand(script: Script[Any], w: Plant) -> Script[Any]:
    """``script`` with each :class:`Follow` served as one :class:`Steps` per set-point (the
    set-point written first): a lock-step driver advances worlds by their smallest request."""
    send, value = script.send, None
    while True:
        try:
            req = send(value)
        except StopIteration as stop:
            return stop.value
        if type(req) is Follow:
            view = w.ctrl
            for row in req.rows:
                view[req.ctrl] = row
                yield Steps(req.hold)
            value = None
        else:
            value = yield req


def drive(worlds: Worlds, scripts: Sequence[Script[Any] | None]) -> list[Any]:
    """The lock-step driver: run one script per world (None: the world idles) to the end; their
    return values. A script's exception leaves here (the trial's scripts end failed trials
    themselves)."""
    n = worlds.nworld
    if len(scripts) > n:
        raise ConfigError(f"{len(scripts)} scripts for {n} worlds")
    gens: list[Script[Any] | None] = [None if s is None else _expand(s, worlds.plant(i)) for i, s in enumerate(scripts)]
    gens += [None] * (n - len(gens))
    results: list[Any] = [None] * n
    left = np.zeros(n, dtype=np.int64)  # steps a world still wants; 0 with a pending image or done
    wants: dict[int, str] = {}  # world -> camera it waits for

    def advance(i: int, value: Any) -> None:
        gen = gens[i]
        assert gen is not None
        try:
            req = gen.send(value)
            while type(req) is Steps and req.n <= 0:
                req = gen.send(None)
        except StopIteration as stop:
            results[i], gens[i] = stop.value, None
            return
        if type(req) is Steps:
            left[i] = req.n
        elif type(req) is Image:
            wants[i] = req.camera
        else:
            raise TypeError(f"a world script yielded {req!r}")

    for i in range(n):
        if gens[i] is not None:
            advance(i, None)
    while True:
        active = np.flatnonzero(left > 0)
        if len(active):
            k = int(left[active].min())
            worlds.step(active, k)
            left[active] -= k
            for i in active[left[active] == 0]:
                advance(int(i), None)
        elif wants:
            camera = next(iter(wants.values()))
            waiting = [i for i, c in wants.items() if c == camera]
            images = worlds.images(camera, waiting)
            for i in waiting:
                del wants[i]
            for i in waiting:
                advance(i, images[i])
        else:
            break
    return results[: len(scripts)]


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


def _as_read(camera: str, rgb: np.ndarray) -> np.ndarray:
    """An RGB render as the trial reads it: the top camera's 8-bit grey, other cameras RGB."""
    return cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY) if camera == "top" else rgb


class BatchCell:
    """``nworld`` MuJoCo Warp worlds of one trial's compiled cell (:class:`Worlds`).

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

    def plant(self, i: int) -> Plant:
        """World ``i``'s rows of the host snapshot (:class:`Plant`)."""
        return _WarpPlant(self, i)

    # ---- stepping ----------------------------------------------------------------------------
    def step(self, active: np.ndarray, k: int) -> None:
        """``k`` batch steps; the rows of ``active`` take the new state, the others keep theirs."""
        wp, mjw = self.wp, self.mjw
        with wp.ScopedDevice(self.device):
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
            self.site_xmat = self.wd.site_xmat.numpy()[:, site].astype(float).reshape(self.nworld, 9)
            self._last_contacts = None

    def run(self, scripts: Sequence[Script[Any] | None]) -> list[Any]:
        """:func:`drive` on these worlds."""
        return drive(self, scripts)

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
    def images(self, camera: str, worlds: Sequence[int]) -> dict[int, np.ndarray]:
        """``camera``'s image of each of ``worlds`` as the trial reads it (top: 8-bit grey)."""
        return {i: _as_read(camera, rgb) for i, rgb in self.render_worlds(camera, worlds).items()}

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
        with wp.ScopedDevice(self.device):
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


class _WarpPlant:
    """One Warp world as a :class:`Plant`: its rows in the host snapshot; kinematics on the host."""

    def __init__(self, batch: BatchCell, i: int) -> None:
        self.batch, self.i = batch, i
        self.s = batch.state.arrays
        cell = batch.trial.cell
        self.cell, self.names = cell, cell.names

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

    def set_time(self, t: float) -> None:
        """Set the world's simulated time [s]."""
        self.s["time"][self.i] = t

    def tool_site(self) -> tuple[np.ndarray, np.ndarray]:
        """The tool site's position and rotation of the last step (Warp's kinematics of it)."""
        return self.batch.site_xpos[self.i], self.batch.site_xmat[self.i]

    def pose(self) -> np.ndarray:
        """Tool pose (x, y, z, theta) of the current qpos (host kinematics)."""
        d, s = self.batch.load(self.i), self.names.tcp_site
        xmat = d.site_xmat[s]
        return np.array([*d.site_xpos[s], math.atan2(xmat[3], xmat[0])])

    def touches_object(self) -> bool:
        """From Warp's contacts of the last step."""
        n = self.names
        return any((g1 in n.gripper_geoms and g2 in n.object_geoms) or (g2 in n.gripper_geoms and g1 in n.object_geoms)
                   for g1, g2 in self.batch.contacts(self.i))

    def object_lowest_z(self) -> float:
        """The object's lowest vertex [m] in the current state (host kinematics)."""
        self.batch.load(self.i)
        return self.cell.object_lowest_z()

    def reset_keyframe(self) -> None:
        """The home keyframe into the world's rows (zero velocities, actuation and warm start)."""
        m, d = self.cell.model, self.cell.data
        mujoco.mj_resetDataKeyframe(m, d, self.names.home_key)
        s, i = self.s, self.i
        s["qpos"][i], s["qvel"][i], s["ctrl"][i] = d.qpos, 0.0, d.ctrl
        s["act"][i], s["qacc_warmstart"][i], s["time"][i] = 0.0, 0.0, d.time

    def forward(self) -> None:
        """Nothing: a Warp step computes its forward pass itself, and the host keeps only state."""


class MujocoWorlds:
    """``nworld`` plain MuJoCo worlds of one trial's compiled cell (:class:`Worlds`): one MjData
    each, stepped by ``mj_step`` and imaged by the trial's own renderers. The lock-step driver on
    them issues the C path's steps and frames exactly (no Warp needed)."""

    def __init__(self, trial: Trial, config: BatchConfig = BatchConfig()) -> None:
        config.check()
        self.trial, self.nworld = trial, config.worlds
        m = trial.cell.model
        self.data = [mujoco.MjData(m) for _ in range(self.nworld)]
        for d in self.data:
            mujoco.mj_resetDataKeyframe(m, d, trial.cell.names.home_key)
            mujoco.mj_forward(m, d)
        self._plants = [CellPlant(trial.cell, d) for d in self.data]

    def plant(self, i: int) -> Plant:
        """World ``i``'s MjData (:class:`~grasp_cell.cell.workcell.CellPlant`)."""
        return self._plants[i]

    def step(self, active: np.ndarray, k: int) -> None:
        """``mj_step`` of each active world."""
        m = self.trial.cell.model
        for i in active:
            mujoco.mj_step(m, self.data[int(i)], k)

    def images(self, camera: str, worlds: Sequence[int]) -> dict[int, np.ndarray]:
        """The trial's own renders of each world's state (:meth:`Workcell.image`)."""
        return {i: self.trial.cell.image(camera, self.data[i]) for i in worlds}


#: a batch of worlds for a trial: :class:`BatchCell` (MuJoCo Warp) or :class:`MujocoWorlds`
WorldsFactory = Callable[[Trial, BatchConfig], Worlds]


@dataclass
class _Job:
    """One world's trial between observe and act."""

    obs: Observation
    log: TrialLog
    world: int
    t_observe: float = 0.0


class BatchTrial:
    """Batches of trials on one object: a :class:`Trial` (the C path's cell, calibration, kit,
    grading and scripts) and a batch of worlds of its model (``worlds``: :class:`BatchCell`, MuJoCo
    Warp, or :class:`MujocoWorlds`). ``observe_many`` places and images up to ``config.worlds``
    objects at once; ``act_many`` grasps and grades them together."""

    def __init__(self, trial: Trial, config: BatchConfig = BatchConfig(), worlds: WorldsFactory = BatchCell) -> None:
        if trial.put_back:
            raise ConfigError("BatchTrial: build its Trial with put_back=False (a batch trial ends at the grade)")
        self.trial = trial
        self.batch = worlds(trial, config)
        self.obj = trial.obj
        self._pending: dict[int, _Job] = {}  # id(observation) -> its trial, in observation order

    def close(self) -> None:
        """Free the trial's renderers."""
        self.trial.close()

    def observe_many(self, rngs: Sequence[np.random.Generator], seeds: Sequence[int | None] | None = None,
                     keep_images: bool = False) -> list[Observation]:
        """Steps 1-2 for each generator (one world each): place, settle, top image, vision."""
        k, nworld = len(rngs), self.batch.nworld
        if k > nworld:
            raise ConfigError(f"observe_many: {k} trials for {nworld} worlds (--worlds)")
        seeds = list(seeds) if seeds is not None else [None] * k
        used = {j.world for j in self._pending.values()}
        while len(used) > nworld - k:  # observations never acted on (a replay's) give way
            used.discard(self._pending.pop(next(iter(self._pending))).world)
        free = [i for i in range(nworld) if i not in used][:k]
        logs = [TrialLog(seed=s, keep_images=keep_images, timed=False) for s in seeds]
        scripts: list[Script[Any] | None] = [None] * nworld
        for i, rng, log in zip(free, rngs, logs, strict=True):
            scripts[i] = self.trial.observe_script(self.batch.plant(i), rng, log)
        t0 = time.perf_counter()
        results = drive(self.batch, scripts)
        t_observe = (time.perf_counter() - t0) / max(k, 1)
        out = []
        for i, log in zip(free, logs, strict=True):
            obs = results[i]
            log.timings["observe"] = t_observe
            self._pending[id(obs)] = _Job(obs, log, i, t_observe)
            out.append(obs)
        return out

    def act_many(self, pairs: Sequence[tuple[Observation, GraspProposal]]) -> list[TrialRecord]:
        """Steps 4-7 of each (observation, proposal) of the last ``observe_many``, together."""
        jobs = []
        for obs, _ in pairs:
            job = self._pending.pop(id(obs), None)
            if job is None or job.obs is not obs:
                raise ConfigError("BatchTrial.act_many: give it observations of its latest observe_many()")
            jobs.append(job)
        scripts: list[Script[Any] | None] = [None] * self.batch.nworld
        for job, (obs, proposal) in zip(jobs, pairs, strict=True):
            scripts[job.world] = self.trial.act_script(self.batch.plant(job.world), obs, proposal, job.log)
        t0 = time.perf_counter()
        times = drive(self.batch, scripts)
        wall = (time.perf_counter() - t0) / max(len(jobs), 1)
        records = []
        for job in jobs:
            job.log.timings["act"] = wall
            records.append(job.log.record(self.obj.name, job.t_observe + wall, float(times[job.world])))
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
                 batch: BatchConfig = BatchConfig(), worlds: WorldsFactory = BatchCell) -> None:
        batch.check()
        if worlds is BatchCell:
            import_warp()  # fail here, before any cell is built
        self.worlds_factory = worlds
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
                      cell_config=self.cell_config, put_back=False)
            self._calib = c.calib
            t = self._trials[object_name] = BatchTrial(c, self.batch_config, self.worlds_factory)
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
