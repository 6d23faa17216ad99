"""The workcell: the MJCF scene composed with one object, its names, reset and cameras.

The scene (``scenes/workcell.xml``) owns every physical constant. :class:`Workcell` compiles it
once per object (a body with a free joint, one mesh geom per convex piece, class ``object``),
resolves every name it needs once into :class:`CellNames`, reads the cell's geometry from the
compiled model into :class:`CellGeometry`, resets from the ``home`` keyframe with the object
placed by hand near the work-area centre, and renders the three cameras:

- ``top``: 768 x 576 8-bit grey (what vision sees), from :meth:`Workcell.render_top`;
- ``side``: 640 x 480 RGB uint8 (black table and backdrop, orange gripper, light object), from
  :meth:`Workcell.render_side`;
- ``overview``: 640 x 480 RGB, for videos.

The trial is written once, as *scripts*: generators that read and set one world's state through a
:class:`Plant` and yield what they need from a driver — :class:`Steps` (physics steps with the
current controls), :class:`Follow` (servo set-points, each held a few steps) or :class:`Image` (a
camera's image of the current state, sent back). :meth:`Workcell.run` is the C driver: one world,
MuJoCo's ``mj_step`` and this cell's renderers. The batch engine
(:mod:`grasp_cell.cell.engines.batch`) drives the same scripts on many worlds at once.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Generator
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol, TypeVar

import mujoco
import numpy as np
import trimesh

from grasp_cell.cell.camera import realism as _realism
from grasp_cell.cell.camera.realism import RealismProfile
from grasp_cell.cell.camera.rendering import CellRenderer
from grasp_cell.cell.camera.scene import SceneRealism
from grasp_cell.cell.objects.solids import ObjectSpec
from grasp_cell.cell.profiles import apply_profile
from grasp_cell.config import WorkcellConfig
from grasp_cell.errors import ConfigError, MeshError, SceneError

#: Names of the cell, looked up in the compiled model (never indices).
ARM_JOINTS = ("shoulder", "elbow", "quill", "wrist")
ARM_ACTUATORS = ("shoulder", "elbow", "quill", "wrist")
FINGER_JOINTS = ("gripper_slide_left", "gripper_slide_right")
GRIP_ACTUATOR = "gripper_grip"
PAD_GEOMS = ("gripper_pad_left", "gripper_pad_right")
FINGER_GEOMS = ("gripper_finger_left", "gripper_finger_right")
PALM_GEOM = "gripper_palm"
GRIPPER_GEOMS = (PALM_GEOM, *FINGER_GEOMS, *PAD_GEOMS)
TCP_SITE = "gripper_tcp"
CAMERAS = ("top", "side", "overview")
#: the headlight's (ambient, diffuse) intensity for frames a person looks at (:meth:`Workcell.render_lit`:
#: the overview of the Gymnasium env's rgb_array); the scene's own is (0.25, 0.45)
VIEWING_HEADLIGHT = (0.55, 0.75)
OBJECT_BODY = "object"
OBJECT_JOINT = "object"
HOME_KEY = "home"


# ---- scripts: the requests a world's script yields, and the state it reads --------------------


@dataclass(frozen=True)
class Steps:
    """A script's request: ``n`` physics steps with the current controls (none when ``n <= 0``)."""

    n: int


@dataclass(frozen=True, eq=False)
class Follow:
    """A script's request: each row of ``rows`` written to the controls ``ctrl`` (a slice), then
    held for ``hold`` physics steps (a servo trajectory: one request, not one per set-point)."""

    rows: np.ndarray
    hold: int
    ctrl: slice


@dataclass(frozen=True)
class Image:
    """A script's request: ``camera``'s image of the current state, as the trial reads it (sent
    back): ``top`` the 8-bit grey image vision reads, ``side`` the RGB frame grading reads, any
    other camera its RGB image."""

    camera: str


Request = Steps | Follow | Image
T = TypeVar("T")
#: a world's script: yields requests, receives an image after an :class:`Image`, returns its result
Script = Generator[Request, Any, T]


