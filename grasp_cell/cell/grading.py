"""Automatic grading from the side camera (paper section 3.2.2, Figure 6).

The arm holds the object at the presentation pose in front of the side camera. Each side image is
segmented by colour and geometry (never MuJoCo's segmentation buffer): background = dark (black
backdrop and table), gripper = saturated orange, object = the remaining bright pixels below the
gripper's palm (the arm above the palm is cut off by geometry). The object's lowest pixel is
turned into a height through the side camera's pinhole model (pose, fovy and image size read
from the MJCF camera).

Depth of the lowest point: at the presentation pose the camera looks along the grasping line,
so the object lies between the pads and a pixel row fixes the height only once the depth of the
lowest point is known. Below the camera's axis the nearest points of a horizontal edge appear
lowest, so the lowest pixel of a flat-bottomed object is the near end of its bottom. The top image
gives that near side: the silhouette mapped to the table, in the grasp frame, is a profile of the
object's near extent (toward the side camera once presented) against the lateral position (across
the grasping line = the side image's columns). At the lowest pixel's column the profile's near
extent (max over ``GradingConfig.profile_window``) times ``GradingConfig.depth_fraction`` is the
depth of the plane in which the height is measured (see GradingConfig for the measured errors).

A held object touches the gripper in the side image; bright pixels that do not (the object on
the table after a fall) are not the held object.

The optimal height is where the lowest point would be had the object not moved in the gripper:
at closing it rests on the table, ``tcp_z_close - table_z`` below the tool point, so it is that
far below the presentation tool point. The grade is a monotone function of the sag
(:class:`~grasp_cell.config.GradingConfig` documents the formula and its constants), applied to
the minimal height over several frames (the object may swing).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import TYPE_CHECKING, NamedTuple

import cv2
import mujoco
import numpy as np
from numpy.typing import ArrayLike

from grasp_cell.cell.camera.calibration import PinholeCamera, TopCalibration, grasp_to_action, image_size
from grasp_cell.cell.workcell import FINGER_GEOMS, PAD_GEOMS, PALM_GEOM, TCP_SITE, Image, Plant, Script, Steps
from grasp_cell.config import GradingConfig
from grasp_cell.errors import ConfigError, SceneError

if TYPE_CHECKING:
    from grasp_cell.cell.workcell import Workcell
    from grasp_cell.vision import Silhouette

__all__ = [
    "SideView",
    "SideMeasurement",
    "GradeResult",
    "segment_side",
    "measure_height",
    "near_profile",
    "NearProfile",
    "grade_from_sag",
    "optimal_height",
    "grade_presentation",
    "capture_frames",
    "frames_script",
    "BACKGROUND",
    "GRIPPER",
    "OBJECT",
    "IGNORED",
]

BACKGROUND, GRIPPER, OBJECT, IGNORED = 0, 1, 2, 3  #: labels of :func:`segment_side`

_PALM, _TCP = PALM_GEOM, TCP_SITE


@dataclass(frozen=True)
class SideView:
    """What grading needs to know about the side camera and the presentation pose."""

    camera: PinholeCamera
    tcp: np.ndarray  #: (3,) presentation tool point [m] (commanded pose)
    palm_above_tcp: float  #: m, height of the palm's underside above the tool point
    #: OpenCV hues (0..180) of the gripper's geoms (palm, fingers, pads) in the compiled model,
    #: lowest and highest; lit, they render within these (measured: 9..12 against 9 and 12)
    gripper_hues: tuple[int, int]

    @classmethod
    def from_model(cls, model: mujoco.MjModel, present_xyz: ArrayLike, config: GradingConfig = GradingConfig()
                   ) -> SideView:
        """Side camera and gripper geometry from a compiled cell (scratch kinematics)."""
        data = mujoco.MjData(model)
        mujoco.mj_forward(model, data)  # camera poses come from mj_camlight, part of mj_forward
        try:
            palm = model.geom(_PALM)
            tcp = data.site(_TCP).xpos
        except KeyError as exc:
            raise SceneError(f"the cell has no {_PALM!r} geom or {_TCP!r} site") from exc
        palm_bottom = data.geom_xpos[palm.id][2] - model.geom_size[palm.id][2]
        try:
            rgb = np.array([model.geom(n).rgba[:3] for n in (PALM_GEOM, *FINGER_GEOMS, *PAD_GEOMS)])
        except KeyError as exc:
            raise SceneError(f"the cell has no gripper geom {exc}") from None
        pixels = np.round(rgb * 255).astype(np.uint8).reshape(1, -1, 3)
        hues = cv2.cvtColor(pixels, cv2.COLOR_RGB2HSV)[0, :, 0].astype(int)
        width, height = image_size(model, config.camera)
        cam = PinholeCamera.from_model(model, data, config.camera, width, height)
        return cls(camera=cam, tcp=np.asarray(present_xyz, dtype=float)[:3].copy(),
                   palm_above_tcp=float(palm_bottom - tcp[2]),
                   gripper_hues=(int(hues.min()), int(hues.max())))

    def palm_row(self) -> float:
        """Image row [px] of the palm's underside at the tool point's depth."""
        return float(self.camera.project(self.tcp + [0.0, 0.0, self.palm_above_tcp])[0, 1])

    @cached_property
    def _fixed(self) -> _ViewConstants:
        """What every frame of this view measures against, computed once (the view is frozen)."""
        return _ViewConstants(cut_row=int(math.floor(self.palm_row())) + 1,
                              tcp_depth=float(self.camera.depth_of(self.tcp)[0]),
                              tcp_col=float(self.camera.project(self.tcp)[0, 0]))


class _ViewConstants(NamedTuple):
    """A :class:`SideView`'s numbers that every side frame uses."""

    cut_row: int  #: the first image row below the palm's underside (:func:`_cut_row`)
    tcp_depth: float  #: m, the tool point's depth along the camera's axis
    tcp_col: float  #: px, the tool point's image column


