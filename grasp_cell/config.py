"""The software's typed parameters: one frozen section per subsystem.

Three other places hold what is not a software parameter, each once: the cell's physical
constants are the MJCF's (below); a camera realism profile, with each parameter's unit and
physical bounds, is :class:`grasp_cell.cell.camera.realism.RealismProfile`; and what decides one run's
results (these sections among them) is :class:`grasp_cell.experiments.spec.RunSpec`.

Frozen dataclasses, SI units inside (m, kg, rad, s, N); the paper's
degrees, millimetres and percentages appear only where tables are written. Physical constants of
the cell itself (masses, friction, solref, camera poses, gripper force) are owned by the MJCF in
``scenes/`` and ``assets/``; the sections here hold the software's parameters and, where Python
needs a physical value, they say which MJCF element it is read from at run time.

Change a value with :func:`dataclasses.replace` on a section, e.g.
``replace(VisionConfig(), threshold=80)``. How the measured values were chosen:
``docs/parameters.md``; the cell's physical constants: ``assets/README.md``.

Why one file rather than each section beside its owner: it is the one place a researcher reads
every parameter of a run with its unit (``run.json`` records them as written here); it imports
only the error types and the registry from the package, so it sits in the bottom layer
(docs/architecture.md) and every layer can combine sections (an experiment's run holds the
learning, trial and cell sections) without an import against the layer order; and the sections
that several packages read (``StudyConfig``: the study, the designed policy's knowledge, the
report; ``LearningConfig``: the learner, the runner, the sweep, the designed policy) would
otherwise need a home of their own.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from pathlib import Path

from grasp_cell.errors import ConfigError
from grasp_cell.registry import Registry

#: Repository root when run from a checkout, else the installed package's parent.
PACKAGE_DIR = Path(__file__).resolve().parent
ROOT_DIR = PACKAGE_DIR.parent
SCENES_DIR = PACKAGE_DIR / "data" / "scenes" if (PACKAGE_DIR / "data").exists() else ROOT_DIR / "scenes"
ASSETS_DIR = PACKAGE_DIR / "data" / "assets" if (PACKAGE_DIR / "data").exists() else ROOT_DIR / "assets"
#: the object sets that ship with the package (objects/ at the root; grasp_cell/data/objects installed)
OBJECTS_DIR = PACKAGE_DIR / "data" / "objects" if (PACKAGE_DIR / "data").exists() else ROOT_DIR / "objects"

# ---- section: workcell / action -----------------------------------------------------------------
# Physical constants (link lengths, camera poses, grasp/approach heights, presentation pose, home,
# gripper opening, pad sizes, grip force) are read from the compiled MJCF by name: see
# grasp_cell.cell.workcell.CellGeometry. The values below are the software's own parameters.


#: video files a trial can write (imageio-ffmpeg picks the container from the suffix)
VIDEO_SUFFIXES = (".mp4", ".mkv", ".mov", ".avi")


# ---- section: physics profiles -------------------------------------------------------------------

@dataclass(frozen=True)
class PhysicsProfile:
    """Solver settings to put on a compiled cell; None keeps the MJCF's value."""

    name: str
    timestep: float | None = None  #: s
    integrator: str | None = None  #: euler, rk4, implicit, implicitfast
    solver: str | None = None  #: pgs, cg, newton
    iterations: int | None = None  #: constraint solver iterations (MJCF: 100)
    ls_iterations: int | None = None  #: line-search iterations (MJCF: 50)
    tolerance: float | None = None  #: solver's early-exit tolerance (MJCF: 1e-8)
    noslip_iterations: int | None = None  #: noslip post-solver iterations (MJCF: 0, off)
    object_margin: float | None = None  #: m, contact margin of the object's geoms (MJCF: 0)

    def describe(self) -> str:
        """The settings that differ from the MJCF, as ``key=value`` (``MJCF as written`` if none)."""
        parts = [f"{f.name}={getattr(self, f.name)}" for f in fields(self)
                 if f.name != "name" and getattr(self, f.name) is not None]
        return ", ".join(parts) or "MJCF as written"


