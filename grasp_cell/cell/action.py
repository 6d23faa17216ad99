"""The action subsystem: the AdeptOne's serial-line commands ``move``, ``open``, ``close``
(paper, section 3.4) on the simulated SCARA, and the paper's motions built from them.

Kinematics are closed form (:class:`ScaraKinematics`, constants read from the compiled model).
A move follows a minimum-jerk joint trajectory fed to the position servos with velocity
feed-forward, precomputed in numpy and served as one :class:`~grasp_cell.cell.workcell.Follow`
request; the tolerance is checked every few steps once the trajectory has ended.

Every motion is written once, as a script on a :class:`~grasp_cell.cell.workcell.Plant`
(:meth:`Arm.move_script`, :meth:`Arm.grip_script`): :class:`Arm`'s commands run them on the cell's
own state with the C driver; the batch engine runs the same scripts on many worlds.
"""

from __future__ import annotations

import enum
import math
import time
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from grasp_cell.cell.workcell import CellGeometry, Follow, Plant, Script, Steps, Workcell
from grasp_cell.config import ActionConfig
from grasp_cell.errors import ConfigError, SceneError, UnreachableError

_JOINT_LABELS = ("shoulder", "elbow", "quill", "wrist")


def wrap_angle(a: float) -> float:
    """``a`` wrapped into (-pi, pi] [rad]."""
    return math.pi - (math.pi - a) % (2.0 * math.pi)


class MoveResult(NamedTuple):
    """Outcome of one move; ``pose`` is the measured tool pose (x, y, z [m], theta [rad])."""

    reached: bool
    pose: tuple[float, float, float, float]
    error_mm: float
    error_deg: float
    sim_s: float
    wall_s: float

    def as_dict(self) -> dict[str, object]:
        """JSON-ready dict with the CLI's keys."""
        return {
            "reached": self.reached,
            "pose": list(self.pose),
            "error_mm": self.error_mm,
            "error_deg": self.error_deg,
            "sim_s": self.sim_s,
            "wall_s": self.wall_s,
        }


class GripperState(enum.Enum):
    """The observable state of the two-state gripper."""

    OPEN = "open"
    CLOSED_ON_OBJECT = "closed_on_object"
    CLOSED_EMPTY = "closed_empty"


@dataclass(frozen=True)
class ScaraKinematics:
    """Closed-form kinematics of the SCARA: joints (shoulder, elbow [rad], quill [m, down],
    wrist [rad]) <-> tool pose (x, y, z [m], theta [rad])."""

    inner_link: float
    outer_link: float
    tcp_z_top: float
    theta_offset: float
    ranges: np.ndarray  # (4, 2)
    elbow: int = 1  # sign of the elbow angle, always the same

    @classmethod
    def from_geometry(cls, g: CellGeometry, elbow: int = 1) -> ScaraKinematics:
        """Kinematics of the compiled cell."""
        if elbow not in (1, -1):
            raise ConfigError(f"ActionConfig.elbow must be +1 or -1, got {elbow!r}")
        return cls(g.inner_link, g.outer_link, g.tcp_z_top, g.tcp_theta_offset, g.arm_ranges, elbow)

    def fk(self, q: np.ndarray) -> np.ndarray:
        """Tool pose (4,) of joint vector ``q`` (4,)."""
        q1, q2, q3, q4 = (float(v) for v in q)
        return np.array(
            [
                self.inner_link * math.cos(q1) + self.outer_link * math.cos(q1 + q2),
                self.inner_link * math.sin(q1) + self.outer_link * math.sin(q1 + q2),
                self.tcp_z_top - q3,
                wrap_angle(q1 + q2 + q4 + self.theta_offset),
            ]
        )

    def ik(self, x: float, y: float, z: float, theta: float, wrist_near: float | None = None) -> np.ndarray:
        """Joint vector (4,) reaching the tool pose; raises UnreachableError outside the workspace
        or the joint limits. The wrist angle is taken in (-pi, pi] (always inside its +-277 deg),
        or, given ``wrist_near``, as the equivalent angle within the limits nearest to it (so a
        move never spins the wrist more than half a turn)."""
        if not all(math.isfinite(v) for v in (x, y, z, theta)):
            raise UnreachableError(f"pose (x, y, z, theta) = ({x}, {y}, {z}, {theta}) must be finite numbers")
        l1, l2 = self.inner_link, self.outer_link
        r2 = x * x + y * y
        c2 = (r2 - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)
        if not -1.0 <= c2 <= 1.0:
            raise UnreachableError(
                f"pose ({x:.4f}, {y:.4f}) m is {math.sqrt(r2):.4f} m from the base axis; the arm reaches "
                f"{abs(l1 - l2):.3f}..{l1 + l2:.3f} m"
            )
        q2 = self.elbow * math.acos(c2)
        q1 = wrap_angle(math.atan2(y, x) - math.atan2(l2 * math.sin(q2), l1 + l2 * math.cos(q2)))
        q3 = self.tcp_z_top - z
        q4 = wrap_angle(theta - self.theta_offset - q1 - q2)
        if wrist_near is not None:
            lo, hi = self.ranges[3]
            turns = np.arange(-2, 3) * 2.0 * math.pi + q4
            turns = turns[(turns >= lo) & (turns <= hi)]
            q4 = float(turns[np.argmin(np.abs(turns - wrist_near))])
        q = np.array([q1, q2, q3, q4])
        eps = 1e-9
        for i, label in enumerate(_JOINT_LABELS):
            lo, hi = self.ranges[i]
            if not lo - eps <= q[i] <= hi + eps:
                unit = "m" if label == "quill" else "rad"
                what = f"z = {z:.4f} m" if label == "quill" else f"pose ({x:.4f}, {y:.4f}, theta {theta:.3f})"
                raise UnreachableError(
                    f"{what} needs {label} = {q[i]:.4f} {unit}, outside its limits [{lo:.4f}, {hi:.4f}] {unit}"
                )
        return np.clip(q, self.ranges[:, 0], self.ranges[:, 1])