class Plant(Protocol):
    """One world's state as a script reads and sets it (arrays are views a script may write)."""

    @property
    def ctrl(self) -> np.ndarray: ...
    @property
    def qpos(self) -> np.ndarray: ...
    @property
    def qvel(self) -> np.ndarray: ...
    @property
    def time(self) -> float: ...

    def set_time(self, t: float) -> None:
        """Set the simulated time [s]."""

    def tool_site(self) -> tuple[np.ndarray, np.ndarray]:
        """The tool site's position (3,) and rotation matrix (9,) as the last step computed them."""

    def pose(self) -> np.ndarray:
        """The tool pose (x, y, z [m], theta [rad]) of the current qpos (kinematics run)."""

    def touches_object(self) -> bool:
        """Whether a gripper geom touches the object in the last step's contacts."""

    def object_lowest_z(self) -> float:
        """The object's lowest vertex [m] in the current state."""

    def reset_keyframe(self) -> None:
        """The ``home`` keyframe: arm, fingers, controls; velocities and time zero."""

    def forward(self) -> None:
        """The derived quantities of the current state (MuJoCo's ``mj_forward``), where the
        driver keeps them between steps."""


def _id(model: mujoco.MjModel, obj: mujoco.mjtObj, name: str) -> int:
    index = mujoco.mj_name2id(model, obj, name)
    if index < 0:
        kind = obj.name.removeprefix("mjOBJ_").lower()
        raise SceneError(f"scene has no {kind} named {name!r}")
    return index


@dataclass(frozen=True)
class CellNames:
    """Ids and addresses of everything the software touches, resolved once by name."""

    arm_qpos: np.ndarray  # (4,) qpos addresses of shoulder, elbow, quill, wrist
    arm_dof: np.ndarray  # (4,) dof addresses
    arm_actuators: np.ndarray  # (4,) actuator ids
    finger_qpos: np.ndarray  # (2,) qpos addresses of the finger slides
    finger_dof: np.ndarray  # (2,)
    grip_actuator: int
    tcp_site: int
    pad_geoms: tuple[int, int]  # left, right
    gripper_geoms: frozenset[int]
    table_geom: int
    cameras: dict[str, int]
    home_key: int
    object_body: int | None  # None when the cell has no object
    object_qpos: int | None  # qpos address of the object's free joint (pos then quat)
    object_dof: int | None
    object_geoms: frozenset[int]

    @classmethod
    def resolve(cls, model: mujoco.MjModel) -> CellNames:
        """Look every name up in ``model``; raises SceneError naming the first missing one."""
        J, A, G = mujoco.mjtObj.mjOBJ_JOINT, mujoco.mjtObj.mjOBJ_ACTUATOR, mujoco.mjtObj.mjOBJ_GEOM
        arm_j = [_id(model, J, n) for n in ARM_JOINTS]
        fin_j = [_id(model, J, n) for n in FINGER_JOINTS]
        has_object = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, OBJECT_BODY) >= 0
        obj_body = _id(model, mujoco.mjtObj.mjOBJ_BODY, OBJECT_BODY) if has_object else None
        obj_joint = _id(model, J, OBJECT_JOINT) if has_object else None
        obj_geoms = (
            frozenset(int(g) for g in np.flatnonzero(model.geom_bodyid == obj_body))
            if has_object
            else frozenset()
        )
        return cls(
            arm_qpos=np.array([model.jnt_qposadr[j] for j in arm_j]),
            arm_dof=np.array([model.jnt_dofadr[j] for j in arm_j]),
            arm_actuators=np.array([_id(model, A, n) for n in ARM_ACTUATORS]),
            finger_qpos=np.array([model.jnt_qposadr[j] for j in fin_j]),
            finger_dof=np.array([model.jnt_dofadr[j] for j in fin_j]),
            grip_actuator=_id(model, A, GRIP_ACTUATOR),
            tcp_site=_id(model, mujoco.mjtObj.mjOBJ_SITE, TCP_SITE),
            pad_geoms=(_id(model, G, PAD_GEOMS[0]), _id(model, G, PAD_GEOMS[1])),
            gripper_geoms=frozenset(_id(model, G, n) for n in GRIPPER_GEOMS),
            table_geom=_id(model, G, "table"),
            cameras={n: _id(model, mujoco.mjtObj.mjOBJ_CAMERA, n) for n in CAMERAS},
            home_key=_id(model, mujoco.mjtObj.mjOBJ_KEY, HOME_KEY),
            object_body=obj_body,
            object_qpos=int(model.jnt_qposadr[obj_joint]) if obj_joint is not None else None,
            object_dof=int(model.jnt_dofadr[obj_joint]) if obj_joint is not None else None,
            object_geoms=obj_geoms,
        )