#: The named profiles (grasp_cell.cell.profiles applies them). No faster setting met the bar for a
#: named profile (>= 99 % outcome agreement, p95 grade difference <= 2): README's accuracy/speed
#: table (scripts/bench_physics.py).
PHYSICS_PROFILES: Registry[PhysicsProfile] = Registry("physics profile", {
    "default": PhysicsProfile("default"),
}, hint=" or give a PhysicsProfile")


# ---- section: the warp engine ----------------------------------------------------------------------

#: the physics engines ``--engine`` accepts
ENGINES: Registry[str] = Registry("--engine", {
    "mujoco": "MuJoCo's C library, one world per call",
    "warp": "MuJoCo Warp, --worlds units in lock-step per call (pip install -e \".[warp]\")",
})
#: where a batch world's images come from
RENDERERS: Registry[str] = Registry("renderer", {
    "warp": "Warp's batch ray tracer",
    "mujoco": "MuJoCo's OpenGL renderer",
})


@dataclass(frozen=True)
class BatchConfig:
    """The warp engine: how many worlds per call, on which Warp device, with which renderer."""

    worlds: int = 8  #: worlds per call (a batch of fewer trials leaves the rest idle)
    device: str = "cpu"  #: Warp device: "cpu" (single-threaded, development) or "cuda[:i]"
    renderer: str = "warp"  #: RENDERERS: Warp's batch ray tracer, or MuJoCo's OpenGL renderer
    #: contacts per world to allocate (MuJoCo Warp's arrays are fixed size); the cell makes
    #: ~10-40 (pads on the object's hull pieces, object on the table)
    nconmax: int = 96
    njmax: int = 400  #: constraint rows per world (contacts x cone dimensions, limits, equality)
    #: the solver's tolerance; None: MuJoCo Warp's, the model's 1e-8 raised to 1e-6 for float32
    #: (``put_model``): a lower one only makes the float32 Newton solver run more iterations
    solver_tolerance: float | None = None

    def check(self) -> None:
        """Raise ConfigError on a bad field."""
        if self.worlds < 1:
            raise ConfigError(f"--worlds {self.worlds}: must be >= 1")
        RENDERERS[self.renderer]  # an unknown one lists the valid ones
        if not (self.device == "cpu" or self.device.startswith("cuda")):
            raise ConfigError(f"--device {self.device!r}: choose cpu or cuda")


@dataclass(frozen=True)
class WorkcellConfig:
    """How the cell is loaded and how an object is placed by hand before a trial."""

    scene: Path = SCENES_DIR / "workcell.xml"
    #: half-width [m] of the uniform position jitter around the work-area centre.
    place_jitter: float = 0.02
    #: the object is dropped from this gap [m] above the table, then left to settle.
    drop_gap: float = 0.0005
    #: settled when the object's linear speed is below this [m/s] ...
    settle_speed: float = 1e-3
    #: ... and its angular speed below this [rad/s] ...
    settle_spin: float = 1e-2
    #: ... for this long [s]; the settling is cut off after settle_max_s.
    settle_hold_s: float = 0.02
    settle_max_s: float = 1.0
    #: the pads' friction (sliding, torsional [m], rolling [m]) set on the compiled model through
    #: MjSpec; None keeps assets/gripper.xml's (what the cell was calibrated with)
    pad_friction: tuple[float, float, float] | None = None
    #: squeeze per pad [N] when closed, set on the grip actuator's force range through MjSpec;
    #: None keeps assets/gripper.xml's (10 N). The servo saturates (an exact force whatever the
    #: object's width) up to kp x its smallest overshoot: 2000 x 0.032 = 64 N.
    grip_force: float | None = None
    #: the pads' contact solref (time constant [s], damping ratio) set on the compiled model through
    #: MjSpec: a longer time constant is a softer pad. None keeps assets/gripper.xml's (0.004, 1):
    #: 2 x the timestep, the stiffest MuJoCo accepts.
    pad_solref: tuple[float, float] | None = None
    #: every object's mass is multiplied by this when it is composed into the cell (the sensitivity
    #: study's object mass scale); 1 keeps the masses the objects' files and catalogue give
    object_mass_scale: float = 1.0
    #: the solver settings: a profile name of grasp_cell.cell.profiles.PHYSICS_PROFILES or a
    #: PhysicsProfile; "default" is the MJCF as written (every recorded grade was made with it)
    physics: str | PhysicsProfile = "default"


