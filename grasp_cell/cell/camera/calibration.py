"""Image-to-robot calibration of the top camera (paper Appendix C) and camera models.

The paper assumes one plane and solves the projective mapping from four points known both in the
image and in robot coordinates. Here a white disc marker is put, one point at a time, at four
known table points in a composed copy of the cell (a mocap body added through ``MjSpec``; the
scene files are untouched) and found in the top image; ``cv2.getPerspectiveTransform`` gives
the homography.

Parallax: the grasped object's silhouette edge is not on the table, and the paper's single plane
maps it as if it were. The same four points are therefore also measured on a second plane
``upper_z`` above the table. Every pixel is then a 3-D ray: its points on the two planes, and
(for a pinhole camera) the point at any height z is affine in z between them, so
:meth:`TopCalibration.image_to_robot` maps a pixel at any height without using the camera model.
The mapping is stored as JSON keyed by a hash of the compiled scene, so a changed scene is
recalibrated.

:class:`PinholeCamera` is the camera model derived from an MJCF camera (pose, fovy, image size),
used for the side camera (grading) and, in tests, to project MuJoCo's true geometry.
"""

from __future__ import annotations

import datetime as _dt
import hashlib
import json
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import cast

import cv2
import mujoco
import numpy as np
from numpy.typing import ArrayLike

from grasp_cell._io import write_atomic
from grasp_cell.cell.camera import realism as _realism
from grasp_cell.cell.camera.realism import RealismProfile
from grasp_cell.cell.camera.sensor import calibration_filter
from grasp_cell.config import CalibrationConfig, WorkcellConfig
from grasp_cell.errors import CalibrationError, SceneError

__all__ = [
    "PinholeCamera",
    "TopCalibration",
    "scene_hash",
    "calibrate",
    "load_or_calibrate",
    "load",
    "save",
    "grasp_to_action",
    "find_marker",
    "calibration_file",
    "measure_accuracy",
    "MarkerRig",
]

FORMAT_VERSION = 1
MARKER = "calib_marker"
DEFAULT_SCENE = WorkcellConfig().scene


# ---- camera model -------------------------------------------------------------------------------

@dataclass(frozen=True)
class PinholeCamera:
    """A MuJoCo perspective camera: world -> pixel (x = column, y = row, pixel centres integral).

    MuJoCo's camera looks along its -z axis with +y up in the image; fovy is the vertical field
    of view, so the focal length is f = (H / 2) / tan(fovy / 2) pixels and the principal point
    is the image centre ((W - 1) / 2, (H - 1) / 2) in pixel-centre coordinates.
    """

    position: np.ndarray  #: (3,) camera centre in world [m]
    rotation: np.ndarray  #: (3, 3) columns = camera x (right), y (up), z (backward) in world
    focal_px: float
    width: int
    height: int

    @classmethod
    def from_model(cls, model: mujoco.MjModel, data: mujoco.MjData, name: str,
                   width: int, height: int) -> PinholeCamera:
        """Camera ``name`` at its current pose (``data`` after ``mj_forward``), rendered W x H."""
        try:
            cam = model.camera(name)
        except KeyError as exc:
            names = [model.camera(i).name for i in range(model.ncam)]
            raise SceneError(f"no camera {name!r} in the scene (cameras: {names})") from exc
        if int(model.cam_projection[cam.id]) != int(mujoco.mjtProjection.mjPROJ_PERSPECTIVE):
            raise SceneError(f"camera {name!r} is not a perspective camera")
        fovy = math.radians(float(model.cam_fovy[cam.id]))
        return cls(position=data.cam(name).xpos.copy(),
                   rotation=data.cam(name).xmat.reshape(3, 3).copy(),
                   focal_px=0.5 * height / math.tan(0.5 * fovy), width=width, height=height)

    @property
    def principal_point(self) -> np.ndarray:
        """(2,) (cx, cy) [px]."""
        return np.array([(self.width - 1) / 2.0, (self.height - 1) / 2.0])

    def to_camera(self, points: np.ndarray) -> np.ndarray:
        """(N, 3) world points [m] -> camera frame (x right, y up, z backward)."""
        return (np.atleast_2d(points) - self.position) @ self.rotation

    def project(self, points: np.ndarray) -> np.ndarray:
        """(N, 3) world points [m] -> (N, 2) pixels (x, y); points must be in front of the camera."""
        pc = self.to_camera(points)
        depth = -pc[:, 2]
        c = self.principal_point
        return np.stack([c[0] + self.focal_px * pc[:, 0] / depth,
                         c[1] - self.focal_px * pc[:, 1] / depth], axis=1)

    def rays(self, pixels: np.ndarray) -> np.ndarray:
        """(N, 2) pixels -> (N, 3) world directions of their rays, scaled to unit depth."""
        px = np.atleast_2d(np.asarray(pixels, dtype=float))
        c = self.principal_point
        local = np.stack([(px[:, 0] - c[0]) / self.focal_px, -(px[:, 1] - c[1]) / self.focal_px,
                          -np.ones(len(px))], axis=1)
        return local @ self.rotation.T

    def depth_of(self, points: np.ndarray) -> np.ndarray:
        """(N,) distance [m] of world points in front of the camera along its view axis."""
        return -self.to_camera(points)[:, 2]


