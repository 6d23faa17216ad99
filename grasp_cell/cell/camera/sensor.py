"""The camera's sensor after the render: an 8-bit CCD (per-trial exposure, vignetting, defocus
blur, shot noise in electrons with a full well, read noise, quantisation) and, on the top camera,
radial lens distortion (an OpenCV remap). Its parameters are a profile's
:class:`~grasp_cell.cell.camera.realism.SensorConfig` and
:class:`~grasp_cell.cell.camera.realism.GeometryConfig`.
"""

from __future__ import annotations

import math
import statistics
from collections.abc import Callable
from typing import Any

import cv2
import numpy as np

from grasp_cell.cell.camera.realism import RealismProfile, SensorConfig, calibration_generator

__all__ = ["Sensor", "calibration_filter", "camera_sensor", "distortion_maps", "undistort_points"]


# Unit-variance normal quantiles at the 256 byte levels: a frame's noise costs one random byte per
# pixel (the render is 8-bit; the noise is ~1 DN, so 256 levels are far finer than the output's).
_Z = np.array([statistics.NormalDist().inv_cdf((i + 0.5) / 256.0) for i in range(256)])
_Z = (_Z / _Z.std()).astype(np.float32).reshape(1, 256)


def distortion_maps(width: int, height: int, focal_px: float, distortion: float
                    ) -> tuple[np.ndarray, np.ndarray]:
    """cv2.remap maps of radial lens distortion: the distorted pixel (x_d, y_d) shows the ideal
    image at ``c + (p_d - c)(1 + k r_d^2)``, r_d normalised by the focal length, with k set so
    that the image corner moves by ``distortion`` (relative; < 0 barrel)."""
    cx, cy = (width - 1) / 2.0, (height - 1) / 2.0
    r2c = (cx**2 + cy**2) / focal_px**2
    k = (1.0 / (1.0 + distortion) - 1.0) / r2c
    xs, ys = np.meshgrid(np.arange(width, dtype=np.float32) - cx, np.arange(height, dtype=np.float32) - cy)
    s = 1.0 + k * (xs**2 + ys**2) / focal_px**2
    return (cx + xs * s).astype(np.float32), (cy + ys * s).astype(np.float32)


def undistort_points(points: np.ndarray, width: int, height: int, focal_px: float, distortion: float
                     ) -> np.ndarray:
    """(N, 2) distorted pixels -> where the ideal (pinhole) camera sees the same points."""
    c = np.array([(width - 1) / 2.0, (height - 1) / 2.0])
    r2c = float(c @ c) / focal_px**2
    k = (1.0 / (1.0 + distortion) - 1.0) / r2c
    d = np.atleast_2d(points) - c
    return c + d * (1.0 + k * np.sum(d**2, axis=1, keepdims=True) / focal_px**2)