@dataclass(frozen=True)
class ActionConfig:
    """The action subsystem's motion parameters (paper, section 3.4)."""

    #: a move is done within this distance [m] and angle [rad] of its target.
    position_tolerance: float = 1e-3
    angle_tolerance: float = math.radians(0.5)
    #: peak joint speeds of the minimum-jerk trajectory: shoulder, elbow [rad/s], quill [m/s],
    #: wrist [rad/s]. A minimum-jerk profile peaks at 1.875 x the mean speed, so a 120 deg
    #: shoulder swing takes ~0.5 s.
    max_speed: tuple[float, float, float, float] = (8.0, 10.0, 1.0, 12.0)
    #: speed factor while the gripper holds an object (payload-dependent speed, as industrial
    #: controllers do): halves the soft-friction creep of the object in the pads.
    carry_speed_scale: float = 0.5
    #: shortest trajectory [s] (fast servos; keeps short hops smooth).
    min_duration: float = 0.12
    #: after the trajectory, how long [s] the servos may take to settle before the move fails.
    settle_timeout: float = 0.5
    #: tolerance is checked every this many physics steps (cheap moves: scripts/bench_cell.py).
    check_every: int = 5
    #: the trajectory's set-point is updated every this many physics steps (a 250 Hz servo loop
    #: at the 2 ms timestep); keeps Python's per-step cost small against mj_step.
    servo_substeps: int = 2
    #: +1 or -1: the sign of the elbow angle chosen by the inverse kinematics, always the same.
    elbow: int = 1
    #: the gripper's open/close motion is done when the fingers move slower than this [m/s]
    #: (checked after min_gripper_s), and is cut off after gripper_timeout [s].
    gripper_still_speed: float = 2e-3
    min_gripper_s: float = 0.03
    gripper_timeout: float = 0.4

# ---- section: objects ---------------------------------------------------------------------------

@dataclass(frozen=True)
class DecompositionConfig:
    """CoACD parameters for non-convex meshes (part of the cache key).

    Tuned for speed on 2 CPU cores (~2-7 s per shared test mesh) rather than fidelity: a concavity
    threshold of 0.1 keeps the grasped outline within a few millimetres, and at most 16 pieces
    keeps collision cheap (pieces dominate the step cost: scripts/bench_cell.py).
    """

    threshold: float = 0.1
    max_convex_hull: int = 16
    resolution: int = 500
    mcts_nodes: int = 10
    mcts_iterations: int = 30
    mcts_max_depth: int = 2
    max_ch_vertex: int = 64
    seed: int = 0
    #: a watertight mesh whose volume is at least this fraction of its hull's stays one piece
    convex_volume_ratio: float = 0.97


@dataclass(frozen=True)
class ObjectsConfig:
    """Limits and defaults for objects (section "objects", :mod:`grasp_cell.cell.objects.lookup`).

    The gripper's opening, pad width, palm height and the work area are the cell's own: read from
    the compiled model (:class:`grasp_cell.cell.objects.fit.GripperLimits`); only the margins kept from
    them live here.
    """

    #: clearance [m] kept between object and open jaws (both sides together), for the
    #: vision/calibration error of a few mm per side
    grasp_clearance_m: float = 0.010
    #: steepest side [rad] a pad may close on, from square to the closing direction: the pads'
    #: friction angle is 45 deg (mu = 1, assets/gripper.xml); 30 deg leaves a margin for the pose
    #: error, so a box is not "graspable" across its corner
    max_contact_slope_rad: float = math.radians(30)
    #: kept [m] between an object's top and the palm's underside at the grasping height, so the
    #: descent never stops on the palm (with 0.016 m + 0.080 m of assets/gripper.xml: 0.090 m)
    palm_margin_m: float = 0.006
    #: smallest largest-dimension [m]: below this a mesh is almost surely in the wrong units
    min_size_m: float = 0.010
    #: density [kg/m^3] used for a mesh given without a mass: hollow plastic / light wood
    default_density_kg_m3: float = 600.0
    #: least mean density [kg/m^3] of an object (its mass over its hull's volume): air's at 20 C;
    #: a body lighter than the air it displaces does not rest on the table (a mass in the wrong
    #: unit, e.g. grams read as kilograms the other way round)
    min_density_kg_m3: float = 1.2
    #: a resting face must resist tipping by at least this angle [rad] (0.1745: 10 deg rounded,
    #: kept as written so that the objects' resting faces stay the same)
    min_tip_angle_rad: float = 0.1745
    #: decomposition cache; None: $GRASP_CELL_CACHE, else ~/.cache/grasp_cell
    cache_dir: Path | None = None
    decomposition: DecompositionConfig = field(default_factory=DecompositionConfig)