# ---- top calibration ----------------------------------------------------------------------------

@dataclass(frozen=True)
class TopCalibration:
    """Two plane homographies image -> robot (x, y), at heights ``z_low`` and ``z_high``."""

    homography_low: np.ndarray  #: (3, 3) pixel (x, y, 1) -> robot (x, y, 1) on z = z_low
    homography_high: np.ndarray  #: (3, 3) the same on z = z_high
    z_low: float  #: m, the table plane as seen (marker face)
    z_high: float  #: m
    scene_hash: str
    image_size: tuple[int, int]  #: (width, height) [px]
    reprojection_error_mm: float = 0.0  #: RMS of the four fitted points through the mapping
    check_error_mm: float = math.nan  #: mean error [mm] on the held-out check points (table plane)
    check_max_error_mm: float = math.nan
    image_points: tuple = ()  #: the measured marker pixels (low plane, high plane, checks)

    def image_to_robot(self, points_px, z: float = 0.0) -> np.ndarray:
        """(N, 2) pixels -> (N, 2) robot (x, y) [m] of the points seen there at height ``z`` [m].

        ``z = 0`` is the paper's single-plane mapping (table); give the height of the silhouette
        edge (e.g. the object's height for a prism) to remove the parallax.
        """
        px = np.asarray(points_px, dtype=float).reshape(-1, 1, 2)
        low = cv2.perspectiveTransform(px, self.homography_low).reshape(-1, 2)
        high = cv2.perspectiveTransform(px, self.homography_high).reshape(-1, 2)
        s = (z - self.z_low) / (self.z_high - self.z_low)
        return low + s * (high - low)

    def robot_to_image(self, points_xy, z: float = 0.0) -> np.ndarray:
        """(N, 2) robot (x, y) at height ``z`` -> (N, 2) pixels (inverse of :meth:`image_to_robot`).

        Solved through the two planes: the pixel is where the ray through both planes passes the
        point, found by Gauss-Newton from the low-plane guess (converges in 2-3 steps).
        """
        xy = np.asarray(points_xy, dtype=float).reshape(-1, 2)
        inv = np.linalg.inv(self.homography_low)
        px = cv2.perspectiveTransform(xy.reshape(-1, 1, 2), inv).reshape(-1, 2)
        for _ in range(8):
            err = self.image_to_robot(px, z) - xy
            if np.max(np.abs(err)) < 1e-9:
                break
            eps = 1e-3
            jx = (self.image_to_robot(px + [eps, 0], z) - self.image_to_robot(px, z)) / eps
            jy = (self.image_to_robot(px + [0, eps], z) - self.image_to_robot(px, z)) / eps
            jac = np.stack([jx, jy], axis=2)  # (N, 2 out, 2 in)
            px = px - np.linalg.solve(jac, err[..., None])[..., 0]
        return px

    def camera_centre(self) -> np.ndarray:
        """(3,) the top camera's centre [m]: where the rays of all pixels meet (least squares)."""
        w, h = self.image_size
        px = np.array([[0, 0], [w - 1, 0], [0, h - 1], [w - 1, h - 1], [(w - 1) / 2, (h - 1) / 2]],
                      dtype=float)
        a = np.c_[self.image_to_robot(px, self.z_low), np.full(len(px), self.z_low)]
        b = np.c_[self.image_to_robot(px, self.z_high), np.full(len(px), self.z_high)]
        d = (b - a) / np.linalg.norm(b - a, axis=1, keepdims=True)
        # minimise the summed squared distance to the lines: sum (I - d d^T) (c - a) = 0
        proj = np.eye(3)[None] - d[:, :, None] * d[:, None, :]
        return np.linalg.solve(proj.sum(axis=0), np.einsum("nij,nj->i", proj, a))

    def silhouette_height(self, vertices: np.ndarray, xy=None) -> float:
        """Height [m] of the object's silhouette edge seen from the top camera.

        ``vertices`` (N, 3) in the object frame (z = 0 at its lowest point), placed at ``xy``
        (default: the point under the image centre). The silhouette is the convex hull of the
        vertices projected from the camera centre; its height is the mean height of the hull's
        vertices weighted by their hull edges. Vertical walls (boxes, standing cylinders) give
        the top (the top rim bounds the outline), a sphere its equator. Map the grasp points at
        this height (:meth:`image_to_robot`) to remove the parallax for the grasp's (x, y).
        """
        c = self.camera_centre()
        if xy is None:
            w, h = self.image_size
            xy = self.image_to_robot([[(w - 1) / 2, (h - 1) / 2]], self.z_low)[0]
        v = np.asarray(vertices, dtype=float).reshape(-1, 3)
        v = v + [xy[0], xy[1], 0.0]
        scale = (c[2] - self.z_low) / (c[2] - v[:, 2])
        flat = c[:2] + (v[:, :2] - c[:2]) * scale[:, None]
        hull = cv2.convexHull(flat.astype(np.float32), returnPoints=False)[:, 0]
        pts, z = flat[hull], v[hull, 2]
        edge = np.linalg.norm(pts - np.roll(pts, -1, axis=0), axis=1)
        weight = 0.5 * (edge + np.roll(edge, 1))
        return float(np.sum(weight * z) / np.sum(weight))

    def to_json(self) -> dict:
        """A JSON-serialisable dict (see :func:`save`)."""
        return {
            "version": FORMAT_VERSION,
            "scene_hash": self.scene_hash,
            "image_size": list(self.image_size),
            "z_low_m": self.z_low,
            "z_high_m": self.z_high,
            "homography_low": np.asarray(self.homography_low).tolist(),
            "homography_high": np.asarray(self.homography_high).tolist(),
            "reprojection_error_mm": self.reprojection_error_mm,
            "check_error_mm": self.check_error_mm,
            "check_max_error_mm": self.check_max_error_mm,
            "image_points": [np.asarray(p).tolist() for p in self.image_points],
            "created": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
        }

    @classmethod
    def from_json(cls, obj: dict, source: str = "calibration") -> TopCalibration:
        """Inverse of :meth:`to_json`; raises :class:`CalibrationError` naming the bad field."""
        if obj.get("version") != FORMAT_VERSION:
            raise CalibrationError(f"{source}: version {obj.get('version')!r}, "
                                   f"expected {FORMAT_VERSION}")
        try:
            hl = np.array(obj["homography_low"], dtype=float)
            hh = np.array(obj["homography_high"], dtype=float)
            if hl.shape != (3, 3) or hh.shape != (3, 3):
                raise ValueError("homography is not 3x3")
            return cls(homography_low=hl, homography_high=hh, z_low=float(obj["z_low_m"]),
                       z_high=float(obj["z_high_m"]), scene_hash=str(obj["scene_hash"]),
                       image_size=cast(tuple[int, int], tuple(int(v) for v in obj["image_size"])),
                       reprojection_error_mm=float(obj["reprojection_error_mm"]),
                       check_error_mm=float(obj["check_error_mm"]),
                       check_max_error_mm=float(obj["check_max_error_mm"]),
                       image_points=tuple(np.array(p) for p in obj.get("image_points", [])))
        except (KeyError, TypeError, ValueError) as exc:
            raise CalibrationError(f"{source}: bad or missing field ({exc})") from exc