@dataclass(frozen=True)
class CellGeometry:
    """The cell's dimensions as compiled [m, rad, N]; every value is read from the model by name."""

    table_z: float  # top of the table (0 by convention)
    work_area_center: np.ndarray  # (2,) x, y of the top camera's view centre
    work_area_half_extents: np.ndarray  # (2,) half extents along x and y
    grasp_height: float  # fixed tool-point height for grasping (numeric "grasp_height")
    approach_height: float  # tool-point height above the target (numeric "approach_height")
    present_pose: np.ndarray  # (4,) x, y, z, theta of the presentation pose (site "present")
    home_arm_qpos: np.ndarray  # (4,) shoulder, elbow, quill, wrist at the "home" keyframe
    inner_link: float  # shoulder-to-elbow distance
    outer_link: float  # elbow-to-quill distance
    tcp_z_top: float  # tool-point height with the quill fully up
    tcp_theta_offset: float  # tool yaw with shoulder + elbow + wrist = 0
    arm_ranges: np.ndarray  # (4, 2) joint limits
    gripper_opening: float  # distance between the pad faces when open
    finger_stroke: float  # travel of each finger from open to its closed limit
    pad_half_size: np.ndarray  # (3,) pad box half sizes: across (closing axis), width, height
    finger_half_size: np.ndarray  # (3,) finger plate half sizes, same axes
    grip_force: float  # squeeze per pad when closed (grip actuator force range x tendon coef)
    pad_friction: float  # sliding friction coefficient of the pads (they rule every pad contact: priority)
    gravity: float  # |g| [m/s^2] of the model's options
    tcp_to_pad_bottom: float  # vertical distance from the tool point down to the pads' bottom
    tcp_to_finger_bottom: float
    tcp_to_palm_bottom: float  # from the tool point up to the palm's underside: the tallest graspable object

    @property
    def liftable_mass(self) -> float:
        """The heaviest object [kg] the pads can hold against gravity, however it is grasped:
        two pads, each squeezing ``grip_force`` with friction ``pad_friction`` (Coulomb):
        2 mu F / g. An off-centre grasp holds less (torque); none holds more."""
        return 2.0 * self.pad_friction * self.grip_force / self.gravity

    @classmethod
    def read(cls, model: mujoco.MjModel, names: CellNames) -> CellGeometry:
        """Measure the cell's geometry from the compiled ``model`` (runs kinematics on a scratch data)."""
        data = mujoco.MjData(model)
        mujoco.mj_resetData(model, data)
        data.qpos[names.arm_qpos] = 0.0
        data.qpos[names.finger_qpos] = [model.jnt_range[j][0] for j in _joint_ids(model, FINGER_JOINTS)]
        mujoco.mj_kinematics(model, data)

        def body_xy(name: str) -> np.ndarray:
            return data.xpos[model.body(name).id][:2].copy()

        shoulder, elbow, quill = body_xy("inner_link"), body_xy("outer_link"), body_xy("quill")
        tcp = data.site_xpos[names.tcp_site]
        tcp_xmat = data.site_xmat[names.tcp_site].reshape(3, 3)
        pad_l, pad_r = names.pad_geoms
        pad_half = model.geom_size[pad_l].copy()
        finger_half = model.geom_size[model.geom(FINGER_GEOMS[0]).id].copy()
        closing_axis = tcp_xmat[:, 0]
        gap = float(np.dot(data.geom_xpos[pad_l] - data.geom_xpos[pad_r], closing_axis)) - 2 * pad_half[0]
        finger_ids = _joint_ids(model, FINGER_JOINTS)
        stroke = float(model.jnt_range[finger_ids[0]][1] - model.jnt_range[finger_ids[0]][0])
        grip = model.actuator(GRIP_ACTUATOR)
        tendon = model.tendon(int(grip.trnid[0]))
        coef = float(model.wrap_prm[model.tendon_adr[tendon.id]])  # both fingers share the same coefficient
        finger_geom = model.geom(FINGER_GEOMS[0]).id
        palm = model.geom(PALM_GEOM).id
        present = model.site("present")
        present_yaw = _yaw(data.site_xmat[present.id].reshape(3, 3))
        work = model.site("work_area")
        table = model.geom("table")
        key = model.key(HOME_KEY)
        return cls(
            table_z=float(data.geom_xpos[table.id][2] + model.geom_size[table.id][2]),
            work_area_center=data.site_xpos[work.id][:2].copy(),
            work_area_half_extents=model.site_size[work.id][:2].copy(),
            grasp_height=float(model.numeric("grasp_height").data[0]),
            approach_height=float(model.numeric("approach_height").data[0]),
            present_pose=np.array([*data.site_xpos[present.id], present_yaw]),
            home_arm_qpos=key.qpos[names.arm_qpos].copy(),
            inner_link=float(np.linalg.norm(elbow - shoulder)),
            outer_link=float(np.linalg.norm(quill - elbow)),
            tcp_z_top=float(tcp[2]),
            tcp_theta_offset=_yaw(tcp_xmat),
            arm_ranges=np.array([model.jnt_range[j] for j in _joint_ids(model, ARM_JOINTS)]),
            gripper_opening=gap,
            finger_stroke=stroke,
            pad_half_size=pad_half,
            finger_half_size=finger_half,
            grip_force=float(grip.forcerange[1]) * abs(coef),
            pad_friction=float(min(model.geom_friction[g][0] for g in names.pad_geoms)),
            gravity=float(np.linalg.norm(model.opt.gravity)),
            tcp_to_pad_bottom=float(tcp[2] - (data.geom_xpos[pad_l][2] - pad_half[2])),
            tcp_to_finger_bottom=float(tcp[2] - (data.geom_xpos[finger_geom][2] - finger_half[2])),
            tcp_to_palm_bottom=float(data.geom_xpos[palm][2] - model.geom_size[palm][2] - tcp[2]),
        )