@dataclass(frozen=True)
class SideMeasurement:
    """One side frame: the object's lowest point and its height."""

    height: float | None  #: m, the object's lowest point; None: no object seen
    lowest_px: tuple[float, float] | None  #: (x, y) of the lowest object pixel row's mean column
    object_px: int  #: object pixels found
    image: np.ndarray = field(repr=False, compare=False)  #: the side frame measured
    view: SideView = field(repr=False, compare=False)
    config: GradingConfig = field(default=GradingConfig(), repr=False, compare=False)

    @property
    def labels(self) -> np.ndarray:
        """(H, W) uint8: BACKGROUND, GRIPPER, OBJECT, IGNORED of the whole frame
        (:func:`segment_side`, made when asked: the measurement labels only what it needs)."""
        return segment_side(self.image, self.view, self.config)


@dataclass(frozen=True)
class GradeResult:
    """The grade of one presentation (several frames)."""

    grade: float  #: [0, 100]
    held: bool  #: an object was seen below the gripper and had not fallen
    min_height: float | None  #: m, minimal height over the frames
    optimal_height: float  #: m
    sag: float | None  #: m, optimal - minimal height (None when not held)
    heights: tuple[float | None, ...]  #: per frame [m]
    reason: str  #: one line: why this grade

    def as_dict(self) -> dict:
        """JSON-friendly (mm for the heights)."""
        mm = lambda v: None if v is None else round(1e3 * v, 3)  # noqa: E731
        return {"grade": round(self.grade, 2), "held": self.held,
                "min_height_mm": mm(self.min_height), "optimal_height_mm": mm(self.optimal_height),
                "sag_mm": mm(self.sag), "heights_mm": [mm(h) for h in self.heights],
                "reason": self.reason}


def segment_side(image: np.ndarray, view: SideView, config: GradingConfig = GradingConfig()
                 ) -> np.ndarray:
    """Label each pixel of an RGB side image: BACKGROUND, GRIPPER, OBJECT or IGNORED (the arm).

    Colour: dark pixels (HSV value <= ``dark_value``) are background; strongly saturated ones of
    the gripper geoms' own hues (:attr:`SideView.gripper_hues`, from the model) are the gripper.
    Geometry: bright pixels above the palm's underside are the arm (quill, flange) and ignored;
    the other bright pixels are the object.
    """
    box, crop = _segment_box(image, view, config)
    labels = np.zeros(image.shape[:2], np.uint8)  # BACKGROUND
    if box is not None:
        x0, y0 = box
        labels[y0:y0 + crop.shape[0], x0:x0 + crop.shape[1]] = crop
    return labels