class Sensor:
    """One camera's sensor (and, for the top camera, lens distortion) as a post-process.

    ``shape`` is the frame's (H, W) or (H, W, 3); the vignetting map (and the distortion maps,
    when ``distortion_maps`` is given) are computed once here.
    """

    def __init__(self, config: SensorConfig, shape: tuple[int, ...], focal_px: float,
                 maps: tuple[np.ndarray, np.ndarray] | None = None) -> None:
        self.config = config
        self.shape = shape
        self.maps = maps
        h, w = shape[:2]
        cx, cy = (w - 1) / 2.0, (h - 1) / 2.0
        xs, ys = np.meshgrid(np.arange(w) - cx, np.arange(h) - cy)
        # natural vignetting cos^4 of the field angle, scaled so the corner loses ``vignetting``
        c4 = (1.0 + (xs**2 + ys**2) / focal_px**2) ** -2
        c4_corner = (1.0 + (cx**2 + cy**2) / focal_px**2) ** -2
        v = 1.0 - config.vignetting * (1.0 - c4) / (1.0 - c4_corner) if config.vignetting else np.ones_like(c4)
        v = v.astype(np.float32)
        self.vignette = np.repeat(v[:, :, None], shape[2], axis=2) if len(shape) == 3 else v
        fw = config.full_well_e
        self._k = 255.0 / fw if fw > 0 else 0.0  # DN per electron
        self._read_var = (config.read_noise_e * self._k) ** 2
        self._levels = 2**config.bits - 1
        self._read: np.ndarray | None = None

    def draw_frame_state(self, rng: np.random.Generator) -> tuple[float, float]:
        """The per-trial (exposure factor, blur sigma [px]) of this sensor."""
        c = self.config
        exposure = float(math.exp(c.exposure_sigma * rng.standard_normal())) if c.exposure_sigma else 1.0
        blur = float(rng.uniform(*c.blur_px)) if c.blur_px[1] > 0 else 0.0
        return exposure, blur

    def apply(self, image: np.ndarray, rng: np.random.Generator, exposure: float = 1.0, blur: float = 0.0
              ) -> np.ndarray:
        """The frame this sensor would read out of the ideal ``image`` (uint8, ``self.shape``)."""
        img = image
        if self.maps is not None:
            img = cv2.remap(img, self.maps[0], self.maps[1], cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
        if blur > 0:
            img = cv2.GaussianBlur(img, (0, 0), blur)
        s = cv2.multiply(img, self.vignette, scale=exposure, dtype=cv2.CV_32F)  # light on the pixel [DN]
        if self._k > 0 or self._read_var > 0:
            # one random byte per pixel, straight from the bit generator (8x faster than rng.bytes)
            raw = rng.bit_generator.random_raw(-(-img.size // 8)).view(np.uint8)[: img.size]
            z = cv2.LUT(raw.reshape(img.shape), _Z)
            # shot noise: variance = mean electrons, in DN k * s; read noise adds k^2 r^2
            sigma = cv2.sqrt(cv2.scaleAdd(s, self._k, self._read_map()))
            cv2.accumulateProduct(sigma, z, s)  # s += sigma * z
        if self._levels != 255:
            step = 255.0 / self._levels
            s = np.round(s / step) * step
        # saturate at zero and full scale, round to 8 bits (convertScaleAbs rounds and clips at 255)
        return cv2.convertScaleAbs(cv2.max(s, 0.0))

    def _read_map(self) -> np.ndarray:
        if self._read is None:
            self._read = np.full(self.shape, self._read_var, np.float32)
        return self._read


def camera_sensor(profile: RealismProfile, model: Any, camera_id: int, colour: bool, lens: bool) -> Sensor:
    """The :class:`Sensor` of a compiled model's camera (its MJCF resolution and fovy)."""
    w, h = (int(v) for v in model.cam_resolution[camera_id])
    focal = 0.5 * h / math.tan(0.5 * math.radians(float(model.cam_fovy[camera_id])))
    g = profile.geometry
    # float maps: measured faster here than OpenCV's fixed-point ones (8 against 14 ms a frame)
    maps = distortion_maps(w, h, focal, g.distortion) if lens and g.distortion else None
    return Sensor(profile.sensor, (h, w, 3) if colour else (h, w), focal, maps)


def calibration_filter(profile: RealismProfile, model: Any, camera: str = "top") -> Callable[[np.ndarray], np.ndarray]:
    """RGB render -> the grey frame ``profile``'s top camera reads (lens and sensor, nominal
    exposure and the profile's mid blur), for the calibration images; noise from
    :func:`calibration_generator`, one stream over the whole calibration."""
    sensor = camera_sensor(profile, model, int(model.camera(camera).id), colour=False, lens=True)
    rng = calibration_generator(profile)
    blur = 0.5 * sum(profile.sensor.blur_px)

    def post(rgb: np.ndarray) -> np.ndarray:
        return sensor.apply(cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY), rng, 1.0, blur)

    return post