# ---- section: vision / calibration / grading ----------------------------------------------------


@dataclass(frozen=True)
class VisionConfig:
    """Top-image segmentation and boundary primitives (paper section 3.2.1, 3.3).

    The object is brighter than the (black) table: pixels with grey value > ``threshold`` are object.
    """

    threshold: int = 60  #: fixed grey threshold [0..255]; object pixels are strictly brighter
    min_patch_px: int = 50  #: object patches smaller than this are removed (paper: 50 pixels)
    smooth_kernel_px: int = 5  #: diameter of the elliptic kernel of the opening+closing; <=1 disables
    normal_neighbour_px: int = 6  #: arc distance (boundary steps) of the two points defining a normal
    max_turn_angle: float = 0.70  #: rad (~40 deg); turning between the two half-chords above this:
    #: the curvature is too high and the normal is undefined
    max_repair_rounds: int = 50  #: bound on the thin-part repair of the boundary (never reached in tests)


@dataclass(frozen=True)
class CalibrationConfig:
    """Four-point top-camera calibration (paper Appendix C) with a second plane for parallax.

    A white disc marker (a mocap body added to a composed copy of the cell) is put at each of the
    four ``marker_xy`` points on the table, then at the same points on a plane ``upper_z`` higher,
    and found in the top image; one homography per plane. ``check_xy`` points are held out and
    give the printed check error.
    """

    #: stored mapping (JSON); None: $GRASP_CELL_CACHE/calibration_top.json, else
    #: ~/.cache/grasp_cell/calibration_top.json (the objects section's cache rule)
    file: Path | None = None
    camera: str = "top"  #: MJCF camera name; its image size is the camera's MJCF resolution
    marker_radius: float = 0.006  #: m; 20 px across at 0.6 mm/px: centroid error << 0.1 px
    marker_half_thickness: float = 0.00025  #: m; the seen face is 2x this above its plane
    #: robot (x, y) [m] of the four calibration points: near the corners of the work area
    marker_xy: tuple[tuple[float, float], ...] = (
        (0.44, -0.16), (0.44, 0.16), (0.66, 0.16), (0.66, -0.16))
    #: held-out points measured after the fit (reported, never fitted)
    check_xy: tuple[tuple[float, float], ...] = (
        (0.55, 0.0), (0.48, 0.09), (0.62, -0.11), (0.50, -0.05), (0.64, 0.06))
    #: m, height of the second calibration plane (above the grasp height; 10 cm apart keeps the rays well conditioned)
    upper_z: float = 0.10
    marker_threshold: int = 128  #: grey level of the white marker on the black table
    home_key: str = "home"  #: keyframe of the calibration renders: the arm out of the top view


@dataclass(frozen=True)
class GradingConfig:
    """Side-camera grading (paper section 3.2.2, Figure 6).

    grade = 100                                   if sag <= tolerance
          = 100 * exp(-(sag - tolerance) / scale)  otherwise,
    sag = optimal height - minimal height over the frames [m]; grade = 0 when a frame shows no held
    object (no object pixels touching the gripper below the palm: not held, or fell) or the minimal
    height is below ``fall_height``. Constants: ``tolerance`` covers the side measurement error
    (mean 0.5 mm, <= 1.5 mm near the camera axis, measured) plus the quill servo's sag under a
    0.5 kg object (0.55 mm, assets/scara.xml); ``scale`` = 10 mm gives 95 at 2.5 mm, 80 at 4.2 mm,
    50 at 8.9 mm and ~0 beyond 50 mm of sag.
    """

    camera: str = "side"  #: MJCF camera name
    tolerance: float = 0.002  #: m, sag graded 100
    scale: float = 0.010  #: m, e-folding sag of the grade
    fall_height: float = 0.02  #: m above the table: lower than this the object fell (grade 0)
    dark_value: int = 40  #: HSV value <= this is background (black backdrop, table, void)
    #: OpenCV hue units (0..180) allowed around the gripper geoms' own hues (read from the model)
    gripper_hue_margin: int = 2
    gripper_saturation_min: int = 170  #: orange gripper pixels are strongly saturated
    min_object_px: int = 30  #: fewer object pixels than this below the gripper: not held
    #: depth of the lowest point = tool point's depth - depth_fraction x the near extent of the
    #: object (top-image profile, max within +-profile_window of the lowest pixel's lateral
    #: position); worst height error 1.57 mm over 56 held poses (docs/parameters.md).
    depth_fraction: float = 0.75
    profile_window: float = 0.008  #: m