def _segment_box(image: np.ndarray, view: SideView, config: GradingConfig, first_row: int = 0
                 ) -> tuple[tuple[int, int] | None, np.ndarray]:
    """:func:`segment_side` on the bounding box of the bright pixels (every pixel outside it is
    dark: BACKGROUND) from row ``first_row`` down: ``((x0, y0), labels of the box)``, or
    ``(None, empty)`` when all is dark. The side frames are mostly black backdrop, so this is
    3-10x less work per frame."""
    masks = _side_masks(image, view, config, first_row)
    if masks is None:
        return None, np.zeros((0, 0), np.uint8)
    (x0, y0), bright, gripper = masks
    labels = np.where(bright > 0, OBJECT, BACKGROUND).astype(np.uint8)
    cut = _cut_row(view) - y0  # rows above the palm's underside, in the box
    if cut > 0:
        top = labels[: min(cut, labels.shape[0])]
        top[top == OBJECT] = IGNORED
    labels[gripper > 0] = GRIPPER
    return (x0, y0), labels


def _side_masks(image: np.ndarray, view: SideView, config: GradingConfig, first_row: int
                ) -> tuple[tuple[int, int], np.ndarray, np.ndarray] | None:
    """The bounding box of the bright pixels from row ``first_row`` down, and two uint8 0/255
    masks of it: bright (HSV value > ``dark_value``) and gripper (bright, of the gripper's hues,
    saturated); None when all is dark."""
    if image.ndim != 3 or image.shape[2] != 3 or image.dtype != np.uint8:
        raise ConfigError(f"side image: expected (H, W, 3) uint8 RGB, got {image.shape} {image.dtype}")
    v_min = config.dark_value + 1
    first_row = min(max(0, first_row), image.shape[0])
    part = np.ascontiguousarray(image[first_row:])
    if part.size == 0:
        return None
    # OpenCV's HSV value of a uint8 pixel is max(R, G, B): bright = some channel >= v_min, so the
    # bright box is that of the bright bytes, a row's bytes read as 3 columns a pixel (numpy's
    # row and column maxima: one pass each, faster here than OpenCV's threshold and boundingRect)
    rows, cols = part.shape[:2]
    flat = part.reshape(rows, 3 * cols)
    bright_rows = np.flatnonzero(flat.max(axis=1) >= v_min)
    if len(bright_rows) == 0:
        return None
    y0, y1 = int(bright_rows[0]), int(bright_rows[-1])
    bright_bytes = np.flatnonzero(flat[y0:y1 + 1].max(axis=0) >= v_min)
    x0, x1 = int(bright_bytes[0]) // 3, int(bright_bytes[-1]) // 3
    w, h = x1 - x0 + 1, y1 - y0 + 1
    y0 += first_row
    hsv = cv2.cvtColor(np.ascontiguousarray(image[y0:y0 + h, x0:x0 + w]), cv2.COLOR_RGB2HSV)
    # the gripper's hues widened by the margin, wrapping around red (OpenCV hue is 0..179)
    lo, hi = view.gripper_hues[0] - config.gripper_hue_margin, view.gripper_hues[1] + config.gripper_hue_margin
    gripper: np.ndarray | None = None
    for a, b in ((lo, hi), (lo + 180, hi + 180), (lo - 180, hi - 180)):
        a, b = max(a, 0), min(b, 179)
        if a <= b:
            part_gripper = cv2.inRange(hsv, (a, config.gripper_saturation_min, v_min), (b, 255, 255))
            gripper = part_gripper if gripper is None else cv2.bitwise_or(gripper, part_gripper)
    if gripper is None:
        gripper = np.zeros(hsv.shape[:2], np.uint8)
    _, bright = cv2.threshold(cv2.extractChannel(hsv, 2), v_min - 1, 255, cv2.THRESH_BINARY)
    return (x0, y0), bright, gripper


def _cut_row(view: SideView) -> int:
    """The first image row below the palm's underside: bright pixels above it are the arm."""
    return view._fixed.cut_row


#: :func:`measure_height`'s touch test dilates the gripper by this square [px]; so it still
#: labels half of it (2 rows) above the cut: gripper pixels that far above an object pixel count
_TOUCH_KERNEL_PX = 5
_TOUCH_ROWS = _TOUCH_KERNEL_PX // 2
#: rows :func:`measure_height` searches at a time, from the bottom, for the held object's lowest
_BAND_ROWS = 16