def grasp_to_action(calib: TopCalibration, p1_px: ArrayLike, p2_px: ArrayLike, z: float = 0.0
                    ) -> tuple[float, float, float]:
    """Two grasp points (pixels) -> the action triple (x [m], y [m], theta [rad]) (Appendix C).

    (x, y) is the midpoint of the two points in robot coordinates (mapped at height ``z``);
    theta is the direction of the grasping line from +x toward +y, folded into [-pi/2, pi/2)
    because the parallel jaw is symmetric (the smaller wrist turn).
    """
    pts = calib.image_to_robot(np.array([p1_px, p2_px], dtype=float), z)
    mid = pts.mean(axis=0)
    d = pts[1] - pts[0]
    if not np.any(d):
        raise CalibrationError("grasp points coincide: no grasping line direction")
    theta = (math.atan2(d[1], d[0]) + math.pi / 2) % math.pi - math.pi / 2
    return float(mid[0]), float(mid[1]), float(theta)


# ---- scene, markers, rendering -----------------------------------------------------------------

def scene_hash(scene: Path | str = DEFAULT_SCENE) -> str:
    """SHA-256 (16 hex) of the compiled scene written back as XML: any change to it changes this."""
    try:
        # absolute: from a relative path MuJoCo 4.0.1 looks for the arm's gripper in the wrong folder
        spec = mujoco.MjSpec.from_file(str(Path(scene).absolute()))
        spec.compile()
    except (ValueError, mujoco.FatalError) as exc:
        raise SceneError(f"{scene}: cannot compile ({_one_line(exc)})") from exc
    return hashlib.sha256(spec.to_xml().encode()).hexdigest()[:16]