# ---- section: section 2 study: cones, strategies, mechanical model ------------------------------


@dataclass(frozen=True)
class ConeConfig:
    """Random generalized cones (section 2) and their synthetic top images.

    Lengths are in image pixels; ``m_per_px`` turns them into metres for the mechanical model.
    """

    image_shape: tuple[int, int] = (240, 320)  # (rows, cols) of the synthetic top image
    length_px: tuple[float, float] = (110.0, 200.0)  # uniform range of the axis length
    radius_px: tuple[float, float] = (15.0, 35.0)  # uniform range of the radius at each knot
    knots: int = 4  # radius knots along the axis, joined by a monotone (PCHIP) spline
    margin_px: float = 8.0  # the cone is kept this far from the image border
    object_grey: int = 200
    background_grey: int = 30
    m_per_px: float = 0.0005  # 0.5 mm per pixel: cones 55-100 mm long


@dataclass(frozen=True)
class StrategyConfig:
    """Distribution parameters of the heuristic strategies s1..s5 (sections 2.1, 3.5).

    ``f1`` is in image pixels along the main axis from the centre of mass (+X positive); its
    standard deviation is given as a fraction of the object's h1 so that one setting suits
    objects of any size. ``f2`` is the angle [rad] of the direction p1 -> p2 from the internal
    normal at p1 (positive from +X toward +Y of the object frame).
    """

    s2_f2_sigma: float = 0.33  # rad
    s3_f1_sigma_h1: float = 0.7
    s3_f2_sigma: float = 0.30
    s4_f1_sigma_h1: float = 0.35
    s4_f2_sigma: float = 0.17
    s5_f1_sigma_h1: float = 0.25
    s5_f2_sigma: float = 0.15
    s5_bias: float = 0.5  # mean of f2 = s5_bias * (angle from the normal at p1 to the centre)
    s5_bias_max: float = 0.15  # rad, cap on that shift ("slightly shifted")
    p1_side: str = "+Y"  # side of the main axis p1 is taken on: "+Y", "-Y" or "random"
    max_tries: int = 50  # redraws per grasp when a draw cannot locate two points with normals


@dataclass(frozen=True)
class SafetyConfig:
    """Appendix B safety checks: the gripper's opening and its fingers' footprint [m]."""

    opening_m: float = 0.08
    finger_width_m: float = 0.008  # across the grasping line
    finger_thickness_m: float = 0.006  # along the grasping line
    contact_margin_m: float = 0.0015  # the footprint starts this far outside the contact point
    samples_along: int = 16
    samples_across: int = 7


@dataclass(frozen=True)
class MechanicsConfig:
    """Appendix A mechanical model. Torques in N*m.

    ``k_mus_force`` is K*mu_s*Force, the resistance of one contact with the force along its
    normal; ``best`` the net torque that grades 100; ``sigma`` how fast the grade falls with the
    shortfall; ``mu`` the friction angle beyond which a finger slides (grade 0);
    ``density_kg_m3`` the weight scale (uniform density of the cones).
    """

    # Calibrated against the paper's Table 1 by study.calibrate_mechanics (least squares over
    # its 30 cells, seed 0, mu fixed at 30 deg; see docs/features.md). best = 2*k_mus_force:
    # only a grasp with a1 = a2 = 0 through the solid's centre of mass grades 100, so grades
    # spread over 60..100 as in Table 1.
    k_mus_force: float = 0.0040
    best: float = 0.0080
    sigma: float = 0.0134
    mu: float = math.radians(30)  # a round value: Table 5's angle bins edge on it
    density_kg_m3: float = 1000.0
    g: float = 9.81