@dataclass(frozen=True)
class NearProfile:
    """The object's near extent along the grasping line against its lateral position [m].

    Grasp frame at presentation: +u = the grasping line pointing away from the side camera
    (world +x), lateral = world +y (image left). ``near[i]`` is how far boundary point i lies
    in front of the grasp midpoint (toward the camera), ``lateral[i]`` its lateral offset.
    """

    lateral: np.ndarray  #: (N,) m
    near: np.ndarray  #: (N,) m

    @classmethod
    def flat(cls, near: float) -> NearProfile:
        """The same near extent at every lateral position (e.g. half the grasp width)."""
        return cls(np.zeros(1), np.array([float(near)]))

    def at(self, lateral: float, window: float) -> float:
        """Largest near extent within ``window`` of ``lateral`` (the overall largest if none)."""
        if len(self.near) == 1:
            return float(self.near[0])
        sel = np.abs(self.lateral - lateral) <= window
        return float(np.max(self.near[sel] if sel.any() else self.near))


def near_profile(calib: TopCalibration, sil: Silhouette, p1_px: ArrayLike, p2_px: ArrayLike, z: float = 0.0
                 ) -> NearProfile:
    """The :class:`NearProfile` of a grasp, from the top image.

    ``calib`` is a :class:`~grasp_cell.cell.camera.calibration.TopCalibration`, ``sil`` the top
    :class:`~grasp_cell.vision.Silhouette`, p1/p2 the grasp points [px], ``z`` the height used to
    map them. The tool turns so that the grasping line direction theta (as in
    :func:`~grasp_cell.cell.camera.calibration.grasp_to_action`) points along world +x, away from the side
    camera, at the presentation pose (yaw 0); so the near side is along -theta.
    """
    x, y, theta = grasp_to_action(calib, p1_px, p2_px, z)
    rel = calib.image_to_robot(sil.boundary, z) - [x, y]
    u = np.array([math.cos(theta), math.sin(theta)])
    return NearProfile(lateral=rel @ np.array([-u[1], u[0]]), near=-(rel @ u))


def measure_height(image: np.ndarray, view: SideView, near: NearProfile | None = None,
                   config: GradingConfig = GradingConfig()) -> SideMeasurement:
    """Height [m] of the held object's lowest point in one RGB side image (None if none is held).

    ``near``: the object's near-side profile from the top image (:func:`near_profile`); None
    measures in the tool point's own vertical plane (module docstring).
    """
    # Object pixels lie below the cut (the bright ones above are the arm), and only gripper
    # pixels within the touch test's reach of them matter: the rows above are never labelled
    # (the same result as labelling the whole frame, in half the pixels: the arm fills the top).
    fixed = view._fixed
    masks = _side_masks(image, view, config, fixed.cut_row - _TOUCH_ROWS)
    if masks is None:
        return SideMeasurement(None, None, 0, image, view, config)
    (x0, y0), bright, gripper = masks
    # components, touch and areas on the bright box: every object and gripper pixel lies in it;
    # the object is what segment_side labels OBJECT: bright, not gripper, below the cut
    obj = cv2.subtract(bright, gripper)  # the gripper's pixels are bright: bright and not gripper
    cut = fixed.cut_row - y0
    if cut > 0:
        obj[:cut] = 0
    n, cc = cv2.connectedComponents(obj, connectivity=8)
    lab = np.asarray(cc, np.int32)  # (no copy: OpenCV's labels are int32)
    # OpenCV's component statistics cost 5x the labelling: the areas by counting
    if n <= 2:
        areas = np.zeros(n, np.int64)
        areas[1:] = cv2.countNonZero(obj)
    else:
        areas = np.bincount(lab.ravel(), minlength=n)
    # Only parts touching the gripper are held (a fallen object lies apart, on the table);
    # specks where a dark face grazes the threshold are not the object either.
    touch = cv2.dilate(gripper, np.ones((_TOUCH_KERNEL_PX,) * 2, np.uint8))
    touching = np.zeros(n, bool)
    touching[lab[cv2.bitwise_and(touch, obj) > 0]] = True
    touching[0] = False
    kept = touching & (areas >= 3)
    total = int(areas[kept].sum())
    if total < config.min_object_px:
        return SideMeasurement(None, None, total, image, view, config)
    # the lowest row with a held part's pixel (looked for from the bottom, a band of rows at a
    # time: it is mostly the box's last row), and that row's held pixels (every held part seen
    # there has its lowest row there)
    row_box = -1
    for end in range(lab.shape[0], 0, -_BAND_ROWS):
        band = np.flatnonzero(np.take(kept, lab[max(0, end - _BAND_ROWS):end]).any(axis=1))
        if len(band):
            row_box = max(0, end - _BAND_ROWS) + int(band[-1])
            break
    cols = np.flatnonzero(np.take(kept, lab[row_box])) + x0
    row = row_box + y0
    col = float(cols.mean())
    # The object's edge lies between the last object row and the next: take the middle.
    px = np.array([[col, row + 0.5]])
    depth = fixed.tcp_depth
    if near is not None:
        # image right = world -y = -lateral; lateral offset measured at the tool point's depth
        lateral = -(col - fixed.tcp_col) * depth / view.camera.focal_px
        depth -= config.depth_fraction * near.at(lateral, config.profile_window)
    point = view.camera.position + depth * view.camera.rays(px)[0]
    return SideMeasurement(float(point[2]), (col, float(row)), total, image, view, config)