def image_size(model: mujoco.MjModel, camera: str) -> tuple[int, int]:
    """(width, height) [px] a camera renders at: its MJCF ``resolution``."""
    try:
        w, h = model.cam_resolution[model.camera(camera).id]
    except KeyError as exc:
        names = [model.camera(i).name for i in range(model.ncam)]
        raise SceneError(f"no camera {camera!r} in the scene (cameras: {names})") from exc
    return int(w), int(h)


def _marker_model(scene: Path | str, config: CalibrationConfig) -> mujoco.MjModel:
    """The cell plus one white disc marker (mocap body), composed through MjSpec."""
    try:
        # absolute: from a relative path MuJoCo 4.0.1 looks for the arm's gripper in the wrong folder
        spec = mujoco.MjSpec.from_file(str(Path(scene).absolute()))
    except ValueError as exc:
        raise SceneError(f"{scene}: cannot load ({_one_line(exc)})") from exc
    spec.add_material(name=MARKER, rgba=[1.0, 1.0, 1.0, 1.0], emission=1.0, specular=0.0)
    body = spec.worldbody.add_body(name=MARKER, mocap=True, pos=[0.0, 0.0, -1.0])
    # Emission 1: a uniformly white disc whatever the lights, so its whole face crosses the
    # threshold and the centroid is the face's centre. Not collidable: it only has to be seen.
    body.add_geom(name=MARKER, type=mujoco.mjtGeom.mjGEOM_CYLINDER,
                  size=[config.marker_radius, config.marker_half_thickness, 0.0],
                  material=MARKER, contype=0, conaffinity=0)
    try:
        return spec.compile()
    except (ValueError, mujoco.FatalError) as exc:
        raise SceneError(f"{scene}: cannot compile ({_one_line(exc)})") from exc


def _one_line(exc: BaseException) -> str:
    """MuJoCo's compiler messages span lines (error, then element): the CLI prints one."""
    return " ".join(str(exc).split())


def find_marker(image: np.ndarray, threshold: int = 128) -> np.ndarray:
    """(2,) pixel centroid (x, y) of the largest bright blob of an RGB or grey uint8 image."""
    grey = image if image.ndim == 2 else cv2.cvtColor(image, cv2.COLOR_RGB2GRAY)
    _, binary = cv2.threshold(grey, threshold, 1, cv2.THRESH_BINARY)
    n, labels, stats, cents = cv2.connectedComponentsWithStats(binary, connectivity=8)
    if n < 2:
        raise CalibrationError(f"calibration marker not found in the image (threshold {threshold})")
    k = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    x, y, w, h = stats[k, :4]
    if x == 0 or y == 0 or x + w == grey.shape[1] or y + h == grey.shape[0]:
        raise CalibrationError("calibration marker touches the image border: outside the view")
    return cents[k].astype(float)