@dataclass(frozen=True)
class StudyConfig:
    """Section 2 study: Tables 1, 4 and 5."""

    objects: int = 20
    grasps_per_object: int = 100
    seed: int = 0
    # The paper grades the study by the mechanical model alone; Appendix B guards the real
    # gripper. True: an unsafe grasp grades 0. Unsafe grasps are counted either way.
    apply_safety: bool = False
    regression_max_vars: int = 9
    # Conditional average prediction (Table 5) binning: distances (d*) in equal-frequency bins,
    # pair_bins / triplet_bins per feature; angles (a*) in fixed-width bins of angle_bin [rad]
    # with edges on multiples of it (so edges fall on +-mu, where the grade jumps to 0).
    pair_bins: int = 8
    triplet_bins: int = 6
    angle_bin: float = math.radians(10)
    cones: ConeConfig = field(default_factory=ConeConfig)
    strategies: StrategyConfig = field(default_factory=StrategyConfig)
    safety: SafetyConfig = field(default_factory=SafetyConfig)
    mechanics: MechanicsConfig = field(default_factory=MechanicsConfig)

# ---- section: benchmarks: physics-graded study and grasp-quality predictors ---------------------


@dataclass(frozen=True)
class PhysicsStudyConfig:
    """``grasp-cell study physics``: the section 2 study graded by the cell (Tables 1, 4, 5).

    ``grasps`` s5 grasps per object and seed (Tables 4, 5 and Table 1's s5 row); every other
    strategy of ``strategies`` gets ``table1_grasps`` per object and seed (Table 1 only).
    """

    grasps: int = 134  # x 15 objects = 2010 s5 grasps, the size of the paper's Table 5 study
    table1_grasps: int = 10
    strategies: tuple[str, ...] = ("s1", "s2", "s3", "s4", "s5")
    #: seed indices and the run seed, as run.json records them: run_physics writes the run's own
    #: (RunSpec.seeds and run_seed) here
    seeds: int = 1
    seed: int = 0
    chunk: int = 20  # grasps per unit of work (one object, strategy and seed)
    #: "light" objects (paper, section 5.1: relative to the gripper's force and friction): the
    #: cell's 10 N pads hold them wherever the centre of mass is; [kg]
    light_mass_kg: float = 0.15
    success_grade: float = 80.0  # grade that counts as a success (Table 1's prob80)


@dataclass(frozen=True)
class QualityConfig:
    """Analytic grasp quality (force closure, Ferrari-Canny epsilon) with soft-finger contacts.

    The pads' friction (sliding mu, torsional [m]) and squeeze force are read from the compiled
    cell (``gripper_pad_left``, the grip actuator); these are the software's parameters.
    """

    friction_edges: int = 8  # edges of the linearised friction cone per contact
    #: torques are divided by this length [m] to compare them with forces (None: the object's
    #: largest vertex distance from its centre of mass, as GraspIt! and Dex-Net do)
    torque_scale_m: float | None = None
    ray_margin_m: float = 0.2  # the contact rays start this far outside the grasp points
    pad_rays: int = 9  # rays over the height of each pad's face
    patch_m: float = 0.0005  # hits this close behind the first touch are the contact patch
    knn_neighbours: int = 15  # the cross-validated regressor on (a1, a2, d9)
    cv_folds: int = 10
    bootstrap: int = 1000  # resamples for the 95% confidence intervals
    top_fraction: float = 0.10  # precision of each predictor's top 10 % grasps


# ---- section: control / trial -------------------------------------------------------------------