def optimal_height(tcp_z_close: float, tcp_z_present: float, table_z: float = 0.0) -> float:
    """Where the lowest point would be at presentation had the object not moved in the gripper [m].

    At closing the object rests on the table: its lowest point is ``tcp_z_close - table_z`` below
    the tool point (both from the arm's own pose); the same distance below ``tcp_z_present``.
    """
    return tcp_z_present - (tcp_z_close - table_z)


def grade_from_sag(sag: float, config: GradingConfig = GradingConfig()) -> float:
    """The grade [0, 100] of a sag [m] (GradingConfig: 100 within tolerance, exponential after)."""
    if sag <= config.tolerance:
        return 100.0
    return 100.0 * math.exp(-(sag - config.tolerance) / config.scale)


def grade_presentation(frames: Sequence[np.ndarray], view: SideView, optimal: float, near: NearProfile | None = None,
                       config: GradingConfig = GradingConfig()) -> GradeResult:
    """Grade a presentation from its side frames: minimal height over frames vs ``optimal`` [m].

    ``near``: see :func:`measure_height`. A frame without a held object means the object fell
    (or was never held): grade 0.
    """
    heights = tuple(measure_height(f, view, near, config).height for f in frames)
    seen = [h for h in heights if h is not None]
    if not frames:
        raise ConfigError("grade_presentation: no side frames given")
    if not seen:
        return GradeResult(0.0, False, None, optimal, None, heights,
                           "no object below the gripper: not held")
    low = min(seen)
    if len(seen) < len(heights):
        return GradeResult(0.0, False, low, optimal, optimal - low, heights,
                           f"object missing in {len(heights) - len(seen)} of {len(heights)} frames: fell")
    if low < config.fall_height:
        return GradeResult(0.0, False, low, optimal, optimal - low, heights,
                           f"lowest point {1e3 * low:.1f} mm above the table: fell")
    sag = optimal - low
    g = grade_from_sag(sag, config)
    return GradeResult(g, True, low, optimal, sag, heights, f"sag {1e3 * sag:.2f} mm")


def capture_frames(cell: Workcell, n_frames: int = 5, interval_s: float = 0.1,
                   observe: Callable[[], object] | None = None) -> list[np.ndarray]:
    """Side frames of the presentation: one now, then one every ``interval_s`` of simulated time
    (:func:`frames_script` on the cell's own state).

    ``cell`` is a :class:`grasp_cell.cell.workcell.Workcell`; the arm's servos keep their targets.
    ``observe`` (optional) is called right after each frame, on the state that frame shows (e.g.
    to read MuJoCo's true lowest point for checking).
    """
    return cell.run(frames_script(cell.plant, n_frames, interval_s, cell.model.opt.timestep, observe))


def frames_script(w: Plant, n_frames: int, interval_s: float, timestep: float,
                  observe: Callable[[], object] | None = None) -> Script[list[np.ndarray]]:
    """:func:`capture_frames` as a script on world ``w`` (physics ``timestep`` [s])."""
    if n_frames < 1 or interval_s < 0:
        raise ConfigError(f"capture_frames: n_frames {n_frames} must be >= 1, interval_s >= 0")
    steps = max(0, round(interval_s / timestep))
    frames = []
    for i in range(n_frames):
        if i and steps:
            yield Steps(steps)
        frames.append((yield Image("side")))
        if observe is not None:
            observe()
    return frames