class Arm:
    """The robot's command interface on a :class:`Workcell`: move / open / close and the paper's
    composable motions (approach, descend, close, lift, present, put_back, retreat)."""

    def __init__(self, cell: Workcell, config: ActionConfig = ActionConfig()) -> None:
        self.cell = cell
        self.config = config
        self.kin = ScaraKinematics.from_geometry(cell.geometry, config.elbow)
        m, n = cell.model, cell.names
        act = n.arm_actuators
        if not np.array_equal(act, np.arange(act[0], act[0] + 4)):
            raise SceneError("the arm actuators shoulder..wrist must be consecutive")  # one ctrl slice
        self._ctrl = slice(int(act[0]), int(act[0]) + 4)
        # position servo: force = kp (ctrl - q) - kv qdot; feeding ctrl = q_d + (kv/kp) qdot_d
        # removes the velocity lag of the servo.
        kp = m.actuator_gainprm[act, 0]
        kv = -m.actuator_biasprm[act, 2]
        self._lead = kv / kp
        self._ctrl_lo, self._ctrl_hi = m.actuator_ctrlrange[act, 0], m.actuator_ctrlrange[act, 1]
        self._target: np.ndarray | None = None  # last commanded pose (x, y, z, theta)

    # ---- measurement ----------------------------------------------------------------------------
    def joints(self) -> np.ndarray:
        """Current arm joint positions (4,)."""
        return self.cell.data.qpos[self.cell.names.arm_qpos].copy()

    def pose(self) -> np.ndarray:
        """Measured tool pose (x, y, z, theta) from the ``gripper_tcp`` site (runs kinematics)."""
        return self.cell.plant.pose()

    @staticmethod
    def _errors(pose: np.ndarray, target: np.ndarray) -> tuple[float, float]:
        return float(np.linalg.norm(pose[:3] - target[:3])), abs(wrap_angle(float(pose[3] - target[3])))

    # ---- move -----------------------------------------------------------------------------------
    def move(self, x: float, y: float, z: float, theta: float) -> MoveResult:
        """Move the tool point to (x, y, z) [m] with the grasping line at ``theta`` [rad].

        Refuses (UnreachableError, before moving) a pose outside the workspace or joint limits.
        Done when within ``config.position_tolerance`` and ``config.angle_tolerance``; reports
        ``reached=False`` if the servos do not settle within ``config.settle_timeout``.
        """
        result = self.cell.run(self.move_script(self.cell.plant, x, y, z, theta))
        self._target = np.array([x, y, z, theta], dtype=float)
        return result

    def move_joints(self, q_goal: np.ndarray) -> MoveResult:
        """Joint-space move to ``q_goal`` (4,) (e.g. home); its target pose is fk(q_goal)."""
        q_goal = np.asarray(q_goal, dtype=float)
        result = self.cell.run(self.joints_script(self.cell.plant, q_goal))
        self._target = self.kin.fk(q_goal)
        return result

    def trajectory(self, q0: np.ndarray, q_goal: np.ndarray, carrying: bool) -> np.ndarray:
        """The servo set-points (n, 4) of a move from ``q0`` to ``q_goal``, each held for
        ``config.servo_substeps`` steps (slower by ``carry_speed_scale`` while ``carrying``)."""
        cfg, dt = self.config, self.cell.model.opt.timestep
        dq = q_goal - q0
        # minimum-jerk duration: peak speed 1.875 * |dq| / T must stay under max_speed.
        speed = np.asarray(cfg.max_speed)
        if carrying:
            speed = speed * cfg.carry_speed_scale
        duration = max(cfg.min_duration, float(np.max(1.875 * np.abs(dq) / speed)))
        sub = max(1, cfg.servo_substeps)
        nset = max(1, math.ceil(duration / (sub * dt)))
        # each set-point is held for `sub` steps: sample the profile at the middle of its hold.
        s = (np.arange(nset) + 0.5) / nset
        pos = s**3 * (10.0 - 15.0 * s + 6.0 * s**2)
        vel = s**2 * (30.0 - 60.0 * s + 30.0 * s**2) / (nset * sub * dt)
        ctrl = q0 + np.outer(pos, dq) + np.outer(vel, dq * self._lead)
        np.clip(ctrl, self._ctrl_lo, self._ctrl_hi, out=ctrl)
        return ctrl

    # ---- the scripts (one world each; any driver) ------------------------------------------------
    def move_script(self, w: Plant, x: float, y: float, z: float, theta: float) -> Script[MoveResult]:
        """:meth:`move` as a script on world ``w`` (the IK refusal is raised when it starts)."""
        q_goal = self.kin.ik(x, y, z, theta, wrist_near=float(w.qpos[self.cell.names.arm_qpos[3]]))
        return (yield from self._run(w, q_goal, np.array([x, y, z, theta], dtype=float)))

    def joints_script(self, w: Plant, q_goal: np.ndarray) -> Script[MoveResult]:
        """:meth:`move_joints` as a script on world ``w``."""
        q_goal = np.asarray(q_goal, dtype=float)
        return (yield from self._run(w, q_goal, self.kin.fk(q_goal)))

    def _run(self, w: Plant, q_goal: np.ndarray, target: np.ndarray) -> Script[MoveResult]:
        cfg, dt = self.config, self.cell.model.opt.timestep
        wall0, sim0 = time.perf_counter(), w.time
        q0 = np.asarray(w.qpos[self.cell.names.arm_qpos], dtype=float)
        carrying = self.state_of(w) is GripperState.CLOSED_ON_OBJECT
        yield Follow(self.trajectory(q0, q_goal, carrying), max(1, cfg.servo_substeps), self._ctrl)
        w.ctrl[self._ctrl] = q_goal
        pos_tol, ang_tol, k = cfg.position_tolerance, cfg.angle_tolerance, cfg.check_every
        reached = False
        tx, ty, tz, tt = (float(v) for v in target)
        for _ in range(max(1, math.ceil(cfg.settle_timeout / (k * dt)))):
            # cheap check on the kinematics of the last step (plain floats: no numpy temporaries)
            (px, py, pz), xmat = w.tool_site()
            e_pos = math.sqrt((px - tx) ** 2 + (py - ty) ** 2 + (pz - tz) ** 2)
            e_ang = abs(wrap_angle(math.atan2(xmat[3], xmat[0]) - tt))
            if e_pos <= pos_tol and e_ang <= ang_tol:
                e_pos, e_ang = self._errors(w.pose(), target)
                if e_pos <= pos_tol and e_ang <= ang_tol:
                    reached = True
                    break
            yield Steps(k)
        pose = w.pose()
        e_pos, e_ang = self._errors(pose, target)
        return MoveResult(
            reached=reached,
            pose=tuple(float(v) for v in pose),  # type: ignore[arg-type]
            error_mm=e_pos * 1e3,
            error_deg=math.degrees(e_ang),
            sim_s=float(w.time - sim0),
            wall_s=time.perf_counter() - wall0,
        )

    def grip_script(self, w: Plant, close: bool) -> Script[GripperState]:
        """:meth:`open` / :meth:`close` as a script on world ``w``: the state once the fingers stop."""
        m, cfg, n = self.cell.model, self.config, self.cell.names
        w.ctrl[n.grip_actuator] = float(m.actuator_ctrlrange[n.grip_actuator, 1 if close else 0])
        k = cfg.check_every
        yield Steps(max(1, round(cfg.min_gripper_s / m.opt.timestep)))
        for _ in range(max(1, math.ceil(cfg.gripper_timeout / (k * m.opt.timestep)))):
            if np.max(np.abs(w.qvel[n.finger_dof])) < cfg.gripper_still_speed:
                break
            yield Steps(k)
        return self.state_of(w)

    def state_of(self, w: Plant) -> GripperState:
        """World ``w``'s gripper: open (commanded open), closed on an object (a gripper geom
        touches it), or closed empty."""
        n = self.cell.names
        if w.ctrl[n.grip_actuator] <= self.cell.model.actuator_ctrlrange[n.grip_actuator, 0]:
            return GripperState.OPEN
        return GripperState.CLOSED_ON_OBJECT if w.touches_object() else GripperState.CLOSED_EMPTY

    # ---- gripper --------------------------------------------------------------------------------
    def open(self) -> GripperState:
        """Open the fingers to the fixed opening; returns the state once they stop."""
        return self.cell.run(self.grip_script(self.cell.plant, close=False))

    def close(self) -> GripperState:
        """Close the fingers with the fixed force; returns the state once they stop."""
        return self.cell.run(self.grip_script(self.cell.plant, close=True))

    def gripper_state(self) -> GripperState:
        """open (commanded open), closed on an object (a gripper geom touches it), or closed empty."""
        return self.state_of(self.cell.plant)

    def finger_gap(self) -> float:
        """Current distance between the pad faces [m]."""
        g, d = self.cell.geometry, self.cell.data
        return float(g.gripper_opening - np.sum(d.qpos[self.cell.names.finger_qpos]))

    # ---- the paper's motions --------------------------------------------------------------------
    def _current_target(self) -> np.ndarray:
        return self._target if self._target is not None else self.pose()

    def approach(self, x: float, y: float, theta: float) -> MoveResult:
        """Above the target: (x, y, approach height, theta)."""
        return self.move(x, y, self.cell.geometry.approach_height, theta)

    def descend(self) -> MoveResult:
        """Straight down to the fixed grasping height at the last commanded (x, y, theta)."""
        x, y, _, theta = self._current_target()
        return self.move(x, y, self.cell.geometry.grasp_height, theta)

    def lift(self) -> MoveResult:
        """Straight up to the approach height at the last commanded (x, y, theta)."""
        x, y, _, theta = self._current_target()
        return self.move(x, y, self.cell.geometry.approach_height, theta)

    def present(self) -> MoveResult:
        """Carry the tool to the presentation pose in front of the side camera (site ``present``)."""
        x, y, z, theta = self.cell.geometry.present_pose
        return self.move(x, y, z, theta)

    def put_back(self, x: float, y: float, theta: float) -> list[MoveResult]:
        """Return the object where it was taken: approach, lower to the grasping height, open,
        and rise to the approach height. Returns the three moves' results."""
        results = [self.approach(x, y, theta), self.descend()]
        self.open()
        results.append(self.lift())
        return results

    def retreat(self) -> MoveResult:
        """Back to the home joints (keyframe ``home``), out of the top camera's view."""
        return self.move_joints(self.cell.geometry.home_arm_qpos)