@dataclass(frozen=True)
class TrialConfig:
    """One grasping trial end to end (:mod:`grasp_cell.cell.control`, paper section 3)."""

    #: heuristic strategy used when a trial is given no other grasp choice (s1..s5)
    strategy: str = "s5"
    #: a strategy draws up to this many grasps until one passes the safety checks (Appendix B);
    #: explicit f1/f2, points and learning choosers are tried once
    strategy_draws: int = 20
    #: after the carry the servos settle this long [s] before the first side frame
    present_settle_s: float = 0.1
    #: side frames taken for the minimal height (the object may still swing), this far apart [s]
    side_frames: int = 3
    side_interval_s: float = 0.1
    #: height [m] of the plane the grasp points are mapped through (calibration parallax);
    #: None: the height of the object's silhouette edge seen from the top camera
    #: (TopCalibration.silhouette_height of its vertices: a box's top, a sphere's equator)
    map_height: float | None = None
    #: Appendix B uses the cell's gripper (opening, 24 mm pad width, pad + finger thickness) with
    #: its footprint starting this far [m] outside each contact point. A 24 mm flat pad on a
    #: tapered outline, or a few degrees off the normal, first touches ~12 mm x tan(angle) beyond
    #: the contact (harmless: the jaws still close on it); the study's 1.5 mm refused most of
    #: s5's grasps on the cones (docs/parameters.md). A finger landing on the object is still refused.
    safety_margin_m: float = 0.004
    #: False: an unsafe grasp is still performed (recorded as unsafe), e.g. to measure what the
    #: physics does with grasps Appendix B would refuse (scripts/quality_table.py)
    apply_safety: bool = True
    #: the cell's s5 draws f1 ~ N(0, s5_f1_sigma_length * (h1 + h2)) (control.CellS5), as a person
    #: spreads grasps over the whole length; None: the study's s5 (s5_f1_sigma_h1 = 0.25 of h1, the
    #: shorter side, calibrated for Table 1 and unchanged). 0.25: a quarter of the length, half
    #: of h1 on a symmetric object (docs/parameters.md).
    s5_f1_sigma_length: float | None = 0.25
    #: video (only with --video): camera, size (width, height) [px] and frame rate [1/s]
    video_camera: str = "overview"
    video_size: tuple[int, int] = (480, 360)
    video_fps: float = 25.0

# ---- section: learning / experiments ------------------------------------------------------------


@dataclass(frozen=True)
class LearningConfig:
    """Section 3.7: stored grasps, nearest-neighbour boxes, acceptable ranges, selection loop.

    Box sizes are the paper's numbers (3, 6, 9): each is the half-width of the box around a
    stored example, in degrees for a1 and a2 and in percent of the normalised distance for d9
    (:func:`grasp_cell.grasping.learner.memory.box_half_widths` converts them to radians / fractions).
    """

    store_grade: float = 95.0  # a trial graded >= this is stored (section 3.7.2)
    remove_average: float = 90.0  # an example whose average falls below this is removed
    remove_trial_grade: float = 70.0  # ... or whose current matched trial grades below this
    success_grade: float = 80.0  # a "good trial" for Portion and the success rate (section 4)
    box_sizes: tuple[float, ...] = (3.0, 6.0, 9.0)  # deg for a1, a2; percent for d9
    # A matched trial whose grade differs from the example's average by more than this is a
    # contradiction: the example's neighbourhood is capped below the box size that matched.
    contradiction_grade: float = 15.0
    # A grade >= store_grade inside the smallest box of an existing example adds no new
    # example (the matched average already counts it); this is what makes the count level off.
    duplicate_box: float = 3.0
    max_heuristic_tries: int = 20  # K consecutive failed candidates before the plain heuristic
    portion_trials: float = 10.0  # Portion = exp(-n / portion_trials), section 3.7.3
    # The parameters' possible extremes ("Minimum"/"Maximum" of section 3.7.3): a1, a2 are
    # angles between the grasping line and an internal normal, so |a| <= pi/2 [rad]; d9 is the
    # signed distance of the centre of mass from the grasping line over h1, which for the
    # grasps the heuristic can make stays within +-1 (the grasping line crosses the object).
    angle_limit: float = math.pi / 2  # [rad]
    d9_limit: float = 1.0  # [fraction of h1]