class MarkerRig:
    """A composed cell with a movable marker and a top-camera renderer (close it, or use ``with``).

    ``realism`` (a :class:`~grasp_cell.cell.camera.realism.RealismProfile`): the marker images go
    through its top camera's lens distortion and sensor, as the real camera's would."""

    def __init__(self, scene: Path | str = DEFAULT_SCENE, config: CalibrationConfig = CalibrationConfig(),
                 realism: RealismProfile | None = None):
        self.config = config
        self.model = _marker_model(scene, config)
        self.data = mujoco.MjData(self.model)
        try:
            mujoco.mj_resetDataKeyframe(self.model, self.data, self.model.key(config.home_key).id)
        except KeyError as exc:
            raise SceneError(f"{scene}: no keyframe {config.home_key!r} (home_key)") from exc
        self._mocap = int(self.model.body(MARKER).mocapid[0])
        self.width, self.height = image_size(self.model, config.camera)
        self.renderer = mujoco.Renderer(self.model, self.height, self.width)
        realism = _realism.active(realism)
        self._post = None if realism is None else calibration_filter(realism, self.model, config.camera)

    def __enter__(self) -> MarkerRig:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        """Release the renderer."""
        self.renderer.close()

    def seen_height(self, z: float) -> float:
        """Height [m] of the marker face seen from above when the marker sits on plane ``z``."""
        return z + 2.0 * self.config.marker_half_thickness

    def render_marker(self, x: float, y: float, z: float) -> np.ndarray:
        """Top RGB image with the marker resting on the plane ``z`` at (x, y)."""
        self.data.mocap_pos[self._mocap] = (x, y, z + self.config.marker_half_thickness)
        mujoco.mj_forward(self.model, self.data)
        self.renderer.update_scene(self.data, self.config.camera)
        image = self.renderer.render()
        return image if self._post is None else self._post(image)

    def locate(self, x: float, y: float, z: float) -> np.ndarray:
        """Pixel (x, y) of the marker put at robot (x, y) on plane ``z``."""
        return find_marker(self.render_marker(x, y, z), self.config.marker_threshold)


def calibrate(scene: Path | str = DEFAULT_SCENE, config: CalibrationConfig = CalibrationConfig(),
              realism: RealismProfile | None = None) -> TopCalibration:
    """Measure the four points on the table and on the upper plane, solve both homographies
    (``realism``: through that profile's top camera, see :class:`MarkerRig`)."""
    if len(config.marker_xy) != 4:
        raise CalibrationError(f"marker_xy: {len(config.marker_xy)} points, the mapping needs 4")
    robot = np.array(config.marker_xy, dtype=np.float32)
    with MarkerRig(scene, config, _realism.active(realism)) as rig:
        img_low = np.array([rig.locate(x, y, 0.0) for x, y in robot], dtype=np.float32)
        img_high = np.array([rig.locate(x, y, config.upper_z) for x, y in robot], dtype=np.float32)
        checks = np.array(config.check_xy, dtype=float).reshape(-1, 2)
        img_check = np.array([rig.locate(x, y, 0.0) for x, y in checks]).reshape(-1, 2)
        z_low, z_high = rig.seen_height(0.0), rig.seen_height(config.upper_z)
        size = (rig.width, rig.height)
    for name, pts in (("table", img_low), ("upper", img_high)):
        area = cv2.contourArea(pts)
        if abs(area) < 100.0:
            raise CalibrationError(f"marker_xy: the four {name} points are degenerate in the image")
    h_low = cv2.getPerspectiveTransform(img_low, robot).astype(float)
    h_high = cv2.getPerspectiveTransform(img_high, robot).astype(float)
    calib = TopCalibration(homography_low=h_low, homography_high=h_high, z_low=z_low,
                           z_high=z_high, scene_hash=scene_hash(scene),
                           image_size=size)
    fitted = np.concatenate([calib.image_to_robot(img_low, z_low) - robot,
                             calib.image_to_robot(img_high, z_high) - robot])
    rms = 1e3 * float(np.sqrt(np.mean(np.sum(fitted**2, axis=1))))
    if len(checks):
        err = 1e3 * np.hypot(*(calib.image_to_robot(img_check, 0.0) - checks).T)
        mean_err, max_err = float(np.mean(err)), float(np.max(err))
    else:
        mean_err = max_err = math.nan
    return TopCalibration(homography_low=h_low, homography_high=h_high, z_low=z_low, z_high=z_high,
                          scene_hash=calib.scene_hash, image_size=calib.image_size,
                          reprojection_error_mm=rms, check_error_mm=mean_err,
                          check_max_error_mm=max_err, image_points=(img_low, img_high, img_check))