def scaled_mass(obj: ObjectSpec | None, scale: float) -> ObjectSpec | None:
    """``obj`` with its mass times ``scale`` (WorkcellConfig.object_mass_scale), as the cell composes it."""
    return obj if obj is None or scale == 1.0 else dataclasses.replace(obj, mass=obj.mass * scale)


def check_liftable(obj: ObjectSpec | None, geometry: CellGeometry) -> None:
    """Raise ConfigError when ``obj`` is heavier than the gripper can lift at all
    (:attr:`CellGeometry.liftable_mass`), before any motion is spent on it."""
    if obj is None or obj.mass <= geometry.liftable_mass:
        return
    raise ConfigError(
        f"object {obj.name!r}: mass {obj.mass:g} kg is more than the gripper can lift: "
        f"{geometry.liftable_mass:.2f} kg (2 pads x {geometry.grip_force:g} N x friction "
        f"{geometry.pad_friction:g} / g); give a --mass up to that")


def _joint_ids(model: mujoco.MjModel, joint_names: tuple[str, ...]) -> list[int]:
    return [_id(model, mujoco.mjtObj.mjOBJ_JOINT, n) for n in joint_names]


def _yaw(xmat: np.ndarray) -> float:
    """Angle of a frame's x axis in the horizontal plane [rad]."""
    return math.atan2(float(xmat[1, 0]), float(xmat[0, 0]))