@dataclass(frozen=True)
class ExperimentConfig:
    """One experiment (paper, section 4): objects, sessions, baseline and the policies.

    The registry of named experiments is :data:`grasp_cell.experiments.registry.EXPERIMENTS`.
    """

    name: str
    objects: tuple[str, ...]
    iterations: tuple[int, ...]  # iterations per session; each session starts with no memory
    baseline_iterations: int  # iterations of the heuristic-only baseline
    random_order: bool  # True: a fresh random object order each iteration (Experiment 2)
    policy: str = "learner"  # the learning sessions' policy (grasp_cell.grasping.policies)
    baseline_policy: str = "heuristic"  # the baseline's policy


@dataclass(frozen=True)
class ExperimentSizes:
    """Sizes that override an experiment's own: each session's iterations, the baseline's
    iterations, and a subset of its objects by index (None keeps the experiment's value)."""

    iterations: tuple[int, ...] | None = None
    baseline: int | None = None
    objects: tuple[int, ...] | None = None


# ---- section: reproduce (`grasp-cell reproduce`) ------------------------------------------------


@dataclass(frozen=True)
class ReproduceConfig:
    """Sizes of one ``grasp-cell reproduce`` run (:mod:`grasp_cell.report.reproduce`).

    ``None`` keeps the paper's value (the study's 20 cones x 100 grasps). ``experiments`` gives
    sizes by registry key (``"1"``, ``"2"``); an experiment not named keeps its registry sizes,
    or with ``quick`` its registry entry's quick sizes.
    """

    study_objects: int | None = None
    study_grasps_per_object: int | None = None
    quick: bool = False  # the experiments run at their registry entries' quick sizes
    experiments: tuple[tuple[str, ExperimentSizes], ...] = ()

    def sizes(self, key: str, quick_sizes: ExperimentSizes) -> ExperimentSizes:
        """The sizes of experiment ``key`` in this run."""
        given = dict(self.experiments)
        if key in given:
            return given[key]
        return quick_sizes if self.quick else ExperimentSizes()


REPRODUCE_FULL = ReproduceConfig()

#: ``--quick``: about a minute under OSMesa in CI (~100 cell trials); each experiment's quick
#: sizes are in its registry entry (grasp_cell.experiments.registry).
REPRODUCE_QUICK = ReproduceConfig(study_objects=10, study_grasps_per_object=50, quick=True)


# ---- section: environment / generic learner (grasp_cell.env, grasp_cell.benchmarks.bandit) -----


@dataclass(frozen=True)
class BanditConfig:
    """The generic contextual-bandit learner (:class:`grasp_cell.benchmarks.bandit.KnnBandit`).

    It knows nothing of the paper: a k-nearest-neighbour regressor from (observation vector,
    action), each standardised by what it has seen, to reward; each step it scores
    ``candidates`` uniform actions by the predicted reward plus ``bonus`` x the mean distance to
    their neighbours (optimism where it has no data), and acts at random for its first ``warmup``
    steps and with probability ``epsilon`` after.
    """

    neighbours: int = 5
    candidates: int = 64
    bonus: float = 0.3
    warmup: int = 10
    epsilon: float = 0.1


# ---- section: the designed policy (section 5.4) -------------------------------------------------


@dataclass(frozen=True)
class DesignedConfig:
    """The designed system's search and recognition settings (not physical constants).

    ``angle_step``/``max_angle`` [rad]: lines through the centre of mass are tried at 0, +step,
    -step, +2 step, ... up to ``max_angle`` from the canonical line. ``offset_step`` [fraction of
    the object's length h1 + h2]: the parallel lines then move along the main axis by +step,
    -step, ... while their origin stays on the object. ``coverage``: the embedded ranges hold this
    central fraction of the study's very good grasps per parameter. ``signature_bins`` angular
    bins of r(angle); ``signature_harmonics`` Fourier magnitudes kept; ``match_distance`` the
    largest relative signature distance still recognised as the same object (0.02 errs toward
    splitting: docs/parameters.md).
    ``failure_box`` (paper units, like ``LearningConfig.box_sizes``): a candidate this close in
    (a1, a2, d9) to a grasp that failed on the same object is predicted poor.
    """

    angle_step: float = math.radians(10)
    max_angle: float = math.radians(60)
    offset_step: float = 0.05
    coverage: float = 0.9
    signature_bins: int = 72
    signature_harmonics: int = 8
    match_distance: float = 0.02
    failure_box: float = 3.0