def measure_accuracy(calib: TopCalibration, rng: np.random.Generator, n: int = 25,
                     heights: tuple[float, ...] = (0.0,), scene: Path | str = DEFAULT_SCENE,
                     config: CalibrationConfig = CalibrationConfig()) -> list[dict]:
    """Errors [mm] of the mapping against MuJoCo's true marker positions at ``n`` random points.

    For each plane height z the marker is put at ``n`` uniform random (x, y) within the hull of
    the calibration points, found in the image and mapped back both with the paper's single table
    plane (``z = 0``: no parallax correction) and at its true seen height (corrected).
    """
    xy = np.array(config.marker_xy)
    lo, hi = xy.min(axis=0) + 0.01, xy.max(axis=0) - 0.01
    pts = rng.uniform(lo, hi, size=(n, 2))
    out = []
    with MarkerRig(scene, config) as rig:
        for z in heights:
            px = np.array([rig.locate(x, y, z) for x, y in pts])
            plain = 1e3 * np.hypot(*(calib.image_to_robot(px, 0.0) - pts).T)
            fixed = 1e3 * np.hypot(*(calib.image_to_robot(px, rig.seen_height(z)) - pts).T)
            out.append({"z_m": z, "n": n,
                        "single_plane_mean_mm": float(plain.mean()),
                        "single_plane_max_mm": float(plain.max()),
                        "corrected_mean_mm": float(fixed.mean()),
                        "corrected_max_mm": float(fixed.max())})
    return out


# ---- storage ------------------------------------------------------------------------------------

def calibration_file(config: CalibrationConfig = CalibrationConfig(),
                     realism: RealismProfile | None = None) -> Path:
    """Where the mapping is stored: ``config.file``, else the shared cache directory; a realism
    profile's calibration (its own lens and sensor) is stored beside it under its digest."""
    if config.file is not None:
        path = Path(config.file)
    else:
        root = os.environ.get("GRASP_CELL_CACHE")
        base = Path(root) if root else Path.home() / ".cache" / "grasp_cell"
        path = base / "calibration_top.json"
    profile = _realism.active(realism)
    if profile is not None:
        path = path.with_name(f"{path.stem}-realism-{profile.digest()}{path.suffix}")
    return path


def save(calib: TopCalibration, path: Path | str) -> None:
    """Write the mapping as JSON atomically (temporary file + ``os.replace``)."""
    path = Path(path)
    if path.is_dir():
        raise CalibrationError(f"{path}: is a directory, not a calibration file name")
    try:
        write_atomic(path, json.dumps(calib.to_json(), indent=1))
    except OSError as exc:
        raise CalibrationError(f"{path}: cannot write the calibration ({exc.strerror or exc})") from None


def load(path: Path | str) -> TopCalibration:
    """Read a stored mapping; raises :class:`CalibrationError` if unreadable."""
    path = Path(path)
    try:
        obj = json.loads(path.read_text())
    except FileNotFoundError as exc:
        raise CalibrationError(f"{path}: no calibration file (run grasp-cell calibrate)") from exc
    except (OSError, json.JSONDecodeError) as exc:
        raise CalibrationError(f"{path}: unreadable calibration ({exc})") from exc
    return TopCalibration.from_json(obj, str(path))


def load_or_calibrate(scene: Path | str = DEFAULT_SCENE,
                      config: CalibrationConfig = CalibrationConfig(),
                      realism: RealismProfile | None = None) -> TopCalibration:
    """The stored mapping if it belongs to this compiled scene and image size, else a new one
    (saved); ``realism``: calibrated through that profile's top camera (stored apart)."""
    realism = _realism.active(realism)
    path = calibration_file(config, realism)
    want = scene_hash(scene)
    try:
        calib = load(path)
        if calib.scene_hash == want:
            return calib
    except CalibrationError:
        pass  # missing, stale format or corrupt: recalibrate
    calib = calibrate(scene, config, realism)
    save(calib, path)
    return calib