def compose(obj: ObjectSpec | None, scene: Path,
            pad_friction: tuple[float, float, float] | None = None,
            grip_force: float | None = None, *, pad_solref: tuple[float, float] | None = None,
            mass_scale: float = 1.0) -> mujoco.MjModel:
    """Compile the scene with ``obj`` added as body/joint ``object`` (class ``object``).

    The object's mass is spread over its convex pieces in proportion to their volumes, so MuJoCo
    computes the inertia of the whole from the pieces' (convex) shapes. ``pad_friction`` replaces
    the pads' (sliding, torsional, rolling) friction in the spec, ``grip_force`` [N per pad] the
    grip actuator's force range (divided by its tendon's coefficient); the files stay untouched.
    """
    try:
        # absolute: from a relative path MuJoCo 4.0.1 looks for the arm's gripper in the wrong folder
        spec = mujoco.MjSpec.from_file(str(Path(scene).absolute()))
    except (ValueError, OSError) as exc:
        raise SceneError(f"{scene}: {exc}") from None
    if pad_friction is not None:
        if len(pad_friction) != 3 or not all(math.isfinite(v) and v >= 0 for v in pad_friction):
            raise SceneError(f"pad_friction {pad_friction}: expected three finite values >= 0")
        for name in PAD_GEOMS:
            spec.geom(name).friction = [float(v) for v in pad_friction]
    if grip_force is not None:
        _set_grip_force(spec, grip_force)
    if pad_solref is not None:
        if len(pad_solref) != 2 or not all(math.isfinite(v) and v > 0 for v in pad_solref):
            raise SceneError(f"pad_solref {pad_solref}: expected a time constant [s] and a damping ratio, both > 0")
        for name in PAD_GEOMS:
            spec.geom(name).solref = [float(v) for v in pad_solref]
    if not (math.isfinite(mass_scale) and mass_scale > 0):
        raise SceneError(f"object_mass_scale {mass_scale}: expected a finite factor > 0")
    scaled = scaled_mass(obj, mass_scale)
    if scaled is not None:
        _add_object(spec, scaled)
    try:
        return spec.compile()
    except ValueError as exc:
        raise SceneError(f"{scene}: cannot compile with object {obj.name if obj else None!r}: {exc}") from None


def _set_grip_force(spec: mujoco.MjSpec, force: float) -> None:
    """Saturate the grip servo at ``force`` [N] per pad (:attr:`CellGeometry.grip_force`)."""
    if not (math.isfinite(force) and force > 0):
        raise SceneError(f"grip_force {force}: expected a finite force > 0 N")
    grip = spec.actuator(GRIP_ACTUATOR)
    coef = abs(float(spec.tendon(grip.target).path[0].coef))  # both fingers share it
    grip.forcerange = [-force / coef, force / coef]


def compile_cell(obj: ObjectSpec | None, config: WorkcellConfig) -> mujoco.MjModel:
    """:func:`compose` with every setting of ``config`` (scene, pad friction, torsion and solref,
    grip force, object mass scale)."""
    return compose(obj, config.scene, config.pad_friction, config.grip_force, pad_solref=config.pad_solref,
                   mass_scale=config.object_mass_scale)


def _add_object(spec: mujoco.MjSpec, obj: ObjectSpec) -> None:

    if not obj.pieces:
        raise MeshError(f"object {obj.name!r}: no convex pieces")
    if not (obj.mass > 0 and math.isfinite(obj.mass)):
        raise MeshError(f"object {obj.name!r}: mass must be a positive number of kg, got {obj.mass!r}")
    volumes = np.array([trimesh.Trimesh(v, f, process=False).convex_hull.volume for v, f in obj.pieces])
    if not np.all(np.isfinite(volumes)) or volumes.sum() <= 0:
        raise MeshError(f"object {obj.name!r}: its pieces enclose no volume")
    default = spec.find_default("object")
    body = spec.worldbody.add_body(name=OBJECT_BODY)
    body.add_freejoint(name=OBJECT_JOINT)
    for i, ((verts, faces), volume) in enumerate(zip(obj.pieces, volumes, strict=True)):
        mesh = spec.add_mesh(
            name=f"object_{i}",
            uservert=np.asarray(verts, dtype=np.float64).ravel().tolist(),
            userface=np.asarray(faces, dtype=np.int32).ravel().tolist(),
            inertia=mujoco.mjtMeshInertia.mjMESH_INERTIA_CONVEX,  # the pieces are convex
        )
        body.add_geom(
            default=default,
            name=f"object_{i}",
            type=mujoco.mjtGeom.mjGEOM_MESH,
            meshname=mesh.name,
            mass=float(obj.mass * volume / volumes.sum()),
            rgba=list(obj.rgba),
        )


class Workcell:
    """The cell with (at most) one object, compiled once; reset between trials, never rebuilt.

    Use as a context manager (or call :meth:`close`) so that the renderers are freed.
    """

    def __init__(self, obj: ObjectSpec | None = None, config: WorkcellConfig = WorkcellConfig(),
                 realism: RealismProfile | None = None) -> None:
        self.config = config
        self.object = obj
        self.model = compile_cell(obj, config)
        self.names = CellNames.resolve(self.model)
        apply_profile(self.model, config.physics, sorted(self.names.object_geoms))
        self.data = mujoco.MjData(self.model)
        self.geometry = CellGeometry.read(self.model, self.names)
        # every path to a trial builds a Workcell
        check_liftable(scaled_mass(obj, config.object_mass_scale), self.geometry)
        self._renderer: CellRenderer | None = None
        #: the realism profile applied to this cell (None: the clean cell, realism never called)
        self.realism = _realism.active(realism)
        self._scene_realism = (None if self.realism is None else
                               SceneRealism(self.realism, self.model, self.names, obj.name if obj else None))
        mujoco.mj_resetDataKeyframe(self.model, self.data, self.names.home_key)
        mujoco.mj_forward(self.model, self.data)
        #: this cell's own state as a script's world (:meth:`run` drives scripts on it)
        self.plant = CellPlant(self, self.data)

    # ---- state ----------------------------------------------------------------------------------
    def reset(self, rng: np.random.Generator) -> None:
        """Home keyframe; the object placed by hand near the work-area centre, then settled
        (:meth:`place_script` on this cell's own state)."""
        self.run(self.place_script(self.plant, rng))

    def place_script(self, w: Plant, rng: np.random.Generator) -> Script[None]:
        """The placement as a script on world ``w``: the home keyframe, the object dropped at a
        seeded pose and stepped (arm at home) until it rests; time starts at zero.

        The position jitter (uniform, +-``config.place_jitter`` in x and y) and the yaw (uniform in
        [0, 2 pi)) are drawn from ``rng``; the object falls ``config.drop_gap`` onto the table.
        """
        if self._scene_realism is not None:  # reads rng's state, draws nothing from it
            self._scene_realism.begin_trial(rng)
        w.reset_keyframe()
        if self.names.object_qpos is not None:
            jitter = rng.uniform(-self.config.place_jitter, self.config.place_jitter, size=2)
            yaw = rng.uniform(0.0, 2.0 * math.pi)
            x, y = self.geometry.work_area_center + jitter
            yield from self.drop_script(w, float(x), float(y), yaw)
        w.set_time(0.0)
        w.forward()

    def place_object(self, x: float, y: float, yaw: float, settle: bool = True) -> None:
        """Put the object (in its resting pose) with its frame origin at (x, y) [m] and ``yaw``
        [rad] about the vertical, just above the table; optionally step until it rests."""
        self.run(self.drop_script(self.plant, x, y, yaw, settle))

    def drop_script(self, w: Plant, x: float, y: float, yaw: float, settle: bool = True) -> Script[None]:
        """:meth:`place_object` as a script on world ``w``."""
        a, dof = self.names.object_qpos, self.names.object_dof
        if a is None or dof is None:
            raise SceneError("this cell has no object")
        w.qpos[a : a + 3] = [x, y, self.geometry.table_z + self.config.drop_gap]
        w.qpos[a + 3 : a + 7] = [math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]
        w.qvel[dof : dof + 6] = 0.0
        if settle:
            cfg, dt = self.config, self.model.opt.timestep
            chunk = max(1, round(cfg.settle_hold_s / dt))
            for _ in range(max(1, math.ceil(cfg.settle_max_s / (chunk * dt)))):
                yield Steps(chunk)
                v = np.asarray(w.qvel[dof : dof + 6], dtype=float)
                if np.linalg.norm(v[:3]) < cfg.settle_speed and np.linalg.norm(v[3:]) < cfg.settle_spin:
                    break
        w.forward()

    def run(self, script: Script[T]) -> T:
        """The C driver: serve ``script``'s requests on this cell's own state (``mj_step``, this
        cell's renderers) and return its result."""
        m, d, step = self.model, self.data, mujoco.mj_step
        send, value = script.send, None
        while True:
            try:
                req = send(value)
            except StopIteration as stop:
                return stop.value
            value = None
            if type(req) is Follow:
                view, hold = d.ctrl[req.ctrl], req.hold
                for row in req.rows:
                    view[:] = row
                    step(m, d, hold)
            elif type(req) is Steps:
                if req.n > 0:
                    step(m, d, req.n)
            elif type(req) is Image:
                value = self.image(req.camera)
            else:
                raise TypeError(f"a script yielded {req!r}")

    def image(self, camera: str, data: mujoco.MjData | None = None) -> np.ndarray:
        """``camera``'s image as a script's :class:`Image` request gets it: :meth:`render_top` for
        ``top``, :meth:`render_side` for ``side``, else :meth:`render` (of ``data``, default
        this cell's own)."""
        if camera == "top":
            return self.render_top(data)
        if camera == "side":
            return self.render_side(data)
        return self.render(camera, data=data)

    def step(self, nstep: int = 1) -> None:
        """Advance the physics ``nstep`` steps with the current controls."""
        mujoco.mj_step(self.model, self.data, nstep)

    def object_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """The object's body position (3,) [m] and quaternion (4,) (w, x, y, z), from qpos."""
        a = self.names.object_qpos
        if a is None:
            raise SceneError("this cell has no object")
        return self.data.qpos[a : a + 3].copy(), self.data.qpos[a + 3 : a + 7].copy()

    def object_lowest_z(self, data: mujoco.MjData | None = None) -> float:
        """Height [m] of the object's lowest vertex in the current state (of ``data``, default
        this cell's own)."""
        if not self.names.object_geoms:
            raise SceneError("this cell has no object")
        m, d = self.model, self.data if data is None else data
        mujoco.mj_kinematics(m, d)  # geom poses of the current qpos (mj_step leaves pre-step ones)
        lows = []
        for g in self.names.object_geoms:
            mesh = m.mesh(int(m.geom_dataid[g]))
            verts = m.mesh_vert[mesh.vertadr[0] : mesh.vertadr[0] + mesh.vertnum[0]]
            lows.append((verts @ d.geom_xmat[g].reshape(3, 3).T + d.geom_xpos[g])[:, 2].min())
        return float(min(lows))

    def pad_forces(self) -> np.ndarray:
        """Contact normal force [N] on the left and right pad from the object, summed over contacts."""
        m, d, n = self.model, self.data, self.names
        out = np.zeros(2)
        f6 = np.zeros(6)
        for i in range(d.ncon):
            c = d.contact[i]
            g1, g2 = int(c.geom1), int(c.geom2)
            for side, pad in enumerate(n.pad_geoms):
                if (g1 == pad and g2 in n.object_geoms) or (g2 == pad and g1 in n.object_geoms):
                    mujoco.mj_contactForce(m, d, i, f6)
                    out[side] += f6[0]
        return out

    def gripper_touches_object(self, data: mujoco.MjData | None = None) -> bool:
        """Whether any gripper geom (pads, fingers, palm) is in contact with the object (in the
        last step's contacts of ``data``, default this cell's own)."""
        n, d = self.names, self.data if data is None else data
        for i in range(d.ncon):
            c = d.contact[i]
            g1, g2 = int(c.geom1), int(c.geom2)
            if (g1 in n.gripper_geoms and g2 in n.object_geoms) or (g2 in n.gripper_geoms and g1 in n.object_geoms):
                return True
        return False

    # ---- rendering ------------------------------------------------------------------------------
    def render_lit(self, camera: str = "overview", headlight: tuple[float, float] = VIEWING_HEADLIGHT) -> np.ndarray:
        """:meth:`render` for a person to look at: the headlight's (ambient, diffuse) raised for
        this frame only. The cell is lit for its cameras (a black table, dark arm: the top
        camera's silhouette and the side camera's grading depend on it), which leaves a view
        of the whole cell too dark to see the grasp; the model's headlight is put back after, so
        no other image changes."""
        light = self.model.vis.headlight
        saved = (light.ambient.copy(), light.diffuse.copy())
        light.ambient[:], light.diffuse[:] = headlight[0], headlight[1]
        try:
            return self.render(camera)
        finally:
            light.ambient[:], light.diffuse[:] = saved

    def render(self, camera: str, grey: bool = False, data: mujoco.MjData | None = None) -> np.ndarray:
        """RGB uint8 (H, W, 3) image of a named camera at its MJCF resolution (row 0 at the top);
        ``grey``: its 8-bit grey (H, W) instead (OpenCV's RGB-to-grey of the same bytes).
        ``data``: the state to show (default this cell's own)."""
        if camera not in self.names.cameras:
            raise SceneError(f"no camera named {camera!r}; cameras are {', '.join(CAMERAS)}")
        if self._renderer is None:
            # one GL context per thread, shared by every cell (grasp_cell.cell.camera.rendering)
            self._renderer = CellRenderer(self.model)
        width, height = self.model.cam_resolution[self.names.cameras[camera]]
        d = self.data if data is None else data
        # kinematics of the current state (cheap), so the image shows exactly qpos.
        mujoco.mj_kinematics(self.model, d)
        mujoco.mj_camlight(self.model, d)
        return self._renderer.render(d, self.names.cameras[camera], int(width), int(height), grey)

    def render_top(self, data: mujoco.MjData | None = None) -> np.ndarray:
        """The top camera's 8-bit grey image, (576, 768) uint8: what vision sees (through the
        realism profile's lens and sensor, if any); of ``data`` (default this cell's own)."""
        grey = self.render("top", grey=True, data=data)
        return grey if self._scene_realism is None else self._scene_realism.frame("top", grey)

    def render_side(self, data: mujoco.MjData | None = None) -> np.ndarray:
        """The side camera's RGB image, (480, 640, 3) uint8, of ``data`` (default this cell's own).

        Colours (for grading): table and backdrop black (~8/255), gripper orange (R high, B low),
        arm dark blue-grey, objects light (their ObjectSpec rgba); through the realism profile's
        sensor, if any.
        """
        rgb = self.render("side", data=data)
        return rgb if self._scene_realism is None else self._scene_realism.frame("side", rgb)

    def close(self) -> None:
        """Free the cell's render context (idempotent)."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def __enter__(self) -> Workcell:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class CellPlant:
    """A :class:`Plant` over an MjData of a :class:`Workcell`'s model: its arrays are the MjData's
    own, its kinematics MuJoCo's (the C driver's world, :meth:`Workcell.run`)."""

    def __init__(self, cell: Workcell, data: mujoco.MjData) -> None:
        self.cell, self.data = cell, data
        self._site = cell.names.tcp_site

    @property
    def ctrl(self) -> np.ndarray:
        return self.data.ctrl

    @property
    def qpos(self) -> np.ndarray:
        return self.data.qpos

    @property
    def qvel(self) -> np.ndarray:
        return self.data.qvel

    @property
    def time(self) -> float:
        return float(self.data.time)

    def set_time(self, t: float) -> None:
        """Set the simulated time [s]."""
        self.data.time = t

    def tool_site(self) -> tuple[np.ndarray, np.ndarray]:
        """The tool site's position and rotation of the last step."""
        return self.data.site_xpos[self._site], self.data.site_xmat[self._site]

    def pose(self) -> np.ndarray:
        """The tool pose of the current qpos (``mj_kinematics``)."""
        mujoco.mj_kinematics(self.cell.model, self.data)
        xpos, xmat = self.tool_site()
        return np.array([*xpos, math.atan2(xmat[3], xmat[0])])

    def touches_object(self) -> bool:
        """Whether a gripper geom touches the object (the last step's contacts)."""
        return self.cell.gripper_touches_object(self.data)

    def object_lowest_z(self) -> float:
        """The object's lowest vertex [m] in the current state."""
        return self.cell.object_lowest_z(self.data)

    def reset_keyframe(self) -> None:
        """The ``home`` keyframe (``mj_resetDataKeyframe``)."""
        mujoco.mj_resetDataKeyframe(self.cell.model, self.data, self.cell.names.home_key)

    def forward(self) -> None:
        """``mj_forward`` of the current state."""
        mujoco.mj_forward(self.cell.model, self.data)
